"""Reading and writing torque data sets: round trips and precise errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robolearn.dataset import TorqueDataset, dataset_bytes, load_dataset, save_dataset
from robolearn.errors import DataFormatError, ParameterError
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
    first, header = path.read_text().splitlines()[:2]
    assert first.startswith("# robolearn-dataset ")
    header = header.split(",")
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
        load_dataset(_write(tmp_path, "q1,dq1,ddq1,u1\n1,2,3,4\n1,2\n", "x.csv"))
    with pytest.raises(DataFormatError, match="no data rows"):
        load_dataset(_write(tmp_path, "q1,dq1,ddq1,u1\n", "y.csv"))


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


# --- reading by name, metadata, conventions --------------------------------------------------


def test_csv_columns_are_read_by_name_in_any_order(tmp_path):
    ds = _ds(n=20)
    path = save_dataset(ds, tmp_path / "d.csv")
    _meta, header, *rows = path.read_text().splitlines()
    cells = [r.split(",") for r in [header, *rows]]
    order = np.random.default_rng(3).permutation(12)
    shuffled = "\n".join(",".join(row[k] for k in order) for row in cells)
    back = load_dataset(_write(tmp_path, shuffled + "\n", "s.csv"))
    for g in ("q", "dq", "ddq", "u"):
        np.testing.assert_array_equal(getattr(back, g), getattr(ds, g))
    assert back.joint_names == ("q1", "q2", "q3") and back.units == ("m", "rad", "m")


def test_csv_named_joints_round_trip(tmp_path):
    ds = _ds().replace(joint_names=("shoulder", "elbow", "wrist"), units=("rad", "rad", "rad"))
    path = save_dataset(ds, tmp_path / "d.csv")
    assert "dq_elbow [rad/s]" in path.read_text() and "u_wrist [Nm]" in path.read_text()
    back = load_dataset(path)
    assert back.joint_names == ds.joint_names
    np.testing.assert_array_equal(back.u, ds.u)


@pytest.mark.parametrize(
    ("header", "needle"),
    [
        ("a,b,c,d,e,f,g,h,i,j,k,l", "no dq column for joints a, b"),
        ("q1,dq1,ddq1,u2", "'u2' names no joint"),
        ("q1,dq1,ddq1,u1,u1", "repeated column names"),
        ("q1 [m],dq1 [rad/s],ddq1,u1", "unit 'rad/s' does not fit joint 'q1'"),
        ("q1 [deg],dq1,ddq1,u1", "unknown position unit 'deg'"),
        ("dq1,ddq1,u1", "names no joint"),
    ],
)
def test_csv_unknown_or_inconsistent_names_are_refused(tmp_path, header, needle):
    n = len(header.split(","))
    text = header + "\n" + ",".join(["1"] * n) + "\n" + ",".join(["2"] * n) + "\n"
    with pytest.raises(DataFormatError, match="line 1") as info:
        load_dataset(_write(tmp_path, text, "h.csv"))
    assert needle in str(info.value) and "h.csv" in str(info.value)


def test_utf8_bom_loads(tmp_path):
    path = save_dataset(_ds(), tmp_path / "d.csv")
    bom = tmp_path / "excel.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + path.read_text().split("\n", 1)[1].encode())
    np.testing.assert_array_equal(load_dataset(bom).q, _ds().q)


@pytest.mark.parametrize("fmt", ["course", "csv", "npz"])
def test_metadata_rate_and_names_survive_every_format(tmp_path, fmt):
    ds = _ds().replace(rate=123.5, joint_names=("a", "b", "c"), units=("rad", "m", "rad"),
                       metadata={"contact": "disabled", "dropped_samples": 4, "viscous_added": [0.1]})
    back = load_dataset(save_dataset(ds, tmp_path / f"d.{ {'course': 'txt'}.get(fmt, fmt)}"))
    assert back.rate == 123.5 and back.joint_names == ("a", "b", "c")
    assert back.units == ("rad", "m", "rad")
    assert back.metadata == {"contact": "disabled", "dropped_samples": 4, "viscous_added": [0.1]}
    assert json.loads(json.dumps(back.metadata)) == back.metadata  # plain JSON-able dict
    assert back.source.endswith(f"d.{ {'course': 'txt'}.get(fmt, fmt)}")


def test_course_conventions_applied_once_at_load(course_data_path, tmp_path):
    from robolearn.spinbot import course_dataset

    ds = load_dataset(course_data_path)  # the generic reader, no Spinbot-specific repair
    assert ds.rate == 500.0 and ds.units == ("m", "rad", "m")
    assert ds.metadata["conventions"] == "course"
    assert course_dataset().rate == 500.0 and load_spinbot(course_data_path).units == ds.units
    # Other joint counts have no convention: no units, no rate.
    text = "\n".join(" ".join(["1.0"] * 5) for _ in range(8))
    two = load_dataset(_write(tmp_path, text))
    assert two.rate is None and two.units == ("", "")


def test_split_is_the_one_70_30_split(course_data_path):
    ds = load_dataset(course_data_path)
    train, test = ds.split()
    assert (train.n_samples, test.n_samples) == (70, 30)
    np.testing.assert_array_equal(np.vstack([train.u, test.u]), ds.u)
    assert train.rate == 500.0 and test.units == ds.units
    assert ds.split(0.5)[0].n_samples == 50
    for bad in (0, 1, 1.5, float("nan"), 0.01, "x"):
        with pytest.raises(ParameterError, match="^fraction"):
            ds.split(bad)


# --- adversarial files ----------------------------------------------------------------------


def _npz(tmp_path, name="x.npz", **arrays):
    base = {g: np.zeros((3, 2)) for g in ("q", "dq", "ddq", "u")}
    base.update(arrays)
    path = tmp_path / name
    with open(path, "wb") as fh:
        np.savez(fh, **base)
    return path


@pytest.mark.parametrize(
    ("arrays", "needle"),
    [
        ({"u": np.array([[1, "a"]] * 3, dtype=object)}, "'u' holds Python objects"),
        ({"q": np.zeros((3, 2), dtype=complex)}, "'q' has dtype complex128"),
        ({"rate": np.float64(np.nan)}, "'rate' must be a positive finite"),
        ({"rate": np.float64(-5.0)}, "'rate' must be a positive finite"),
        ({"rate": np.zeros(2)}, "'rate' must be one real number"),
        ({"joint_names": np.array(["a"])}, "'joint_names' must hold 2 strings"),
        ({"extra": np.zeros(2)}, "unknown arrays ['extra']"),
        ({"ddq": np.full((3, 2), 1e300)}, "absurd magnitude (beyond 1e+12) in ddq[0, 0]"),
        ({g: np.zeros((1, 2)) for g in ("q", "dq", "ddq", "u")}, "need at least 2 samples"),
    ],
)
def test_bad_npz_contents_are_named(tmp_path, arrays, needle):
    path = _npz(tmp_path, **arrays)
    with pytest.raises(DataFormatError) as info:
        load_dataset(path)
    assert str(info.value).startswith(str(path)) and needle in str(info.value)


def test_npy_random_bytes_directory_and_devices_are_named(tmp_path):
    np.save(tmp_path / "a.npy", np.zeros(3))
    (tmp_path / "a.npy").rename(tmp_path / "a.npz")
    with pytest.raises(DataFormatError, match="a single .npy array"):
        load_dataset(tmp_path / "a.npz")
    (tmp_path / "r.npz").write_bytes(np.random.default_rng(0).bytes(500))
    with pytest.raises(DataFormatError, match="not a readable npz archive") as info:
        load_dataset(tmp_path / "r.npz")
    assert "pickle" not in str(info.value)
    (tmp_path / "dir.txt").mkdir()
    with pytest.raises(DataFormatError, match="dir.txt: is a directory"):
        load_dataset(tmp_path / "dir.txt")
    with pytest.raises(DataFormatError, match="/dev/zero: not a regular file"):
        load_dataset("/dev/zero", "course")
    (tmp_path / "bin.txt").write_bytes(b"\x00\x01\xff" * 10)
    with pytest.raises(DataFormatError, match="bin.txt: not a text file"):
        load_dataset(tmp_path / "bin.txt")


def test_oversized_file_is_refused_before_reading(tmp_path):
    path = _write(tmp_path, "\n".join(" ".join(["1.0"] * 50) for _ in range(12)))
    with pytest.raises(DataFormatError, match="beyond the 100-byte limit"):
        load_dataset(path, max_bytes=100)


@pytest.mark.parametrize(("token", "needle"), [("1e300", "absurd magnitude"), ("inf", "non-finite"),
                                              ("-1e13", "absurd magnitude")])
def test_absurd_values_in_text_name_line_and_column(tmp_path, token, needle):
    rows = [["1.0"] * 5 for _ in range(12)]
    rows[9][2] = token
    with pytest.raises(DataFormatError, match=rf"line 10, column 3: {needle}"):
        load_dataset(_write(tmp_path, "\n".join(" ".join(r) for r in rows)))


def test_one_sample_names_the_file(tmp_path):
    with pytest.raises(DataFormatError, match=r"one.txt: need at least 2 samples, found 1"):
        load_dataset(_write(tmp_path, "\n".join(["1.0"] * 12), "one.txt"))


def test_output_suffix_must_be_a_format(tmp_path):
    from robolearn.dataset import output_format

    assert output_format(tmp_path / "d.TXT") == "course" and output_format("d.x", "npz") == "npz"
    with pytest.raises(DataFormatError, match="d.json: cannot tell the format"):
        output_format(tmp_path / "d.json")
    with pytest.raises(DataFormatError, match="d.json: cannot tell the format"):
        save_dataset(_ds(), tmp_path / "d.json")
    assert not (tmp_path / "d.json").exists()


def test_bad_header_json_is_named(tmp_path):
    text = "# robolearn-dataset {bad\n" + "\n".join(" ".join(["1.0"] * 5) for _ in range(12))
    with pytest.raises(DataFormatError, match="line 1: bad robolearn-dataset header"):
        load_dataset(_write(tmp_path, text))


@pytest.mark.parametrize("fmt", ["csv", "npz"])
def test_constraint_force_channel_round_trips(tmp_path, fmt):
    ds = _ds().replace(constraint_force=np.arange(21.0).reshape(7, 3))
    back = load_dataset(save_dataset(ds, tmp_path / f"d.{fmt}"))
    np.testing.assert_array_equal(back.constraint_force, ds.constraint_force)
    np.testing.assert_array_equal(back.subset(slice(2, 4)).constraint_force, ds.constraint_force[2:4])
    assert _ds().constraint_force is None and load_dataset(save_dataset(_ds(), tmp_path / f"e.{fmt}")) \
        .constraint_force is None
    with pytest.raises(DataFormatError, match="no constraint-force channel"):
        save_dataset(ds, tmp_path / "d.txt")


def test_a_format_that_contradicts_the_suffix_is_refused(tmp_path):
    from robolearn.dataset import output_format

    with pytest.raises(DataFormatError, match="format 'course' does not match the suffix '.npz'"):
        output_format(tmp_path / "d.npz", "course")
    assert output_format(tmp_path / "d.data", "csv") == "csv"


# --- fuzzing: any bytes either load or raise DataFormatError -----------------------------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def _valid_bytes(fmt: str) -> bytes:
    return dataset_bytes(_ds(n=4), fmt)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fmt=st.sampled_from(["course", "csv", "npz"]), data=st.data())
def test_mutated_files_load_or_raise_data_format_error(tmp_path, fmt, data):
    raw = bytearray(_valid_bytes(fmt))
    for _ in range(data.draw(st.integers(1, 6))):
        op = data.draw(st.sampled_from(["flip", "cut", "insert"]))
        i = data.draw(st.integers(0, max(0, len(raw) - 1)))
        if op == "flip" and raw:
            raw[i] = data.draw(st.integers(0, 255))
        elif op == "cut":
            del raw[i:i + data.draw(st.integers(1, 50))]
        else:
            raw[i:i] = data.draw(st.binary(min_size=1, max_size=20))
    path = tmp_path / f"f.{ {'course': 'txt'}.get(fmt, fmt)}"
    path.write_bytes(bytes(raw))
    try:
        ds = load_dataset(path)
    except DataFormatError as exc:
        assert str(exc).startswith(str(path)) and "\n" not in str(exc)
    else:  # what loads is sane
        assert ds.n_samples >= 2 and np.all(np.isfinite(ds.X)) and np.all(np.abs(ds.u) <= 1e12)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.text(alphabet=st.sampled_from(list("0123456789.,-+eE naif#[]qdu_\n\t\ufeff")), max_size=300))
def test_random_text_loads_or_raises_data_format_error(tmp_path, text):
    for suffix in ("txt", "csv"):
        path = tmp_path / f"r.{suffix}"
        path.write_text(text, encoding="utf-8")
        try:
            load_dataset(path)
        except DataFormatError as exc:
            assert "\n" not in str(exc)


@pytest.mark.parametrize("fmt", ["course", "csv", "npz"])
def test_byte_flips_load_or_raise_data_format_error(tmp_path, fmt):
    """Seeded byte flips (they once reached zlib.error, NotImplementedError and csv.Error)."""
    rng = np.random.default_rng(0)
    good = dataset_bytes(TorqueDataset(*(rng.normal(size=(50, 3)) for _ in range(4)), rate=500.0), fmt)
    path = tmp_path / f"f.{ {'course': 'txt'}.get(fmt, fmt)}"
    refused = 0
    for _ in range(150):
        raw = bytearray(good)
        for i in rng.integers(0, len(raw), size=rng.integers(1, 5)):
            raw[i] = rng.integers(0, 256)
        path.write_bytes(bytes(raw))
        try:
            load_dataset(path)
        except DataFormatError:
            refused += 1
    assert refused > 100


# ------------------------------------------------------------------ CSV names (issue 31)


def _named(names, units=None):
    rng = np.random.default_rng(3)
    n = len(names)
    return TorqueDataset(*(rng.normal(size=(4, n)) for _ in range(4)), rate=100.0,
                         joint_names=tuple(names), units=units or ("rad",) * n)


@pytest.mark.parametrize("names", [("el,bow", "bow"), ('=HYPERLINK("http://x","y")', "+1", "-a", "@b"),
                                   ('a"b', "new line"), ("é ü", "a[b]c"), ("q2", "x")])
def test_csv_quotes_and_neutralises_names_and_reads_them_back(tmp_path, names):
    ds = _named(names)
    path = save_dataset(ds, tmp_path / "d.csv")
    header = next(r for r in path.read_text().splitlines() if not r.startswith("#"))
    assert not header.startswith(("=", "+", "-", "@"))
    assert ",=" not in header and ",+" not in header and ",@" not in header  # no live formula
    back = load_dataset(path)
    assert back.joint_names == ds.joint_names
    np.testing.assert_array_equal(back.u, ds.u)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.text(min_size=1, max_size=12), min_size=1, max_size=3, unique=True))
def test_every_csv_name_the_writer_accepts_reads_back(names):
    import tempfile
    from pathlib import Path

    ds = _named(names)
    with tempfile.TemporaryDirectory() as tmp:
        try:
            path = save_dataset(ds, Path(tmp) / "d.csv")
        except DataFormatError as exc:
            assert "write .npz" in str(exc)
            return
        back = load_dataset(path)
        assert back.joint_names == ds.joint_names
        np.testing.assert_array_equal(back.q, ds.q)


def test_crafted_header_json_is_out_of_range_not_internal(tmp_path):
    path = save_dataset(_ds(), tmp_path / "d.csv")
    text = path.read_text()
    head, rest = text.split("\n", 1)
    deep = head.replace('"metadata": {}', '"metadata": {"x": ' + "[" * 5000 + "]" * 5000 + "}")
    digits = head.replace('"metadata": {}', '"metadata": {"x": ' + "9" * 5000 + "}")
    assert deep != head and digits != head
    for crafted, why in ((deep, "nested deeper"), (digits, "out of range")):
        path.write_text(crafted + "\n" + rest)
        with pytest.raises(DataFormatError, match=f"line 1: bad robolearn-dataset header .*{why}"):
            load_dataset(path)
