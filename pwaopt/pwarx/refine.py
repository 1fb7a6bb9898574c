"""Simulation-error refinement of PWARX models (beyond the thesis, its section 6.2).

The two-step identification of chapter 3 fits each submodel to one-step
prediction errors (3.4)-(3.8) and the partition to labels (section 3.4);
nothing in it asks the model to *simulate* well, and on real data a model
with a good one-step Fit (3.27) can drift far in free run.  :func:`refine`
starts from such a model and minimises its free-run simulation error
directly, over the submodel parameters theta, the gate (classifier score)
parameters and the initial outputs, for the smooth model
:class:`~pwaopt.pwarx.smooth.SmoothPWARX` (softmax of the scores at temperature
``tau``, differentiable in all of them)::

    J(p, y0) = (1/T) [ sum_{t < n0} (y0(t) - y(t))^2 + sum_{t >= n0} (y_sim(t; p, y0) - y(t))^2 ]
               + reg * ||p - p_start||^2

where ``n0 = max(na, nb)``, ``y_sim`` is the free run (3.3) fed with the
model's own outputs and ``y0`` its first ``n0`` outputs (the unknown initial
conditions of the record, started from the measured ones).

Multiple shooting: the record is cut into ``segments`` pieces; each piece
after the first starts from its own free initial state (``na`` outputs,
started from the measured outputs and kept within the range of the measured
outputs widened by its span on both sides), and equality constraints tie it
to the end of the previous piece.  At a solution the constraints hold and ``J`` is
exactly the single-shooting simulation cost, but the iterates stay close to
the data, the gradients do not pass through the whole record, and an
unstable start cannot blow up.  ``segments=1`` is single shooting.  Output
constraints ``lo <= y_sim(t) <= hi`` (e.g. a tank's 10 V overflow) are
optional.  The NLP is solved by IPOPT (CasADi ``nlpsol``, limited-memory
Hessian by default), silently; a solver failure gives a
:class:`~pwaopt.exceptions.ConvergenceWarning`, and a result whose
(single-shooting) cost is above the starting cost is rejected, so the cost
``refine`` minimises never increases.

Held-out record (early stopping): with ``validation=(u_val, y_val)`` every
IPOPT iterate is also simulated in free run on that record, started from its
first ``max(na, nb)`` measured outputs (as the Cascaded Tanks benchmark
protocol starts a validation run), and scored by the mean squared error over
its samples ``t >= max(na, nb)``.  ``refine`` then returns the iterate with
the lowest held-out cost among those whose (single-shooting) training cost
``J`` is not above the start's, and the start itself when no iterate lowers
the held-out cost: the returned model's held-out cost is never worse than the
start's.  ``patience`` stops IPOPT once the held-out cost has not improved
for that many iterations.  Only the parameters ``p`` of an iterate matter for
the held-out run, so iterates of multiple shooting that still violate the
continuity constraints are scored exactly.
"""

from __future__ import annotations

import logging
import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from pwaopt._validation import (
    as_array,
    as_generator,
    as_signal,
    check_choice,
    check_int,
    check_limits,
    check_real,
)
from pwaopt.exceptions import ConvergenceWarning, DataError
from pwaopt.pwarx.early_stopping import Monitor, finite, heldout_cost_function
from pwaopt.pwarx.estimator import PWARX
from pwaopt.pwarx.smooth import SmoothPWARX
from pwaopt.pwarx.stability import StableParameters

__all__ = ["HESSIANS", "RefineResult", "check_record", "refine", "simulation_cost"]

logger = logging.getLogger(__name__)

