"""Exceptions and warnings raised by pwaopt.

Every error is built on one of Python's own so that callers can catch either
the specific class or the generic one:

* :class:`DataError` (a :class:`ValueError`) for bad data: NaN/inf, wrong
  shapes, too few samples, mismatched lengths.
* :class:`NotFittedError` (scikit-learn's, a :class:`ValueError` and
  :class:`AttributeError`) when a method needs ``fit`` first.
* :class:`RankDeficientError` (a :class:`ValueError`) when a least-squares
  problem has no unique solution.
* :class:`UnobservableError` (a :class:`ValueError`) when a switched
  state-space system violates the uniform observability assumption.
* :class:`ModelFileError` (a :class:`ValueError`) for malformed or tampered
  model files.
* :class:`OutputPathError` (a :class:`ValueError`) for an output path that
  names an input or another output, a folder, a device, a place where no
  file can be created, or an unsupported figure format (see
  :mod:`pwaopt.output`); a write that fails (a full disk) is an
  :class:`OSError` naming the file.
* :class:`SizeLimitError` (a :class:`ValueError`) when a computation would
  exceed a stated size limit (steps, switching sequences, memory); the
  message names the limit and the option that raises it.
* :class:`SolverError` (a :class:`RuntimeError`) when a numerical solver fails,
  and :class:`InfeasibleProblemError` for an empty feasible set.

:class:`NotFittedError` and :class:`ConvergenceWarning` are scikit-learn's own
classes, looked up on first use (PEP 562), so that importing this module (as
every CLI call does) does not import scikit-learn.

Warnings: :class:`ConvergenceWarning` (scikit-learn's) when an iteration stops
at ``max_iter``; :class:`RankWarning` when a weighted least-squares update is
skipped because it is ill-posed; :class:`DivergenceWarning` when a free run,
a simulation or a closed loop leaves its bound (``SimulationDivergedWarning``
is its pwaopt 0.1 name, kept for one release).
"""

from __future__ import annotations

from typing import Any

from pwaopt.solvers._errors import (
    InfeasibleProblemError,
    RankDeficientError,
    SolverError,
)

__all__ = [
    "ConvergenceWarning",  # noqa: F822 (PEP 562, below)
    "DataError",
    "DataNotFoundError",
    "DivergenceWarning",
    "InfeasibleProblemError",
    "ModelFileError",
    "NotFittedError",  # noqa: F822 (PEP 562, below)
    "OutputPathError",
    "RankDeficientError",
    "RankWarning",
    "SimulationDivergedWarning",
    "SizeLimitError",
    "SolverError",
    "UnobservableError",
]


class DataError(ValueError):
    """Input data are unusable: non-finite values, wrong shape or too few samples."""


class DataNotFoundError(DataError, FileNotFoundError):
    """A benchmark data file could not be found (a :class:`DataError` and a :class:`FileNotFoundError`)."""


class UnobservableError(ValueError):
    """A switched state-space system is not uniformly observable (Assumption 5.1)."""


class ModelFileError(ValueError):
    """A saved model file is malformed, of an unknown format version, or tampered with."""


class OutputPathError(ValueError):
    """An output path is unusable: an input or another output, a folder or device, unwritable, or a bad figure format."""


class SizeLimitError(ValueError):
    """A computation would exceed a stated size limit; the message names the limit and how to raise it."""


class RankWarning(UserWarning):
    """A weighted least-squares step was ill-posed and was handled as documented."""


class DivergenceWarning(UserWarning):
    """A free run, simulation or closed loop left its bound; the message names the first sample."""


#: The pwaopt 0.1 name of :class:`DivergenceWarning` (one class: catching either catches both).
SimulationDivergedWarning = DivergenceWarning


#: Names this module hands out from scikit-learn, imported on first use.
_SKLEARN_NAMES = frozenset({"ConvergenceWarning", "NotFittedError"})


def __getattr__(name: str) -> Any:
    if name in _SKLEARN_NAMES:
        import sklearn.exceptions

        return getattr(sklearn.exceptions, name)
    raise AttributeError(f"module 'pwaopt.exceptions' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | _SKLEARN_NAMES)
