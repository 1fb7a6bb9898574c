"""Exact predictive control of a hard PWARX model by branch and bound over mode sequences (``solver="enumerate"``).

The problem is that of :mod:`pwaopt.control.mixed_integer` with the quadratic
cost.  A node of the depth-first search fixes the region pieces of steps
0..k; its QP in u(t..t+k), with the cost terms of those steps only, is a
lower bound of every completion (the dropped terms are non-negative and the
later constraints only shrink the feasible set), so a node is pruned when
its QP is infeasible or its bound is not below the incumbent (branch and
bound; exact, since the bound is valid).  Children are explored cheapest
first, the warm start's piece (the previous plan's sequence shifted) first
among ties.  For H = 1 this is Method IV (4.12) with one QP per mode.

The QPs are solved by DAQP (dual active set, exact) through one CasADi
``conic`` per depth, evaluated through preallocated buffers (a few
microseconds per QP); every answer is checked (primal feasibility and the
KKT conditions) and re-solved with HiGHS's active-set QP solver when the
check fails, and also before a node is called infeasible where DAQP's word
is not enough (measured 2026-12-22; pruning such nodes dropped the optimum
while the step still claimed ``optimal=True``: a 36 times costlier plan,
feasible problems called infeasible): an answer that misses the feasibility
tolerance by little (within :data:`NEAR_TOL`; with the default weights
lambda = rho = 0 DAQP's answers of feasible nodes missed by 2-4e-7, those of
infeasible nodes by 0.1-50), and every infeasible answer when the Hessians
are singular up to the ridge (lambda = rho = 0 with several inputs: the cost
sees fewer directions than there are inputs; misses of feasible nodes up to
0.03).  Re-solving every infeasible node made closed loops 1.8-2.7 times
slower, with no node found feasible where the Hessian is regular.  A
small ridge (:data:`RIDGE`) keeps the Hessians positive definite, as DAQP
needs.  A ``time_limit`` stops the search; the incumbent
is then returned with ``optimal=False`` and its gap to the open nodes' bounds.
The per-depth QPs are dense, about H^3 / 3 numbers in all: a horizon whose
estimate (:func:`levels_memory`) exceeds ``max_memory`` is refused before
any allocation (measured: H = 300 took 1.1 GB).
"""

from __future__ import annotations

import logging
import time
from typing import Any

import casadi as ca
import numpy as np

from pwaopt._validation import check_limit
from pwaopt.control._horizon import HardModel, Solution, StepData, polyhedral_pieces
from pwaopt.limits import MAX_MEMORY
from pwaopt.solvers.plugins import conic_solver, solver_stats

__all__ = ["BYTES_PER_ENTRY", "COST_TOL", "FEAS_TOL", "NEAR_TOL", "RIDGE", "EnumerateBackend", "levels_memory"]

logger = logging.getLogger(__name__)

#: Costs within this (relative) of the incumbent are not explored further.
COST_TOL: float = 1e-9
#: Constraint violation accepted from a QP answer.
FEAS_TOL: float = 1e-7
#: Relative violation below which DAQP's infeasible-looking answer is re-solved by HiGHS (module docstring).
NEAR_TOL: float = 1e-4
#: Ridge added to the QP Hessians (DAQP needs them positive definite).
RIDGE: float = 1e-10
#: Bytes held per float of the levels' dense QP arrays (numpy's copy and the QP solver's), measured on a
#: two-mode model at H = 200 (253 MB resident for 82 MB of numpy arrays): about 3 copies; 4 stated.
BYTES_PER_ENTRY = 4 * 8


def levels_memory(horizon: int, n_u: int, n_region_rows: int, y_bounds: bool) -> float:
    """Estimated bytes of the enumeration's per-depth QPs (dense: about H^3 / 3 entries in all).

    Parameters
    ----------
    horizon : int
        H; depth k has ``(k + 1) n_u`` variables.
    n_u : int
        Inputs.
    n_region_rows : int
        The largest number of rows of a region piece.
    y_bounds : bool
        Whether output bounds add a row per step.

    Returns
    -------
    float
        :data:`BYTES_PER_ENTRY` times the entries of every depth's Hessian,
        constraint matrix and vectors.
    """
    total = 0
    for k in range(horizon):
        n = (k + 1) * n_u
        m = n + (k + 1 if y_bounds else 0) + (k + 1) * n_region_rows
        total += n * n + m * n + 4 * (n + m)
    return float(total * BYTES_PER_ENTRY)


