"""The simulation-error refinement NLP, built once and solved many times (used by :func:`pwaopt.pwarx.refine.refine`).

:class:`RefineProblem` holds the CasADi graph of the cost ``J(p, y0)`` of
:mod:`pwaopt.pwarx.refine` (multiple shooting over segments, continuity
equalities, optional output bounds and Schur-stable submodels), the IPOPT
solver built from it through :func:`pwaopt.solvers.plugins.nlp_solver`, the
bounds and the shooting-node starts.  :meth:`RefineProblem.solve` runs IPOPT
from a parameter vector (the starting model's, or a perturbed one for a
restart) without rebuilding anything, and returns a :class:`RefineRun`.
With a held-out record, an IPOPT iteration callback
(:class:`~pwaopt.pwarx.early_stopping.Monitor`) keeps the best admissible
iterate and can stop IPOPT early.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from pwaopt._validation import (
    as_array,
    as_signal,
    check_choice,
    check_int,
    check_limit,
    check_limits,
    check_real,
    check_samples_per_model,
)
from pwaopt.exceptions import DataError
from pwaopt.pwarx.early_stopping import Monitor, finite, heldout_cost_function
from pwaopt.pwarx.kernels import simulation_cost
from pwaopt.pwarx.smooth import SmoothPWARX
from pwaopt.pwarx.stability import StableParameters
from pwaopt.solvers.plugins import nlp_solver, solver_stats

__all__ = [
    "DEFAULT_SEGMENT_LENGTH",
    "HESSIANS",
    "MAX_REFINE_WORK",
    "RefineProblem",
    "RefineRun",
    "check_record",
    "segment_bounds",
    "shooting_segments",
    "simulation_cost",
]

#: Hessian options: IPOPT's limited-memory (L-BFGS) approximation, or CasADi's exact Hessian.
HESSIANS: tuple[str, ...] = ("limited-memory", "exact")
#: Default target length of a shooting segment, in samples.
DEFAULT_SEGMENT_LENGTH = 64
#: Largest work of one IPOPT iteration that :class:`RefineProblem` accepts: the CasADi instructions of one
#: model step, times the simulated steps, times ``1 + min(n_p, n_g)`` (the directional sweeps of
#: the constraint Jacobian, whose rows depend on every parameter).  Measured in the bench-regions
#: study (NL2, 4000 samples, 300 IPOPT iterations, loaded 2-core machine): affine gates (152-280
#: instructions, 40 parameters; work 2.5e7-4.8e7) 40-66 s; a 20-unit MLP gate (624 instructions,
#: 204 parameters, 126 constraints; 3.2e8) 533 s; an RBF-SVM gate (104418 instructions, every
#: support vector at every step) about 40 s per iteration, hours in all.  The limit keeps a
#: refinement of the default length to about two minutes on that machine.
#: :func:`pwaopt.pwarx.refine.refine` reads it as ``pwaopt.pwarx.refine.MAX_REFINE_WORK``.
MAX_REFINE_WORK = 1e8


def check_record(model: SmoothPWARX, u: Any, y: Any, *, held_out: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(U, Y)`` of a training or held-out record of ``model``, or a DataError naming the problem.

    A training record (``held_out=False``) must also give every submodel as many regressor rows
    as it has parameters (:func:`~pwaopt._validation.check_samples_per_model`, the rule of
    ``PWARX.fit``): the refinement re-fits them all, and with fewer rows it fits the record's
    noise.  The messages of a held-out record name it ("validation u", "validation y").
    """
    nu, ny = ("validation u", "validation y") if held_out else ("u", "y")
    U = as_signal(u, nu)
    Y = as_array(y, ny, ndim=(1, 2))
    if Y.ndim == 2:
        if Y.shape[1] != 1:
            raise DataError(f"{ny} must have one output column, got shape {Y.shape}")
        Y = Y[:, 0]
    if U.shape[0] != Y.shape[0]:
        raise DataError(f"{nu} and {ny} must have the same number of rows: {nu} has {U.shape[0]}, "
                        f"{ny} has {Y.shape[0]}")
    if U.shape[1] != model.n_u_:
        raise DataError(f"{nu} must have {model.n_u_} input column(s) (the model's), got shape {U.shape}")
    n0 = model.n_start
    if Y.shape[0] < n0 + 2:
        raise DataError(f"{nu} and {ny} need at least max(na, nb) + 2 = {n0 + 2} samples, got {Y.shape[0]}")
    if not held_out:
        check_samples_per_model(Y.shape[0] - n0, model.n_models, model.regressor_layout.n_phi,
                                what="u and y", startup=n0)
    return U, Y


