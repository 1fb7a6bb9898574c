"""pwaopt.io: strict numbers, duplicate and identical columns, overflow, line numbers, atomic CSV writing."""

from __future__ import annotations

import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

from pwaopt.exceptions import DataError
from pwaopt.io import parse_number, read_csv, write_csv
from pwaopt.limits import MAX_ABS_VALUE


@pytest.mark.parametrize("text, value", [("1", 1.0), ("-2.5", -2.5), ("+.5", 0.5), ("5.", 5.0), ("1e3", 1000.0),
                                         ("  3.25E-2 ", 0.0325), ("-0", 0.0)])
def test_plain_decimal_numbers_parse(text, value):
    assert parse_number(text, "x") == value


@pytest.mark.parametrize(
    "text, message",
    [
        ("1_000", "digit separators '_' are not accepted"),
        ("0x10", "only decimal numbers are accepted"),
        ("-0x10", "only decimal numbers are accepted"),
        ("0b101", "only decimal numbers are accepted"),
        ("١٢", "is not a number"),  # Arabic-Indic digits, which float() accepts
        ("1,5", "is not a number"),
        ("1e", "is not a number"),
        ("abc", "is not a number"),
        ("nan", "is not finite"),
        ("-Infinity", "is not finite"),
        ("1e309", "overflows a 64-bit float"),
        ("", "empty value"),
    ],
)
def test_other_spellings_are_refused_with_a_reason(text, message):
    with pytest.raises(DataError, match=message):
        parse_number(text, "--seed")


def test_too_large_magnitudes_are_reported_as_overflow():
    with pytest.raises(DataError, match=r"1e308 is too large \(numeric overflow"):
        parse_number("1e308", "cell", max_abs=1e100)
    assert parse_number("1e99", "cell", max_abs=1e100) == 1e99


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_repr_of_every_float_round_trips(x):
    assert parse_number(repr(x), "x") == x


def write(tmp_path, text, name="d.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "cell, message",
    [("1_000", "line 3, column 'u': '1_000' is not a number (digit separators"),
     ("0x10", "line 3, column 'u': '0x10' is not a number (only decimal"),
     ("1e308", "line 3, column 'u': 1e308 is too large (numeric overflow"),
     ("-1e309", "line 3, column 'u': -1e309 overflows a 64-bit float"),
     ("inf", "line 3, column 'u': inf is not finite (fill or drop missing samples)"),
     ("", "line 3, column 'u': empty cell")],
)
def test_cells_are_parsed_strictly(tmp_path, cell, message):
    table = read_csv(write(tmp_path, f"u,y\n1,2\n{cell},3\n"))
    with pytest.raises(DataError, match=re.escape(message)):
        table.column("u")


_DECIMALS = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False, min_value=-1e100, max_value=1e100).map(repr),
    st.from_regex(r"\A[+-]?(?:[0-9]{1,20}(?:\.[0-9]{0,20})?|\.[0-9]{1,20})(?:[eE][+-]?[0-9]{1,2})?\Z"),
)


@given(st.lists(_DECIMALS, min_size=1, max_size=30))
def test_a_column_reads_the_same_numbers_as_its_cells_one_by_one(tmp_path_factory, cells):
    """The vectorised path of ``CsvTable.column`` against :func:`parse_number` cell by cell."""
    path = tmp_path_factory.mktemp("col") / "d.csv"
    path.write_text("u,y\n" + "".join(f"{c},1\n" for c in cells))
    expected = [parse_number(c, "cell", max_abs=MAX_ABS_VALUE) if abs(float(c)) <= MAX_ABS_VALUE else None
                for c in cells]
    table = read_csv(path)
    if None in expected:
        with pytest.raises(DataError, match="is too large|overflows"):
            table.column("u")
    else:
        assert table.column("u").tolist() == expected


