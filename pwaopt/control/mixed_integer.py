"""Exact predictive control of a hard PWARX model by mixed-integer programming (big-M MLD form).

The problem solved at time t (horizon H, weights q, lambda, rho >= 0)::

    min   sum_{k=1..H} q l(y(t+k) - r(t+k)) + sum_{k=0..H-1} [lambda l(u(t+k)) + rho l(u(t+k) - u(t+k-1))]
    s.t.  y(t+k+1) = theta_{sigma(t+k)}^T [x(t+k); 1],  sigma(t+k) = h(c(t+k))     (4.7), (4.8)
          u_lo <= u(t+k) <= u_hi,  |u(t+k) - u(t+k-1)| <= du,  y_lo <= y(t+k) <= y_hi

with ``l(e) = e^2`` (quadratic cost) or ``l(e) = |e|`` (1-norm cost).  For H = 1,
q = 1, rho = 0 and the quadratic cost this is Method IV, (4.11)-(4.12): the
minimum over modes s of (4.11) subject to the classifier picking s.

The classifier picks s where ``c`` lies in one of the polyhedral pieces of its
region, ``G c <= g`` (:meth:`pwaopt.classifiers.Classifier.regions`); as in
Method IV a ``margin`` is required on every row, ``G c <= g - margin``, which for
the affine kinds is exactly Method IV's ``score_s - score_j >= margin``.  For
kinds with piecewise-affine scores (e.g. ``"pairwise"``) the margin acts on the
pieces' rows rather than on the scores: the two feasible sets differ by a
band of the order of the margin and agree as it tends to 0 (``margin=0``
gives Method IV's answers exactly, up to ties on the boundaries).

The mixed-integer model (:class:`MixedIntegerBackend`, ``solver="milp"``/``"miqp"``):
one binary ``delta[k, p]`` per step and piece, ``sum_p delta[k, p] = 1``, and
the big-M form of the mixed logical dynamical (MLD) model of Bemporad and
Morari::

    |y(t+k+1) - theta_s^T phi(t+k)| <= M_ks (1 - sum_{p in s} delta[k, p])
    G_p c(t+k) - (g_p - margin)     <= M_kp (1 - delta[k, p])

Every M is the exact range of its row over the box that the stated bounds
give: the input bounds, the inputs reachable from u(t-1) under the rate
limit, the measured past, and the output intervals propagated by interval
arithmetic through the affine submodels (clipped to the stated output
bounds).  They are recomputed at every step from the measurements, so they
are valid and as small as interval arithmetic allows; pieces that cannot be
entered within the box are fixed to 0.  The 1-norm cost is a MILP (slack
variables), solved by HiGHS or CBC; the quadratic cost a convex MIQP, solved
by Bonmin's branch and bound (B-BB) with zero allowable gaps, whose
continuous part is then re-solved with the binaries fixed (HiGHS's QP
solver; IPOPT inside Bonmin relaxes bounds by about 1e-8).  Each solver
object is built once; each step passes new matrix values and bounds.

The other exact method, one QP per admissible mode sequence, is
:mod:`pwaopt.control.enumeration`.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import casadi as ca
import numpy as np

from pwaopt.control._horizon import (
    HardModel,
    Solution,
    StepData,
    interval_affine,
    polyhedral_pieces,
)
from pwaopt.solvers.plugins import conic_solver, nlp_solver, quiet_stdout, solver_stats

__all__ = ["MI_SOLVERS", "MixedIntegerBackend", "polyhedral_pieces"]

logger = logging.getLogger(__name__)

#: Mixed-integer solvers by problem class.
MI_SOLVERS: dict[str, tuple[str, ...]] = {"milp": ("highs", "cbc"), "miqp": ("bonmin",)}

class _Bounds:
    """Interval bounds of one step's horizon (big-M constants and pruned pieces)."""

    def __init__(self, hm: HardModel, pieces: list[tuple[int, np.ndarray, np.ndarray]], data: StepData,
                 ulo: np.ndarray, uhi: np.ndarray, y_bounds: tuple[float, float] | None, margin: float) -> None:
        H = ulo.shape[0]
        N, P = hm.n_modes, len(pieces)
        ci = hm.classifier_index
        self.ylo, self.yhi = np.empty(H), np.empty(H)
        self.plo, self.phi = np.empty((H, N)), np.empty((H, N))
        self.piece_ok = np.zeros((H, P), dtype=bool)
        self.row_max: list[list[np.ndarray]] = []
        for k in range(H):
            xl, xh = hm.regressor_box(k, data, self.ylo, self.yhi, ulo, uhi)
            cl, ch = xl[ci], xh[ci]
            mid, rad = 0.5 * (cl + ch), 0.5 * (ch - cl)
            rows_k = []
            for p, (_, G, g) in enumerate(pieces):
                centre = G @ mid
                spread = np.abs(G) @ rad
                rhs = g - margin
                rows_k.append(centre + spread - rhs)
                self.piece_ok[k, p] = bool(np.all(centre - spread <= rhs + 1e-12))
            self.row_max.append(rows_k)
            for s in range(N):
                self.plo[k, s], self.phi[k, s] = interval_affine(hm.theta[s, :-1], float(hm.theta[s, -1]) + data.d,
                                                                 xl, xh)
            modes_ok = np.zeros(N, dtype=bool)
            for p, (s, _, _) in enumerate(pieces):
                modes_ok[s] |= self.piece_ok[k, p]
            if not modes_ok.any():
                modes_ok[:] = True  # infeasible anyway; keep the intervals finite
            lo_k, hi_k = float(self.plo[k, modes_ok].min()), float(self.phi[k, modes_ok].max())
            if y_bounds is not None:
                lo_k, hi_k = max(lo_k, y_bounds[0]), min(hi_k, y_bounds[1])
            self.ylo[k], self.yhi[k] = lo_k, hi_k

    @property
    def infeasible(self) -> bool:
        return bool(np.any(~self.piece_ok.any(axis=1)) or np.any(self.ylo > self.yhi))


