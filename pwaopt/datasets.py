"""Loaders of the real benchmark data sets used by the studies.

Only the Cascaded Tanks benchmark for now (M. Schoukens, P. Mattsson, T.
Wigren, J.P. Noel, "Cascaded tanks benchmark combining soft and hard
nonlinearities", 2016).  pwaopt does not ship the data: the file is looked
up when a loader is *called* (never at import time), in this order:

1. the ``path`` argument (a file, or a folder holding ``cascaded_tanks.csv``);
2. the folder named by the environment variable :data:`DATA_ENV`
   (``PWAOPT_DATA``);
3. ``../shared/data`` relative to the current directory, then relative to
   the repository that holds this package.

The file's SHA-256 is checked against :data:`CASCADED_TANKS_SHA256` (the
value in the data README), so a truncated or edited file is refused.
"""

from __future__ import annotations

import csv
import hashlib
import io
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pwaopt.exceptions import DataError, DataNotFoundError
from pwaopt.io import parse_number
from pwaopt.limits import MAX_ABS_VALUE

__all__ = [
    "CASCADED_TANKS_FILE",
    "CASCADED_TANKS_SHA256",
    "DATA_ENV",
    "CascadedTanks",
    "DataNotFoundError",
    "data_search_paths",
    "find_cascaded_tanks",
    "load_cascaded_tanks",
]

logger = logging.getLogger(__name__)

#: Environment variable naming the data folder.
DATA_ENV = "PWAOPT_DATA"
#: File name of the Cascaded Tanks benchmark.
CASCADED_TANKS_FILE = "cascaded_tanks.csv"
#: SHA-256 of the distributed ``cascaded_tanks.csv`` (from the data README).
CASCADED_TANKS_SHA256 = "7416cb2aeb97c0775f2d9fdd4be698024d49608f8b0a8e767755c5ecb2bb023c"
_COLUMNS = ("uEst", "uVal", "yEst", "yVal", "Ts")


@dataclass(frozen=True)
class CascadedTanks:
    """The Cascaded Tanks records.

    Attributes
    ----------
    uEst, yEst : ndarray of shape (n,)
        Estimation experiment: pump voltage (V) and lower-tank level (V).
    uVal, yVal : ndarray of shape (n,)
        Validation experiment.
    ts : float
        Sampling time in seconds (4 s).
    path : Path
        File read.
    sha256 : str
        Its SHA-256.
    """

    uEst: np.ndarray
    yEst: np.ndarray
    uVal: np.ndarray
    yVal: np.ndarray
    ts: float
    path: Path
    sha256: str

    def __post_init__(self) -> None:
        n = self.uEst.shape[0]
        for name in ("uEst", "yEst", "uVal", "yVal"):
            arr = getattr(self, name)
            if not isinstance(arr, np.ndarray) or arr.shape != (n,):
                raise DataError(f"{name} must be an array of shape ({n},)")
            arr = arr.copy()  # read-only, without freezing the caller's array
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)


def data_search_paths(data_dir: str | os.PathLike[str] | None = None) -> list[Path]:
    """The folders searched for benchmark data, in order (see the module docstring)."""
    paths: list[Path] = []
    if data_dir is not None:
        paths.append(Path(data_dir))
    env = os.environ.get(DATA_ENV)
    if env:
        paths.append(Path(env))
    paths.append(Path.cwd().parent / "shared" / "data")
    repo = Path(__file__).resolve().parent.parent
    paths.append(repo.parent / "shared" / "data")
    out: list[Path] = []
    for p in paths:
        if p not in out:
            out.append(p)
    return out


def find_cascaded_tanks(path: str | os.PathLike[str] | None = None) -> Path:
    """Locate ``cascaded_tanks.csv``.

    Parameters
    ----------
    path : path-like, optional
        A file, or a folder holding the file.  When given, only it is tried.

    Raises
    ------
    DataNotFoundError
        Listing the places tried.
    """
    if path is not None:
        p = Path(path)
        cand = p / CASCADED_TANKS_FILE if p.is_dir() else p
        if cand.is_file():
            return cand
        raise DataNotFoundError(f"Cascaded Tanks data not found: {cand} does not exist")
    tried = [d / CASCADED_TANKS_FILE for d in data_search_paths()]
    for cand in tried:
        if cand.is_file():
            return cand
    raise DataNotFoundError(
        "Cascaded Tanks data not found; looked for "
        + ", ".join(str(t) for t in tried)
        + f" (set {DATA_ENV} to the folder holding {CASCADED_TANKS_FILE})"
    )