#: Hessian options: IPOPT's limited-memory (L-BFGS) approximation, or CasADi's exact Hessian.
HESSIANS: tuple[str, ...] = ("limited-memory", "exact")
#: Default target length of a shooting segment, in samples.
DEFAULT_SEGMENT_LENGTH = 64
#: Largest work of one IPOPT iteration that :func:`refine` accepts: the CasADi instructions of one
#: model step, times the simulated steps, times ``1 + min(n_p, n_g)`` (the directional sweeps of
#: the constraint Jacobian, whose rows depend on every parameter).  Measured in the bench-regions
#: study (NL2, 4000 samples, 300 IPOPT iterations, loaded 2-core machine): affine gates (152-280
#: instructions, 40 parameters; work 2.5e7-4.8e7) 40-66 s; a 20-unit MLP gate (624 instructions,
#: 204 parameters, 126 constraints; 3.2e8) 533 s; an RBF-SVM gate (104418 instructions, every
#: support vector at every step) about 40 s per iteration, hours in all.  The limit keeps a
#: refinement of the default length to about two minutes on that machine.
MAX_REFINE_WORK = 1e8


@dataclass(frozen=True)
class RefineResult:
    """Outcome of :func:`refine`.

    Attributes
    ----------
    model : SmoothPWARX
        The refined smooth model (the starting model when ``accepted`` is
        False); ``.to_pwarx()`` (or :attr:`pwarx`) gives the hard model.
    start : SmoothPWARX
        The starting model at the refinement temperature.
    y_init : ndarray of shape (max(na, nb),)
        Refined initial outputs of the training record.
    initial_cost, final_cost : float
        ``J`` of the module docstring at the start and at the end (single
        shooting, regularisation included); ``final_cost <= initial_cost``.
    initial_rmse, final_rmse : float
        Free-run RMS error over the samples ``t >= max(na, nb)`` of the
        training record, smooth model, from the start's (measured) and the
        refined initial outputs.
    cost_history : ndarray
        IPOPT's objective at every iteration (with multiple shooting, at
        iterates that may violate the continuity constraints).
    iterations : int
        IPOPT iterations.
    seconds : float
        Wall time of the whole refinement (building and solving).
    status : str
        IPOPT's return status (e.g. ``"Solve_Succeeded"``).
    success : bool
        ``stats()["success"]`` of the solver.
    accepted : bool
        Whether the solution lowered the cost (otherwise ``model`` is the start).
    temperature : float
        Softmax temperature of the refinement.
    segments : int
        Number of shooting segments.
    max_gap : float
        Largest continuity-constraint violation at the solution.
    initial_validation_cost, validation_cost : float
        Held-out cost (module docstring) of the start and of the returned
        model; NaN without ``validation``.
    validation_history : ndarray
        Held-out cost of every IPOPT iterate of the kept run (empty without
        ``validation``; ``inf`` where the held-out run diverges).
    best_iteration : int
        Iterate of the kept run that was returned (0 is the starting point,
        -1 when the start was kept); without ``validation``, the last one.
    stopped_early : bool
        Whether ``patience`` stopped IPOPT.
    """

    model: SmoothPWARX
    start: SmoothPWARX
    y_init: np.ndarray
    initial_cost: float
    final_cost: float
    initial_rmse: float
    final_rmse: float
    cost_history: np.ndarray = field(repr=False)
    iterations: int
    seconds: float
    status: str
    success: bool
    accepted: bool
    temperature: float
    segments: int
    max_gap: float
    initial_validation_cost: float = float("nan")
    validation_cost: float = float("nan")
    validation_history: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    best_iteration: int = -1
    stopped_early: bool = False

    @property
    def pwarx(self) -> PWARX:
        """The refined model's hard limit, a :class:`~pwaopt.PWARX`."""
        return self.model.to_pwarx()


