"""Numerical back ends: weighted least squares, QP, NLP and exact 1-D solvers.

Every CasADi solver of pwaopt is built here (:mod:`pwaopt.solvers.plugins`, whose
names load CasADi on first use only).

This subpackage imports no other pwaopt code.
"""

from __future__ import annotations

import importlib
from typing import Any

from pwaopt.solvers._errors import InfeasibleProblemError, RankDeficientError, SolverError
from pwaopt.solvers.lstsq import LstsqResult, solve_gram, weighted_gram, weighted_lstsq
from pwaopt.solvers.qp import LinearConstraints, constrained_gram, constrained_lstsq, solve_qp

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
    "solve_qp",
    "weighted_gram",
    "weighted_lstsq",
]

#: Names of :mod:`pwaopt.solvers.plugins`, imported on first use (``import pwaopt.solvers`` does not load CasADi).
_PLUGIN_NAMES = frozenset({"check_plugin", "conic_solver", "has_plugin", "nlp_solver", "qp_solver", "root_solver"})


def __getattr__(name: str) -> Any:
    if name in _PLUGIN_NAMES:
        return getattr(importlib.import_module("pwaopt.solvers.plugins"), name)
    raise AttributeError(f"module 'pwaopt.solvers' has no attribute {name!r}")
