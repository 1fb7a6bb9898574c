"""Multiple-shooting NLPs for predictive control: the smooth PWARX model and the oracle NMPC on the plant.

:class:`ShootingNLP` is the structured NLP solved by IPOPT, FATROP or CasADi's
``sqpmethod`` (with the active-set QP solver qrqp).  Stage variables
``Z_k = [s_k; v_k]`` (model state s_k and the previous input v_k = u(t+k-1))
and ``U_k = u(t+k)`` are ordered ``[Z_0, U_0, Z_1, U_1, ..., Z_H]`` and the
constraints stage by stage (gap-closing ``Z_{k+1} = [F(s_k, U_k, p_k); U_k]``
first, then ``Z_0 = [s(t); u(t-1)]``, then the path constraints), the order
FATROP's ``structure_detection="auto"`` needs::

    min  sum_{k=0}^{H-1} q (Y(s_{k+1}) - r(t+k+1))^2 + lambda |U_k|^2 + rho_k |U_k - v_k|^2
    s.t. gap-closing and initial conditions              (multiple shooting)
         |U_k - v_k| <= rate_limit,  u_lo <= U_k <= u_hi,  y_lo <= Y(s_k) <= y_hi
         g_lo(p_k) <= G(s_k, U_k, p_k) <= g_hi(p_k)      (classifier constraints, hard gating)

The solver object is built once per controller with the measurements, the
reference, the stage parameters p_k and the bounds as inputs; each step
passes them with the previous solution shifted by one step as the initial
guess (its states re-simulated so that the guess closes the gaps) and
checks ``stats()["success"]``.  sqpmethod convexifies an indefinite Hessian by
clipping its negative eigenvalues (``convexify_strategy="eigen-clip"``: on the
studies' models it failed least; reflection and regularisation each failed on
one of them).

The model of :class:`PWARXShooting` is the PWARX model of (4.1) in the
input-output state ``s(t) = [y(t), ..., y(t-na+1), u(t-1), ..., u(t-nb+1)]``:

* ``gating="smooth"``: ``y(t+1) = sum_m w_m phi^T theta_m`` with
  ``w = softmax(s(c)/tau)`` (:class:`pwaopt.pwarx.SmoothPWARX`);
* ``gating="hard"``: the affine submodel of a fixed mode sequence (the one
  the classifier assigns along the warm start), with Method IV's classifier
  constraint (4.12) ``score_sigma(c) - score_j(c) >= margin`` at every stage
  (any classifier with CasADi scores, e.g. an MLP).  Local in the sequence.

:class:`OracleNMPC` solves the same problem on the true plant (a CasADi
graph of :mod:`pwaopt.models`) with full knowledge of its state: the upper
bound on what a model-based controller can reach with the same cost,
constraints and horizon.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import casadi as ca
import numpy as np

from pwaopt._validation import check_choice, check_int, check_real
from pwaopt.control._horizon import (
    HardModel,
    Solution,
    StepData,
    check_horizon,
    check_preview,
    check_y_bounds,
    horizon_reference,
)
from pwaopt.control.checks import as_box, check_histories, check_rate, sized_vector
from pwaopt.exceptions import DataError
from pwaopt.limits import MAX_HORIZON
from pwaopt.solvers.plugins import check_plugin, nlp_solver, solver_stats

__all__ = ["NLP_SOLVERS", "OracleNMPC", "PWARXShooting", "ShootingNLP"]

logger = logging.getLogger(__name__)

#: NLP solver name -> CasADi nlpsol plugin.
NLP_SOLVERS: dict[str, str] = {"ipopt": "ipopt", "fatrop": "fatrop", "sqp": "sqpmethod"}
#: Default iteration limits.
DEFAULT_MAX_ITER: dict[str, int] = {"ipopt": 200, "fatrop": 200, "sqp": 50}


def _solver_options(solver: str, equality: list[bool], time_limit: float | None, max_iter: int | None,
                    extra: dict[str, Any]) -> dict[str, Any]:
    it = max_iter or DEFAULT_MAX_ITER[solver]
    if solver == "ipopt":
        opts: dict[str, Any] = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                                "ipopt.max_iter": it, "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-6}
        if time_limit is not None:
            opts["ipopt.max_wall_time"] = float(time_limit)
    elif solver == "fatrop":
        opts = {"print_time": False, "structure_detection": "auto", "equality": equality, "expand": True,
                "fatrop.print_level": 0, "fatrop.max_iter": it, "fatrop.tol": 1e-8}
    else:
        opts = {"print_time": False, "print_header": False, "print_iteration": False, "print_status": False,
                "qpsol": "qrqp", "max_iter": it, "tol_pr": 1e-8, "tol_du": 1e-8,
                "convexify_strategy": "eigen-clip",
                "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False}}
    opts["error_on_fail"] = False
    opts.update(extra)
    return opts


class ShootingNLP:
    """The multiple-shooting NLP of the module docstring, built once.

    Parameters
    ----------
    F : casadi.Function
        ``F(s, u, p_k) -> s_next`` (SX).
    Y : casadi.Function
        ``Y(s) -> y`` (scalar).
    n_pk : int
        Length of the stage parameter p_k (0 for none).
    path : casadi.Function, optional
        ``G(s, u, p_k) -> g`` (path constraints of each stage k < H).
    horizon, solver, q, lam, rho, u_bounds, rate, y_bounds, time_limit, max_iter, options
        As :class:`pwaopt.control.PredictiveControl`.
    """

    def __init__(self, F: ca.Function, Y: ca.Function, n_pk: int, horizon: int, solver: str, *, q: float,
                 lam: float, rho: float, u_bounds: tuple[np.ndarray, np.ndarray], rate: np.ndarray | None,
                 y_bounds: tuple[float, float] | None, path: ca.Function | None = None,
                 time_limit: float | None = None, max_iter: int | None = None,
                 options: dict[str, Any] | None = None) -> None:
        plugin = NLP_SOLVERS[solver]
        check_plugin("nlpsol", plugin)
        self.solver, self.H = solver, horizon
        n_s, n_u = int(F.size1_in(0)), int(F.size1_in(1))
        self.n_s, self.n_u, self.n_pk = n_s, n_u, n_pk
        self.n_path = 0 if path is None else int(path.size1_out(0))
        self.rate, self.y_bounds, self.u_bounds = rate, y_bounds, u_bounds
        n_z = n_s + n_u
        H = horizon
        Z = [ca.SX.sym(f"Z{k}", n_z) for k in range(H + 1)]
        U = [ca.SX.sym(f"U{k}", n_u) for k in range(H)]
        s0 = ca.SX.sym("s0", n_s)
        v0 = ca.SX.sym("v0", n_u)
        w_rho0 = ca.SX.sym("w_rho0")
        ref = ca.SX.sym("ref", H)
        P = ca.SX.sym("P", max(n_pk, 1), H)
        w, g, eq, f = [], [], [], 0
        self._layout: list[tuple[str, int]] = []  # (kind, k) of each g block, for the bounds
        for k in range(H):
            w += [Z[k], U[k]]
            sk, vk = Z[k][:n_s], Z[k][n_s:]
            pk = P[:n_pk, k] if n_pk else ca.SX(0, 1)
            g.append(Z[k + 1] - ca.vertcat(F(sk, U[k], pk), U[k]))
            eq += [True] * n_z
            self._layout.append(("gap", k))
            if k == 0:
                g.append(Z[0] - ca.vertcat(s0, v0))
                eq += [True] * n_z
                self._layout.append(("init", 0))
            if rate is not None:
                g.append(U[k] - vk)
                eq += [False] * n_u
                self._layout.append(("rate", k))
            if path is not None:
                g.append(path(sk, U[k], pk))
                eq += [False] * self.n_path
                self._layout.append(("path", k))
            if y_bounds is not None and k >= 1:
                g.append(Y(sk))
                eq += [False]
                self._layout.append(("y", k))
            e = Y(Z[k + 1][:n_s]) - ref[k]
            rho_k = rho * (w_rho0 if k == 0 else 1.0)
            f += q * e * e + lam * ca.sumsqr(U[k]) + rho_k * ca.sumsqr(U[k] - vk)
        w.append(Z[H])
        if y_bounds is not None:
            g.append(Y(Z[H][:n_s]))
            eq += [False]
            self._layout.append(("y", H))
        self.n_w = int(sum(v.numel() for v in w))
        self.n_z = n_z
        p = ca.vertcat(s0, v0, w_rho0, ref, ca.vec(P))
        nlp = {"x": ca.vertcat(*w), "p": p, "f": f, "g": ca.vertcat(*g)}
        opts = _solver_options(solver, eq, time_limit, max_iter, dict(options or {}))
        self._nlp = nlp_solver(f"mpc_{solver}", plugin, nlp, opts)

        self.time_limit = time_limit
        # bounds of the decision vector: inputs bounded, states free
        lbw, ubw = [], []
        for _ in range(H):
            lbw += [np.full(n_z, -np.inf), u_bounds[0]]
            ubw += [np.full(n_z, np.inf), u_bounds[1]]
        lbw.append(np.full(n_z, -np.inf))
        ubw.append(np.full(n_z, np.inf))
        self._lbw, self._ubw = np.concatenate(lbw), np.concatenate(ubw)
        # the simulator of the warm start
        s = ca.SX.sym("s", n_s)
        u = ca.SX.sym("u", n_u)
        pk = ca.SX.sym("pk", max(n_pk, 1))
        step = ca.Function("sim_step", [s, ca.vertcat(u, pk)], [F(s, u, pk[:n_pk] if n_pk else ca.SX(0, 1))])
        self._sim = step.mapaccum("sim", H)

    def simulate(self, s0: np.ndarray, u_plan: np.ndarray, pk: np.ndarray) -> np.ndarray:
        """States s_1..s_H of a plan: (H, n_s)."""
        cols = np.vstack((u_plan.T, pk.reshape(self.H, -1).T if self.n_pk else np.zeros((1, self.H))))
        return np.asarray(self._sim(s0, cols), dtype=float).T.reshape(self.H, self.n_s)

    def solve(self, s0: np.ndarray, u_prev: np.ndarray | None, ref: np.ndarray, warm_u: np.ndarray,
              pk: np.ndarray | None = None, path_lb: np.ndarray | None = None,
              path_ub: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float, bool, str, int]:
        """Solve from ``s(t) = s0``; returns ``(u_plan, states, objective, success, status, iterations)``."""
        H, n_s, n_u, n_z = self.H, self.n_s, self.n_u, self.n_z
        pk = np.zeros((H, max(self.n_pk, 1))) if pk is None else np.asarray(pk, dtype=float).reshape(H, -1)
        v0 = np.zeros(n_u) if u_prev is None else u_prev
        S = self.simulate(s0, warm_u, pk)
        w0 = []
        for k in range(H):
            w0 += [s0 if k == 0 else S[k - 1], v0 if k == 0 else warm_u[k - 1], warm_u[k]]
        w0 += [S[H - 1], warm_u[H - 1]]
        w0 = np.concatenate(w0)
        w0 = np.where(np.isfinite(w0), w0, 0.0)
        lbg, ubg = [], []
        for kind, k in self._layout:
            if kind in ("gap", "init"):
                lbg.append(np.zeros(n_z))
                ubg.append(np.zeros(n_z))
            elif kind == "rate":
                if k == 0 and u_prev is None:
                    lbg.append(np.full(n_u, -np.inf))
                    ubg.append(np.full(n_u, np.inf))
                else:
                    lbg.append(-self.rate)
                    ubg.append(self.rate)
            elif kind == "path":
                lbg.append(path_lb[k])
                ubg.append(path_ub[k])
            else:
                lbg.append(np.array([self.y_bounds[0]]))
                ubg.append(np.array([self.y_bounds[1]]))
        p = np.concatenate((s0, v0, [0.0 if u_prev is None else 1.0], ref, pk.reshape(-1)))  # stage-major, as ca.vec(P)
        args = {"x0": w0, "p": p, "lbx": self._lbw, "ubx": self._ubw, "lbg": np.concatenate(lbg),
                "ubg": np.concatenate(ubg)}
        sol = self._nlp(**args)
        stats = solver_stats(self._nlp)
        iters = int(stats.get("iter_count", -1) or -1)
        x = np.asarray(sol["x"], dtype=float).reshape(-1)
        stride = n_z + n_u
        u_plan = np.array([x[k * stride + n_z: k * stride + n_z + n_u] for k in range(H)])
        states = np.array([x[(k + 1) * stride: (k + 1) * stride + n_s] for k in range(H)])
        success = bool(stats.get("success", False)) and bool(np.all(np.isfinite(x)))
        return u_plan, states, float(sol["f"]), success, str(stats.get("return_status", "")), iters


def _arx_state(y_lags: np.ndarray, u_lags: np.ndarray, na_s: int, nb: int, n_u: int) -> np.ndarray:
    ys = np.zeros(na_s)
    ys[: y_lags.size] = y_lags
    return np.concatenate((ys, u_lags[: nb - 1].reshape(-1)))


class PWARXShooting:
    """The NLP backend of :class:`pwaopt.control.PredictiveControl` (module docstring)."""

    def __init__(self, hm: HardModel, smooth: Any, horizon: int, solver: str, *, gating: str, q: float, lam: float,
                 rho: float, u_bounds: tuple[np.ndarray, np.ndarray], rate: np.ndarray | None,
                 y_bounds: tuple[float, float] | None, margin: float, time_limit: float | None,
                 max_iter: int | None, options: dict[str, Any]) -> None:
        self.hm, self.smooth, self.gating, self.H, self.margin = hm, smooth, gating, horizon, margin
        na, nb, n_u, N = hm.na, hm.nb, hm.n_u, hm.n_modes
        self.na_s = max(na, 1)
        n_s = self.na_s + (nb - 1) * n_u
        s = ca.SX.sym("s", n_s)
        u = ca.SX.sym("u", n_u)
        ys = [s[i] for i in range(self.na_s)]
        us = [s[i] for i in range(self.na_s, n_s)]  # (CasADi slices past the end are not empty)
        x = ca.vertcat(*ys[:na], u, *us)
        path = None
        if gating == "smooth":
            pk = ca.SX.sym("pk", 1)  # the disturbance d
            y_next = smooth.to_casadi()(x)[0] + pk[0]
            self._n_pk = 1
        else:
            pk = ca.SX.sym("pk", N + 1)  # one-hot mode of the stage, then d
            preds = ca.mtimes(ca.DM(hm.theta[:, :-1]), x) + ca.DM(hm.theta[:, -1])
            y_next = ca.dot(pk[:N], preds) + pk[N]
            c = ca.vertcat(*[x[int(i)] for i in hm.classifier_index])
            sc = hm.classifier.to_casadi(c)
            g = ca.dot(pk[:N], sc) - sc  # score_sigma - score_j for every j
            path = ca.Function("classifier", [s, u, pk], [g])
            self._n_pk = N + 1
        parts = [y_next] + ys[: self.na_s - 1]
        if nb > 1:
            parts += [u] + us[: (nb - 2) * n_u]
        s_next = ca.vertcat(*parts)
        F = ca.Function("F", [s, u, pk], [s_next])
        Y = ca.Function("Y", [s], [s[0]])
        self.nlp = ShootingNLP(F, Y, self._n_pk, horizon, solver, q=q, lam=lam, rho=rho, u_bounds=u_bounds,
                               rate=rate, y_bounds=y_bounds, path=path, time_limit=time_limit,
                               max_iter=max_iter, options=options)
        if gating == "smooth":
            xx = ca.SX.sym("x", hm.n_x)
            _, wgt = smooth.to_casadi()(xx)
            self._weights = ca.Function("w", [xx], [wgt])

    def predict(self, data: StepData, plan: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Smooth model's predictions and largest-weight modes along a plan."""
        s0 = _arx_state(data.y_lags, data.u_lags, self.na_s, self.hm.nb, self.hm.n_u)
        S = self.nlp.simulate(s0, plan, np.full((self.H, 1), data.d))
        y = S[:, 0].copy()
        modes = np.empty(self.H, dtype=int)
        for k in range(self.H):
            x = self.hm.regressor_at(k, data.y_lags, data.u_lags, y, plan)
            modes[k] = int(np.argmax(np.asarray(self._weights(x)).reshape(-1)))
        return y, modes

    def solve(self, data: StepData, ulo: np.ndarray, uhi: np.ndarray, warm: np.ndarray | None) -> Solution:
        hm, H = self.hm, self.H
        s0 = _arx_state(data.y_lags, data.u_lags, self.na_s, hm.nb, hm.n_u)
        if warm is None:
            hold = data.u_prev if data.u_prev is not None else np.zeros(hm.n_u)
            warm = np.tile(hold, (H, 1))
        warm = np.clip(warm, ulo, uhi)
        pk = np.full((H, 1), data.d)
        lb = ub = None
        modes = None
        if self.gating == "hard":
            _, modes = hm.simulate(data, warm)
            onehot = np.zeros((H, hm.n_modes))
            onehot[np.arange(H), modes] = 1.0
            pk = np.column_stack((onehot, np.full(H, data.d)))
            lb = np.where(onehot > 0, -np.inf, self.margin)
            ub = np.full_like(lb, np.inf)
        u_plan, _, f, ok, status, it = self.nlp.solve(s0, data.u_prev, data.ref, warm, pk, lb, ub)
        return Solution(u_plan, f, ok, False, np.inf, status, it, modes)