def check_record(model: SmoothPWARX, u: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(U, Y)`` of a training or held-out record of ``model``, or a DataError naming the problem."""
    U = as_signal(u, "u")
    Y = as_array(y, "y", ndim=(1, 2))
    if Y.ndim == 2:
        if Y.shape[1] != 1:
            raise DataError(f"y must have one output column, got shape {Y.shape}")
        Y = Y[:, 0]
    if U.shape[0] != Y.shape[0]:
        raise DataError(f"u and y must have the same number of rows: u has {U.shape[0]}, y has {Y.shape[0]}")
    if U.shape[1] != model.n_u_:
        raise DataError(f"u must have {model.n_u_} input column(s) (the model's), got shape {U.shape}")
    n0 = model.n_start
    if Y.shape[0] < n0 + 2:
        raise DataError(f"u and y need at least max(na, nb) + 2 = {n0 + 2} samples, got {Y.shape[0]}")
    return U, Y


def simulation_cost(model: SmoothPWARX | PWARX, u: Any, y: Any, y_init: Any = None) -> float:
    """Mean squared free-run error ``(1/T) sum_t (y_sim(t) - y(t))^2`` of a record.

    Parameters
    ----------
    model : SmoothPWARX or PWARX
    u, y : array_like
        Record (time along axis 0, one output).
    y_init : array_like of shape (max(na, nb),), optional
        Initial outputs of the run (default: the measured ones); their own
        errors count in the sum, as in ``J``.

    Returns
    -------
    float
        ``inf`` when the free run diverges.
    """
    U = as_signal(u, "u")
    Y = as_array(y, "y", ndim=(1, 2)).reshape(-1)
    if U.shape[0] != Y.shape[0]:
        raise DataError(f"u and y must have the same number of rows: u has {U.shape[0]}, y has {Y.shape[0]}")
    n0 = model.n_start
    y0 = Y[:n0] if y_init is None else as_array(y_init, "y_init", ndim=(0, 1)).reshape(-1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = model.simulate(U, y0)
    if not np.all(np.isfinite(sim)):
        return float("inf")
    return float(np.mean((sim - Y) ** 2))


def _segment_bounds(n_targets: int, segments: int) -> list[tuple[int, int]]:
    edges = np.linspace(0, n_targets, segments + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


def _check_work(smooth: SmoothPWARX, step: ca.Function, n_steps: int, n_p: int, n_g: int) -> None:
    """Refuse a refinement whose IPOPT iterations would exceed :data:`MAX_REFINE_WORK` (see there)."""
    from pwaopt._validation import check_limit

    work = float(step.n_instructions()) * n_steps * (1 + min(n_p, n_g))
    check_limit(work, MAX_REFINE_WORK, f"refine: one iteration over {n_steps} steps through a "
                f"{smooth.classifier_.kind!r} gate ({step.n_instructions()} CasADi instructions per step, {n_p} "
                f"parameters, {n_g} constraints)",
                "pwaopt.pwarx.refine.MAX_REFINE_WORK; faster: pwaopt.pwarx.hard.refine_hard (the hard model, "
                "partition fixed, any classifier), a polyhedral classifier ('pairwise', 'rlp', 'logistic'), "
                "or a shorter record")


def refine(
    model: PWARX | SmoothPWARX,
    u: Any,
    y: Any,
    *,
    temperature: float | None = None,
    segments: int | None = None,
    reg: float = 1e-4,
    output_bounds: tuple[float | None, float | None] | None = None,
    max_iter: int = 300,
    tol: float = 1e-8,
    refine_gate: bool = True,
    refine_initial: bool = True,
    hessian: str = "limited-memory",
    n_starts: int = 1,
    start_scale: float = 0.02,
    random_state: Any = None,
    validation: tuple[Any, Any] | None = None,
    patience: int | None = None,
    stable_margin: float | None = None,
) -> RefineResult:
    """Refine a PWARX model by minimising its free-run simulation error (module docstring).

    Parameters
    ----------
    model : PWARX or SmoothPWARX
        The starting model, typically the two-step model of
        :meth:`pwaopt.PWARX.fit`; it is not modified.
    u : array_like of shape (T,) or (T, n_u)
        Input record.
    y : array_like of shape (T,) or (T, 1)
        Measured outputs.
    temperature : float, optional
        Softmax temperature ``tau > 0`` of the gate.  Default: the model's
        own for a SmoothPWARX, 1.0 for a PWARX (for an MLP classifier, its
        class probabilities).  Smaller values keep the refined smooth model
        closer to its hard limit but make the cost less smooth.
    segments : int, optional
        Number of multiple-shooting segments (1 = single shooting); default
        about one per :data:`DEFAULT_SEGMENT_LENGTH` samples.
    reg : float, default 1e-4
        Weight of ``||p - p_start||^2``, the regularisation toward the
        starting model (p: theta and the gate parameters).
    output_bounds : (lo, hi), optional
        Constraints ``lo <= y_sim(t) <= hi`` on every simulated output and on
        the initial outputs; ``None`` for no bound on that side.
    max_iter : int, default 300
        IPOPT iteration limit.
    tol : float, default 1e-8
        IPOPT's (relative) convergence tolerance.
    refine_gate, refine_initial : bool, default True
        Whether the gate parameters and the initial outputs are free
        (otherwise they are fixed at their starting values); theta is always free.
    hessian : {"limited-memory", "exact"}, default "limited-memory"
        IPOPT's L-BFGS approximation or CasADi's exact Hessian of the Lagrangian.
    n_starts : int, default 1
        Number of IPOPT runs; starts after the first perturb the starting
        parameters by ``start_scale * (|p| + 1e-3)`` times standard normal
        draws (regularised toward the unperturbed start); the run with the
        lowest cost is kept.
    start_scale : float, default 0.02
        Relative size of those perturbations.
    random_state : int, numpy Generator or None
        Seed of the perturbations (unused when ``n_starts == 1``; refinement
        is then deterministic).
    validation : (u_val, y_val), optional
        A held-out record (never fitted): every iterate is scored by its
        free-run error on it, and the iterate with the lowest held-out cost
        (among those not worse than the start on the training cost) is
        returned, or the start when none improves it (module docstring).
        With ``n_starts > 1`` the run with the lowest held-out cost is kept.
    patience : int, optional
        With ``validation``: stop IPOPT after this many iterations without a
        held-out improvement (early stopping).  Default: run to ``max_iter``
        and still return the best iterate.
    stable_margin : float, optional
        Keep every submodel's autoregressive part Schur-stable with this
        margin (spectral radius at most ``1 - stable_margin``) throughout:
        its coefficients are optimised as reflection coefficients in
        [-1, 1] (:class:`pwaopt.pwarx.stability.StableParameters`).  A start
        outside that set is first projected onto it (roots moved onto the
        radius), and that projected model is the ``start`` of the result.

    Returns
    -------
    RefineResult

    Raises
    ------
    TypeError
        If ``model`` is neither a PWARX nor a SmoothPWARX, or an option has the wrong type.
    DataError
        On bad records (NaN, lengths, shapes, too short).
    ValueError
        On bad options (non-positive temperature, segments out of range,
        ``lo >= hi``, unknown Hessian).
    SizeLimitError
        When one IPOPT iteration would exceed :data:`MAX_REFINE_WORK` (an
        RBF-SVM gate evaluates every support vector at every step; an MLP
        gate on thousands of samples); the message names the faster options.

    Warns
    -----
    ConvergenceWarning
        If IPOPT does not report success (e.g. iteration limit: raise
        ``max_iter``; not when ``patience`` stopped it), or the solution did
        not lower the cost (the held-out cost, with ``validation``) and the
        starting model was kept.
    """
    t_start = time.perf_counter()
    if isinstance(model, PWARX):
        smooth = SmoothPWARX.from_pwarx(model, 1.0 if temperature is None else temperature)
    elif isinstance(model, SmoothPWARX):
        smooth = model if temperature is None else model.with_temperature(temperature)
    else:
        raise TypeError(f"model must be a PWARX or a SmoothPWARX, got {type(model).__name__}")
    U, Y = check_record(smooth, u, y)
    reg = check_real(reg, "reg", minimum=0.0)
    max_iter = check_int(max_iter, "max_iter", minimum=1)
    tol = check_real(tol, "tol", minimum=0.0, strict=True)
    check_choice(hessian, "hessian", HESSIANS)
    n_starts = check_int(n_starts, "n_starts", minimum=1)
    start_scale = check_real(start_scale, "start_scale", minimum=0.0)
    for name, flag in (("refine_gate", refine_gate), ("refine_initial", refine_initial)):
        if not isinstance(flag, bool):
            raise TypeError(f"{name} must be a bool, got {type(flag).__name__}")
    lo, hi = check_limits(output_bounds, "output_bounds")
    if patience is not None:
        patience = check_int(patience, "patience", minimum=1)
    if validation is not None:
        if not isinstance(validation, (tuple, list)) or len(validation) != 2:
            raise TypeError(f"validation must be a (u, y) pair or None, got {type(validation).__name__}")
        U_val, Y_val = check_record(smooth, validation[0], validation[1])
    elif patience is not None:
        raise ValueError("patience needs a validation record (early stopping is on held-out data)")

    T, n0, na = Y.shape[0], smooth.n_start, smooth.na
    n_tg = T - n0
    if segments is None:
        segments = max(1, int(round(n_tg / DEFAULT_SEGMENT_LENGTH)))
    segments = check_int(segments, "segments", minimum=1)
    if segments > n_tg:
        raise ValueError(f"segments must be <= the {n_tg} simulated samples, got {segments}")
    if na == 0:
        segments = 1  # no output state to shoot: every segment would be independent anyway

    stab = None
    if stable_margin is not None:
        stab = StableParameters(smooth.n_models, smooth.regressor_layout.n_phi, na, smooth.n_parameters,
                                stable_margin)
        smooth = smooth.with_parameters(stab.to_p(stab.to_q(smooth.parameters())))

    def to_p(q: np.ndarray) -> np.ndarray:
        return q if stab is None else stab.to_p(q)

    p_start = smooth.parameters()
    q_start = p_start if stab is None else stab.to_q(p_start)
    n_p = p_start.size
    ns = max(na, 1)
    ulag = smooth.u_lag_matrix(U)  # (n_ul, n_tg): column j drives step t = n0 - 1 + j
    bounds = _segment_bounds(n_tg, segments)

    # ---- decision variables: q (= p, or p with reflection coefficients), y0, states of segments 1..K-1
    q = ca.MX.sym("q", n_p)
    p = q if stab is None else stab.to_p(q)
    y0 = ca.MX.sym("y0", n0)
    S = [ca.MX.sym(f"s{k}", ns) for k in range(1, segments)]
    w = ca.vertcat(q, y0, *S)
    step = smooth.step_function()
    sims: dict[int, ca.Function] = {}
    cost = ca.sumsqr(y0 - ca.DM(Y[:n0]))
    gaps, outs = [], []
    state0 = ca.vertcat(*[y0[n0 - 1 - i] for i in range(na)]) if na else ca.MX.zeros(1)
    state = state0
    for k, (a, b) in enumerate(bounds):
        L = b - a
        if L not in sims:
            sims[L] = step.mapaccum(f"sim{L}", L)
        if k > 0:
            state = S[k - 1]
        X_acc, Y_seg = sims[L](state, ca.DM(ulag[:, a:b]), p)
        cost += ca.sumsqr(Y_seg.T - ca.DM(Y[n0 + a : n0 + b]))
        outs.append(Y_seg.T)
        if k + 1 < segments:
            gaps.append(S[k] - X_acc[:, -1])
    J = cost / T + reg * ca.sumsqr(p - ca.DM(p_start))
    g_parts, lbg, ubg = [], [], []
    if gaps:
        g_gap = ca.vertcat(*gaps)
        g_parts.append(g_gap)
        lbg.append(np.zeros(g_gap.shape[0]))
        ubg.append(np.zeros(g_gap.shape[0]))
    if lo > -np.inf or hi < np.inf:
        g_out = ca.vertcat(*outs)
        g_parts.append(g_out)
        lbg.append(np.full(g_out.shape[0], lo))
        ubg.append(np.full(g_out.shape[0], hi))
    g = ca.vertcat(*g_parts) if g_parts else ca.MX(0, 1)
    _check_work(smooth, step, n_tg, n_p, int(g.shape[0]))
    nlp = {"x": w, "f": J, "g": g}
    opts = {
        "print_time": False,
        "show_eval_warnings": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": max_iter,
        "ipopt.tol": tol,
        "ipopt.hessian_approximation": hessian,
    }
    monitor: Monitor | None = None
    if validation is not None:
        heldout = heldout_cost_function(smooth, U_val, Y_val)
        # single-shooting training cost J(p, y0) of an iterate, for the admissibility test
        p_s, y0_s = ca.MX.sym("p", n_p), ca.MX.sym("y0", n0)
        F_tr = smooth.simulator(n_tg)
        st0 = ca.vertcat(*[y0_s[n0 - 1 - i] for i in range(na)]) if na else ca.MX.zeros(1)
        _, Y_tr = F_tr(st0, ca.DM(ulag), p_s)
        J_ss = (ca.sumsqr(y0_s - ca.DM(Y[:n0])) + ca.sumsqr(Y_tr.T - ca.DM(Y[n0:]))) / T \
            + reg * ca.sumsqr(p_s - ca.DM(p_start))
        train_cost = ca.Function("train_cost", [p_s, y0_s], [J_ss])

        def score(x: np.ndarray) -> tuple[float, float]:
            px = to_p(x[:n_p])
            return (finite(train_cost(px, x[n_p : n_p + n0])), finite(heldout(px)))

        monitor = Monitor(w.shape[0], g.shape[0], score, np.inf, np.inf, patience)
        opts["iteration_callback"] = monitor
    solver = ca.nlpsol("refine", "ipopt", nlp, opts)

    # ---- bounds and starting point
    n_free_gate = n_p - smooth.n_theta
    lbx = np.full(w.shape[0], -np.inf)
    ubx = np.full(w.shape[0], np.inf)
    if stab is not None:
        lbx[:n_p], ubx[:n_p] = stab.bounds()
    if not refine_gate and n_free_gate:
        lbx[smooth.n_theta : n_p] = ubx[smooth.n_theta : n_p] = p_start[smooth.n_theta :]
    y0_start = np.clip(Y[:n0], lo, hi)
    if refine_initial:
        lbx[n_p : n_p + n0] = lo
        ubx[n_p : n_p + n0] = hi
    else:
        lbx[n_p : n_p + n0] = ubx[n_p : n_p + n0] = Y[:n0]
    # shooting-node states: within the outputs' range widened by its span (keeps IPOPT's
    # iterates away from diverging runs), and within the output bounds
    span = float(np.ptp(Y)) or 1.0
    s_lo, s_hi = max(float(Y.min()) - span, lo), min(float(Y.max()) + span, hi)
    lbx[n_p + n0 :] = s_lo
    ubx[n_p + n0 :] = s_hi
    s_start = []
    for a, _ in bounds[1:]:
        t = n0 + a - 1  # the state of the step t is [y(t), ..., y(t-na+1)]
        s_start.append(np.clip(Y[t - na + 1 : t + 1][::-1], s_lo, s_hi) if na else np.zeros(1))
    rng = as_generator(random_state)
    lbg_a = np.concatenate(lbg) if lbg else np.zeros(0)
    ubg_a = np.concatenate(ubg) if ubg else np.zeros(0)

    initial_cost = simulation_cost(smooth, U, Y)
    val_start = finite(heldout(p_start)) if validation is not None else float("nan")
    gap_f = ca.Function("gap", [w], [g_gap]) if gaps else None
    # best: (selection key, cost J, x, stats, held-out history, chosen iterate, stopped early)
    best: tuple[float, float, np.ndarray | None, dict[str, Any], np.ndarray, int, bool] | None = None
    for run in range(n_starts):
        q_run = q_start.copy()
        if run > 0:
            p_run = p_start + start_scale * (np.abs(p_start) + 1e-3) * rng.standard_normal(n_p)
            if not refine_gate:
                p_run[smooth.n_theta :] = p_start[smooth.n_theta :]
            q_run = p_run if stab is None else stab.to_q(p_run)
        x0 = np.concatenate([q_run, y0_start if refine_initial else Y[:n0], *s_start])
        if monitor is not None:
            monitor.train_limit = initial_cost * (1.0 - 1e-9)  # margin for numpy vs CasADi rounding
            monitor.reset(val_start)
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg_a, ubg=ubg_a)
        stats = dict(solver.stats())
        if monitor is None:
            x_opt: np.ndarray | None = np.asarray(sol["x"]).ravel()
            chosen, v_hist, stopped = int(stats.get("iter_count", 0)), np.zeros(0), False
        else:
            x_opt, chosen = monitor.best_x, monitor.best_iter
            v_hist, stopped = np.asarray(monitor.history, dtype=float), monitor.stopped
        if x_opt is None:  # no iterate lowered the held-out cost
            c, key = initial_cost, val_start
            stats["max_gap"] = 0.0
        else:
            p_opt = to_p(x_opt[:n_p])
            cand = smooth.with_parameters(p_opt)
            c = simulation_cost(cand, U, Y, x_opt[n_p : n_p + n0]) + reg * float(np.sum((p_opt - p_start) ** 2))
            key = monitor.best_val if monitor is not None else c
            stats["max_gap"] = float(np.max(np.abs(np.asarray(gap_f(x_opt))))) if gap_f is not None else 0.0
        logger.info("refine run %d: %s, %d iterations, cost %.6g -> %.6g, held-out %.6g -> %.6g",
                    run, stats.get("return_status"), stats.get("iter_count", -1), initial_cost, c,
                    val_start, key if monitor is not None else float("nan"))
        if best is None or key < best[0]:
            best = (key, c, x_opt, stats, v_hist, chosen, stopped)
    _, final_cost, x_opt, stats, v_hist, chosen, stopped = best  # type: ignore[misc]  # n_starts >= 1
    status = str(stats.get("return_status", "unknown"))
    success = bool(stats.get("success", False))
    iterations = int(stats.get("iter_count", 0))
    history = np.asarray(stats.get("iterations", {}).get("obj", []), dtype=float)
    if not success and not stopped:
        warnings.warn(
            f"IPOPT stopped with status {status!r} after {iterations} iterations; the model is "
            "refined only as far as it got (raise max_iter, loosen tol, or use more segments)",
            ConvergenceWarning,
            stacklevel=2,
        )
    accepted = bool(x_opt is not None and np.isfinite(final_cost) and final_cost <= initial_cost)
    if accepted:
        refined = smooth.with_parameters(to_p(x_opt[:n_p]))  # type: ignore[index]
        y_init = x_opt[n_p : n_p + n0].copy()  # type: ignore[index]
        val_final = finite(heldout(to_p(x_opt[:n_p]))) if validation is not None else float("nan")  # type: ignore[index]
    else:
        what = (f"held-out cost (start: {val_start:.6g})" if validation is not None
                else f"simulation cost (start: {initial_cost:.6g})")
        warnings.warn(
            f"refinement did not lower the {what}: the starting model is returned (try more "
            "segments, a larger reg or another temperature)",
            ConvergenceWarning,
            stacklevel=2,
        )
        refined, y_init, final_cost, val_final, chosen = smooth, Y[:n0].copy(), initial_cost, val_start, -1
    n_after = max(T - n0, 1)
    rmse0 = float(np.sqrt(simulation_cost(smooth, U, Y) * T / n_after))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = refined.simulate(U, y_init)
    rmse1 = float(np.sqrt(np.mean((sim[n0:] - Y[n0:]) ** 2))) if np.all(np.isfinite(sim)) else float("inf")
    seconds = time.perf_counter() - t_start
    logger.info("refine: %d segments, %d iterations, %.1f s, status %s, RMS %.4g -> %.4g",
                segments, iterations, seconds, status, rmse0, rmse1)
    return RefineResult(
        model=refined,
        start=smooth,
        y_init=y_init,
        initial_cost=float(initial_cost),
        final_cost=float(final_cost),
        initial_rmse=rmse0,
        final_rmse=rmse1,
        cost_history=history,
        iterations=iterations,
        seconds=seconds,
        status=status,
        success=success,
        accepted=accepted,
        temperature=float(smooth.temperature),
        segments=int(segments),
        max_gap=float(stats["max_gap"]),
        initial_validation_cost=float(val_start),
        validation_cost=float(val_final),
        validation_history=v_hist,
        best_iteration=int(chosen),
        stopped_early=bool(stopped),
    )