class EnumerateBackend:
    """Branch and bound over piece sequences with one QP per node (module docstring).

    Parameters are those of :class:`MixedIntegerBackend` for the quadratic
    cost, plus ``qp_solver`` (a CasADi ``conic`` plugin; default DAQP).
    """

    def __init__(self, hm: HardModel, horizon: int, *, q: float, lam: float, rho: float,
                 rate: np.ndarray | None, y_bounds: tuple[float, float] | None, margin: float,
                 time_limit: float | None, qp_solver: str = "daqp", max_memory: float = MAX_MEMORY) -> None:
        self.hm, self.H = hm, horizon
        self.q, self.lam, self.rho, self.rate, self.y_bounds, self.margin = q, lam, rho, rate, y_bounds, margin
        self.time_limit = time_limit
        self.pieces = polyhedral_pieces(hm.classifier, "enumerate")
        self.mmax = max((G.shape[0] for _, G, _ in self.pieces), default=0)
        n_u = hm.n_u
        self.nU = horizon * n_u
        self.qp_solver = qp_solver
        #: Node Hessians singular up to the ridge: no input weight and several inputs (module docstring).
        self._singular = lam == 0.0 and rho == 0.0 and n_u > 1
        check_limit(levels_memory(horizon, n_u, self.mmax, y_bounds is not None), max_memory,
                    f"solver='enumerate' at horizon {horizon} (its dense QPs per depth grow with H^3)",
                    "max_memory (bytes; pwaopt control --max-memory GB), or use solver='milp'/'miqp' (sparse) or a "
                    "shorter horizon,", unit="bytes")
        self._levels = []
        for k in range(horizon):
            n = (k + 1) * n_u
            n_rows = n + (k + 1 if y_bounds is not None else 0) + (k + 1) * self.mmax
            self._levels.append(_QPLevel(n, n_rows, qp_solver))
        self._backup: dict[int, Any] = {}

    def _backup_solve(self, k: int, lv: _QPLevel) -> tuple[np.ndarray | None, float]:
        """Re-solve a level's QP with HiGHS, with its status (for answers that fail the check)."""
        S = self._backup.get(k)
        if S is None:
            S = conic_solver(f"enum_backup_{k}", "highs", {"h": ca.Sparsity.dense(lv.n, lv.n),
                                                           "a": ca.Sparsity.dense(lv.m, lv.n)},
                             {"highs": {"output_flag": False}, "error_on_fail": False})
            self._backup[k] = S
        sol = S(h=lv.H, g=lv.g, a=lv.A, lba=lv.lba, uba=lv.uba, lbx=lv.lbx, ubx=lv.ubx)
        if not solver_stats(S).get("success", False):
            return None, np.inf
        x = np.asarray(sol["x"], dtype=float).reshape(-1)
        if not lv.feasible(x):
            return None, np.inf
        return x, float(sol["cost"])

    def solve(self, data: StepData, ulo: np.ndarray, uhi: np.ndarray, warm_pieces: np.ndarray | None) -> Solution:
        hm, H, n_u, nU = self.hm, self.H, self.hm.n_u, self.nU
        deadline = None if self.time_limit is None else time.perf_counter() + self.time_limit
        ci = hm.classifier_index
        ref = data.ref
        # input terms per step (fixed): lambda |u_k|^2 + rho |u_k - u_{k-1}|^2
        # (per depth: the increment terms of steps 0..k only, so that the bound stays valid)
        gu = np.zeros(nU)
        cu = 0.0
        D = np.eye(nU) - np.eye(nU, k=-n_u)
        W = np.ones(nU)
        if data.u_prev is None:
            W[:n_u] = 0.0
        Hu_k = []
        for k in range(H):
            n = (k + 1) * n_u
            Dn = D[:n, :n]
            Hu_k.append(2.0 * self.lam * np.eye(n) + 2.0 * self.rho * Dn.T @ (W[:n, None] * Dn))
        if data.u_prev is not None and self.rho > 0:
            gu[:n_u] = -2.0 * self.rho * data.u_prev
            cu = self.rho * float(data.u_prev @ data.u_prev)
        # fixed rows: rate limits on the first (k+1) n_u inputs
        Yc = np.zeros((H, nU))  # y(t+k+1) = Yc[k] @ U + Yk[k]
        Yk = np.zeros(H)
        Hacc = [np.zeros((nU, nU)) for _ in range(H + 1)]
        gacc = [np.zeros(nU) for _ in range(H + 1)]
        cacc = np.zeros(H + 1)
        reg_A = np.zeros((H, self.mmax, nU))
        reg_b = np.full((H, self.mmax), np.inf)
        best = {"cost": np.inf, "u": None, "pieces": None}
        stats = {"n": 0, "checked": 0, "timeout": False, "open_lb": np.inf}
        pieces = self.pieces
        theta = hm.theta
        warm = None if warm_pieces is None else [int(p) for p in warm_pieces]

        def x_form(k: int) -> tuple[np.ndarray, np.ndarray]:
            Xc = np.zeros((hm.n_x, nU))
            Xk = np.zeros(hm.n_x)
            for i in range(hm.na):
                j = k - i
                if j >= 1:
                    Xc[i], Xk[i] = Yc[j - 1], Yk[j - 1]
                else:
                    Xk[i] = data.y_lags[-j]
            for i in range(hm.nb):
                j = k - i
                for c in range(n_u):
                    row = hm.na + i * n_u + c
                    if j >= 0:
                        Xc[row, j * n_u + c] = 1.0
                    else:
                        Xk[row] = data.u_lags[-j - 1, c]
            return Xc, Xk

        def evaluate(k: int, p: int, Xc: np.ndarray, Xk: np.ndarray) -> tuple[float, np.ndarray | None, Any]:
            s, G, g = pieces[p]
            n = (k + 1) * n_u
            yc = theta[s, :-1] @ Xc
            yk = float(theta[s, :-1] @ Xk + theta[s, -1]) + data.d
            # region rows of step k: G c <= g - margin
            rA = G @ Xc[ci]
            rb = g - self.margin - G @ Xk[ci]
            e = yk - ref[k]
            Hn = Hacc[k] + 2.0 * self.q * np.outer(yc, yc)
            gn = gacc[k] + 2.0 * self.q * e * yc
            cn = cacc[k] + self.q * e * e
            lv = self._levels[k]
            lv.H[:] = Hn[:n, :n] + Hu_k[k] + RIDGE * np.eye(n)
            lv.g[:] = gn[:n] + gu[:n]
            lv.lbx[:], lv.ubx[:] = ulo.reshape(-1)[:n], uhi.reshape(-1)[:n]
            r = 0
            A, lba, uba = lv.A, lv.lba, lv.uba
            A[:] = 0.0
            lba[:] = -np.inf
            uba[:] = np.inf
            if self.rate is not None:
                for kk in range(k + 1):
                    for c in range(n_u):
                        col = kk * n_u + c
                        A[r, col] = 1.0
                        if kk > 0:
                            A[r, col - n_u] = -1.0
                            lba[r], uba[r] = -self.rate[c], self.rate[c]
                        elif data.u_prev is not None:
                            lba[r], uba[r] = data.u_prev[c] - self.rate[c], data.u_prev[c] + self.rate[c]
                        r += 1
            else:
                r += n
            if self.y_bounds is not None:
                for kk in range(k):
                    A[r, :n] = Yc[kk, :n]
                    lba[r], uba[r] = self.y_bounds[0] - Yk[kk], self.y_bounds[1] - Yk[kk]
                    r += 1
                A[r, :n] = yc[:n]
                lba[r], uba[r] = self.y_bounds[0] - yk, self.y_bounds[1] - yk
                r += 1
            for kk in range(k):
                m = self.mmax
                A[r: r + m, :n] = reg_A[kk, :, :n]
                uba[r: r + m] = reg_b[kk]
                r += m
            A[r: r + G.shape[0], :n] = rA[:, :n]
            uba[r: r + G.shape[0]] = rb
            x, cost = lv.solve()
            stats["n"] += 1
            if (x is None and (self._singular or lv.feasible(lv.x, NEAR_TOL))) or (x is not None and not lv.verified(x)):
                stats["checked"] += 1
                x, cost = self._backup_solve(k, lv)
            if x is None:
                return np.inf, None, None
            return cost + cn + cu, x, (yc, yk, rA, rb, Hn, gn, cn)

        def threshold() -> float:
            inc = best["cost"]
            return inc - COST_TOL * max(1.0, abs(inc)) if np.isfinite(inc) else np.inf

        def recurse(k: int, prefix: list[int], node_lb: float) -> None:
            if deadline is not None and time.perf_counter() > deadline:
                stats["timeout"] = True  # this node stays open: its bound bounds everything below it
                stats["open_lb"] = min(stats["open_lb"], node_lb)
                return
            Xc, Xk = x_form(k)
            children = []
            for p in range(len(pieces)):
                lb, x, parts = evaluate(k, p, Xc, Xk)
                if x is not None and lb < threshold():
                    prio = 0 if (warm is not None and k < len(warm) and warm[k] == p) else 1
                    children.append((lb, prio, p, x, parts))
            children.sort(key=lambda c: (c[0], c[1]))
            for idx, (lb, _, p, x, parts) in enumerate(children):
                if lb >= threshold():
                    break
                if stats["timeout"] or (deadline is not None and time.perf_counter() > deadline):
                    stats["timeout"] = True
                    stats["open_lb"] = min(stats["open_lb"], min(c[0] for c in children[idx:]))
                    return
                yc, yk, rA, rb, Hn, gn, cn = parts
                if k == H - 1:
                    best["cost"], best["u"], best["pieces"] = lb, x.copy(), prefix + [p]
                    continue
                Yc[k], Yk[k] = yc, yk
                mrow = rA.shape[0]
                reg_A[k] = 0.0
                reg_b[k] = np.inf
                reg_A[k, :mrow] = rA
                reg_b[k, :mrow] = rb
                Hacc[k + 1], gacc[k + 1], cacc[k + 1] = Hn, gn, cn
                recurse(k + 1, prefix + [p], lb)

        recurse(0, [], -np.inf)
        if best["u"] is None:
            status = "time limit, no feasible sequence found" if stats["timeout"] else "infeasible"
            return Solution(np.zeros((H, n_u)), np.inf, False, False, np.inf, status, stats["n"])
        u_plan = np.clip(best["u"].reshape(H, n_u), ulo, uhi)
        modes = np.array([pieces[p][0] for p in best["pieces"]])
        if stats["timeout"]:
            lb = stats["open_lb"]
            gap = max(0.0, (best["cost"] - lb) / max(abs(best["cost"]), 1e-12)) if np.isfinite(lb) else np.inf
            sol = Solution(u_plan, best["cost"], True, False, gap, "time limit (incumbent)", stats["n"], modes)
        else:
            sol = Solution(u_plan, best["cost"], True, True, 0.0, "optimal", stats["n"], modes)
        sol.pieces = np.array(best["pieces"])
        return sol


