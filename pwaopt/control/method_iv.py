"""Method IV's searches (thesis section 4.3.4), each a problem object built once and solved every step.

For every mode s, (4.12) minimises the cost (4.11) of u(t) subject to the
classifier picking s, ``score_s(x(t)) - score_j(x(t)) >= margin`` for all
j != s, within the admissible box of u(t); Method IV keeps the cheapest
feasible mode.  Every search visits the modes in the order of a lower
bound on their cost (the cost of the clipped unconstrained minimiser) and,
with ``prune``, stops once that bound cannot beat the best feasible cost
found (branch and bound; exact, since the bound is valid).

==========  ================================================================
solver      search
==========  ================================================================
``exact``   :class:`ExactSearch`, one input: the global optimum over the union
            of intervals where the classifier picks s (closed form for linear
            scores, bracketed roots refined by Brent's method otherwise: there
            global up to the grid, a region narrower than its spacing is missed)
``ipopt``   :class:`IpoptSearch`: one CasADi ``nlpsol`` per mode, built once,
            warm-started from the mode's previous solution, several starts
``qp``      :class:`QPSearch`, linear classifier: the polyhedral region makes
            (4.12) a QP (OSQP through :func:`pwaopt.solvers.solve_qp`)
==========  ================================================================

:data:`SEARCHES` maps each solver name to its class; a search's
:meth:`~MethodIVSearch.solve` returns ``(best, n_solves, failures)`` with
``best = (mode, u, cost)`` or ``None`` when no mode is feasible.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from pwaopt.control._scores import margins
from pwaopt.control.switched_law import SwitchedLaw
from pwaopt.exceptions import InfeasibleProblemError, SolverError
from pwaopt.solvers import exact1d

__all__ = ["COST_TOL", "FEAS_TOL", "SEARCHES", "ExactSearch", "IpoptSearch", "MethodIVSearch", "QPSearch"]

logger = logging.getLogger(__name__)

#: Modes whose lower bound is within this of the best cost found are not
#: searched (branch and bound); costs are squared output errors.
COST_TOL: float = 1e-9
#: Constraint violation accepted from IPOPT and OSQP solutions.
FEAS_TOL: float = 1e-7

Best = tuple[int, np.ndarray, float]


class MethodIVSearch:
    """Base of the Method IV searches: the box of u(t) and the branch and bound over modes.

    Parameters
    ----------
    law : SwitchedLaw
        The laws, costs and classifier check of the controller's model.
    search_range : (ndarray, ndarray)
        Finite range of u(t) searched, intersected with each step's admissible box.
    prune : bool
        Skip modes whose lower bound cannot beat the best feasible cost found.
    """

    def __init__(self, law: SwitchedLaw, search_range: tuple[np.ndarray, np.ndarray], prune: bool) -> None:
        self.law = law
        self.search_range = search_range
        self.prune = prune

    def reset(self) -> None:
        """Forget warm starts (nothing to forget for a search without them)."""

    def solve(self, x_mod: np.ndarray, e: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[Best | None, int, int]:
        """The cheapest feasible mode of (4.12) within the box ``[lo, hi]`` and the search range.

        Where the search range and the box are disjoint, u(t) is held at the
        box's edge nearest to the range.
        """
        slo, shi = self.search_range
        L = np.maximum(lo, slo)
        H = np.minimum(hi, shi)
        bad = L > H
        if np.any(bad):
            L = np.where(bad, np.where(lo > shi, lo, hi), L)
            H = np.where(bad, L, H)
        return self._branch_and_bound(x_mod, e, L, H)

    def _branch_and_bound(self, x_mod: np.ndarray, e: np.ndarray, L: np.ndarray, H: np.ndarray) -> tuple[Best | None, int, int]:
        law = self.law
        Uc, lb = law.lower_bounds(e, L, H)
        # modes whose clipped law is already picked by the classifier first (ties of lb)
        picked = law.picks(x_mod, Uc)
        order = np.lexsort((~picked, np.floor(lb / COST_TOL)))
        best: Best | None = None
        incumbent = np.inf
        n_solves = failures = 0
        for s in order:
            s = int(s)
            if self.prune and lb[s] >= incumbent - COST_TOL:
                break
            res, k, fails = self._solve_mode(s, x_mod, e, L, H, Uc[s])
            n_solves += k
            failures += fails
            if res is not None and res[1] < incumbent:
                best, incumbent = (s, res[0], res[1]), res[1]
        return best, n_solves, failures

    def _solve_mode(
        self, s: int, x_mod: np.ndarray, e: np.ndarray, L: np.ndarray, H: np.ndarray, u_law: np.ndarray
    ) -> tuple[tuple[np.ndarray, float] | None, int, int]:
        """(4.12) for mode ``s``: ``((u, cost) or None, solves, failed solves)``."""
        raise NotImplementedError  # pragma: no cover - every search defines it


class ExactSearch(MethodIVSearch):
    """The global optimum of Method IV for one input (``solver="exact"``).

    The set {u : the classifier picks s} within the range is a union of
    intervals: in closed form for linear scores; for MLP/RBF scores the roots
    of the score margin along u are bracketed on a grid of ``n_grid`` points
    and refined by Brent's method (:mod:`pwaopt.solvers.exact1d`).  The scalar
    quadratic (4.11) is then minimised over those intervals in closed form.
    For MLP/RBF scores the optimum is global up to the grid: a mode's region
    narrower than the grid spacing (search range / (n_grid - 1)) can be missed
    (a region of width 0.01 in a range of 6 at the default 257 points); raise
    ``n_grid`` where regions are that thin.  At lambda = 0 several modes can
    reach cost 0; the search then keeps the lowest computed cost, so rounding
    decides between them (the other solvers keep their search order).
    """

    def __init__(self, law: SwitchedLaw, search_range: tuple[np.ndarray, np.ndarray], prune: bool,
                 n_grid: int) -> None:
        super().__init__(law, search_range, prune)
        self.n_grid = n_grid

    def solve(self, x_mod: np.ndarray, e: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[Best | None, int, int]:
        slo, shi = self.search_range
        lo0, hi0, slo0, shi0 = float(lo[0]), float(hi[0]), float(slo[0]), float(shi[0])  # plain floats
        L0 = lo0 if lo0 > slo0 else slo0
        H0 = hi0 if hi0 < shi0 else shi0
        if L0 > H0:  # search range and admissible box disjoint: keep the admissible edge
            L0 = H0 = lo0 if lo0 > shi0 else hi0
        return self._optimum(x_mod, e, L0, H0), 0, 0

    def _optimum(self, x_mod: np.ndarray, e: np.ndarray, L: float, H: float) -> Best | None:
        law = self.law
        b = law.b1
        q2 = law.den
        q1 = -2.0 * b * e
        q0 = e * e
        x0 = law.full_x(x_mod, np.zeros((1, 1)))[0]
        line = law.fast.line(x0, law.na)
        vert = law.gain1 * e  # the minimiser of (4.11), law (4.10)
        N = law.n_modes
        if law.fast.kind == "linear":
            su = line._su
            s0 = line._s0
            A = su[:, None] - su[None, :]
            C = s0[:, None] - s0[None, :] - law.margin
            Ls, Hs, ok = exact1d.linear_feasible_intervals(A, C, L, H, ~np.eye(N, dtype=bool))
            us = np.minimum(np.maximum(vert, Ls), Hs)
            cost = np.where(ok, (q2 * us + q1) * us + q0, np.inf)
            s = int(np.argmin(cost))
            if not np.isfinite(cost[s]):
                return None
            return s, np.array([us[s]]), float(cost[s])
        v = np.minimum(np.maximum(vert, L), H)
        res_v = b * v - e
        lb = res_v * res_v + law.lam * v * v
        feas = law.own_margin(line.at(v)) >= 0.0
        best: Best | None = None
        incumbent = np.inf
        cand = np.where(feas, lb, np.inf)
        s = int(np.argmin(cand))
        if feas[s]:
            best, incumbent = (s, np.array([v[s]]), float(lb[s])), float(lb[s])
            if self.prune and np.min(lb) >= incumbent - COST_TOL:
                return best
        grid = values = None
        for s in np.argsort(lb, kind="stable"):
            s = int(s)
            if self.prune and lb[s] >= incumbent - COST_TOL:
                break
            if feas[s]:
                continue
            if grid is None:
                grid = np.linspace(L, H, self.n_grid)
                values = margins(line.at(grid), law.margin)
            others = law.others[s]
            margin = law.margin

            def f(uu: float, s: int = s, others: np.ndarray = others) -> float:
                sc = line.at1(uu)
                return float(sc[s] - sc[others].max() - margin)

            res = exact1d.minimize_quadratic_superlevel(
                float(q2[s]), float(q1[s]), float(q0[s]), f, grid, values[:, s],
                upper=incumbent if self.prune else np.inf,
            )
            if res is not None and res[1] < incumbent:
                best, incumbent = (s, np.array([res[0]]), float(res[1])), float(res[1])
        return best


class IpoptSearch(MethodIVSearch):
    """Method IV by IPOPT (``solver="ipopt"``): one ``nlpsol`` per mode, built once.

    The regressor history x~(t) and the reference r(t+1) are the NLP's
    parameters; each mode's NLP is warm-started from its previous solution,
    ``stats()["success"]`` is checked, and up to ``n_starts`` starts are tried
    while the solver fails or ends on the (non-convex) classifier constraint.
    """

    def __init__(self, law: SwitchedLaw, search_range: tuple[np.ndarray, np.ndarray], prune: bool,
                 classifier: Any, n_starts: int, options: dict[str, Any] | None) -> None:
        super().__init__(law, search_range, prune)
        self.n_starts = n_starts
        self.nlps = self._build(classifier, options)
        self.warm: dict[int, np.ndarray] = {}

    def reset(self) -> None:
        """Forget the warm starts."""
        self.warm = {}

    def _build(self, classifier: Any, options: dict[str, Any] | None) -> list[Any]:
        import casadi as ca

        from pwaopt.solvers.nlp import ParametricNLP

        law = self.law
        na, nb, n_u = law.na, law.nb, law.n_u
        n_mod = na + (nb - 1) * n_u
        nlps = []
        for s in range(law.n_modes):
            u = ca.SX.sym("u", n_u)
            p = ca.SX.sym("p", n_mod + 1)
            # entry by entry: an SX slice p[:0] of a 1 x 1 p is 1 x 0, not 0 x 1, and would widen x
            x = ca.vertcat(*[p[i] for i in range(na)], u, *[p[i] for i in range(na, n_mod)])
            r = p[n_mod]
            yhat = ca.dot(ca.DM(law.theta[s, :-1]), x) + float(law.theta[s, -1])
            f = (yhat - r) ** 2 + law.lam * ca.sumsqr(u)
            if law.n_modes > 1:
                sc = classifier.to_casadi(x)
                g = ca.vertcat(*[sc[s] - sc[j] for j in law.others[s]])
            else:
                g = ca.SX(0, 1)
            # no relaxation of the classifier constraint: a solution must make the classifier pick s
            opts = {"ipopt.bound_relax_factor": 0.0, **(options or {})}
            nlps.append(ParametricNLP(u, p, f, g, name=f"method_iv_mode{s}", options=opts))
        return nlps

    def _starts(self, s: int, L: np.ndarray, H: np.ndarray, u_law: np.ndarray) -> list[np.ndarray]:
        starts = []
        warm = self.warm.get(s)
        if warm is not None:
            starts.append(np.minimum(np.maximum(warm, L), H))
        starts.append(u_law)
        extra = self.n_starts - len(starts)
        if extra > 0:
            fr = (np.arange(extra) + 0.5) / extra
            starts.extend(L + f * (H - L) for f in fr)
        out: list[np.ndarray] = []
        for st in starts:
            st = np.where(np.isfinite(st), st, 0.0)
            if not any(np.allclose(st, o, rtol=0, atol=1e-9) for o in out):
                out.append(st)
        return out[: self.n_starts]

    def _solve_mode(
        self, s: int, x_mod: np.ndarray, e: np.ndarray, L: np.ndarray, H: np.ndarray, u_law: np.ndarray
    ) -> tuple[tuple[np.ndarray, float] | None, int, int]:
        law = self.law
        nlp = self.nlps[s]
        # parameters: x~(t) and r(t+1) (= e_s plus the free response of mode s)
        r = float(e[s]) + float(law.R[s] @ x_mod + law.c[s])
        p = np.concatenate((x_mod, [r]))
        best: tuple[np.ndarray, float] | None = None
        k = fails = 0
        starts = self._starts(s, L, H, u_law)
        if law.fast.kind == "linear":  # convex constraint set: one start suffices
            starts = starts[:1]
        for x0 in starts:
            res = nlp.solve(x0, p, lbx=L, ubx=H, lbg=law.margin, ubg=np.inf)
            k += 1
            us = np.minimum(np.maximum(res.x, L), H)
            if not (res.success and np.all(np.isfinite(us)) and law.feasible(x_mod, s, us, FEAS_TOL)):
                fails += 1
                continue
            cost = law.cost(s, e, us)
            if best is None or cost < best[1]:
                best = (us, cost)
            if res.g.size == 0 or float(np.min(res.g)) - law.margin > 1e-6:
                break  # constraint inactive: minimum of the convex cost over the box, global for s
        if best is not None:
            self.warm[s] = best[0].copy()
        return best, k, fails


class QPSearch(MethodIVSearch):
    """Method IV as one QP per mode (``solver="qp"``): the region of a linear classifier is a polyhedron."""

    def __init__(self, law: SwitchedLaw, search_range: tuple[np.ndarray, np.ndarray], prune: bool) -> None:
        super().__init__(law, search_range, prune)
        if law.fast.kind != "linear":
            raise ValueError("solver='qp' needs a linear classifier (polyhedral regions)")
        n_u = law.n_u
        self._P = [2.0 * (np.outer(b, b) + law.lam * np.eye(n_u)) + 1e-12 * np.eye(n_u) for b in law.B]

    def _solve_mode(
        self, s: int, x_mod: np.ndarray, e: np.ndarray, L: np.ndarray, H: np.ndarray, u_law: np.ndarray
    ) -> tuple[tuple[np.ndarray, float] | None, int, int]:
        from pwaopt.solvers import LinearConstraints, solve_qp

        law = self.law
        n_u = law.n_u
        q = -2.0 * law.B[s] * e[s]
        G = h = None
        if law.n_modes > 1:
            x0 = law.full_x(x_mod, np.zeros((1, n_u)))[0]
            W, b = law.fast.affine()  # scores = x @ W + b, W of shape (n_x, N)
            s0 = x0 @ W + b
            Wu = W[law.na : law.na + n_u].T  # (N, n_u)
            others = law.others[s]
            G = -(Wu[s][None, :] - Wu[others])
            h = s0[s] - s0[others] - law.margin
        cons = LinearConstraints(
            lb=np.where(np.isfinite(L), L, -1e20), ub=np.where(np.isfinite(H), H, 1e20), G=G, h=h
        )
        try:
            x = solve_qp(self._P[s], q, cons)
        except InfeasibleProblemError:
            return None, 1, 1
        except SolverError as exc:
            logger.debug("QP of mode %d failed: %s", s, exc)
            return None, 1, 1
        us = np.minimum(np.maximum(x, L), H)
        if not law.feasible(x_mod, s, us, FEAS_TOL):
            return None, 1, 1
        return (us, law.cost(s, e, us)), 1, 0


#: solver name -> search class
SEARCHES: dict[str, type[MethodIVSearch]] = {"exact": ExactSearch, "ipopt": IpoptSearch, "qp": QPSearch}
