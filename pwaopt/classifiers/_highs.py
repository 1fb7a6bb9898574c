"""HiGHS through SciPy's own binding, without ``scipy.optimize.linprog``'s per-call overhead.

The pairwise partitions solve thousands of small LPs per fit (nonlinear
system 1, T = 4000, N = 8: about 1900 in one ``PWARX`` fit with the
defaults).  ``linprog(method="highs")`` spends most of each call outside the
solver: the option checks of its wrapper build an options manager per
option, and it reads the bound marginals by a Python loop over the columns
(the dual LPs of :func:`pwaopt.classifiers._lp._rlp_dual` have one column per
sample); measured on that fit, 1.9 s of 8.8 s inside HiGHS.  :func:`solve`
passes the same model, with the same options, to the same HiGHS build
(``scipy.optimize._highspy._core``, SciPy >= 1.15), and reads only what the
LPs of this package use, so its solutions are the ones ``linprog`` returns,
to the last bit (the tests compare the two).  Where SciPy has no such module
(older versions; the module is private), ``linprog`` itself is called.

The result keeps ``linprog``'s meaning: ``status`` 0 optimal, 1 a limit
reached, 2 infeasible, 3 unbounded, 4 numerical trouble (including an
"optimal" point that violates the constraints by more than
``sqrt(1e-9) * 10``, as ``linprog`` checks).
"""

from __future__ import annotations

import functools
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

try:  # SciPy >= 1.15: the HiGHS binding linprog calls
    from scipy.optimize._highspy import _core as _hc
except ImportError:  # pragma: no cover - older SciPy
    _hc = None

__all__ = ["LPResult", "solve"]

#: Per-thread HiGHS objects (:func:`_instance`).
_LOCAL = threading.local()
#: ``linprog``'s feasibility check of an optimal point: ``sqrt(tol) * 10`` with its default ``tol = 1e-9``.
_CHECK_TOL: float = float(np.sqrt(1e-9) * 10)


@dataclass(frozen=True)
class LPResult:
    """What the LPs of this package read from a solve (``linprog``'s fields of the same meaning).

    Attributes
    ----------
    status : int
        ``linprog``'s status code (module docstring).
    message : str
    x : ndarray or None
        Primal solution (None unless optimal).
    ineq_marginals, eq_marginals : ndarray or None
        Duals of the inequality and equality rows (``linprog``'s
        ``ineqlin.marginals`` and ``eqlin.marginals``).
    """

    status: int
    message: str
    x: np.ndarray | None
    ineq_marginals: np.ndarray | None
    eq_marginals: np.ndarray | None


def _status(model_status: Any) -> int:
    """``linprog``'s status for a HiGHS model status (``scipy.optimize._linprog_highs``'s table)."""
    ms = _hc.HighsModelStatus
    table = {ms.kOptimal: 0, ms.kTimeLimit: 1, ms.kIterationLimit: 1, ms.kInfeasible: 2, ms.kModelError: 2,
             ms.kUnbounded: 3}
    return table.get(model_status, 4)


