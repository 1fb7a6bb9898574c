"""Reading users' data files: CSV signals and JSON system descriptions.

Every problem with a file is raised as one :class:`~pwaopt.exceptions.DataError`
(a :class:`ValueError`) whose message names the file, and where it helps the
line and the column, so that the command line can print it as a single line:

* a missing file: :class:`FileNotFoundError` (an :class:`OSError`) naming it;
* a missing column: the message lists the columns the file has;
* two columns of the same name;
* a cell that is not a number, empty or NaN/inf, or too large in magnitude
  (:data:`pwaopt.limits.MAX_ABS_VALUE`): its line and column;
* the same column chosen for two roles (``--u y --y y``), or two chosen
  columns holding the same numbers (:meth:`CsvTable.select`);
* too few rows for the requested use;
* JSON that does not parse (line and column), holds NaN/Infinity constants,
  repeats a key, or lacks the keys a command needs (:func:`read_json`, also
  the reader of the model files).

Numbers are parsed strictly (:func:`parse_number`), the same way for cells
and for command-line options: an optional sign, decimal digits with an
optional point, an optional exponent -- ``1_000`` (Python's digit
separator), ``0x10`` (hexadecimal) and other spellings that :class:`float`
happens to accept are refused.

CSV files need a header row. Columns are chosen by name (quotes around
names, as MATLAB writes them, are removed) or by 0-based position; only the
chosen columns are checked, so unrelated columns may be empty (e.g. the
``Ts`` column of the Cascaded Tanks file).
"""

from __future__ import annotations

import csv
import hashlib
import hmac
import io
import json
import math
import numbers
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pwaopt.exceptions import DataError, ModelFileError
from pwaopt.limits import MAX_ABS_VALUE
from pwaopt.output import check_path_type, write_text

__all__ = [
    "CsvTable",
    "canonical",
    "checksum",
    "decode_matrix",
    "parse_csv",
    "parse_number",
    "read_csv",
    "read_json",
    "split_columns",
    "verify_checksum",
    "write_csv",
]


_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
_NONFINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.ASCII | re.IGNORECASE)
#: A CSV line end (RFC 4180's CRLF, and LF or a lone CR).
_LINE_END = re.compile(r"\r\n|\r|\n")


def parse_number(text: str, where: str, *, max_abs: float | None = None) -> float:
    """The number written in ``text``, parsed strictly (see the module docstring).

    Parameters
    ----------
    text : str
        The text (surrounding white space is ignored).
    where : str
        What the text is, for messages (e.g. ``"data.csv line 3, column 'u'"``
        or ``"--seed"``).
    max_abs : float, optional
        Largest magnitude accepted.

    Returns
    -------
    float
        A finite number.

    Raises
    ------
    DataError
        If ``text`` is empty or not a plain decimal number, names NaN or
        infinity, overflows a 64-bit float, or exceeds ``max_abs``.
    """
    s = str(text).strip()
    if not s:
        raise DataError(f"{where}: empty value")
    if _NUMBER.fullmatch(s):
        v = float(s)
        if math.isinf(v):
            raise DataError(f"{where}: {s} overflows a 64-bit float (largest magnitude 1.8e308)")
        if max_abs is not None and abs(v) > max_abs:
            raise DataError(
                f"{where}: {s} is too large (numeric overflow: magnitudes above {max_abs:g} would overflow "
                "the squares and products of a fit); rescale the signal"
            )
        return v
    if _NONFINITE.fullmatch(s):
        raise DataError(f"{where}: {s} is not finite")
    hint = ""
    if "_" in s:
        hint = " (digit separators '_' are not accepted)"
    elif s.lower().lstrip("+-").startswith(("0x", "0o", "0b")):
        hint = " (only decimal numbers are accepted)"
    raise DataError(f"{where}: {s!r} is not a number{hint}")