def test_line_numbers_count_comment_and_blank_lines(tmp_path):
    table = read_csv(write(tmp_path, "# a comment\nu,y\n\n1,2\n# another\nbad,3\n"))
    with pytest.raises(DataError, match="line 6, column 'u'"):
        table.column("u")


def test_only_csv_line_ends_split_rows(tmp_path):
    # \u2028 and \f are not line ends in CSV: str.splitlines made 3 rows (and wrong line numbers) of these 2
    with pytest.raises(DataError, match="line 2 has 3 cells"):
        read_csv(write(tmp_path, "u,y\n1,2\u20283,4\n5,6\n"))
    table = read_csv(write(tmp_path, "u,y\r\n1,2\r\n\r\n3,4\r5,6\n", "crlf.csv"))
    assert table.rows == [["1", "2"], ["3", "4"], ["5", "6"]] and table.lines == [2, 4, 5]


def test_a_row_with_a_cell_too_many_is_refused_and_trailing_empty_cells_are_not(tmp_path):
    with pytest.raises(DataError, match="line 4 has 3 cells, the header names 2 columns: a cell too many"):
        read_csv(write(tmp_path, "u,y\n1,2\n# c\n3,4,5\n"))
    assert read_csv(write(tmp_path, "u,y\n1,2,\n3,4,,\n", "t.csv")).rows == [["1", "2"], ["3", "4"]]


def test_duplicate_column_names_are_refused(tmp_path):
    with pytest.raises(DataError, match="columns 0 and 2 .* are both named 'u': rename one"):
        read_csv(write(tmp_path, "u,y,u\n1,2,3\n"))
    # empty names (a trailing delimiter, as in the Cascaded Tanks file) are not duplicates
    assert read_csv(write(tmp_path, '"u","y",,\n1,2,,\n', "t.csv")).columns == ["u", "y", "", ""]


@pytest.mark.parametrize(
    "roles, message",
    [({"--u": ["y"], "--y": ["y"]}, "column 'y' is chosen twice (--u and --y both name it)"),
     ({"--u": ["u", "0"], "--y": ["y"]}, "column 'u' is chosen twice (--u names it twice)"),
     ({"--u": ["1"], "--y": ["y"]}, "column 'y' is chosen twice"),  # by position and by name
     ({"--u": ["u"], "--y": ["copy"]}, "columns 'u' (--u) and 'copy' (--y) hold the same numbers")],
)
def test_a_column_is_chosen_once(tmp_path, roles, message):
    table = read_csv(write(tmp_path, "u,y,copy\n1,5,1\n2,6,2\n3,8,3\n"))
    with pytest.raises(DataError, match=re.escape(message)):
        table.select(roles)
    out = table.select({"--u": ["u"], "--y": ["y"]})
    assert out["--u"][:, 0].tolist() == [1, 2, 3] and out["--y"][:, 0].tolist() == [5, 6, 8]


def test_positions_must_be_plain_digits(tmp_path):
    table = read_csv(write(tmp_path, "u,y\n1,2\n"))
    assert table.index("1") == 1
    for bad in ("-1", "²", "1_0"):
        with pytest.raises(DataError, match="no column"):
            table.index(bad)


def test_numeric_header_is_refused(tmp_path):
    with pytest.raises(DataError, match="must name the columns"):
        read_csv(write(tmp_path, "1,2.5\n3,4\n"))


def test_write_csv_goes_through_the_output_helper(tmp_path):
    path = tmp_path / "out" / "x.csv"
    write_csv(path, {"a": [1.0, float("nan")], "b": [2, 3]})
    assert path.read_text().splitlines() == ["a,b", "1.0,2.0", ",3.0"]
    with pytest.raises(DataError, match="differ in length"):
        write_csv(path, {"a": [1.0], "b": [1.0, 2.0]})
    assert path.read_text().splitlines()[0] == "a,b"
    with pytest.raises(TypeError, match="str or os.PathLike"):
        write_csv(5, {"a": [1.0]})
