"""Simulation-error refinement of the hard PWARX model: fixed partition, and temperature continuation.

:func:`pwaopt.pwarx.refine.refine` refines the *smooth* (softmax-gated)
model; a user who needs a piecewise-affine model (Methods I-V, polyhedral
QP/MILP control, analysis) needs the hard one to simulate well.  Two routes:

:func:`refine_hard`
    The partition ``h`` stays as it is; the submodels are refined for the
    hard model's free-run error.  That error is piecewise smooth in theta:
    for a fixed *mode sequence* ``sigma(t)`` of the free run the model is a
    switched affine system, smooth in theta.  Each round simulates the hard
    model, fixes its mode sequence, and minimises
    ``(1/T) sum_t (y_sim(t) - y(t))^2 + reg ||theta - theta_start||^2`` over
    theta by IPOPT (multiple shooting, exact Hessian) with ``sigma`` fixed;
    the new theta is kept only if the hard model's own free-run cost (its
    modes recomputed by the partition) is lower, else the step is halved up
    to :data:`HALVINGS` times.  The cost of the returned model is therefore
    never above the start's.

    Held-out record (``validation=(u, y)``, or ``holdout=share``: the last
    ``share`` of the training record, run from the ``max(na, nb)`` measured
    outputs before it, the rest being the training record): a step is kept
    only if it lowers the training cost *and* does not raise the held-out
    free-run cost, and the rounds stop at the first round with no such step
    (early stopping, monotone on the held-out record).  Both cost histories
    are then non-increasing, and the returned model is never worse than the
    start on the held-out record.  The free-run cost alone guards the held-out record only: in
    ``pwaopt study refine-nl3`` (full run, 2026-12-20) every round lowered
    the early-stopping error of the NL3 model (RMS 1.804 -> 1.571), and its
    free-run Fit on the sinusoidal test input still fell from 52.5 % to
    12.0 %, as before this rule; a held-out record of another input class
    than the one the model will be used on does not protect that use.

    One-step guard (``one_step_guard=True``, the default, with a held-out
    record; pwaopt 0.3, issue 12): a step is also rejected when the product
    of the held-out free-run cost and the hard model's held-out mean squared
    *one-step* prediction error (3.3), (3.4) (predictions from the measured
    regressors) rises: the one-step error may rise only by a smaller factor
    than the free-run cost falls.  Why: when a model cannot track a record
    in free run, the free-run mean squared error is lowered by damping the
    model towards the record's mean, a trade that the one-step error shows
    at once and that does not carry over to another input class.  The rule
    has no threshold and no units (a ratio against a ratio); the free-run
    history stays non-increasing, and so does the product.

    Protocol history of the guard (numbers seen before each version):
    NL3, N = 4, the first round of ``pwaopt study refine-nl3``'s full setting,
    partition fixed: the full step lowered the early-stopping free-run MSE
    3.26 -> 2.58 and raised the one-step error on the same record (Fit
    51.8 -> 23.0 %), and the Fit on the sinusoidal test input fell 52.5 ->
    16.6 % (free run) and 69.6 -> 44.8 % (one-step).  A first version
    rejected any rise of the held-out one-step error; it kept NL3 at 49.8 %
    (NL2: the start, 82.1 %), but on the tanks folds it also rejected the
    steps that rescue a start whose free run nearly diverges (early-stopping
    RMS 695 -> 0.93 V with a one-step RMS 0.035 -> 0.226 V), so the rule
    became the product above before the study was run with it.  Its full
    ``refine-nl3`` run (2026-12-20): NL3's test-input free-run Fit 52.5 ->
    54.3 % (one-step 69.6 -> 63.4 %), NL2's 82.1 -> 78.0 % (76.8 % without
    the guard): the guard stops the damping, not every loss on an input
    class no record showed.

    Mode retries (``mode_retries=k``, default 0; pwaopt 0.3, 2026-12-21):
    when every step of a round is rejected, the round is solved again, up to
    ``k`` times, with the mode sequence of its own rejected full step's free
    run (the modes the new theta actually visits) instead of the current
    model's, and its steps tried under the same acceptance test.  Every
    accepted step still passes that test, so the cost histories stay
    non-increasing, and the runs agree up to the first round without an
    acceptable step, where the run without retries stops: the final training
    cost with retries is never above the one without.  Why: from a poor
    start the fixed-mode optimum leaves the modes it was computed for, and
    refine_hard stopped after one step (Cascaded Tanks, N = 2, na = nb = 2,
    fitted on estimation samples 0..511: training free-run RMS 0.751 V,
    0.273 V with three retries).

    A round whose every step is rejected ends the rounds, and the result
    says which test rejected each tried step (``rejections``) and whether
    any step was accepted (``accepted``; otherwise ``model`` is the start).

    Re-assigned partition (``repartition=True``, the alternation of
    multiple shooting with the mode sequence fixed and the modes
    re-assigned): after each round's theta step, every step of the hard
    model's free run is labelled by the submodel whose prediction from the
    *simulated* regressor comes closest to the measured next output, and a
    copy of the partition's classifier (same kind and settings) is fitted
    to these labels on the simulated regressors, each weighted by what a
    wrong label costs there (:func:`pwaopt.pwarx.joint.partition_weights`).
    The new partition is kept under the same acceptance test as a theta
    step (lower training cost, held-out cost not raised).

:func:`anneal`
    Temperature continuation of :func:`~pwaopt.pwarx.refine.refine`: the
    smooth model is refined at each temperature of a decreasing sequence,
    each run started from the previous one, and the hard limit of every
    stage is scored; the stage whose *hard* model has the lowest cost
    (held-out with ``validation``, training otherwise) is returned, with
    the smooth and hard costs of every stage, which say how close the hard
    model comes to the smooth one.
"""

