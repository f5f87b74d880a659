"""Strict number parsing (``robolearn.numparse``): ASCII decimal notation only."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from robolearn.numparse import MAX_INT_DIGITS, float_arg, int_arg, parse_float, parse_int


@pytest.mark.parametrize(("text", "value"), [("1", 1.0), ("-2.5", -2.5), ("+7", 7.0), (".5", 0.5),
                                             ("7.", 7.0), ("1e-3", 1e-3), ("-1E+300", -1e300), (" 3 ", 3.0)])
def test_plain_decimals_parse_as_float_does(text, value):
    assert parse_float(text) == value == float(text)


@pytest.mark.parametrize("text", ["nan", "-inf", "Infinity", "+NaN"])
def test_non_finite_words_parse_and_callers_refuse_them(text):
    assert not math.isfinite(parse_float(text))


@pytest.mark.parametrize("text", ["1_000", "1e1_0", "\u0661\u0662", "\uff11", "\u00b2", "0x10", "1,5", "",
                                  "e3", "1e", "--1", "1.2.3", "in f", "\u20071"])
def test_what_float_accepts_beyond_ascii_decimals_is_refused(text):
    with pytest.raises(ValueError, match="not a plain decimal number"):
        parse_float(text)


@pytest.mark.parametrize("text", ["1_0", "\u0661", "1.0", "1e3", "", "+", "0b1"])
def test_integers_are_ascii_digits_with_a_sign(text):
    with pytest.raises(ValueError, match="not a plain decimal integer"):
        parse_int(text)
    assert parse_int(" -12 ") == -12 and parse_int("+0") == 0


def test_huge_integers_are_out_of_range_not_an_internal_error():
    assert parse_int("9" * MAX_INT_DIGITS) == int("9" * MAX_INT_DIGITS)
    with pytest.raises(ValueError, match=f"an integer of {MAX_INT_DIGITS + 1} digits is out of range"):
        parse_int("9" * (MAX_INT_DIGITS + 1))
    with pytest.raises(ValueError, match="not a number"):
        parse_float(None)


def test_argparse_types_name_the_builtin_they_replace():
    assert (float_arg.__name__, int_arg.__name__) == ("float", "int")
    assert float_arg("2.5") == 2.5 and int_arg("3") == 3


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_every_repr_of_a_float_round_trips(x):
    assert parse_float(repr(x)) == x


@given(st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=8))
def test_whatever_parses_is_what_float_reads_and_ascii(text):
    try:
        value = parse_float(text)
    except ValueError:
        return
    assert text.strip(" \t\r\n").isascii()
    assert value == float(text) or (math.isnan(value) and math.isnan(float(text)))