_PLAIN_COLUMN = re.compile(rf"(?:{_NUMBER.pattern}\n)*{_NUMBER.pattern}", re.ASCII)


def _plain_column(cells: list[str]) -> np.ndarray | None:
    """The numbers of ``cells`` when every one is a plain decimal within :data:`MAX_ABS_VALUE`, else ``None``.

    The fast path of :meth:`CsvTable.column`: one regular-expression pass
    over the joined cells and one vectorised conversion give the same floats
    as :func:`parse_number` cell by cell (both round the decimal text
    correctly); ``None`` sends the caller to the cell-by-cell loop, which
    names the first bad cell.
    """
    if not cells or not _PLAIN_COLUMN.fullmatch("\n".join(cells)):
        return None
    out = np.array(cells, dtype=np.float64)
    return out if bool(np.all(np.abs(out) <= MAX_ABS_VALUE)) else None


@dataclass(frozen=True)
class CsvTable:
    """The header and raw cells of a CSV file.

    Attributes
    ----------
    path : Path
        The file read.
    columns : list of str
        Header names (stripped, quotes removed).
    rows : list of list of str
        Data rows (cells as text), padded to the header's width.
    lines : list of int
        The 1-based line of the file each data row comes from (blank and
        ``#`` comment lines are skipped).
    """

    path: Path
    columns: list[str]
    rows: list[list[str]]
    lines: list[int]

    def index(self, column: str | int) -> int:
        """Position of ``column`` (a header name, or a 0-based position).

        Raises
        ------
        DataError
            If the file has no such column; the message lists its columns.
        """
        if isinstance(column, str) and column in self.columns:
            return self.columns.index(column)
        text = str(column).strip()
        if text in self.columns:
            return self.columns.index(text)
        if text.isascii() and text.isdigit():
            pos = int(text)
            if pos < len(self.columns):
                return pos
        shown = ", ".join(repr(c) for c in self.columns if c) or "none"
        raise DataError(f"{self.path}: no column {column!r}; its columns are {shown}")

    def column(self, column: str | int) -> np.ndarray:
        """The numbers of one column (float array of length ``len(rows)``).

        Raises
        ------
        DataError
            On a missing column, or a cell that is empty, not a number, NaN or
            infinite (the message gives the line and the column).
        """
        j = self.index(column)
        name = self.columns[j] or f"#{j}"
        cells = [row[j].strip().strip('"').strip() if j < len(row) else "" for row in self.rows]
        fast = _plain_column(cells)
        if fast is not None:
            return fast
        out = np.empty(len(self.rows))
        for i, (line, cell) in enumerate(zip(self.lines, cells)):
            where = f"{self.path} line {line}, column {name!r}"
            if not cell:
                raise DataError(f"{where}: empty cell (fill or drop missing samples)")
            try:
                out[i] = parse_number(cell, where, max_abs=MAX_ABS_VALUE)
            except DataError as exc:
                if _NONFINITE.fullmatch(cell):
                    raise DataError(f"{exc} (fill or drop missing samples)") from None
                raise
        return out

    def columns_array(self, columns: Sequence[str | int]) -> np.ndarray:
        """Several columns side by side, shape ``(len(rows), len(columns))``."""
        return np.column_stack([self.column(c) for c in columns]) if columns else np.empty((len(self.rows), 0))

    def select(self, roles: Mapping[str, Sequence[str | int]]) -> dict[str, np.ndarray]:
        """The columns of several roles, each column used once.

        Parameters
        ----------
        roles : mapping of role -> column names or positions
            e.g. ``{"--u": ["u1", "u2"], "--y": ["y"]}``; the role names
            appear in messages.

        Returns
        -------
        dict
            role -> array of shape ``(len(rows), len(columns))``.

        Raises
        ------
        DataError
            If a column is missing, named twice (in one role or two: ``--u y
            --y y``, also by name and position), two chosen columns hold
            exactly the same numbers, or a cell is bad.
        """
        seen: dict[int, str] = {}
        for role, cols in roles.items():
            for c in cols:
                j = self.index(c)
                if j in seen:
                    first = seen[j]
                    both = f"{role} names it twice" if first == role else f"{first} and {role} both name it"
                    raise DataError(f"{self.path}: column {self.columns[j] or j!r} is chosen twice ({both}): "
                                    "each role needs its own column")
                seen[j] = role
        out = {role: self.columns_array(list(cols)) for role, cols in roles.items()}
        chosen = [(role, k, out[role][:, k]) for role in out for k in range(out[role].shape[1])]
        for a in range(len(chosen)):
            for b in range(a + 1, len(chosen)):
                (ra, ka, va), (rb, kb, vb) = chosen[a], chosen[b]
                if np.array_equal(va, vb):
                    na = self.columns[self.index(roles[ra][ka])]
                    nb = self.columns[self.index(roles[rb][kb])]
                    raise DataError(f"{self.path}: columns {na!r} ({ra}) and {nb!r} ({rb}) hold the same numbers: "
                                    "choose the right columns")
        return out