from __future__ import annotations

import itertools
import logging
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from sklearn.base import clone

from pwaopt._validation import check_int, check_real, check_samples_per_model
from pwaopt.classifiers import misclassification_weights
from pwaopt.exceptions import DataError, SolverError
from pwaopt.pwarx.estimator import PWARX
from pwaopt.pwarx.kernels import saturate
from pwaopt.pwarx.refine import (
    DEFAULT_SEGMENT_LENGTH,
    RefineResult,
    check_record,
    refine,
    simulation_cost,
)
from pwaopt.pwarx.refine_problem import segment_bounds, shooting_segments
from pwaopt.pwarx.smooth import SmoothPWARX
from pwaopt.pwarx.stability import StableParameters
from pwaopt.regressors import add_constant, arx_regressors
from pwaopt.solvers import nlp_solver

__all__ = ["REJECTIONS", "AnnealResult", "HardRefineResult", "anneal", "free_run_modes", "one_step_cost", "refine_hard"]

logger = logging.getLogger(__name__)

#: Step halvings tried when a round's theta does not lower the hard model's cost.
HALVINGS = 3
#: Tests a refine_hard step can fail, in the order they are applied (``HardRefineResult.rejections``).
REJECTIONS = ("training", "held-out free run", "held-out one-step")
#: Default temperatures of :func:`anneal`.
TEMPERATURES: tuple[float, ...] = (1.0, 0.3, 0.1, 0.03)


