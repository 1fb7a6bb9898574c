"""The files a command reads and writes: CSV records, model files, the checked set of outputs."""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "Record",
    "check_varies",
    "command_outputs",
    "default_beside",
    "read_record",
    "read_records",
    "validation_path",
]


@dataclass(frozen=True)
class Record:
    """An input-output record read from a CSV file (``y`` is None without an output column)."""

    u: np.ndarray
    y: np.ndarray | None
    u_cols: list[str]
    path: Path
    label: str

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.u.shape[0])

    def part(self, start: int, stop: int, what: str) -> Record:
        """Samples ``start .. stop-1``, labelled with ``what``."""
        return Record(self.u[start:stop], None if self.y is None else self.y[start:stop], self.u_cols, self.path,
                      f"{self.label}, {what} (samples {start}..{stop - 1})")


def read_record(path: Path, u_spec: str, y_spec: str | None, *, min_rows: int = 2, u_option: str = "--u",
                y_option: str = "--y", table: Any = None) -> tuple[Record, Any]:
    """The input column(s) and the output column of a CSV file, each column chosen once; also its table."""
    from pwaopt.io import read_csv, split_columns

    table = table if table is not None else read_csv(path, min_rows=min_rows)
    u_cols = split_columns(u_spec)
    if not u_cols:
        raise ValueError(f"{u_option} needs at least one column")
    roles: dict[str, list[str]] = {u_option: u_cols}
    if y_spec is not None and not y_spec.strip():
        raise ValueError(f"{y_option} needs a column (a name or a 0-based number)")
    if y_spec:
        roles[y_option] = [y_spec]
    cols = table.select(roles)
    U = cols[u_option]
    names = [table.columns[table.index(c)] or str(c) for c in u_cols]
    y_name = table.columns[table.index(y_spec)] or str(y_spec) if y_spec else None
    label = f"{path.name} ({','.join(names)}" + (f" -> {y_name})" if y_name else ")")
    rec = Record(u=U[:, 0] if U.shape[1] == 1 else U, y=cols[y_option][:, 0] if y_spec else None,
                 u_cols=names, path=path, label=label)
    return rec, table


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def validation_path(args: argparse.Namespace) -> Path | None:
    """The file of the validation record: --validation, else DATA when --validation-u/-y name its columns."""
    if args.validation is not None:
        return args.validation
    if args.validation_u is not None or args.validation_y is not None:
        return args.data
    return None


def read_records(args: argparse.Namespace, *, min_rows: int) -> tuple[Record, Record | None]:
    """The estimation record of DATA and the validation record (or None).

    Raises
    ------
    ValueError
        If the validation record is DATA's own estimation columns again
        (the same file without --validation-u/--validation-y).
    """
    est, table = read_record(args.data, args.u, args.y, min_rows=min_rows)
    path = validation_path(args)
    if path is None:
        return est, None
    vu = args.validation_u if args.validation_u is not None else args.u
    vy = args.validation_y if args.validation_y is not None else args.y
    same = _same_file(path, args.data)
    val, vtable = read_record(path, vu, vy, min_rows=min_rows, u_option="--validation-u",
                              y_option="--validation-y", table=table if same else None)
    if same:
        from pwaopt.io import split_columns

        est_idx = [table.index(c) for c in [*split_columns(args.u), args.y]]
        val_idx = [vtable.index(c) for c in [*split_columns(vu), vy]]
        if est_idx == val_idx:
            raise ValueError(
                f"the validation record is {args.data.name}'s estimation columns again: give the validation "
                "columns with --validation-u COL --validation-y COL (e.g. uVal, yVal), or another file"
            )
    if len(val.u_cols) != len(est.u_cols):
        raise ValueError(f"the validation record has {len(val.u_cols)} input column(s), the estimation record "
                         f"{len(est.u_cols)}")
    return est, val


def check_varies(rec: Record, what: str) -> None:
    """Refuse a record whose output is constant (nothing to ``what``, the Fit (3.27) undefined)."""
    from pwaopt.exceptions import DataError

    if rec.y is not None and np.ptp(rec.y) == 0:
        raise DataError(f"{rec.label}: the output is constant ({rec.y[0]:g} in every sample): there is nothing "
                        f"to {what} and the Fit (3.27) is undefined")


def check_inputs(rec: Record, model: Any, model_path: Path, u_option: str = "--u") -> None:
    """Refuse a record whose input columns do not match the model's number of inputs, naming both."""
    if len(rec.u_cols) != model.n_u_:
        raise ValueError(f"{rec.label}: {len(rec.u_cols)} input column(s) but {model_path.name} has "
                         f"{model.n_u_} input(s): name them with {u_option} (comma-separated)")


def default_beside(path: Path, suffix: str) -> Path:
    """``DIR/STEM{suffix}`` for ``path = DIR/STEM.ext``."""
    return path.with_name(f"{path.stem}{suffix}")


def command_outputs(args: argparse.Namespace, main: tuple[str, Path], inputs: dict[str, Path | None],
                    extra: dict[str, Path | None] | None = None) -> Any:
    """The command's OutputSet: its main output, any ``extra`` ones and the figure, checked now."""
    from pwaopt.output import OutputSet

    label, path = main
    if args.no_figure and args.figure:
        raise ValueError("--figure and --no-figure contradict each other: give one")
    # no default figure beside a path without a file name ("-o ."): the check below names the folder
    figure = None if args.no_figure or not (args.figure or path.name) else (args.figure or path.with_suffix(".png"))
    return OutputSet({label: path, **(extra or {}), "--figure": figure}, inputs, figures=["--figure"])