def _matrix(A_ub: Any, A_eq: Any, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``[A_ub; A_eq]`` in CSC form ``(start, index, value)``, entries in ``linprog``'s order (by column, then row)."""
    if sp.issparse(A_ub) or sp.issparse(A_eq):
        parts = [sp.coo_array((0, n) if A is None else A, dtype=float, copy=True) for A in (A_ub, A_eq)]
        A = sp.csc_array(sp.vstack(parts))
        return A.indptr.astype(np.int32), A.indices.astype(np.int32), A.data
    At = np.vstack([np.zeros((0, n)) if A is None else np.asarray(A, dtype=float) for A in (A_ub, A_eq)]).T
    nonzero = At != 0  # what csc_array(dense) keeps
    rows = At.shape[1]
    if nonzero.all():  # the usual case, and the same arrays as the general one
        return (np.arange(0, rows * n + 1, rows, dtype=np.int32), np.tile(np.arange(rows, dtype=np.int32), n),
                At.ravel())
    start = np.concatenate([[0], np.cumsum(np.count_nonzero(nonzero, axis=1))]).astype(np.int32)
    return start, np.nonzero(nonzero)[1].astype(np.int32), At[nonzero]


@functools.cache
def _options(presolve: bool, ipm: bool) -> Any:
    """HiGHS options as ``linprog`` sets them (``presolve``; ``solver="ipm"`` for ``"highs-ipm"``), built once."""
    opts = _hc.HighsOptions()
    opts.presolve = "on" if presolve else "off"
    if ipm:
        opts.solver = "ipm"
    opts.highs_debug_level = _hc.HighsDebugLevel.kHighsDebugLevelNone
    opts.log_to_console = False
    opts.output_flag = False
    opts.simplex_strategy = _hc.simplex_constants.SimplexStrategy.kSimplexStrategyDual
    return opts


def _instance() -> Any:
    """This thread's HiGHS object, cleared (a new one costs 0.2 ms; ``clearModel`` leaves no basis or solution)."""
    highs = getattr(_LOCAL, "highs", None)
    if highs is None:
        highs = _LOCAL.highs = _hc._Highs()
    else:
        highs.clearModel()
    return highs


def _finite(x: np.ndarray) -> np.ndarray:
    """``x`` with +-inf as HiGHS's infinity (``linprog`` replaces them; HiGHS reads larger values as infinite too)."""
    return np.clip(x, -_hc.kHighsInf, _hc.kHighsInf)


def solve(
    c: np.ndarray, A_ub: Any, b_ub: np.ndarray, bounds: np.ndarray, *, presolve: bool = True, ipm: bool = False,
    A_eq: Any = None, b_eq: np.ndarray | None = None,
) -> LPResult:
    """``linprog(c, A_ub, b_ub, A_eq, b_eq, bounds, method="highs" or "highs-ipm", options={"presolve": presolve})``.

    Parameters
    ----------
    c : ndarray of shape (n,)
    A_ub : ndarray or sparse matrix of shape (m_ub, n)
    b_ub : ndarray of shape (m_ub,)
    bounds : ndarray of shape (n, 2)
        Lower and upper bound of every variable (``-inf``/``inf`` for none).
    presolve : bool, default True
    ipm : bool, default False
        HiGHS's interior-point method (``"highs-ipm"``) instead of its choice (dual simplex).
    A_eq, b_eq : optional
        Equality rows.

    Returns
    -------
    LPResult
    """
    if _hc is None:  # older SciPy (the tests take this path as the reference)
        return _by_linprog(c, A_ub, b_ub, bounds, presolve, ipm, A_eq, b_eq)
    c = np.asarray(c, dtype=float).reshape(-1)
    n = c.size
    b_ub = np.asarray(b_ub, dtype=float).reshape(-1)
    b_eq = np.zeros(0) if b_eq is None else np.asarray(b_eq, dtype=float).reshape(-1)
    start, index, value = _matrix(A_ub, A_eq, n)
    m_ub = b_ub.size
    lhs = _finite(np.concatenate([np.full(m_ub, -np.inf), b_eq]))
    rhs = _finite(np.concatenate([b_ub, b_eq]))
    bounds = np.asarray(bounds, dtype=float)
    lb, ub = _finite(bounds[:, 0]), _finite(bounds[:, 1])
    highs = _instance()
    if highs.passOptions(_options(presolve, ipm)) == _hc.HighsStatus.kError:
        model_status, solved = highs.getModelStatus(), False
    elif highs.passModel(n, rhs.size, value.size, int(_hc.MatrixFormat.kColwise), int(_hc.ObjSense.kMinimize), 0.0,
                         c, lb, ub, lhs, rhs, start, index, value, np.zeros(n, dtype=np.int32)) == _hc.HighsStatus.kError:
        model_status, solved = _hc.HighsModelStatus.kModelError, False
    else:
        solved = highs.run() != _hc.HighsStatus.kError
        model_status = highs.getModelStatus()
    if not solved or model_status != _hc.HighsModelStatus.kOptimal:
        return LPResult(_status(model_status) or 4, f"HiGHS: {highs.modelStatusToString(model_status)}", None, None,
                        None)
    sol = highs.getSolution()
    x = np.array(sol.col_value)
    row_dual = np.array(sol.row_dual)
    slack = rhs - np.array(sol.row_value)
    tol = _CHECK_TOL  # linprog's check; a NaN fails every comparison
    if not (np.all(x >= bounds[:, 0] - tol) and np.all(x <= bounds[:, 1] + tol) and np.all(slack[:m_ub] >= -tol)
            and np.all(np.abs(slack[m_ub:]) <= tol)):
        return LPResult(4, "HiGHS: Optimal, but the point violates the constraints", None, None, None)
    return LPResult(0, "HiGHS: Optimal", x, row_dual[:m_ub], row_dual[m_ub:])


def _by_linprog(
    c: np.ndarray, A_ub: Any, b_ub: np.ndarray, bounds: np.ndarray, presolve: bool, ipm: bool, A_eq: Any,
    b_eq: np.ndarray | None,
) -> LPResult:
    from scipy.optimize import linprog

    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds,
                  method="highs-ipm" if ipm else "highs", options={"presolve": presolve})
    if res.status != 0 or res.x is None:
        return LPResult(int(res.status) if res.status else 4, str(res.message), None, None, None)
    return LPResult(0, str(res.message), np.asarray(res.x, dtype=float),
                    np.asarray(res.ineqlin.marginals, dtype=float), np.asarray(res.eqlin.marginals, dtype=float))