@dataclass(frozen=True)
class HardRefineResult:
    """Outcome of :func:`refine_hard`.

    Attributes
    ----------
    model : PWARX
        The refined hard model (same partition as the start).
    start : PWARX
        The starting model (after projection when ``stable_margin`` is given).
    initial_cost, final_cost : float
        Training free-run mean squared error of the start and of ``model``.
    cost_history : ndarray
        Training cost after every accepted step (non-increasing), starting with ``initial_cost``.
    initial_validation_cost, validation_cost : float
        Held-out free-run mean squared error (NaN without a held-out record).
    validation_history : ndarray
        Held-out cost after every accepted step (non-increasing; empty without a held-out record).
    given_cost, given_validation_cost : float
        Training and held-out free-run costs of ``model`` as given, before
        the projection of ``stable_margin`` (equal to ``initial_cost`` and
        ``initial_validation_cost`` without it; the held-out one NaN without
        a held-out record): the projection alone can make the start simulate
        worse, and a caller may prefer the given model then.
    initial_one_step_cost, one_step_cost : float
        Held-out one-step prediction mean squared error of the start and of
        ``model`` (NaN without a held-out record).
    accepted : bool
        Whether any step was accepted (False: ``model`` is ``start``).
    rejections : dict
        Tried steps rejected, by the first test each failed: ``"training"``
        (training cost not lowered), ``"held-out free run"``, ``"held-out one-step"`` (the product
        of the held-out free-run and one-step costs raised).
    rounds : int
        Rounds run.
    repartitions : int
        Accepted partition re-fits (0 unless ``repartition``).
    seconds : float
        Wall time.
    """

    model: PWARX
    start: PWARX
    initial_cost: float
    final_cost: float
    cost_history: np.ndarray = field(repr=False)
    initial_validation_cost: float
    validation_cost: float
    validation_history: np.ndarray = field(repr=False)
    given_cost: float
    given_validation_cost: float
    initial_one_step_cost: float
    one_step_cost: float
    accepted: bool
    rejections: dict[str, int]
    rounds: int
    repartitions: int
    seconds: float


