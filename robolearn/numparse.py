"""Strict parsing of numbers written as text: data cells and command-line values.

Python's ``float()`` and ``int()`` accept more than a data file or an option means: digit
group underscores (``1_000``), any Unicode decimal digit (Arabic-Indic ``١٢``, full-width
``１``) and surrounding whitespace. A cell ``1_0`` read as ten is silently wrong, so every
reader and every numeric option of the CLI goes through :func:`parse_float` and
:func:`parse_int`, which take only ASCII decimal notation:

- floats: an optional sign, ASCII digits with an optional point, an optional exponent
  (``-1.5e-3``, ``.5``, ``7.``), or the words ``nan``, ``inf``, ``infinity`` (any case;
  the callers refuse non-finite values with their own message);
- integers: an optional sign and ASCII digits, at most :data:`MAX_INT_DIGITS` of them.

Both raise ``ValueError`` like the built-ins they replace (argparse then reports
"invalid float value"); the message names the text.
"""

from __future__ import annotations

import re

__all__ = ["MAX_INT_DIGITS", "float_arg", "int_arg", "parse_float", "parse_int"]

#: Longest integer accepted (digits): beyond it no count, seed or size of this project fits.
MAX_INT_DIGITS = 100

_FLOAT = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
_WORDS = re.compile(r"[+-]?(?:nan|inf|infinity)", re.ASCII | re.IGNORECASE)
_INT = re.compile(r"[+-]?[0-9]+", re.ASCII)


def parse_float(text: str) -> float:
    """``float(text)`` for plain ASCII decimal notation only (see the module docstring)."""
    if not isinstance(text, str):
        raise ValueError(f"not a number: {text!r}")
    token = text.strip(" \t\r\n")
    if not (_FLOAT.fullmatch(token) or _WORDS.fullmatch(token)):
        raise ValueError(f"not a plain decimal number: {text!r}")
    return float(token)


def parse_int(text: str) -> int:
    """``int(text)`` for an optional sign and ASCII digits only (see the module docstring)."""
    if not isinstance(text, str):
        raise ValueError(f"not an integer: {text!r}")
    token = text.strip(" \t\r\n")
    if not _INT.fullmatch(token):
        raise ValueError(f"not a plain decimal integer: {text!r}")
    if len(token.lstrip("+-")) > MAX_INT_DIGITS:
        raise ValueError(f"an integer of {len(token.lstrip('+-'))} digits is out of range")
    return int(token)


def float_arg(text: str) -> float:
    """argparse ``type`` replacing ``float``: :func:`parse_float`."""
    return parse_float(text)


def int_arg(text: str) -> int:
    """argparse ``type`` replacing ``int``: :func:`parse_int`."""
    return parse_int(text)


# argparse names the type in its message ("invalid float value: '1_0'"), as for the built-ins
float_arg.__name__ = "float"
int_arg.__name__ = "int"