class _QPLevel:
    """One preallocated dense QP ``min 1/2 x'Hx + g'x, lba <= A x <= uba, lbx <= x <= ubx`` (CasADi conic)."""

    def __init__(self, n: int, m: int, plugin: str) -> None:
        self.n, self.m = n, m
        opts: dict[str, Any] = {"error_on_fail": False}
        if plugin == "qpoases":
            opts["printLevel"] = "none"
        self.fn = conic_solver("enum_qp", plugin, {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(m, n)}, opts)
        # CasADi stores dense matrices column-major: keep Fortran-ordered arrays
        self.H = np.zeros((n, n), order="F")
        self.A = np.zeros((m, n), order="F")
        self.g, self.lba, self.uba = np.zeros(n), np.zeros(m), np.zeros(m)
        self.lbx, self.ubx = np.zeros(n), np.zeros(n)
        self.x, self.cost, self.lam_a, self.lam_x = np.zeros(n), np.zeros(1), np.zeros(m), np.zeros(n)
        self._buf, self._eval = self.fn.buffer()
        ins = {"h": self.H, "g": self.g, "a": self.A, "lba": self.lba, "uba": self.uba,
               "lbx": self.lbx, "ubx": self.ubx}
        outs = {"x": self.x, "cost": self.cost, "lam_a": self.lam_a, "lam_x": self.lam_x}
        self._keep = []
        for i, name in enumerate(self.fn.name_in()):
            if name in ins:
                mv = memoryview(ins[name].reshape(-1, order="F") if ins[name].ndim == 2 else ins[name])
                self._keep.append(mv)
                self._buf.set_arg(i, mv)
        for i, name in enumerate(self.fn.name_out()):
            if name in outs:
                mv = memoryview(outs[name])
                self._keep.append(mv)
                self._buf.set_res(i, mv)

    def solve(self) -> tuple[np.ndarray | None, float]:
        self._eval()
        x = self.x
        if not self.feasible(x):  # also refuses a non-finite answer
            return None, np.inf
        return x.copy(), float(self.cost[0])

    def feasible(self, x: np.ndarray, tol: float = FEAS_TOL) -> bool:
        """Whether ``x`` meets the level's constraints within ``tol`` (relative to ``1 + max |x|``)."""
        if not np.all(np.isfinite(x)):
            return False
        ax = self.A @ x
        tol = tol * (1.0 + np.max(np.abs(x), initial=0.0))
        return bool(np.all(ax >= self.lba - tol) and np.all(ax <= self.uba + tol)
                    and np.all(x >= self.lbx - tol) and np.all(x <= self.ubx + tol))

    def verified(self, x: np.ndarray) -> bool:
        """KKT check of an answer: stationarity and complementarity (CasADi's multiplier signs)."""
        la, lx = self.lam_a, self.lam_x
        res = self.H @ x + self.g + self.A.T @ la + lx
        scale = 1.0 + np.max(np.abs(self.g), initial=0.0) + np.max(np.abs(self.H), initial=0.0) * (
            1.0 + np.max(np.abs(x), initial=0.0))
        if np.max(np.abs(res), initial=0.0) > 1e-6 * scale:
            return False
        ax = self.A @ x
        tol = 1e-6 * (1.0 + np.max(np.abs(x), initial=0.0))
        up = la > 1e-9
        dn = la < -1e-9
        if np.any(self.uba[up] - ax[up] > tol) or np.any(ax[dn] - self.lba[dn] > tol):
            return False
        up = lx > 1e-9
        dn = lx < -1e-9
        return not (np.any(self.ubx[up] - x[up] > tol) or np.any(x[dn] - self.lbx[dn] > tol))
