"""A parametric NLP built once with CasADi ``nlpsol`` and solved many times.

Following do-mpc's pattern: the problem ``min_x f(x, p) s.t. lbg <= g(x, p)
<= ubg, lbx <= x <= ubx`` is built once with a parameter vector ``p``; each
solve only passes new parameters, bounds and a warm start.  Unlike do-mpc,
every solve reports ``stats()["success"]`` and the return status, and IPOPT
is silenced (``print_level 0``, ``print_time False``, ``sb yes``).

This module imports no pwaopt code.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from pwaopt.solvers.plugins import nlp_solver

__all__ = ["DEFAULT_IPOPT_OPTIONS", "NLPResult", "ParametricNLP"]

#: Options passed to ``nlpsol(..., "ipopt", ...)`` unless overridden.
DEFAULT_IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.max_iter": 100,
    "ipopt.tol": 1e-10,
    "ipopt.acceptable_tol": 1e-8,
}


@dataclass(frozen=True)
class NLPResult:
    """Result of one :meth:`ParametricNLP.solve`.

    Attributes
    ----------
    x : ndarray of shape (n_x,)
        The solver's final point.
    f : float
        Objective at ``x``.
    g : ndarray of shape (n_g,)
        Constraint values at ``x``.
    success : bool
        ``solver.stats()["success"]``.
    status : str
        The solver's return status (e.g. ``"Solve_Succeeded"``,
        ``"Infeasible_Problem_Detected"``).
    iterations : int
        Iteration count (-1 if the solver does not report one).
    """

    x: np.ndarray
    f: float
    g: np.ndarray
    success: bool
    status: str
    iterations: int


class ParametricNLP:
    """``min_x f(x, p)`` s.t. ``lbg <= g(x, p) <= ubg``, ``lbx <= x <= ubx``, built once.

    Parameters
    ----------
    x, p : casadi.SX or casadi.MX
        Decision variables and parameters (column vectors).
    f : casadi.SX or casadi.MX
        Scalar objective.
    g : casadi.SX or casadi.MX, optional
        Constraint vector (may be empty).
    name : str
        Name of the CasADi solver function.
    solver : str, default "ipopt"
        Any ``nlpsol`` plugin.
    options : dict, optional
        Solver options; for IPOPT they update :data:`DEFAULT_IPOPT_OPTIONS`.
    """

    def __init__(
        self,
        x: Any,
        p: Any,
        f: Any,
        g: Any = None,
        *,
        name: str = "nlp",
        solver: str = "ipopt",
        options: dict[str, Any] | None = None,
    ) -> None:
        if g is None:
            g = type(x)(0, 1)
        opts = dict(DEFAULT_IPOPT_OPTIONS) if solver == "ipopt" else {}
        opts.update(options or {})
        self.n_x = int(x.numel())
        self.n_p = int(p.numel())
        self.n_g = int(g.numel())
        self._solver = nlp_solver(name, solver, {"x": x, "p": p, "f": f, "g": g}, opts)

    @property
    def function(self) -> ca.Function:
        """The CasADi solver function."""
        return self._solver

    def solve(
        self,
        x0: Any,
        p: Any,
        *,
        lbx: Any = -np.inf,
        ubx: Any = np.inf,
        lbg: Any = -np.inf,
        ubg: Any = np.inf,
    ) -> NLPResult:
        """Solve for parameters ``p`` from the start ``x0``.

        Returns
        -------
        NLPResult
            Also when the solver fails: check ``success``.
        """
        sol = self._solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = self._solver.stats()
        return NLPResult(
            x=np.asarray(sol["x"], dtype=float).reshape(-1),
            f=float(sol["f"]),
            g=np.asarray(sol["g"], dtype=float).reshape(-1),
            success=bool(stats.get("success", False)),
            status=str(stats.get("return_status", "")),
            iterations=int(stats.get("iter_count", -1)),
        )