def _check_file(path: str | os.PathLike[str], error: type[ValueError] = DataError) -> Path:
    p = check_path_type(path, "path")  # a str or PathLike, not empty, no NUL character
    try:
        present = p.exists()
    except OSError as exc:  # a name longer than the file system allows
        raise error(f"{p}: {exc.strerror}") from None
    if not present:
        raise FileNotFoundError(f"{p}: no such file")
    if p.is_dir():
        raise error(f"{p} is a folder, expected a file")
    return p


def read_csv(path: str | os.PathLike[str], *, min_rows: int = 1) -> CsvTable:
    """Read a CSV file with a header row.

    Parameters
    ----------
    path : path-like
        The file. Delimiter ``,``, ``;`` or tab (sniffed from the header).
    min_rows : int, default 1
        Fewest data rows accepted.

    Returns
    -------
    CsvTable

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    DataError
        If it is not UTF-8 text, is empty, has no header, has a data row with
        more (non-empty) cells than the header, or fewer than ``min_rows`` data
        rows.
    """
    p = _check_file(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise DataError(f"{p} is not a UTF-8 text (CSV) file") from None
    return parse_csv(text, p, min_rows=min_rows)


def parse_csv(text: str, path: str | os.PathLike[str], *, min_rows: int = 1) -> CsvTable:
    """The :class:`CsvTable` of CSV ``text`` read from ``path`` (named in messages); see :func:`read_csv`.

    Raises
    ------
    DataError
        If the text is empty, has no header, repeats a column name, has a data
        row with more (non-empty) cells than the header, or has fewer than
        ``min_rows`` data rows.
    """
    p = Path(path)
    # the line ends of CSV (str.splitlines also splits at \f, \x85, \u2028, ..., which CSV readers keep)
    numbered = [(k + 1, ln) for k, ln in enumerate(_LINE_END.split(text))
                if ln.strip() and not ln.lstrip().startswith("#")]
    if not numbered:
        raise DataError(f"{p} is empty: expected a header row and data rows")
    header = numbered[0][1]
    delimiter = max((",", ";", "\t"), key=header.count)
    reader = csv.reader([ln for _, ln in numbered], delimiter=delimiter)
    try:
        rows = list(reader)
    except csv.Error as exc:
        raise DataError(f"{p} is not a readable CSV file: {exc}") from None
    if len(rows) != len(numbered):
        raise DataError(f"{p} is not a readable CSV file: a quoted cell spans several lines")
    columns = [c.strip().strip('"').strip() for c in rows[0]]
    if not any(columns):
        raise DataError(f"{p} has an empty header row: the first line must name the columns")
    if all(_NUMBER.fullmatch(c) or _NONFINITE.fullmatch(c) for c in columns if c):
        raise DataError(f"{p}: the first line must name the columns (it holds numbers: {header[:60]!r})")
    first: dict[str, int] = {}
    for j, c in enumerate(columns):
        if c and c in first:
            raise DataError(f"{p}: columns {first[c]} and {j} (0-based) are both named {c!r}: rename one")
        first.setdefault(c, j)
    width = len(columns)
    for (line, _), r in zip(numbered[1:], rows[1:]):
        if len(r) > width and any(c.strip() for c in r[width:]):  # trailing empty cells are harmless
            raise DataError(f"{p} line {line} has {len(r)} cells, the header names {width} columns: "
                            "a cell too many (a missing header name, or a stray delimiter)")
    data = [r[:width] + [""] * (width - len(r)) for r in rows[1:]]
    if len(data) < min_rows:
        raise DataError(f"{p} has {len(data)} data row(s); at least {min_rows} are needed")
    return CsvTable(path=p, columns=columns, rows=data, lines=[k for k, _ in numbered[1:]])


def split_columns(spec: str | Sequence[str] | None) -> list[str]:
    """Column names from ``"u1,u2"`` or a list; empty for ``None``."""
    if spec is None:
        return []
    items = spec.split(",") if isinstance(spec, str) else list(spec)
    return [s.strip() for s in items if s.strip()]


def write_csv(path: str | os.PathLike[str], columns: Mapping[str, Any]) -> Path:
    """Write equal-length 1-D columns to a CSV file with a header; returns the path.

    Non-finite values are written as empty cells.  The file is written
    through :func:`pwaopt.output.write_text` (atomically; a failure leaves an
    existing file unchanged).

    Raises
    ------
    DataError
        If the columns differ in length.
    OSError
        If the file cannot be written (the message names it).
    """
    arrays = {k: np.asarray(v, dtype=float).reshape(-1) for k, v in columns.items()}
    lengths = {a.size for a in arrays.values()}
    if len(lengths) > 1:
        raise DataError(f"columns to write differ in length: { {k: a.size for k, a in arrays.items()} }")
    n = lengths.pop() if lengths else 0
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(list(arrays))
    for i in range(n):
        w.writerow(["" if not math.isfinite(a[i]) else repr(float(a[i])) for a in arrays.values()])
    return write_text(path, buf.getvalue())


def _reject_constant(name: str) -> None:
    raise ValueError(f"holds the non-finite constant {name}, which JSON does not allow")


def _finite_float(text: str) -> float:
    value = float(text)
    if math.isinf(value):
        raise ValueError(f"holds the number {text}, beyond the range of a 64-bit float")
    return value


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"repeats the key {key!r} in one object")
        out[key] = value
    return out