def _column(rows: list[list[str]], j: int, name: str, where: Path) -> np.ndarray:
    """Column ``j`` as floats, parsed strictly as every data cell (:func:`pwaopt.io.parse_number`)."""
    vals = []
    for i, row in enumerate(rows):
        cell = row[j].strip() if j < len(row) else ""
        if not cell:
            raise DataError(f"{where}: row {i + 2}, column {name!r} is not a number: {cell!r}")
        if cell.lower().lstrip("+-") in ("nan", "inf", "infinity"):
            raise DataError(f"{where}: column {name!r} holds NaN or infinite values (row {i + 2}: {cell})")
        vals.append(parse_number(cell, f"{where}: row {i + 2}, column {name!r}", max_abs=MAX_ABS_VALUE))
    return np.array(vals, dtype=np.float64)


def load_cascaded_tanks(
    path: str | os.PathLike[str] | None = None, *, sha256: str | None = CASCADED_TANKS_SHA256
) -> CascadedTanks:
    """Read the Cascaded Tanks benchmark (columns ``uEst, uVal, yEst, yVal, Ts``).

    Parameters
    ----------
    path : path-like, optional
        The CSV file or its folder; default: the search of the module docstring.
    sha256 : str or None, default CASCADED_TANKS_SHA256
        Expected SHA-256 of the file; ``None`` skips the check (for other
        copies or excerpts of the data).

    Returns
    -------
    CascadedTanks

    Raises
    ------
    DataNotFoundError
        If the file cannot be found.
    DataError
        If its hash differs, or it is not the expected CSV (missing columns,
        non-numeric cells, ragged rows, no ``Ts``, fewer than two rows).
    """
    file = find_cascaded_tanks(path)
    try:
        raw = file.read_bytes()
    except OSError as exc:
        raise DataError(f"cannot read {file}: {exc}") from None
    digest = hashlib.sha256(raw).hexdigest()
    if sha256 is not None and digest != sha256.lower():
        raise DataError(
            f"{file} has SHA-256 {digest}, expected {sha256}: the file is corrupted or not the "
            "distributed benchmark (pass sha256=None to read it anyway)"
        )
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise DataError(f"{file} is not UTF-8 text") from None
    rows = [r for r in csv.reader(io.StringIO(text)) if any(c.strip() for c in r)]
    if not rows:
        raise DataError(f"{file} is empty")
    header = [c.strip() for c in rows[0]]
    repeated = sorted({c for c in header if header.count(c) > 1 and c in _COLUMNS})
    if repeated:
        raise DataError(f"{file} repeats the column(s) {repeated} in its header: which one holds the data?")
    missing = [c for c in _COLUMNS if c not in header]
    if missing:
        raise DataError(f"{file} lacks the column(s) {missing}; its header is {header}")
    body = rows[1:]
    long = next((i for i, r in enumerate(body) if len(r) > len(header)), None)
    if long is not None:
        raise DataError(f"{file}: row {long + 2} has {len(body[long])} cells, more than the header's {len(header)}")
    if len(body) < 2:
        raise DataError(f"{file} needs at least 2 data rows, got {len(body)}")
    cols: dict[str, Any] = {}
    for name in _COLUMNS[:4]:
        cols[name] = _column(body, header.index(name), name, file)
    ts_cell = body[0][header.index("Ts")].strip() if header.index("Ts") < len(body[0]) else ""
    try:
        ts = parse_number(ts_cell, f"{file}: Ts")
    except DataError:
        raise DataError(f"{file}: the first row must hold the sampling time Ts, got {ts_cell!r}") from None
    if not ts > 0:
        raise DataError(f"{file}: Ts must be positive, got {ts}")
    logger.debug("read %s (%d samples, Ts = %g s)", file, len(body), ts)
    return CascadedTanks(
        uEst=cols["uEst"], yEst=cols["yEst"], uVal=cols["uVal"], yVal=cols["yVal"],
        ts=ts, path=file, sha256=digest,
    )
