"""Generated malformed data files for every command that reads one (hypothesis).

Random text in the shapes the loaders expect (numbers, separators, headers, non-finite and
huge values, ragged rows) and random bytes, under each suffix the loaders dispatch on.
Every file must be either read (exit 0, no warning) or refused in one line naming it.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ._harness import assert_ok, assert_refused, run_cli

_TOKENS = st.sampled_from(["1", "0", "-2.5", "1e300", "-1e308", "nan", "inf", "", "x", "q1",
                           "u3", "1,2", "\ufeff", "0x10", "1e-320", "+7", "é"])
_LINE = st.lists(_TOKENS, min_size=0, max_size=13).map(lambda t: " ".join(t))
_CSV_LINE = st.lists(_TOKENS, min_size=0, max_size=13).map(lambda t: ",".join(t))
_TEXT = st.lists(st.one_of(_LINE, _CSV_LINE), min_size=0, max_size=12).map("\n".join)

#: Commands reading a data file; ``{F}`` is the generated file.
READERS = {
    "spinbot identify": ["spinbot", "identify", "{F}", "--json"],
    "identify ols": ["identify", "--model", "spinbot", "--data", "{F}", "--json"],
    "gridworld solve": ["gridworld", "solve", "--grid", "{F}", "--horizon", "2", "--json"],
}


def _check(o, path):
    if o.code == 0:
        assert_ok(o)
        assert not o.warnings, o.describe()
    else:
        assert_refused(o)
        assert path.name in o.err, o.describe()


@pytest.mark.parametrize("reader", sorted(READERS))
@pytest.mark.parametrize("suffix", [".txt", ".csv"])
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=_TEXT)
def test_generated_text_files_are_read_or_refused_in_one_line(tmp_path, reader, suffix, text):
    path = tmp_path / f"data{suffix}"
    path.write_text(text, encoding="utf-8")
    argv = [a.replace("{F}", str(path)) for a in READERS[reader]]
    _check(run_cli(argv, tmp_path), path)


@pytest.mark.parametrize("reader", sorted(READERS))
@pytest.mark.parametrize("suffix", [".txt", ".npz", ".csv"])
@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=300))
def test_generated_binary_files_are_refused_in_one_line(tmp_path, reader, suffix, data):
    path = tmp_path / f"data{suffix}"
    path.write_bytes(data)
    argv = [a.replace("{F}", str(path)) for a in READERS[reader]]
    _check(run_cli(argv, tmp_path), path)


@pytest.mark.parametrize("reader", ["spinbot identify", "identify ols"])
@pytest.mark.parametrize(
    "arrays",
    [
        {"q": np.zeros((5, 3), dtype=object)},                       # object array
        {"q": np.zeros((5, 3)) + 1j},                                # complex
        {"q": np.full((5, 3), np.nan), "dq": np.zeros((5, 3))},      # NaN, missing keys
        {},                                                          # empty archive
    ],
    ids=["object", "complex", "nan", "empty"],
)
def test_malformed_npz_archives_are_refused(tmp_path, reader, arrays):
    path = tmp_path / "data.npz"
    np.savez(path, **arrays)
    argv = [a.replace("{F}", str(path)) for a in READERS[reader]]
    o = run_cli(argv, tmp_path)
    assert_refused(o, "data.npz")