def read_json(
    path: str | os.PathLike[str],
    *,
    what: str = "JSON file",
    keys: Sequence[str] = (),
    error: type[ValueError] = DataError,
) -> Any:
    """Read a JSON file strictly: the one JSON reader of pwaopt (data files and model files).

    Refused, with a message that starts with the file's path: text that is
    not UTF-8 (a byte-order mark is allowed), JSON that does not parse (its
    line and column), the non-finite constants ``NaN``, ``Infinity`` and
    ``-Infinity`` (not JSON, though Python's :mod:`json` reads them), and an
    object that repeats a key (which :mod:`json` would silently resolve to
    the last value).

    Parameters
    ----------
    path : str or os.PathLike
    what : str
        What the file should be, used in messages (e.g. ``"system description"``).
    keys : sequence of str
        Keys the top-level object must have (then it must be an object).
    error : ValueError subclass, default DataError
        The exception raised for a bad file (:class:`~pwaopt.exceptions.ModelFileError`
        for model files).

    Raises
    ------
    TypeError
        If ``path`` is neither ``str`` nor ``os.PathLike`` (an int would be
        opened as a file descriptor).
    FileNotFoundError
        If the file does not exist (the message names it).
    DataError or ``error``
        If it is a folder, not UTF-8 JSON, holds NaN/Infinity or a number
        beyond the float range (``1e400``), repeats a key, or lacks ``keys``.
    """
    p = _check_file(path, error)
    try:
        text = p.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError:
        raise error(f"{p} is not UTF-8 text (expected a {what})") from None
    try:
        doc = json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float,
                         object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as exc:
        raise error(f"{p} is not valid JSON ({what}): {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except ValueError as exc:
        raise error(f"{p}: the {what} {exc}") from None
    except RecursionError:
        raise error(f"{p}: the {what} is nested too deeply to be read") from None
    if keys:
        if not isinstance(doc, dict):
            raise error(f"{p}: a {what} must be a JSON object with keys {list(keys)}, got {type(doc).__name__}")
        missing = [k for k in keys if k not in doc]
        if missing:
            raise error(f"{p}: the {what} lacks key(s) {missing}; it has {sorted(doc)}")
    return doc


# --------------------------------------------------------------------------- checksums
def canonical(doc: Mapping[str, Any]) -> bytes:
    """The canonical bytes of a JSON document: what is checksummed.

    Parameters
    ----------
    doc : mapping
        A JSON-serialisable document.

    Returns
    -------
    bytes
        ``json.dumps`` with sorted keys, no spaces, ASCII only.

    Raises
    ------
    ValueError
        If ``doc`` holds NaN or an infinity (not JSON).
    """
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False).encode("ascii")


