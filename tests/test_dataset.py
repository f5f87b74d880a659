"""Reading and writing torque data sets: round trips and precise errors."""

from __future__ import annotations

import numpy as np
import pytest

from robolearn.dataset import TorqueDataset, dataset_bytes, load_dataset, save_dataset
from robolearn.errors import DataFormatError
from robolearn.spinbot import load_dataset as load_spinbot


def _ds(n=7, seed=0):
    rng = np.random.default_rng(seed)
    return TorqueDataset(*(rng.normal(size=(n, 3)) for _ in range(4)), rate=500.0,
                         units=("m", "rad", "m"))


@pytest.mark.parametrize("fmt", ["course", "csv", "npz"])
def test_round_trip_is_exact(tmp_path, fmt):
    ds = _ds()
    path = save_dataset(ds, tmp_path / f"d.{ {'course': 'txt'}.get(fmt, fmt)}")
    back = load_dataset(path)
    for g in ("q", "dq", "ddq", "u"):
        np.testing.assert_array_equal(getattr(back, g), getattr(ds, g))
    assert back.n_joints == 3


def test_format_override_and_deterministic_bytes(tmp_path):
    ds = _ds()
    path = save_dataset(ds, tmp_path / "d.data", fmt="csv")
    assert load_dataset(path, "csv").n_samples == 7
    for fmt in ("course", "csv", "npz"):
        assert dataset_bytes(ds, fmt) == dataset_bytes(_ds(), fmt)


def test_csv_header_names_channels_and_units(tmp_path):
    path = save_dataset(_ds(), tmp_path / "d.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header[:3] == ["q1 [m]", "q2 [rad]", "q3 [m]"]
    assert header[3] == "dq1 [m/s]" and header[-2] == "u2 [Nm]" and header[-1] == "u3 [N]"


def test_course_file_layout(course_data_path):
    ds = load_spinbot(course_data_path)
    assert (ds.n_samples, ds.n_joints) == (100, 3)
    assert ds.q[0, 0] == pytest.approx(9.5172117e-03)


def _write(tmp_path, text, name="bad.txt"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_empty_file(tmp_path):
    with pytest.raises(DataFormatError, match="bad.txt: empty file"):
        load_dataset(_write(tmp_path, "\n\n"))


def test_ragged_rows_name_the_line(tmp_path):
    rows = "\n".join(" ".join(["1.0"] * (5 if i != 4 else 4)) for i in range(12))
    with pytest.raises(DataFormatError, match=r"bad.txt, line 5: ragged rows"):
        load_dataset(_write(tmp_path, rows))


def test_non_numeric_names_line_and_column(tmp_path):
    rows = [["1.0"] * 5 for _ in range(12)]
    rows[2][3] = "abc"
    with pytest.raises(DataFormatError, match=r"line 3, column 4: not a number: 'abc'"):
        load_dataset(_write(tmp_path, "\n".join(" ".join(r) for r in rows)))


def test_nan_names_line_and_column(tmp_path):
    rows = [["1.0"] * 5 for _ in range(12)]
    rows[7][1] = "nan"
    with pytest.raises(DataFormatError, match=r"line 8, column 2: non-finite"):
        load_dataset(_write(tmp_path, "\n".join(" ".join(r) for r in rows)))


@pytest.mark.parametrize("n_rows", [11, 13])
def test_wrong_channel_count_for_the_spinbot(tmp_path, n_rows):
    text = "\n".join(" ".join(["1.0"] * 5) for _ in range(n_rows))
    with pytest.raises(DataFormatError, match=f"expected 12 channels.*found {n_rows}"):
        load_spinbot(_write(tmp_path, text))


def test_csv_errors(tmp_path):
    with pytest.raises(DataFormatError, match="line 3: 2 fields"):
        load_dataset(_write(tmp_path, "a,b,c,d\n1,2,3,4\n1,2\n", "x.csv"))
    with pytest.raises(DataFormatError, match="no data rows"):
        load_dataset(_write(tmp_path, "a,b,c,d\n", "y.csv"))


def test_npz_errors(tmp_path):
    path = tmp_path / "x.npz"
    np.savez(path, q=np.zeros((3, 3)))
    with pytest.raises(DataFormatError, match="missing arrays"):
        load_dataset(path)
    np.savez(path, q=np.zeros((3, 3)), dq=np.zeros((3, 3)), ddq=np.full((3, 3), np.inf),
             u=np.zeros((3, 3)))
    with pytest.raises(DataFormatError, match=r"non-finite value in ddq\[0, 0\]"):
        load_dataset(path)
    _write(tmp_path, "garbage", "z.npz")
    with pytest.raises(DataFormatError, match="not a readable npz"):
        load_dataset(tmp_path / "z.npz")


def test_unknown_suffix_and_format(tmp_path):
    with pytest.raises(DataFormatError, match="cannot tell the format"):
        load_dataset(tmp_path / "x.bin")
    with pytest.raises(DataFormatError, match="unknown format 'xml'"):
        load_dataset(tmp_path / "x.txt", "xml")
    with pytest.raises(FileNotFoundError):
        load_dataset(tmp_path / "missing.txt")
