"""The one CSV table reader (``robolearn.table``): rows, comments and errors with their place."""

from __future__ import annotations

import numpy as np
import pytest

from robolearn.errors import DataFormatError, MissingFileError
from robolearn.table import MAX_ABS, read_table, split_unit, time_columns


def _file(tmp_path, text: str | bytes, name: str = "t.csv"):
    path = tmp_path / name
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


def test_rows_keep_their_line_numbers_and_comments_before_the_header(tmp_path):
    table = read_table(_file(tmp_path, '\ufeff# one\n\n# two\na,"b,c", d \n1,2,3\n# skipped\n\n4,5,6\n'))
    assert table.header == ("a", "b,c", " d ") and table.names == ["a", "b,c", "d"]
    assert table.header_line == 4 and table.comments == ((1, "# one"), (3, "# two"))
    assert [line for line, _ in table.rows] == [5, 8]
    np.testing.assert_array_equal(table.numbers(), [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_array_equal(table.numbers([2, 0]), [[3, 1], [6, 4]])
    assert table.cells(1) == ["2", "5"]
    assert [line for line, _ in table.subset(np.array([False, True])).rows] == [8]


@pytest.mark.parametrize(("text", "needle"), [
    ("a,b\n1,2\n3\n", "t.csv, line 3: 1 fields, the header has 2"),
    ("a,b\n1,x\n", "t.csv, line 2, column 2: not a number: 'x'"),
    ("a,b\n1,1_000\n", "t.csv, line 2, column 2: not a number: '1_000'"),
    ("a,b\n\u0661,1\n", "t.csv, line 2, column 1: not a number"),
    ("a,b\n1,nan\n", "t.csv, line 2, column 2: non-finite value nan"),
    ("a,b\n1,2e12\n", f"t.csv, line 2, column 2: absurd magnitude (beyond {MAX_ABS:g})"),
    ("# only a comment\n\n", "t.csv: empty file: no header"),
])
def test_errors_name_file_line_and_column(tmp_path, text, needle):
    table_error = None
    try:
        read_table(_file(tmp_path, text)).numbers()
    except DataFormatError as exc:
        table_error = str(exc)
    assert table_error is not None and needle in table_error, table_error


def test_files_that_are_not_text_tables_are_refused(tmp_path):
    with pytest.raises(DataFormatError, match="contains NUL bytes"):
        read_table(_file(tmp_path, b"a,b\n1,\x002\n"))
    with pytest.raises(DataFormatError, match=r"not a UTF-8 text file \(format 'log'\): byte 4"):
        read_table(_file(tmp_path, b"a,b\n\xff\n"), fmt="log")
    with pytest.raises(DataFormatError, match="is a directory"):
        read_table(tmp_path)
    with pytest.raises(MissingFileError):
        read_table(tmp_path / "none.csv")
    with pytest.raises(DataFormatError, match="beyond the 5-byte limit"):
        read_table(_file(tmp_path, "a,b\n1,2\n"), max_bytes=5)


def test_time_columns_and_units():
    names = ["x", "__time", "header.stamp", "%time", "time [ms]", "timeout", "stamps"]
    assert time_columns(names) == [1, 2, 3, 4]
    assert split_unit(" time [ms] ") == ("time", "ms") and split_unit("q1") == ("q1", "")