def checksum(doc: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical form of ``doc``: the ``"sha256"`` entry of pwaopt's model files.

    Parameters
    ----------
    doc : mapping
        The document without its ``"sha256"`` entry.

    Returns
    -------
    str
        64 hexadecimal digits of ``sha256(canonical(doc))``.
    """
    return hashlib.sha256(canonical(doc)).hexdigest()


def verify_checksum(doc: Mapping[str, Any], what: str) -> None:
    """Check the ``"sha256"`` entry of a model-file document against the rest of it.

    Parameters
    ----------
    doc : mapping
        A parsed document with a ``"sha256"`` entry.
    what : str
        The file's kind, for messages (e.g. ``"PWARX model file"``).

    Raises
    ------
    ModelFileError
        If the content is not canonical JSON or the checksum differs (the
        file was edited or damaged after it was written).
    """
    stored = doc["sha256"]
    try:
        actual = checksum({k: v for k, v in doc.items() if k != "sha256"})
    except (TypeError, ValueError) as exc:
        raise ModelFileError(f"{what} content is not canonical JSON: {exc}") from None
    if not isinstance(stored, str) or not hmac.compare_digest(stored, actual):
        raise ModelFileError(
            f"{what} checksum mismatch: the content was modified after it was saved "
            "(or the file is corrupted)"
        )


def decode_matrix(value: Any, key: str, shape: tuple[int, int]) -> np.ndarray:
    """A JSON list of rows of numbers as a finite float matrix.

    Parameters
    ----------
    value : object
        The parsed entry.
    key : str
        Its name, for messages.
    shape : (int, int)
        The required shape.

    Returns
    -------
    ndarray of shape ``shape``

    Raises
    ------
    ModelFileError
        If it is not a list of lists of numbers (text and booleans are
        refused), is ragged, has another shape or holds NaN or infinities.
    """
    if not isinstance(value, list) or not all(isinstance(r, list) for r in value):
        raise ModelFileError(f"{key!r} must be a list of rows (shape {shape})")
    for row in value:
        for v in row:
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                raise ModelFileError(f"{key!r} must hold only numbers, found {v!r}")
    try:
        arr = np.array(value, dtype=np.float64)
    except ValueError:
        raise ModelFileError(f"{key!r} is not a rectangular array") from None
    if arr.shape != shape:
        raise ModelFileError(f"{key!r} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelFileError(f"{key!r} holds NaN or infinite values")
    return arr