def free_run_modes(model: PWARX, u: np.ndarray, y_init: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Free run of a hard model and the mode of every step: ``(y, sigma)``, ``sigma[j]`` for step ``n0 - 1 + j``.

    ``sigma`` is -1 from the first step whose output is not finite (a diverged run).
    """
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        y = model.simulate(u, y_init)
    n0 = model.n_start
    T = y.shape[0]
    sigma = np.full(T - n0, -1, dtype=np.int64)
    ok = np.isfinite(y)
    if T > n0:
        yy = np.where(ok, y, 0.0)
        reg = arx_regressors(u, yy, model.na, model.nb)
        X = reg.X[reg.t >= n0 - 1]
        modes = model.mode(model.classifier_input(X))
        good = ok[n0 - 1 : T - 1] & np.cumprod(ok[n0:]).astype(bool)
        sigma[: modes.shape[0]] = np.where(good[: modes.shape[0]], modes, -1)
    return y, sigma


def one_step_cost(model: PWARX, u: np.ndarray, y: np.ndarray) -> float:
    """Mean squared one-step prediction error (3.3), (3.4) over ``t >= max(na, nb)``, regressors from measured data."""
    n0 = model.n_start
    return float(np.mean((model.predict(u, y)[n0:] - y[n0:]) ** 2))


def _switched_step(model: PWARX) -> ca.Function:
    """``Function('step', [state, drive, theta], [state_next, y_next])`` with the mode one-hot in ``drive``."""
    na, nb, n_u, N = model.na, model.nb, model.n_u_, model.n_models
    n_phi = model.regressor_layout.n_phi
    ns, nu = max(na, 1), nb * n_u
    state = ca.SX.sym("state", ns)
    drive = ca.SX.sym("drive", nu + N)
    theta = ca.SX.sym("theta", N * n_phi)
    parts = ([state] if na else []) + ([drive[:nu]] if nb else [])
    phi = ca.vertcat(*parts, 1)
    Th = ca.reshape(theta, n_phi, N)  # column m = theta_m (theta stored row by row)
    y_next = saturate(ca.dot(drive[nu:], ca.mtimes(Th.T, phi)), model.limits)
    if na > 1:
        state_next = ca.vertcat(y_next, *[state[i] for i in range(na - 1)])
    else:
        state_next = y_next if na else state
    return ca.Function("step", [state, drive, theta], [state_next, y_next])


def _round(model: PWARX, U: np.ndarray, Y: np.ndarray, sigma: np.ndarray, theta_start: np.ndarray,
           reg: float, max_iter: int, stab: StableParameters | None) -> np.ndarray:
    """One round: theta minimising the simulation cost with the mode sequence ``sigma`` fixed."""
    n0, na, N = model.n_start, model.na, model.n_models
    T = Y.shape[0]
    n_tg = T - n0
    smooth = SmoothPWARX.from_pwarx(model)
    ulag = smooth.u_lag_matrix(U)[: model.nb * model.n_u_]
    drive = np.vstack([ulag, np.eye(N)[np.maximum(sigma, 0)].T]) if N else ulag
    segments = max(1, round(n_tg / DEFAULT_SEGMENT_LENGTH)) if na else 1
    bounds = segment_bounds(n_tg, segments)
    step = _switched_step(model)
    n_th = theta_start.size
    q = ca.MX.sym("q", n_th)
    th = q if stab is None else stab.to_p(q)
    ns = max(na, 1)
    S = [ca.MX.sym(f"s{k}", ns) for k in range(1, segments)]
    state = ca.DM(Y[:n0][::-1][:na]) if na else ca.DM.zeros(1)
    cost, gaps, _ = shooting_segments(step, state, S, bounds, drive, th, Y, n0)
    J = cost / T + reg * ca.sumsqr(th - ca.DM(theta_start))
    g = ca.vertcat(*gaps) if gaps else ca.MX(0, 1)
    solver = nlp_solver("refine_hard", "ipopt", {"x": ca.vertcat(q, *S), "f": J, "g": g},
                        {"ipopt.max_iter": max_iter, "ipopt.hessian_approximation": "exact"})
    # shooting-node states within the outputs' range widened by its span, as in refine
    span = float(np.ptp(Y)) or 1.0
    s_lo, s_hi = float(Y.min()) - span, float(Y.max()) + span
    lbx = np.full(n_th + ns * (segments - 1), s_lo)
    ubx = np.full(lbx.shape, s_hi)
    lbx[:n_th], ubx[:n_th] = (np.full(n_th, -np.inf), np.full(n_th, np.inf)) if stab is None else stab.bounds()
    q0 = theta_start if stab is None else stab.to_q(theta_start)
    s0 = [np.clip(Y[n0 + int(a) - na : n0 + int(a)][::-1], s_lo, s_hi) for a, _ in bounds[1:]]
    sol = solver(x0=np.concatenate([q0, *s0]), lbx=lbx, ubx=ubx, lbg=0, ubg=0)
    x = np.asarray(sol["x"]).ravel()[:n_th]
    return x if stab is None else stab.to_p(x)


def _with_theta(model: PWARX, theta: np.ndarray, classifier: Any = None) -> PWARX:
    """``model`` with submodels ``theta`` (and partition ``classifier``, default its own)."""
    clf = model.classifier_ if classifier is None else classifier
    new = PWARX.from_parts(theta.reshape(model.theta_.shape), clf, model.na, model.nb,
                           model.regressor, n_u=model.n_u_, method=model.method,
                           random_state=model.random_state, output_limits=model.output_limits,
                           divergence_bound=model.divergence_bound_)
    # the given model's settings too (a classifier object's own with them), so that a clone refits with the
    # same pipeline
    return new.set_params(**model.get_params(deep=False))


def _simulated_partition(model: PWARX, U: np.ndarray, Y: np.ndarray) -> Any:
    """The partition re-fitted to the free run's best submodels (``repartition``, module docstring).

    ``None`` when the free run diverges, gives fewer than two distinct labels,
    or the classifier cannot be fitted (a solver failure).
    """
    sim, _ = free_run_modes(model, U, Y[: model.n_start])
    if not np.all(np.isfinite(sim)) or model.n_models < 2:
        return None
    reg = arx_regressors(U, sim, model.na, model.nb)
    keep = reg.t >= model.n_start - 1
    X, t = reg.X[keep], reg.t[keep]
    E = saturate(add_constant(X) @ model.theta_.T, model.limits) - Y[t + 1][:, None]
    labels = np.argmin(np.abs(E), axis=1)
    if np.unique(labels).size < 2:
        return None
    try:
        return clone(model.classifier_).fit(model.classifier_input(X), labels, model.n_models,
                                            sample_weight=misclassification_weights(E))
    except (SolverError, DataError) as exc:
        logger.info("refine_hard: the partition re-fit failed (%s); partition kept", exc)
        return None


def _split_holdout(U: np.ndarray, Y: np.ndarray, share: float, n0: int) -> tuple[tuple[np.ndarray, ...], ...]:
    """``((U_train, Y_train), (U_held, Y_held))``: the held-out tail is the last ``share`` of the record."""
    k = round(Y.shape[0] * (1.0 - share))
    if k < n0 + 2 or Y.shape[0] - k < 2:
        raise DataError(f"holdout={share:g} of {Y.shape[0]} samples leaves too few for training or held-out "
                        f"(need at least {n0 + 2} and 2 samples)")
    return (U[:k], Y[:k]), (U[k - n0 :], Y[k - n0 :])


def refine_hard(
    model: PWARX,
    u: Any,
    y: Any,
    *,
    rounds: int = 5,
    reg: float = 1e-4,
    max_iter: int = 100,
    stable_margin: float | None = None,
    validation: tuple[Any, Any] | None = None,
    holdout: float | None = None,
    repartition: bool = False,
    one_step_guard: bool = True,
    mode_retries: int = 0,
) -> HardRefineResult:
    """Refine the submodels of a hard model for its free-run error, partition fixed (module docstring).

    Parameters
    ----------
    model : PWARX
        A fitted hard model; not modified.
    u, y : array_like
        Training record (one output).
    rounds : int, default 5
        Largest number of rounds (mode sequence fixed, IPOPT, acceptance).
    reg : float, default 1e-4
        Weight of ``||theta - theta_start||^2``.
    max_iter : int, default 100
        IPOPT iterations per round.
    stable_margin : float, optional
        Keep every submodel's AR part within spectral radius ``1 - stable_margin``
        (the start is projected onto that set first).
    validation : (u_val, y_val), optional
        Held-out record: no step that raises its free-run cost is accepted,
        and the rounds stop at the first round without an acceptable step
        (module docstring); the start is returned when no step is acceptable.
    holdout : float, optional
        Instead of ``validation``: the last ``holdout`` share (in (0, 0.5])
        of the record is the held-out record and only the rest is trained on.
    repartition : bool, default False
        Also re-fit the partition to the free run's best submodels after
        every round (module docstring); otherwise the partition is fixed.
    one_step_guard : bool, default True
        With a held-out record, also reject a step that raises the product of
        the held-out free-run and one-step prediction errors (module
        docstring); no effect without one.
    mode_retries : int, default 0
        Re-solves of a round whose every step is rejected, each with the mode
        sequence of the previous solve's full step (module docstring).

    Returns
    -------
    HardRefineResult

    Raises
    ------
    TypeError
        If ``model`` is not a fitted PWARX, or ``validation`` is not a pair.
    ValueError
        If both ``validation`` and ``holdout`` are given, or ``holdout`` is out of range.
    DataError
        On bad records.
    """
    t0 = time.perf_counter()
    if not isinstance(model, PWARX):
        raise TypeError(f"model must be a fitted pwaopt.PWARX, got {type(model).__name__}")
    model._check_fitted()
    smooth = SmoothPWARX.from_pwarx(model)
    U, Y = check_record(smooth, u, y)
    rounds = check_int(rounds, "rounds", minimum=1)
    reg = check_real(reg, "reg", minimum=0.0)
    max_iter = check_int(max_iter, "max_iter", minimum=1)
    mode_retries = check_int(mode_retries, "mode_retries", minimum=0)
    for name, flag in (("repartition", repartition), ("one_step_guard", one_step_guard)):
        if not isinstance(flag, (bool, np.bool_)):
            raise TypeError(f"{name} must be True or False, got {type(flag).__name__}")
    if validation is not None and holdout is not None:
        raise ValueError("give validation=(u, y) or holdout=share, not both")
    if validation is not None:
        if not isinstance(validation, (tuple, list)) or len(validation) != 2:
            raise TypeError(f"validation must be a (u, y) pair or None, got {type(validation).__name__}")
        held_out = check_record(smooth, validation[0], validation[1], held_out=True)
    elif holdout is not None:
        share = check_real(holdout, "holdout", minimum=0.0, strict=True)
        if share > 0.5:
            raise ValueError(f"holdout must be a share in (0, 0.5], got {share:g}")
        (U, Y), held_out = _split_holdout(U, Y, share, model.n_start)
        check_samples_per_model(Y.shape[0] - model.n_start, model.n_models, model.regressor_layout.n_phi,
                                what=f"the training part of holdout={share:g}", startup=model.n_start)
    else:
        held_out = None
    stab = None
    theta = model.theta_.ravel().copy()
    if stable_margin is not None:
        stab = StableParameters(model.n_models, model.regressor_layout.n_phi, model.na, theta.size, stable_margin)
        theta = stab.to_p(stab.to_q(theta))
    start = _with_theta(model, theta)
    n0 = model.n_start

    def costs(m: PWARX) -> tuple[float, float, float]:
        """Training free-run, held-out free-run and held-out one-step costs (NaN without a held-out record)."""
        if held_out is None:
            return simulation_cost(m, U, Y), float("nan"), float("nan")
        return simulation_cost(m, U, Y), simulation_cost(m, *held_out), one_step_cost(m, *held_out)

    rejections = dict.fromkeys(REJECTIONS, 0)

    def acceptable(c: tuple[float, float, float], ref: tuple[float, float, float]) -> bool:
        """The acceptance test of the module docstring; a failure is counted under its first failed test."""
        failed = [not c[0] < ref[0], held_out is not None and not c[1] <= ref[1],
                  held_out is not None and one_step_guard and not c[1] * c[2] <= ref[1] * ref[2]]
        for name, bad in zip(REJECTIONS, failed, strict=True):
            if bad:
                rejections[name] += 1
                return False
        return True

    current, J = start, costs(start)
    J0 = J
    given = J[:2] if stab is None else (simulation_cost(model, U, Y),
                                        J[1] if held_out is None else simulation_cost(model, *held_out))
    history, val_history = [J[0]], [J[1]]
    n_round = n_parts = 0
    for n_round in range(1, rounds + 1):
        _, sigma = free_run_modes(current, U, Y[:n0])
        if np.any(sigma < 0):
            logger.info("refine_hard: the free run diverges; modes after it are taken as mode 0")
        moved = False
        for attempt in range(mode_retries + 1):
            new = _round(current, U, Y, sigma, current.theta_.ravel(), reg, max_iter, stab)
            # with a margin, halved in the reflection coefficients: the stable AR parts are a box there,
            # not a convex set in theta (na >= 3), so halving in theta could leave the margin
            now = current.theta_.ravel() if stab is None else stab.to_q(current.theta_.ravel())
            step = new - now if stab is None else stab.to_q(new) - now
            for h in range(HALVINGS + 1):
                if stab is None:
                    theta = now + step / 2**h
                else:
                    theta = new if h == 0 else np.asarray(stab.to_p(now + step / 2**h), dtype=float).ravel()
                cand = _with_theta(current, theta)
                Jc = costs(cand)
                if acceptable(Jc, J):
                    current, J, moved = cand, Jc, True
                    history.append(J[0])
                    val_history.append(J[1])
                    break
            if moved or attempt == mode_retries:
                break
            _, sigma = free_run_modes(_with_theta(current, new), U, Y[:n0])  # the modes the full step visits
        if repartition:
            clf = _simulated_partition(current, U, Y)
            cand = None if clf is None else _with_theta(current, current.theta_.ravel(), clf)
            Jc = costs(cand) if cand is not None else None
            if Jc is not None and acceptable(Jc, J):
                current, J, moved = cand, Jc, True
                history.append(J[0])
                val_history.append(J[1])
                n_parts += 1
        if not moved:
            break
    return HardRefineResult(
        model=current, start=start, initial_cost=float(history[0]), final_cost=float(J[0]),
        cost_history=np.asarray(history), initial_validation_cost=float(val_history[0]),
        validation_cost=float(J[1]), validation_history=np.asarray(val_history if held_out is not None else []),
        given_cost=given[0], given_validation_cost=given[1], initial_one_step_cost=float(J0[2]), one_step_cost=float(J[2]), accepted=len(history) > 1,
        rejections=rejections, rounds=n_round, repartitions=n_parts, seconds=time.perf_counter() - t0,
    )


@dataclass(frozen=True)
class AnnealResult:
    """Outcome of :func:`anneal`.

    Attributes
    ----------
    model : PWARX
        The hard limit of the chosen stage.
    smooth : SmoothPWARX
        The smooth model of the chosen stage.
    stages : list of dict
        One per temperature: ``temperature``, ``smooth_cost``, ``hard_cost``
        (training free-run mean squared error), ``smooth_validation``,
        ``hard_validation`` (held-out, NaN without ``validation``), ``iterations``, ``seconds``.
    chosen : int
        Index of the chosen stage.
    results : list of RefineResult
    seconds : float
    """

    model: PWARX
    smooth: SmoothPWARX
    stages: list[dict[str, Any]]
    chosen: int
    results: list[RefineResult] = field(repr=False)
    seconds: float


def anneal(
    model: PWARX | SmoothPWARX,
    u: Any,
    y: Any,
    *,
    temperatures: tuple[float, ...] = TEMPERATURES,
    validation: tuple[Any, Any] | None = None,
    **refine_options: Any,
) -> AnnealResult:
    """Temperature continuation of :func:`refine`, ending in a hard model (module docstring).

    Parameters
    ----------
    model : PWARX or SmoothPWARX
        Start (a hard model is smoothed at the first temperature).
    u, y : array_like
        Training record.
    temperatures : tuple of float, default (1, 0.3, 0.1, 0.03)
        Decreasing positive temperatures.
    validation : (u_val, y_val), optional
        Held-out record: used to choose the stage (its hard model's free-run
        cost) and, passed on to :func:`refine`, for early stopping.
    **refine_options
        Options of :func:`refine` (``reg``, ``max_iter``, ``hessian``, ...).

    Returns
    -------
    AnnealResult
    """
    t0 = time.perf_counter()
    temps = tuple(check_real(t, "temperatures", minimum=0.0, strict=True) for t in temperatures)
    if not temps or any(b >= a for a, b in itertools.pairwise(temps)):
        raise ValueError(f"temperatures must be a non-empty decreasing sequence, got {temperatures!r}")
    if "temperature" in refine_options:
        raise TypeError("anneal takes temperatures=..., not temperature=")
    current: PWARX | SmoothPWARX = model
    stages: list[dict[str, Any]] = []
    results: list[RefineResult] = []
    if validation is not None:
        Uv, Yv = validation[0], validation[1]
    for tau in temps:
        ts = time.perf_counter()
        res = refine(current, u, y, temperature=tau, validation=validation, **refine_options)
        hard = res.pwarx
        row = {"temperature": tau, "smooth_cost": simulation_cost(res.model, u, y),
               "hard_cost": simulation_cost(hard, u, y), "smooth_validation": float("nan"),
               "hard_validation": float("nan"), "iterations": res.iterations, "seconds": time.perf_counter() - ts}
        if validation is not None:
            row["smooth_validation"] = simulation_cost(res.model, Uv, Yv)
            row["hard_validation"] = simulation_cost(hard, Uv, Yv)
        stages.append(row)
        results.append(res)
        current = res.model
    key = "hard_validation" if validation is not None else "hard_cost"
    chosen = int(np.argmin([s[key] for s in stages]))
    if not np.isfinite(stages[chosen][key]):
        raise DataError("every stage's hard model diverges in free run")
    return AnnealResult(model=results[chosen].pwarx, smooth=results[chosen].model, stages=stages, chosen=chosen,
                        results=results, seconds=time.perf_counter() - t0)