class OracleNMPC:
    """Nonlinear MPC on the true plant, with full state knowledge: the upper bound of model-based control.

    Stepped like :class:`pwaopt.control.PredictiveControl` (same cost, bounds,
    preview and :class:`~pwaopt.control.predictive.PredictiveStep` record), on
    the plant's own CasADi graph ``f(x, u, mode)``, ``h(x)``.

    The state x(t) is known exactly: for a plant in input-output form
    (``pwaopt.models`` ARX plants, state ``[y(t..), u(t-1..)]``) it is read
    from the histories; otherwise it is replayed from ``x0`` (default the
    plant's initial state, as :func:`~pwaopt.control.closed_loop` starts it)
    with the inputs the controller applied, which is exact for a noise-free
    run started after :meth:`reset`.

    Parameters
    ----------
    plant : pwaopt.models.CasadiPlant
        Not randomly switched (its mode must follow from the state).
    horizon : int, default 5
    solver : {"ipopt", "fatrop", "sqp"}, default "ipopt"
    q, lam, rho, u_bounds, rate_limit, y_bounds, preview, time_limit, max_iter, solver_options
        As :class:`pwaopt.control.PredictiveControl`.
    output : casadi.Function, optional
        ``y = output(x)`` to track instead of ``plant.h`` (e.g. a smooth
        surrogate of a quantised measurement, whose gradient is zero).
        Default: the plant's ``smooth_output`` where it has one (the
        ``dc-motor``'s encoder), else ``plant.h``.
    x0 : array_like, optional
        Initial state of the replay.
    u_init : float or array_like, default 0.0
        Input before t = 0 (as :func:`~pwaopt.control.closed_loop`).
    fallback : {"shifted", "hold"}, default "shifted"
    n_starts : int, default 3
        Starts per step, the best successful solve is kept: the shifted
        previous plan (from the second step), the hold of u(t-1), then
        u(t-1) held plus and minus a quarter of the input range.
    max_horizon : int, default :data:`pwaopt.limits.MAX_HORIZON`
        Largest ``horizon`` accepted (a SizeLimitError names it).
    """

    def __init__(self, plant: Any, horizon: int = 5, solver: str = "ipopt", *, q: float = 1.0, lam: float = 0.0,
                 rho: float = 0.0, u_bounds: Any = None, rate_limit: Any = None, y_bounds: Any = None,
                 preview: Any = None, time_limit: float | None = None, max_iter: int | None = None,
                 solver_options: dict[str, Any] | None = None, output: ca.Function | None = None,
                 x0: Any = None, u_init: Any = 0.0, fallback: str = "shifted", n_starts: int = 3,
                 max_horizon: int = MAX_HORIZON) -> None:

        for attr in ("f", "h", "n_u", "n_x", "initial_state"):
            if not hasattr(plant, attr):
                raise TypeError(f"plant must be a pwaopt.models CasADi plant (no {attr!r}), got {type(plant).__name__}")
        if getattr(plant, "switching", "none") == "random":
            raise ValueError(f"plant {plant.name!r} is randomly switched: its mode is not known to an oracle")
        self.plant = plant
        self.solver = check_choice(solver, "solver", tuple(NLP_SOLVERS))
        self.horizon = H = check_horizon(horizon, max_horizon)
        self.fallback = check_choice(fallback, "fallback", ("shifted", "hold"))
        self.n_starts = check_int(n_starts, "n_starts", minimum=1)
        self.q = check_real(q, "q", minimum=0.0)
        self.lam = check_real(lam, "lam", minimum=0.0)
        self.rho = check_real(rho, "rho", minimum=0.0)
        n_u, n_x = int(plant.n_u), int(plant.n_x)
        self.n_u = n_u
        if u_bounds is None:
            self._u_lo, self._u_hi = np.full(n_u, -np.inf), np.full(n_u, np.inf)
        else:
            self._u_lo, self._u_hi = as_box(u_bounds, n_u, "u_bounds")
        self._rate = check_rate(rate_limit, n_u)
        self.y_bounds = check_y_bounds(y_bounds)
        self._preview = None if preview is None else check_preview(preview)
        self._arx = hasattr(plant, "state_na") and getattr(plant, "state_nb", None) is not None
        self._x0 = plant.initial_state() if x0 is None else sized_vector(x0, "x0", n_x, "state")
        self._u_init = sized_vector(u_init, "u_init", n_u, "input", scalar_ok=True)
        x = ca.SX.sym("x", n_x)
        u = ca.SX.sym("u", n_u)
        pk = ca.SX(0, 1)
        F = ca.Function("F", [x, u, pk], [plant.f(x, u, 0)])
        smooth = getattr(plant, "smooth_output", None)
        h = output if output is not None else (plant.h if smooth is None else smooth)
        Y = ca.Function("Y", [x], [h(x)[0]])
        self._Y = Y
        self.nlp = ShootingNLP(F, Y, 0, H, self.solver, q=self.q, lam=self.lam, rho=self.rho,
                               u_bounds=(self._u_lo, self._u_hi), rate=self._rate, y_bounds=self.y_bounds,
                               time_limit=time_limit, max_iter=max_iter, options=solver_options)
        na = int(getattr(plant, "state_na", 1))
        nb = int(getattr(plant, "state_nb", 1))
        self.history_length = max(na + 1, nb, 2)
        self.reset()

    def reset(self) -> None:
        """Forget the past: the replayed state, warm start and preview counter."""
        self._x = self._x0.copy()
        self._plan: np.ndarray | None = None
        self._t = 0
        self.last_step: Any = None

    def _state(self, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        if self._arx:
            na, nb = int(self.plant.state_na), int(self.plant.state_nb)
            ys = y[::-1][:na]
            if ys.size < na:
                ys = np.concatenate((ys, np.full(na - ys.size, ys[-1] if ys.size else 0.0)))
            us = u[::-1][: max(nb - 1, 0)].reshape(-1)
            if us.size < max(nb - 1, 0) * self.n_u:
                us = np.concatenate((us, np.tile(self._u_init, max(nb - 1, 0))[us.size:]))
            return np.concatenate((ys, us))
        if self._t > 0:
            applied = u[-1] if u.shape[0] else self._u_init
            self._x = self.plant.step(self._x, applied) if getattr(self.plant, "switching", "none") != "random" else self._x
        return self._x.copy()

    def step(self, y_history: Any, u_history: Any, r_next: Any) -> Any:
        """Compute u(t) (see :meth:`pwaopt.control.PredictiveControl.step`)."""
        from pwaopt.control.predictive import PredictiveStep

        y, u = check_histories(y_history, u_history, 1, 1, self.n_u)
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(u))):
            raise DataError("y_history and u_history must be finite")
        ref = self._reference(r_next)
        x = self._state(y, u)
        u_prev = u[-1].copy() if u.shape[0] else None
        H = self.horizon
        lo, hi = self._u_lo.copy(), self._u_hi.copy()
        if self._rate is not None and u_prev is not None:
            lo, hi = np.maximum(lo, u_prev - self._rate), np.minimum(hi, u_prev + self._rate)
            bad = lo > hi
            lo, hi = np.where(bad, np.where(u_prev > self._u_hi, self._u_hi, self._u_lo), lo), np.where(
                bad, np.where(u_prev > self._u_hi, self._u_hi, self._u_lo), hi)
        hold = np.clip(u_prev if u_prev is not None else np.zeros(self.n_u), self._u_lo, self._u_hi)
        starts = []
        if self._plan is not None:
            starts.append(np.clip(np.vstack((self._plan[1:], self._plan[-1:])), self._u_lo, self._u_hi))
        starts.append(np.tile(hold, (H, 1)))
        span = np.where(np.isfinite(self._u_hi - self._u_lo), 0.25 * (self._u_hi - self._u_lo), 1.0)
        for sign in (1.0, -1.0):  # off the hold: a stationary point there (e.g. u^3 at u = 0) is not a minimum
            starts.append(np.tile(np.clip(hold + sign * span, self._u_lo, self._u_hi), (H, 1)))
        best = None
        t0 = time.perf_counter()
        iters = 0
        status = ""
        for warm in starts[: self.n_starts]:
            plan, states, f, ok, st, it = self.nlp.solve(x, u_prev, ref, warm)
            iters += max(it, 0)
            status = status or st
            ok = ok and bool(np.all(plan[0] >= lo - 1e-6) and np.all(plan[0] <= hi + 1e-6))
            if ok and (best is None or f < best[2] - 1e-12):
                best = (plan, states, f, st)
        seconds = time.perf_counter() - t0
        if best is not None:
            plan, states, f, status = best
            plan = np.clip(plan, self._u_lo, self._u_hi)
            self._plan = plan
            y_plan = np.array([float(self._Y(s)) for s in states])
            info = PredictiveStep(plan[0].copy(), -1, True, f, plan, y_plan, np.full(H, -1), True, False,
                                  np.inf, status, seconds, iters, None)
        else:
            shifted = self.fallback == "shifted" and self._plan is not None
            nxt = self._plan[min(1, self._plan.shape[0] - 1)] if shifted else hold  # H = 1: its only input
            u0 = np.clip(nxt, lo, hi)
            self._plan = None
            plan = np.tile(u0, (H, 1))
            states = self.nlp.simulate(x, plan, np.zeros((H, 1)))
            y_plan = np.array([float(self._Y(s)) for s in states])
            e = y_plan - ref
            du = np.diff(np.vstack((plan[:1] if u_prev is None else u_prev[None, :], plan)), axis=0)
            cost = float(self.q * e @ e + self.lam * np.sum(plan * plan) + self.rho * np.sum(du * du))
            info = PredictiveStep(u0, -1, False, cost, plan, y_plan, np.full(H, -1), False, False, np.inf, status,
                                  seconds, iters, self.fallback)
        self.last_step = info
        self._t += 1
        return float(info.u[0]) if self.n_u == 1 else info.u.copy()

    def _reference(self, r_next: Any) -> np.ndarray:
        return horizon_reference(r_next, self.horizon, self._t, self._preview)