class MixedIntegerBackend:
    """Big-M mixed-integer model of the hard PWARX over the horizon (module docstring).

    Parameters
    ----------
    hm : HardModel
    horizon : int
    problem : {"milp", "miqp"}
        1-norm cost (MILP) or quadratic cost (MIQP).
    mi_solver : str
        ``"highs"`` or ``"cbc"`` for MILP, ``"bonmin"`` for MIQP.
    q, lam, rho : float
        Weights of the tracking error, the input and the input increment.
    rate : ndarray or None
        Rate limit per input.
    y_bounds : (float, float) or None
        Output bounds (hard constraints).
    margin : float
        Classifier margin on every region row.
    time_limit : float or None
        Seconds per solve.
    options : dict, optional
        Extra solver options (merged into the plugin's option dict).
    """

    def __init__(self, hm: HardModel, horizon: int, problem: str, mi_solver: str, *, q: float, lam: float,
                 rho: float, rate: np.ndarray | None, y_bounds: tuple[float, float] | None, margin: float,
                 time_limit: float | None, options: dict[str, Any] | None = None) -> None:
        self.hm, self.H, self.problem, self.mi_solver = hm, horizon, problem, mi_solver
        self.q, self.lam, self.rho, self.rate, self.y_bounds, self.margin = q, lam, rho, rate, y_bounds, margin
        self.pieces = polyhedral_pieces(hm.classifier, problem)
        H, n_u, P = horizon, hm.n_u, len(self.pieces)
        self.nU = H * n_u
        self.iy = self.nU
        self.idelta = self.nU + H
        nv = self.idelta + H * P
        if problem == "milp":
            self.iey = nv
            nv += H
            self.ieu = nv
            nv += H * n_u if lam > 0 else 0
            self.iedu = nv
            nv += H * n_u if rho > 0 else 0
        self.nv = nv
        self.time_limit = time_limit
        self._build_rows()
        self._build_solver(time_limit, options or {})

    # ---------------------------------------------------------------- structure
    def _x_entries(self, k: int) -> list[tuple[int | None, Any]]:
        """For each entry of x(t+k): (variable index, None) or (None, ('y', lag) / ('u', lag, i))."""
        hm = self.hm
        out: list[tuple[int | None, Any]] = []
        for i in range(hm.na):
            j = k - i
            out.append((self.iy + j - 1, None) if j >= 1 else (None, ("y", -j)))
        for i in range(hm.nb):
            j = k - i
            for c in range(hm.n_u):
                out.append((j * hm.n_u + c, None) if j >= 0 else (None, ("u", -j - 1, c)))
        return out

    def _build_rows(self) -> None:
        hm, H, n_u, P = self.hm, self.H, self.hm.n_u, len(self.pieces)
        rows: list[np.ndarray] = []
        kinds: list[tuple] = []  # what the row's bounds and big-M are made of

        def new_row() -> np.ndarray:
            r = np.zeros(self.nv)
            rows.append(r)
            return r

        ci = hm.classifier_index
        for k in range(H):
            r = new_row()
            r[self.idelta + k * P: self.idelta + (k + 1) * P] = 1.0
            kinds.append(("sum", k))
        for k in range(H):
            ent = self._x_entries(k)
            for s in range(hm.n_modes):
                members = [p for p, (sp, _, _) in enumerate(self.pieces) if sp == s]
                if not members:
                    continue
                for sign in (1.0, -1.0):
                    r = new_row()
                    r[self.iy + k] = sign
                    for i, (v, _) in enumerate(ent):
                        if v is not None:
                            r[v] -= sign * hm.theta[s, i]
                    kinds.append(("dyn", k, s, sign, members))
            cent = [ent[i] for i in ci]
            for p, (_, G, g) in enumerate(self.pieces):
                for i in range(G.shape[0]):
                    r = new_row()
                    for j, (v, _) in enumerate(cent):
                        if v is not None:
                            r[v] += G[i, j]
                    kinds.append(("reg", k, p, i, cent))
        for k in range(H):
            for c in range(n_u):
                r = new_row()
                r[k * n_u + c] = 1.0
                if k > 0:
                    r[(k - 1) * n_u + c] = -1.0
                kinds.append(("rate", k, c))
        if self.problem == "milp":
            for k in range(H):
                for sign in (1.0, -1.0):  # ey >= sign (y - r)
                    r = new_row()
                    r[self.iey + k] = 1.0
                    r[self.iy + k] = -sign
                    kinds.append(("ey", k, sign))
            if self.lam > 0:
                for k in range(H):
                    for c in range(n_u):
                        for sign in (1.0, -1.0):
                            r = new_row()
                            r[self.ieu + k * n_u + c] = 1.0
                            r[k * n_u + c] = -sign
                            kinds.append(("free",))
            if self.rho > 0:
                for k in range(H):
                    for c in range(n_u):
                        for sign in (1.0, -1.0):
                            r = new_row()
                            r[self.iedu + k * n_u + c] = 1.0
                            r[k * n_u + c] = -sign
                            if k > 0:
                                r[(k - 1) * n_u + c] = sign
                            kinds.append(("edu", k, c, sign))
        A = np.array(rows)
        # big-M columns are structural non-zeros even where M happens to be 0
        mask = A != 0
        for ridx, kd in enumerate(kinds):
            if kd[0] == "dyn":
                for p in kd[4]:
                    mask[ridx, self.idelta + kd[1] * P + p] = True
            elif kd[0] == "reg":
                mask[ridx, self.idelta + kd[1] * P + kd[2]] = True
        self.A0, self.kinds = A, kinds
        cols, rws = np.nonzero(mask.T)  # column-major order of the non-zeros
        self.nz_rows, self.nz_cols = rws, cols
        self.sp_a = ca.Sparsity.triplet(A.shape[0], self.nv, rws.tolist(), cols.tolist())
        Hq = np.zeros((self.nv, self.nv))
        if self.problem == "miqp":
            for k in range(H):
                Hq[self.iy + k, self.iy + k] = 2.0 * self.q
            D = np.eye(self.nU) - np.eye(self.nU, k=-n_u)
            Hq[: self.nU, : self.nU] = 2.0 * self.lam * np.eye(self.nU) + 2.0 * self.rho * D.T @ D
        self.Hq = Hq
        hmask = (Hq != 0) | (Hq != 0).T
        hc, hr = np.nonzero(hmask.T)  # column-major order
        self.sp_h = ca.Sparsity.triplet(self.nv, self.nv, hr.tolist(), hc.tolist())
        self.h_rows, self.h_cols = hr, hc
        self.discrete = [False] * self.idelta + [True] * (H * P) + [False] * (self.nv - self.idelta - H * P)

    def _build_solver(self, time_limit: float | None, options: dict[str, Any]) -> None:
        if self.mi_solver == "highs":
            hopts = {"output_flag": False, "mip_rel_gap": 1e-9, "mip_abs_gap": 1e-9}
            if time_limit is not None:
                hopts["time_limit"] = float(time_limit)
            hopts.update(options.pop("highs", {}))
            self._solver = conic_solver("mpc_milp", "highs", {"h": self.sp_h, "a": self.sp_a},
                                        {"discrete": self.discrete, "highs": hopts, "error_on_fail": False, **options})
        elif self.mi_solver == "cbc":
            copts = {"loglevel": 0, "logLevel": 0}
            if time_limit is not None:
                copts["MaximumSeconds"] = float(time_limit)  # CBC's name ("maxSeconds" was ignored, 2026-12-22)
            copts.update(options.pop("cbc", {}))
            self._solver = conic_solver("mpc_milp", "cbc", {"h": self.sp_h, "a": self.sp_a},
                                        {"discrete": self.discrete, "cbc": copts, "error_on_fail": False, **options})
        elif self.mi_solver == "bonmin":
            v = ca.SX.sym("v", self.nv)
            pa = ca.SX.sym("pa", self.sp_a.nnz())
            ph = ca.SX.sym("ph", self.nv)
            pd = ca.SX.sym("pd", self.nv)  # correction of the Hessian's diagonal (no u(t-1) known)
            Am = ca.SX(self.sp_a, pa)
            f = 0.5 * ca.bilin(ca.DM(self.Hq), v, v) + 0.5 * ca.dot(pd * v, v) + ca.dot(ph, v)
            opts = {
                "discrete": self.discrete, "print_time": False, "error_on_fail": False,
                "bonmin.print_level": 0, "bonmin.bb_log_level": 0, "bonmin.nlp_log_level": 0,
                "bonmin.nlp_log_at_root": 0, "bonmin.fp_log_level": 0, "bonmin.lp_log_level": 0, "bonmin.milp_log_level": 0,
                "bonmin.oa_log_level": 0, "bonmin.sb": "yes",
                "bonmin.algorithm": "B-BB", "bonmin.allowable_gap": 0.0, "bonmin.allowable_fraction_gap": 0.0,
            }
            if time_limit is not None:
                opts["bonmin.time_limit"] = float(time_limit)
            opts.update(options)
            self._solver = nlp_solver("mpc_miqp", "bonmin",
                                      {"x": v, "p": ca.vertcat(pa, ph, pd), "f": f, "g": ca.mtimes(Am, v)}, opts)
            # polish: the convex QP with Bonmin's binaries fixed, by HiGHS's active-set QP solver
            self._polish = conic_solver("mpc_miqp_polish", "highs", {"h": self.sp_h, "a": self.sp_a},
                                        {"highs": {"output_flag": False}, "error_on_fail": False})
        else:  # pragma: no cover - checked by the caller
            raise ValueError(f"unknown mixed-integer solver {self.mi_solver!r}")

    # ---------------------------------------------------------------- per step
    def _measured(self, data: StepData, spec: Any) -> float:
        if spec[0] == "y":
            return float(data.y_lags[spec[1]])
        return float(data.u_lags[spec[1], spec[2]])

    def solve(self, data: StepData, ulo: np.ndarray, uhi: np.ndarray, warm: np.ndarray | None) -> Solution:
        hm, H, n_u, P = self.hm, self.H, self.hm.n_u, len(self.pieces)
        b = _Bounds(hm, self.pieces, data, ulo, uhi, self.y_bounds, self.margin)
        if b.infeasible:
            return Solution(np.zeros((H, n_u)), np.inf, False, False, np.inf, "infeasible (bounds)")
        A = self.A0.copy()
        m = A.shape[0]
        lba = np.full(m, -np.inf)
        uba = np.full(m, np.inf)
        ref = data.ref
        for ridx, kd in enumerate(self.kinds):
            tag = kd[0]
            if tag == "sum":
                lba[ridx] = uba[ridx] = 1.0
            elif tag == "dyn":
                _, k, s, sign, members = kd
                const = float(hm.theta[s, -1]) + data.d + sum(
                    hm.theta[s, i] * self._measured(data, spec)
                    for i, (v, spec) in enumerate(self._x_entries(k)) if v is None)
                M = (b.yhi[k] - b.plo[k, s]) if sign > 0 else (b.phi[k, s] - b.ylo[k])
                for p in members:
                    A[ridx, self.idelta + k * P + p] = M
                uba[ridx] = sign * const + M
            elif tag == "reg":
                _, k, p, i, cent = kd
                G, g = self.pieces[p][1], self.pieces[p][2]
                meas = sum(G[i, j] * self._measured(data, spec) for j, (v, spec) in enumerate(cent) if v is None)
                M = float(b.row_max[k][p][i])
                A[ridx, self.idelta + k * P + p] = M
                uba[ridx] = g[i] - self.margin - meas + M
            elif tag == "rate":
                _, k, c = kd
                if self.rate is not None:
                    if k > 0:
                        lba[ridx], uba[ridx] = -self.rate[c], self.rate[c]
                    elif data.u_prev is not None:
                        lba[ridx], uba[ridx] = data.u_prev[c] - self.rate[c], data.u_prev[c] + self.rate[c]
            elif tag == "ey":
                _, k, sign = kd
                lba[ridx] = -sign * ref[k]
            elif tag == "free":
                lba[ridx] = 0.0
            elif tag == "edu":
                _, k, c, sign = kd
                if k > 0:
                    lba[ridx] = 0.0
                elif data.u_prev is not None:
                    lba[ridx] = -sign * data.u_prev[c]
                else:  # increment of u(t) unknown: no cost
                    lba[ridx] = -np.inf
        lbx = np.full(self.nv, -np.inf)
        ubx = np.full(self.nv, np.inf)
        lbx[: self.nU], ubx[: self.nU] = ulo.reshape(-1), uhi.reshape(-1)
        lbx[self.iy: self.iy + H], ubx[self.iy: self.iy + H] = b.ylo, b.yhi
        lbx[self.idelta: self.idelta + H * P] = 0.0
        ubx[self.idelta: self.idelta + H * P] = b.piece_ok.reshape(-1).astype(float)
        g = np.zeros(self.nv)
        const = 0.0
        if self.problem == "milp":
            lbx[self.iey:] = 0.0
            g[self.iey: self.iey + H] = self.q
            if self.lam > 0:
                g[self.ieu: self.ieu + self.nU] = self.lam
            if self.rho > 0:
                g[self.iedu: self.iedu + self.nU] = self.rho
        else:
            g[self.iy: self.iy + H] = -2.0 * self.q * ref
            const = self.q * float(ref @ ref)
            if data.u_prev is not None and self.rho > 0:
                g[:n_u] += -2.0 * self.rho * data.u_prev
                const += self.rho * float(data.u_prev @ data.u_prev)
        Hq = self.Hq
        if self.problem == "miqp" and data.u_prev is None and self.rho > 0:
            Hq = Hq.copy()
            for c in range(n_u):
                Hq[c, c] -= 2.0 * self.rho  # no increment term for u(t)
        a_nz = A[self.nz_rows, self.nz_cols]
        x0 = np.zeros(self.nv)
        if warm is not None:
            x0[: self.nU] = np.clip(warm.reshape(-1), lbx[: self.nU], ubx[: self.nU])
        if self.mi_solver == "bonmin":
            pdiag = np.diag(Hq) - np.diag(self.Hq)
            start = time.perf_counter()
            try:
                with quiet_stdout():  # Bonmin's NLP log ignores its log-level options
                    sol = self._solver(x0=x0, p=np.concatenate((a_nz, g, pdiag)), lbx=lbx, ubx=ubx, lbg=lba,
                                       ubg=uba)
            except RuntimeError as exc:  # Bonmin raises on some internal failures
                logger.debug("Bonmin failed: %s", exc)
                return Solution(np.zeros((H, n_u)), np.inf, False, False, np.inf, "Bonmin error")
            elapsed = time.perf_counter() - start
            stats = solver_stats(self._solver)
            x = np.asarray(sol["x"], dtype=float).reshape(-1)
            obj = float(sol["f"])
            success = bool(stats.get("success", False))
            status = str(stats.get("return_status", ""))
            gap = 0.0 if success else np.inf
            if success and self.time_limit is not None and elapsed >= 0.9 * self.time_limit:
                # near its time limit Bonmin's SUCCESS is not a proof: keep the point, not the claim
                gap = np.inf
                status += " (at the time limit: optimality not proven)"
            n_solves = int(stats.get("iter_count", 0) or 0)
            if success:
                d = np.round(x[self.idelta: self.idelta + H * P])
                lbp, ubp = lbx.copy(), ubx.copy()
                lbp[self.idelta: self.idelta + H * P] = ubp[self.idelta: self.idelta + H * P] = d
                pol = self._polish(h=ca.DM(self.sp_h, Hq[self.h_rows, self.h_cols]), g=g, a=ca.DM(self.sp_a, a_nz), lba=lba, uba=uba, lbx=lbp,
                                   ubx=ubp, x0=x)
                if solver_stats(self._polish).get("success", False):
                    # exact for these binaries (IPOPT inside Bonmin relaxes bounds by ~1e-8)
                    x, obj = np.asarray(pol["x"], dtype=float).reshape(-1), float(pol["cost"])
        else:
            h_nz = Hq[self.h_rows, self.h_cols]
            sol = self._solver(h=ca.DM(self.sp_h, h_nz), g=g, a=ca.DM(self.sp_a, a_nz), lba=lba, uba=uba, lbx=lbx, ubx=ubx, x0=x0)
            stats = solver_stats(self._solver)
            x = np.asarray(sol["x"], dtype=float).reshape(-1)
            obj = float(sol["cost"])
            status = str(stats.get("return_status", ""))
            success = bool(stats.get("success", False))
            gap = float(stats.get("mip_gap", 0.0 if success else np.inf))
            if (not success and self.mi_solver == "highs" and status == "Time limit reached"
                    and np.isfinite(gap) and np.all(np.isfinite(x))):
                success = True  # the incumbent, with HiGHS's (relative) gap, as the time limit promises
            if self.mi_solver == "cbc":
                success = success and "infeasible" not in str(stats.get("secondary_return_status", "")).lower()
                gap = 0.0 if success else np.inf
            n_solves = int(stats.get("node_count", stats.get("simplex_iteration_count", 0)) or 0)
        if not np.all(np.isfinite(x)):
            success = False
        u_plan = np.clip(x[: self.nU].reshape(H, n_u), ulo, uhi)
        delta = x[self.idelta: self.idelta + H * P].reshape(H, P)
        modes = np.array([self.pieces[int(np.argmax(delta[k]))][0] for k in range(H)])
        if success:
            viol = np.max(np.concatenate((np.maximum(0.0, lba - A @ x), np.maximum(0.0, A @ x - uba))), initial=0.0)
            scale = 1.0 + np.max(np.abs(A), initial=0.0) * (1.0 + np.max(np.abs(x)))
            if viol > 1e-6 * scale:
                success = False
                status = f"{status} (constraint violation {viol:.2g})"
        return Solution(u_plan, obj + const, success, success and gap <= 1e-6, gap if success else np.inf,
                        status, n_solves, modes)