def segment_bounds(n_targets: int, segments: int) -> list[tuple[int, int]]:
    """``[(a, b), ...]``: the simulated samples ``a..b-1`` of each of ``segments`` near-equal shooting segments."""
    edges = np.linspace(0, n_targets, segments + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


def shooting_segments(step: ca.Function, state: Any, S: list[Any], bounds: list[tuple[int, int]], drive: np.ndarray,
                      params: Any, Y: np.ndarray, n0: int, cost: Any = 0) -> tuple[Any, list[Any], list[Any]]:
    """Multiple shooting of ``step`` over the segments ``bounds`` (of :func:`segment_bounds`).

    Segment ``k`` starts from ``state`` (k = 0) or from the shooting state ``S[k-1]``, is driven by the
    columns ``a..b-1`` of ``drive`` and simulates the targets ``Y[n0 + a : n0 + b]``.  Returns ``cost``
    plus the segments' squared output errors, the continuity gaps ``S[k] - (last state of segment k)``
    (to be constrained to zero) and the simulated outputs of each segment.
    """
    sims: dict[int, ca.Function] = {}
    gaps, outs = [], []
    for k, (a, b) in enumerate(bounds):
        L = b - a
        if L not in sims:
            sims[L] = step.mapaccum(f"sim{L}", L)
        if k > 0:
            state = S[k - 1]
        X_acc, Y_seg = sims[L](state, ca.DM(drive[:, a:b]), params)
        cost += ca.sumsqr(Y_seg.T - ca.DM(Y[n0 + a : n0 + b]))
        outs.append(Y_seg.T)
        if k + 1 < len(bounds):
            gaps.append(S[k] - X_acc[:, -1])
    return cost, gaps, outs


def _check_work(smooth: SmoothPWARX, step: ca.Function, n_steps: int, n_p: int, n_g: int, limit: float) -> None:
    """Refuse a refinement whose IPOPT iterations would exceed ``limit`` (see :data:`MAX_REFINE_WORK`)."""
    work = float(step.n_instructions()) * n_steps * (1 + min(n_p, n_g))
    check_limit(work, limit, f"refine: one iteration over {n_steps} steps through a "
                f"{smooth.classifier_.kind!r} gate ({step.n_instructions()} CasADi instructions per step, {n_p} "
                f"parameters, {n_g} constraints)",
                "refine(..., max_work=W) or 'pwaopt refine --max-work W' if the machine has the time for it; "
                "faster: pwaopt.pwarx.hard.refine_hard (the hard model, "
                "partition fixed, any classifier), a polyhedral classifier ('pairwise', 'rlp', 'logistic'), "
                "or a shorter record")


@dataclass(frozen=True)
class RefineRun:
    """Outcome of one :meth:`RefineProblem.solve`.

    Attributes
    ----------
    parameters : ndarray of shape (n_parameters,) or None
        The chosen iterate's model parameters ``p`` (:meth:`SmoothPWARX.parameters`);
        None when, with a held-out record, no iterate lowered the held-out cost.
    y_init : ndarray of shape (max(na, nb),) or None
        The chosen iterate's initial outputs (None with ``parameters``).
    cost : float
        Single-shooting ``J`` (regularisation included) of the chosen iterate,
        the problem's starting cost when ``parameters`` is None.
    key : float
        What restarts are compared by: the held-out cost with a held-out
        record, otherwise ``cost``.
    status : str
        IPOPT's return status.
    success : bool
        ``stats()["success"]`` of the solver.
    iterations : int
        IPOPT iterations.
    cost_history : ndarray
        IPOPT's objective at every iteration.
    validation_history : ndarray
        Held-out cost of every iterate (empty without a held-out record).
    best_iteration : int
        The chosen iterate (the last one without a held-out record; -1 when none was chosen).
    stopped_early : bool
        Whether ``patience`` stopped IPOPT.
    max_gap : float
        Largest continuity-constraint violation at the chosen iterate.
    """

    parameters: np.ndarray | None
    y_init: np.ndarray | None
    cost: float
    key: float
    status: str
    success: bool
    iterations: int
    cost_history: np.ndarray = field(repr=False)
    validation_history: np.ndarray = field(repr=False)
    best_iteration: int
    stopped_early: bool
    max_gap: float


@dataclass(frozen=True)
class _Graph:
    """The NLP's symbols and expressions (decision vector ``w = [q; y0; s_1; ...; s_{K-1}]``)."""

    w: Any
    J: Any
    g: Any
    lbg: np.ndarray
    ubg: np.ndarray
    gap: ca.Function | None


class RefineProblem:
    """The refinement NLP of :func:`pwaopt.pwarx.refine.refine` for one model and record, built once.

    Parameters
    ----------
    model : SmoothPWARX
        The starting model, at the refinement temperature (the temperature is
        a constant of the graph: another temperature is another problem).
    u, y : array_like
        Training record (time along axis 0, one output).
    segments, reg, output_bounds, max_iter, tol, refine_gate, refine_initial, hessian, validation, patience, stable_margin
        As :func:`pwaopt.pwarx.refine.refine`.
    max_work : float, optional
        Largest accepted work of one IPOPT iteration; default :data:`MAX_REFINE_WORK`.

    Attributes
    ----------
    start : SmoothPWARX
        The starting model (projected onto the stable set with ``stable_margin``);
        the regularisation pulls toward its parameters ``p_start``.
    U, Y : ndarray
        The checked training record.
    segments : int
        Number of shooting segments.
    initial_cost : float
        ``J`` of the start (single shooting, measured initial outputs).
    initial_validation_cost : float
        Held-out cost of the start (NaN without ``validation``).

    Raises
    ------
    TypeError, DataError, ValueError, SizeLimitError
        As :func:`pwaopt.pwarx.refine.refine`.
    """

    def __init__(self, model: SmoothPWARX, u: Any, y: Any, *, segments: int | None = None, reg: float = 1e-4,
                 output_bounds: tuple[float | None, float | None] | None = None, max_iter: int = 300,
                 tol: float = 1e-8, refine_gate: bool = True, refine_initial: bool = True,
                 hessian: str = "limited-memory", validation: tuple[Any, Any] | None = None,
                 patience: int | None = None, stable_margin: float | None = None,
                 max_work: float | None = None) -> None:
        if not isinstance(model, SmoothPWARX):
            raise TypeError(f"model must be a SmoothPWARX, got {type(model).__name__}")
        self.U, self.Y = check_record(model, u, y)
        self.reg = check_real(reg, "reg", minimum=0.0)
        self.max_iter = check_int(max_iter, "max_iter", minimum=1)
        self.tol = check_real(tol, "tol", minimum=0.0, strict=True)
        self.hessian = check_choice(hessian, "hessian", HESSIANS)
        for name, flag in (("refine_gate", refine_gate), ("refine_initial", refine_initial)):
            if not isinstance(flag, bool):
                raise TypeError(f"{name} must be a bool, got {type(flag).__name__}")
        self.refine_gate, self.refine_initial = refine_gate, refine_initial
        self.lo, self.hi = check_limits(output_bounds, "output_bounds")
        self.patience = None if patience is None else check_int(patience, "patience", minimum=1)
        self._validation = self._check_validation(model, validation, self.patience)
        self.n0, self.na = model.n_start, model.na
        self.segments = self._check_segments(segments)
        self._stab = None if stable_margin is None else StableParameters(
            model.n_models, model.regressor_layout.n_phi, model.na, model.n_parameters, stable_margin)
        self.start = model if self._stab is None else model.with_parameters(
            self._stab.to_p(self._stab.to_q(model.parameters())))
        self.p_start = self.start.parameters()
        self.n_p = self.p_start.size
        self._bounds = segment_bounds(self.Y.shape[0] - self.n0, self.segments)
        limit = MAX_REFINE_WORK if max_work is None else check_real(max_work, "max_work", minimum=0.0, strict=True)
        self._graph = self._build_graph(limit)
        self.initial_cost = simulation_cost(self.start, self.U, self.Y)
        self._heldout = None if self._validation is None else heldout_cost_function(self.start, *self._validation)
        self._monitor = None if self._validation is None else self._make_monitor()
        self._solver = nlp_solver("refine", "ipopt", {"x": self._graph.w, "f": self._graph.J, "g": self._graph.g},
                                  self._options())
        self.initial_validation_cost = float("nan") if self._heldout is None else self.heldout_cost(self.p_start)
        self._lbx, self._ubx, self._s_start = self._box()

    # ------------------------------------------------------------ construction
    @staticmethod
    def _check_validation(model: SmoothPWARX, validation: Any, patience: int | None
                          ) -> tuple[np.ndarray, np.ndarray] | None:
        if validation is None:
            if patience is not None:
                raise ValueError("patience needs a validation record (early stopping is on held-out data)")
            return None
        if not isinstance(validation, (tuple, list)) or len(validation) != 2:
            raise TypeError(f"validation must be a (u, y) pair or None, got {type(validation).__name__}")
        return check_record(model, validation[0], validation[1], held_out=True)

    def _check_segments(self, segments: int | None) -> int:
        n_tg = self.Y.shape[0] - self.n0
        if segments is None:
            segments = max(1, int(round(n_tg / DEFAULT_SEGMENT_LENGTH)))
        segments = check_int(segments, "segments", minimum=1)
        if segments > n_tg:
            raise ValueError(f"segments must be <= the {n_tg} simulated samples, got {segments}")
        return segments if self.na else 1  # no output state to shoot: every segment would be independent

    def to_p(self, q: np.ndarray) -> np.ndarray:
        """Model parameters ``p`` of the optimised vector ``q`` (reflection coefficients mapped back)."""
        return q if self._stab is None else self._stab.to_p(q)

    def _to_q(self, p: np.ndarray) -> np.ndarray:
        return p if self._stab is None else self._stab.to_q(p)

    def _initial_state(self, y0: Any) -> Any:
        """State ``[y0(n0-1), ..., y0(n0-na)]`` of the first step (one dummy entry when ``na = 0``)."""
        n0, na = self.n0, self.na
        return ca.vertcat(*[y0[n0 - 1 - i] for i in range(na)]) if na else ca.MX.zeros(1)

    def _build_graph(self, max_work: float) -> _Graph:
        """``J`` of the module docstring of :mod:`pwaopt.pwarx.refine`, by multiple shooting, and its constraints."""
        n0, na, Y, T = self.n0, self.na, self.Y, self.Y.shape[0]
        ns = max(na, 1)
        q = ca.MX.sym("q", self.n_p)
        p = q if self._stab is None else self._stab.to_p(q)
        y0 = ca.MX.sym("y0", n0)
        S = [ca.MX.sym(f"s{k}", ns) for k in range(1, self.segments)]
        w = ca.vertcat(q, y0, *S)
        step = self.start.step_function()
        ulag = self.start.u_lag_matrix(self.U)  # (n_ul, n_tg): column j drives step t = n0 - 1 + j
        cost, gaps, outs = shooting_segments(step, self._initial_state(y0), S, self._bounds, ulag, p, Y, n0,
                                             cost=ca.sumsqr(y0 - ca.DM(Y[:n0])))
        J = cost / T + self.reg * ca.sumsqr(p - ca.DM(self.p_start))
        g_parts, lbg, ubg = [], [], []
        if gaps:
            g_gap = ca.vertcat(*gaps)
            g_parts.append(g_gap)
            lbg.append(np.zeros(g_gap.shape[0]))
            ubg.append(np.zeros(g_gap.shape[0]))
        if self.lo > -np.inf or self.hi < np.inf:
            g_out = ca.vertcat(*outs)
            g_parts.append(g_out)
            lbg.append(np.full(g_out.shape[0], self.lo))
            ubg.append(np.full(g_out.shape[0], self.hi))
        g = ca.vertcat(*g_parts) if g_parts else ca.MX(0, 1)
        _check_work(self.start, step, Y.shape[0] - n0, self.n_p, int(g.shape[0]), max_work)
        return _Graph(w=w, J=J, g=g, lbg=np.concatenate(lbg) if lbg else np.zeros(0),
                      ubg=np.concatenate(ubg) if ubg else np.zeros(0),
                      gap=ca.Function("gap", [w], [g_gap]) if gaps else None)

    def _train_cost_function(self) -> ca.Function:
        """Single-shooting training cost ``J(p, y0)`` of an iterate, for the admissibility test of early stopping."""
        n0, Y, T = self.n0, self.Y, self.Y.shape[0]
        p_s, y0_s = ca.MX.sym("p", self.n_p), ca.MX.sym("y0", n0)
        _, Y_tr = self.start.simulator(T - n0)(self._initial_state(y0_s), ca.DM(self.start.u_lag_matrix(self.U)), p_s)
        J_ss = (ca.sumsqr(y0_s - ca.DM(Y[:n0])) + ca.sumsqr(Y_tr.T - ca.DM(Y[n0:]))) / T \
            + self.reg * ca.sumsqr(p_s - ca.DM(self.p_start))
        return ca.Function("train_cost", [p_s, y0_s], [J_ss])

    def _make_monitor(self) -> Monitor:
        train_cost, n_p, n0 = self._train_cost_function(), self.n_p, self.n0

        def score(x: np.ndarray) -> tuple[float, float]:
            px = self.to_p(x[:n_p])
            return (finite(train_cost(px, x[n_p : n_p + n0])), self.heldout_cost(px))

        return Monitor(self._graph.w.shape[0], self._graph.g.shape[0], score, np.inf, np.inf, self.patience)

    def _options(self) -> dict[str, Any]:
        opts: dict[str, Any] = {
            "print_time": False,
            "show_eval_warnings": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": self.max_iter,
            "ipopt.tol": self.tol,
            "ipopt.hessian_approximation": self.hessian,
        }
        if self._monitor is not None:
            opts["iteration_callback"] = self._monitor
        return opts

    def _box(self) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        """Bounds of the decision vector and the starts of the shooting-node states."""
        n_p, n0, na, Y, lo, hi = self.n_p, self.n0, self.na, self.Y, self.lo, self.hi
        n_theta = self.start.n_theta
        n_w = self._graph.w.shape[0]
        lbx, ubx = np.full(n_w, -np.inf), np.full(n_w, np.inf)
        if self._stab is not None:
            lbx[:n_p], ubx[:n_p] = self._stab.bounds()
        if not self.refine_gate and n_p > n_theta:
            lbx[n_theta:n_p] = ubx[n_theta:n_p] = self.p_start[n_theta:]
        if self.refine_initial:
            lbx[n_p : n_p + n0], ubx[n_p : n_p + n0] = lo, hi
        else:
            lbx[n_p : n_p + n0] = ubx[n_p : n_p + n0] = Y[:n0]
        # shooting-node states: within the outputs' range widened by its span (keeps IPOPT's
        # iterates away from diverging runs), and within the output bounds
        span = float(np.ptp(Y)) or 1.0
        s_lo, s_hi = max(float(Y.min()) - span, lo), min(float(Y.max()) + span, hi)
        if s_lo > s_hi:
            raise ValueError(f"output_bounds ({lo:g}, {hi:g}) leave no room for outputs within the data's range "
                             f"widened by its span ({float(Y.min()) - span:g} to {float(Y.max()) + span:g})")
        lbx[n_p + n0 :], ubx[n_p + n0 :] = s_lo, s_hi
        s_start = []
        for a, _ in self._bounds[1:]:
            t = n0 + a - 1  # the state of the step t is [y(t), ..., y(t-na+1)]
            s_start.append(np.clip(Y[t - na + 1 : t + 1][::-1], s_lo, s_hi) if na else np.zeros(1))
        return lbx, ubx, s_start

    # ------------------------------------------------------------------ use
    @property
    def has_validation(self) -> bool:
        """Whether a held-out record scores the iterates (early stopping)."""
        return self._heldout is not None

    def heldout_cost(self, p: np.ndarray) -> float:
        """Held-out cost of the parameters ``p`` (``inf`` where the run diverges; needs ``validation``)."""
        if self._heldout is None:
            raise ValueError("this RefineProblem has no validation record")
        return finite(self._heldout(p))

    def perturbed_start(self, rng: np.random.Generator, scale: float) -> np.ndarray:
        """``p_start + scale (|p_start| + 1e-3) N(0, 1)`` (the gate kept when it is not refined): a restart."""
        p = self.p_start + scale * (np.abs(self.p_start) + 1e-3) * rng.standard_normal(self.n_p)
        if not self.refine_gate:
            p[self.start.n_theta :] = self.p_start[self.start.n_theta :]
        return p

    def _start_point(self, p: np.ndarray) -> np.ndarray:
        y0 = np.clip(self.Y[: self.n0], self.lo, self.hi) if self.refine_initial else self.Y[: self.n0]
        return np.concatenate([self._to_q(p), y0, *self._s_start])

    def solve(self, start: Any = None) -> RefineRun:
        """Run IPOPT from the parameters ``start`` (default ``p_start``), measured initial outputs and node states.

        The regularisation still pulls toward ``p_start``.  Deterministic: the same
        start gives the same run.

        Raises
        ------
        DataError
            If ``start`` is not a finite vector of ``n_p`` parameters.
        """
        p0 = self.p_start if start is None else as_array(start, "start", ndim=1)
        if p0.shape != (self.n_p,):
            raise DataError(f"start must have shape ({self.n_p},) (the model's parameters), got {p0.shape}")
        monitor = self._monitor
        if monitor is not None:
            monitor.train_limit = self.initial_cost * (1.0 - 1e-9)  # margin for numpy vs CasADi rounding
            monitor.reset(self.initial_validation_cost)
        sol = self._solver(x0=self._start_point(p0), lbx=self._lbx, ubx=self._ubx,
                           lbg=self._graph.lbg, ubg=self._graph.ubg)
        stats = solver_stats(self._solver)
        if monitor is None:
            x: np.ndarray | None = np.asarray(sol["x"]).ravel()
            chosen, v_hist, stopped = int(stats.get("iter_count", 0)), np.zeros(0), False
        else:
            x, chosen = monitor.best_x, monitor.best_iter
            v_hist, stopped = np.asarray(monitor.history, dtype=float), monitor.stopped
        return self._run(x, stats, chosen, v_hist, stopped)

    def _run(self, x: np.ndarray | None, stats: dict[str, Any], chosen: int, v_hist: np.ndarray,
             stopped: bool) -> RefineRun:
        n_p, n0 = self.n_p, self.n0
        validating = self.has_validation
        if x is None:  # no iterate lowered the held-out cost
            p = y_init = None
            cost, key, gap = self.initial_cost, self.initial_validation_cost, 0.0
        else:
            p, y_init = self.to_p(x[:n_p]), x[n_p : n_p + n0].copy()
            cost = simulation_cost(self.start.with_parameters(p), self.U, self.Y, y_init) \
                + self.reg * float(np.sum((p - self.p_start) ** 2))
            key = self._monitor.best_val if validating else cost  # type: ignore[union-attr]
            gap = float(np.max(np.abs(np.asarray(self._graph.gap(x))))) if self._graph.gap is not None else 0.0
        return RefineRun(
            parameters=p, y_init=y_init, cost=float(cost), key=float(key),
            status=str(stats.get("return_status", "unknown")), success=bool(stats.get("success", False)),
            iterations=int(stats.get("iter_count", 0)),
            cost_history=np.asarray(stats.get("iterations", {}).get("obj", []), dtype=float),
            validation_history=v_hist, best_iteration=int(chosen), stopped_early=bool(stopped), max_gap=gap,
        )
