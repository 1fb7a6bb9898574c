"""Exact switched regression by mixed-integer programming (Roll, Bemporad and Ljung 2004).

Roll, J., Bemporad, A. and Ljung, L. (2004). "Identification of piecewise
affine systems via mixed-integer programming." *Automatica* 40, 37-50
(reference [67] of the thesis: "the cost functions are guaranteed to converge
to the global optimum, but the worst-case complexity is very high and the
procedure is therefore only suitable for cases where relatively few data are
available").  For switched (or PWARX, with the regions left to the
classifier) regression the problem is

    min_{theta, delta}  sum_t sum_i delta_ti |y_t - phi_t^T theta_i|^p,
    delta_ti in {0, 1},  sum_i delta_ti = 1,

i.e. ``sum_t min_i |e_i(t)|^p`` minimised over the parameters.  With bounds
``|theta_ik| <= B`` the products are linearised by big-M constraints with the
per-sample constant ``M_t = |y_t| + B ||phi_t||_1`` (the largest residual any
bounded theta can have at sample t):

* ``p = 1`` (MILP, default, solved by HiGHS through ``casadi.qpsol``):
  ``e_t >= +-(y_t - phi_t^T theta_i) - M_t (1 - delta_ti)``, ``e_t >= 0``,
  minimise ``sum_t e_t``;
* ``p = 2`` (MIQP, solved by Bonmin through ``casadi.nlpsol``, which is exact
  for this convex relaxation): ``|r_t - (y_t - phi_t^T theta_i)| <= M_t (1 - delta_ti)``,
  minimise ``sum_t r_t^2``.

The modes are interchangeable; the symmetry is broken by ordering the first
parameter, ``theta_{0,0} <= theta_{1,0} <= ...``, which keeps at least one
optimal solution.  Both solvers ship with the CasADi wheel (checked for
CasADi 3.8: plugins ``conic_highs``, ``conic_cbc``, ``nlpsol_bonmin``).
Bonmin writes its branch-and-bound log to standard output (a C-level log
that its CasADi options do not silence reliably).

The number of binaries is ``T N``; branch and bound is exponential in it, so
:func:`mip` refuses more than ``max_binaries`` (default
:data:`MAX_BINARIES` = 100) with a :class:`~pwaopt.exceptions.DataError`.
Measured: T = 40 noiseless samples of two modes of (2.54) (80 binaries) take
about 4 s with HiGHS, with noise std 0.2 about 50 s; four modes (160
binaries) did not finish in 10 minutes.
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np

from pwaopt._validation import check_choice, check_int, check_real
from pwaopt.exceptions import DataError, SolverError
from pwaopt.identification.assignment import (
    assignment_cost,
    check_switched_data,
    lstsq_with_rank,
    one_solution_fit,
)
from pwaopt.identification.base import SwitchedFit, register_method
from pwaopt.solvers.plugins import nlp_solver, qp_solver, quiet_stdout, solver_stats

__all__ = ["MAX_BINARIES", "mip"]

#: Default largest number of binary variables ``T * N`` that :func:`mip` accepts.
MAX_BINARIES = 100


def _default_bound(Phi: np.ndarray, Y: np.ndarray) -> float:
    theta_ls, _ = lstsq_with_rank(Phi, Y)
    return 10.0 * max(1.0, float(np.max(np.abs(theta_ls))))


def _build(
    Phi: np.ndarray, Y: np.ndarray, n_models: int, bound: float, norm: str
) -> tuple[dict[str, Any], dict[str, list[float]], list[bool]]:
    T, d = Phi.shape
    N = n_models
    th = ca.SX.sym("theta", N * d)
    e = ca.SX.sym("e", T)
    de = ca.SX.sym("delta", T * N)
    M = np.abs(Y) + bound * np.abs(Phi).sum(axis=1)
    g, lbg, ubg = [], [], []
    inf = float("inf")
    for t in range(T):
        for i in range(N):
            pth = ca.dot(ca.DM(Phi[t]), th[i * d : (i + 1) * d])
            dl = de[t * N + i]
            if norm == "l1":
                g += [e[t] + pth - M[t] * dl, e[t] - pth - M[t] * dl]
                lbg += [Y[t] - M[t], -Y[t] - M[t]]
                ubg += [inf, inf]
            else:
                g += [e[t] + pth + M[t] * dl, e[t] + pth - M[t] * dl]
                lbg += [-inf, Y[t] - M[t]]
                ubg += [Y[t] + M[t], inf]
        g.append(ca.sum1(de[t * N : (t + 1) * N]))
        lbg.append(1.0)
        ubg.append(1.0)
    for i in range(N - 1):
        g.append(th[(i + 1) * d] - th[i * d])
        lbg.append(0.0)
        ubg.append(inf)
    f = ca.sum1(e) if norm == "l1" else ca.sumsqr(e)
    prob = {"x": ca.vertcat(th, e, de), "f": f, "g": ca.vertcat(*g)}
    lbe = 0.0 if norm == "l1" else -inf
    bounds = {
        "lbx": [-bound] * (N * d) + [lbe] * T + [0.0] * (T * N),
        "ubx": [bound] * (N * d) + [inf] * T + [1.0] * (T * N),
        "lbg": lbg,
        "ubg": ubg,
    }
    discrete = [False] * (N * d + T) + [True] * (T * N)
    return prob, bounds, discrete


@register_method("mip")
def mip(
    Phi: Any,
    Y: Any,
    n_models: int,
    *,
    norm: str = "l1",
    theta_bound: float | None = None,
    solver: str | None = None,
    max_binaries: int = MAX_BINARIES,
    random_state: Any = None,
) -> SwitchedFit:
    """Globally optimal switched regression by mixed-integer programming (Roll et al. 2004).

    Parameters
    ----------
    Phi : array_like of shape (T, d)
        Regressors phi(t), one a row.
    Y : array_like of shape (T,)
        Targets y(t+1).
    n_models : int
        Number of models N.
    norm : {"l1", "l2"}, default "l1"
        Minimise ``sum_t min_i |e_i(t)|`` (MILP) or ``sum_t min_i e_i(t)^2`` (MIQP).
    theta_bound : float, optional
        Bound B on every parameter, ``|theta_ik| <= B``, which sets the big-M
        constants.  Default ``10 max(1, ||theta_LS||_inf)`` with theta_LS the
        least-squares fit of one model to all data.  The optimum is global
        over this box only: choose B above the magnitude the parameters can
        have (a larger B weakens the relaxation and slows the search).
    solver : str, optional
        ``"highs"`` (default for l1) or ``"cbc"`` for the MILP, ``"bonmin"``
        (default and only choice for l2) for the MIQP.
    max_binaries : int, default :data:`MAX_BINARIES`
        Largest accepted number of binary variables ``T N``.
    random_state : None, int or Generator, optional
        Accepted for the common method signature; the method is deterministic.

    Returns
    -------
    SwitchedFit
        ``cost`` is ``sum_t min_i |e_i(t)|^p`` recomputed from the returned
        theta; ``cost_history`` holds it alone; ``n_iter`` 0; ``converged``
        True (the solver reported an optimal solution).

    Raises
    ------
    DataError
        On NaN/inf, mismatched lengths, ``T < N d`` or ``T N > max_binaries``.
    SolverError
        If the solver does not report success.
    TypeError, ValueError
        On bad option values.
    """
    del random_state  # deterministic
    start = time.perf_counter()
    Phi, Y, n_models = check_switched_data(Phi, Y, n_models, method="mip")
    norm = check_choice(norm, "norm", ("l1", "l2"))
    max_binaries = check_int(max_binaries, "max_binaries", minimum=1)
    choices = ("highs", "cbc") if norm == "l1" else ("bonmin",)
    solver = choices[0] if solver is None else check_choice(solver, "solver", choices)
    T = Phi.shape[0]
    n_bin = T * n_models
    if n_bin > max_binaries:
        raise DataError(
            f"mip would need T * n_models = {T} * {n_models} = {n_bin} binary variables, "
            f"more than max_binaries={max_binaries}: branch and bound is exponential in the "
            "number of binaries (Roll et al. 2004 use it for small data sets only); use fewer "
            "samples or modes, or raise max_binaries knowingly"
        )
    bound = _default_bound(Phi, Y) if theta_bound is None else check_real(
        theta_bound, "theta_bound", minimum=0.0, strict=True
    )
    prob, bounds, discrete = _build(Phi, Y, n_models, bound, norm)
    try:
        if norm == "l1":
            opts: dict[str, Any] = {"discrete": discrete, "error_on_fail": False}
            if solver == "highs":
                opts["highs"] = {"output_flag": False}
            S = qp_solver("mip", solver, prob, opts)
        else:
            opts = {
                "discrete": discrete, "error_on_fail": False, "print_time": False,
                "bonmin": {"print_level": 0, "sb": "yes", "bb_log_level": 0, "nlp_log_level": 0},
            }
            S = nlp_solver("mip", solver, prob, opts)
        with quiet_stdout():
            sol = S(**bounds)
    except RuntimeError as exc:
        raise SolverError(f"mip: {solver} failed: {exc}") from None
    stats = solver_stats(S)
    if not stats.get("success", False):
        raise SolverError(
            f"mip: {solver} did not report an optimal solution (status "
            f"{stats.get('return_status')!r})"
        )
    d = Phi.shape[1]
    theta = np.array(sol["x"][: n_models * d]).reshape(n_models, d)
    return one_solution_fit(theta, assignment_cost(Phi, Y, theta, norm), method="mip", started=start)
