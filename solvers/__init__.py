"""Numerical back ends: weighted least squares, QP, NLP and exact 1-D solvers.

Every CasADi solver of pwaopt is built here (:mod:`pwaopt.solvers.plugins`).
Only the error classes load with the package; every other name imports its
module (scipy, qpsolvers, CasADi) on first use, so that ``pwaopt.exceptions``
and the command line start without them.

This subpackage imports no other pwaopt code.
"""

from __future__ import annotations

import importlib
from typing import Any

from pwaopt.solvers._errors import InfeasibleProblemError, RankDeficientError, SolverError

__all__ = [
    "InfeasibleProblemError",
    "LinearConstraints",
    "LstsqResult",
    "RankDeficientError",
    "SolverError",
    "check_plugin",
    "conic_solver",
    "constrained_gram",
    "constrained_lstsq",
    "has_plugin",
    "nlp_solver",
    "qp_solver",
    "root_solver",
    "solve_gram",
    "solve_grams",
    "solve_qp",
    "solver_stats",
    "weighted_gram",
    "weighted_lstsq",
]

#: Where each lazily imported name lives.
_LAZY: dict[str, str] = {
    **dict.fromkeys(("LstsqResult", "solve_gram", "solve_grams", "weighted_gram", "weighted_lstsq"), "pwaopt.solvers.lstsq"),
    **dict.fromkeys(("LinearConstraints", "constrained_gram", "constrained_lstsq", "solve_qp"), "pwaopt.solvers.qp"),
    **dict.fromkeys(("check_plugin", "conic_solver", "has_plugin", "nlp_solver", "qp_solver", "root_solver",
                     "solver_stats"), "pwaopt.solvers.plugins"),
}


#: The submodules, also reachable as attributes (``pwaopt.solvers.qp``) as when they were imported eagerly.
_SUBMODULES = frozenset({"exact1d", "lstsq", "nlp", "plugins", "qp"})


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # looked up once
        return value
    raise AttributeError(f"module 'pwaopt.solvers' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
