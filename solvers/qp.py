"""Constrained weighted least squares as a quadratic programme (qpsolvers, OSQP by default).

Used where parameters are known to satisfy linear constraints: known-zero
coefficients (equalities), sign or magnitude bounds (e.g. ``b >= 0``), or
general inequalities ``G x <= h``.  The weighted least-squares cost (2.2)
becomes ``1/2 x^T P x + q^T x`` with ``P = A^T diag(omega) A`` and
``q = -A^T diag(omega) b``, scaled so that ``P`` has unit mean diagonal (the
solution is unchanged; solver tolerances become meaningful).
"""

from __future__ import annotations

from dataclasses import dataclass

import warnings

import numpy as np
import qpsolvers
import scipy.sparse as sp

from pwaopt.solvers._errors import InfeasibleProblemError, SolverError
from pwaopt.solvers.lstsq import check_lstsq_data, weighted_gram

__all__ = ["LinearConstraints", "constrained_gram", "constrained_lstsq", "DEFAULT_QP_SOLVER", "solve_qp"]

DEFAULT_QP_SOLVER = "osqp"
#: Tight OSQP settings: parameter estimates are reported to 1e-6 and better.
_SOLVER_OPTIONS: dict[str, dict[str, object]] = {
    "osqp": {"eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 200000, "polishing": False, "raise_error": False},
}


@dataclass(frozen=True)
class LinearConstraints:
    """Linear constraints on a parameter vector of length ``d``.

    ``lb <= x <= ub``, ``A_eq x = b_eq`` and ``G x <= h``; any part may be None.
    """

    lb: np.ndarray | None = None
    ub: np.ndarray | None = None
    A_eq: np.ndarray | None = None
    b_eq: np.ndarray | None = None
    G: np.ndarray | None = None
    h: np.ndarray | None = None

    def check(self, d: int) -> None:
        """Raise ValueError if a part does not fit a parameter vector of length ``d`` or holds NaN
        (bounds may be infinite, the equality and inequality rows must be finite)."""
        for name in ("lb", "ub"):
            v = getattr(self, name)
            if v is not None and np.shape(v) != (d,):
                raise ValueError(f"{name} must have shape ({d},), got {np.shape(v)}")
        for M, v, mname, vname in ((self.A_eq, self.b_eq, "A_eq", "b_eq"), (self.G, self.h, "G", "h")):
            if (M is None) != (v is None):
                raise ValueError(f"{mname} and {vname} must be given together")
            if M is not None:
                M = np.atleast_2d(M)
                if M.shape[1] != d or np.shape(v) != (M.shape[0],):
                    raise ValueError(
                        f"{mname} must be (k, {d}) and {vname} (k,), got {M.shape} and {np.shape(v)}"
                    )
        for name in ("lb", "ub", "A_eq", "b_eq", "G", "h"):
            v = getattr(self, name)
            if v is not None and np.any(np.isnan(np.asarray(v, dtype=float))):
                raise ValueError(f"{name} holds NaN (an open bound is -inf or +inf)")
        for name in ("A_eq", "b_eq", "G", "h"):
            v = getattr(self, name)
            if v is not None and not np.all(np.isfinite(np.asarray(v, dtype=float))):
                raise ValueError(f"{name} must be finite")
        if self.lb is not None and self.ub is not None and np.any(np.asarray(self.lb) > np.asarray(self.ub)):
            raise InfeasibleProblemError("lb exceeds ub for some parameter")


def solve_qp(
    P: np.ndarray,
    q: np.ndarray,
    constraints: LinearConstraints,
    *,
    solver: str = DEFAULT_QP_SOLVER,
    initvals: np.ndarray | None = None,
) -> np.ndarray:
    """Solve ``min 1/2 x^T P x + q^T x`` under ``constraints`` with qpsolvers.

    Raises
    ------
    InfeasibleProblemError
        When the solver reports primal infeasibility.
    SolverError
        When the solver is unknown or fails to return a solution.
    """
    if solver not in qpsolvers.available_solvers:
        raise SolverError(
            f"QP solver {solver!r} is not available; installed: {', '.join(qpsolvers.available_solvers)}"
        )
    c = constraints
    def sparse(M: np.ndarray | None) -> sp.csc_matrix | None:
        return None if M is None else sp.csc_matrix(np.atleast_2d(np.asarray(M, float)))

    problem = qpsolvers.Problem(
        sp.csc_matrix(P), np.asarray(q, float),
        G=sparse(c.G),
        h=None if c.h is None else np.asarray(c.h, float),
        A=sparse(c.A_eq),
        b=None if c.b_eq is None else np.asarray(c.b_eq, float),
        lb=None if c.lb is None else np.asarray(c.lb, float),
        ub=None if c.ub is None else np.asarray(c.ub, float),
    )
    with warnings.catch_warnings():
        # qpsolvers warns about a failed solve; it is reported below as an exception.
        warnings.filterwarnings("ignore", category=UserWarning, module="qpsolvers")
        sol = qpsolvers.solve_problem(
            problem, solver=solver, initvals=initvals, verbose=False, **_SOLVER_OPTIONS.get(solver, {})
        )
    if sol.x is None or not sol.found:
        status = getattr(sol, "extras", {}).get("info", None)
        text = str(getattr(status, "status", "")) if status is not None else ""
        if "infeasible" in text.lower():
            raise InfeasibleProblemError(f"QP is infeasible ({solver}: {text})")
        raise SolverError(f"QP solver {solver} found no solution ({text or 'no status'})")
    return np.asarray(sol.x, dtype=float)


def constrained_lstsq(
    A: np.ndarray,
    b: np.ndarray,
    omega: np.ndarray | None,
    constraints: LinearConstraints,
    *,
    solver: str = DEFAULT_QP_SOLVER,
    initvals: np.ndarray | None = None,
) -> np.ndarray:
    """Minimise ``sum_i omega_i (b_i - a_i^T x)^2`` under linear constraints.

    Parameters
    ----------
    A, b, omega
        As in :func:`pwaopt.solvers.weighted_lstsq`.
    constraints : LinearConstraints
        Bounds, equalities and inequalities on ``x``.
    solver : str, default "osqp"
        Any solver name known to qpsolvers and installed.
    initvals : ndarray, optional
        Warm start.

    Returns
    -------
    ndarray of shape (d,)
    """
    A, b, omega = check_lstsq_data(A, b, omega)
    P, g = weighted_gram(A, b, omega)
    return constrained_gram(P, g, constraints, solver=solver, initvals=initvals)


def constrained_gram(
    G: np.ndarray,
    g: np.ndarray,
    constraints: LinearConstraints,
    *,
    solver: str = DEFAULT_QP_SOLVER,
    initvals: np.ndarray | None = None,
) -> np.ndarray:
    """Minimise ``1/2 x^T G x - g^T x`` under ``constraints`` (least squares from its Gram matrix).

    ``G = A^T diag(omega) A`` and ``g = A^T diag(omega) b`` as returned by
    :func:`pwaopt.solvers.weighted_gram`.
    """
    d = G.shape[0]
    constraints.check(d)
    scale = float(np.mean(np.diag(G)))
    if not scale > 0.0:
        raise SolverError("all weights are zero: the constrained least-squares problem is empty")
    P = 0.5 * (G + G.T) / scale
    # A tiny ridge keeps OSQP's KKT system well posed when P is singular on the
    # constraint set's complement; 1e-12 relative to unit diagonal is below the
    # estimates' reported precision.
    P = P + 1e-12 * np.eye(d)
    return solve_qp(P, -np.asarray(g, float) / scale, constraints, solver=solver, initvals=initvals)
