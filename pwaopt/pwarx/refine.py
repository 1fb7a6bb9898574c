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
optional.  The NLP is solved by IPOPT (CasADi ``nlpsol`` through
:func:`pwaopt.solvers.plugins.nlp_solver`, limited-memory Hessian by
default), silently; a solver failure gives a
:class:`~pwaopt.exceptions.ConvergenceWarning`, and a result whose
(single-shooting) cost is above the starting cost is rejected, so the cost
``refine`` minimises never increases.

The NLP is a :class:`~pwaopt.pwarx.refine_problem.RefineProblem`, built once
(graph, solver, bounds) and solved once per start: :func:`refine` builds it,
solves it from the starting model and from ``n_starts - 1`` perturbed starts,
keeps the best run and post-processes it into a :class:`RefineResult`.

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

import numpy as np

from pwaopt._validation import as_generator, check_int, check_real
from pwaopt.exceptions import ConvergenceWarning
from pwaopt.pwarx.estimator import PWARX
from pwaopt.pwarx.refine_problem import (
    DEFAULT_SEGMENT_LENGTH,
    HESSIANS,
    MAX_REFINE_WORK,
    RefineProblem,
    RefineRun,
    check_record,
    simulation_cost,
)
from pwaopt.pwarx.smooth import SmoothPWARX

__all__ = [
    "DEFAULT_SEGMENT_LENGTH",
    "HESSIANS",
    "MAX_REFINE_WORK",
    "RefineProblem",
    "RefineResult",
    "check_record",
    "refine",
    "simulation_cost",
]

logger = logging.getLogger(__name__)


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
    max_work: float | None = None,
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
    max_work : float, optional
        Largest accepted work of one IPOPT iteration (CasADi instructions per
        model step x simulated steps x Jacobian sweeps); default
        :data:`MAX_REFINE_WORK` (1e8, about two minutes per refinement of the
        default length on a 2-core machine).

    Returns
    -------
    RefineResult

    Raises
    ------
    TypeError
        If ``model`` is neither a PWARX nor a SmoothPWARX, or an option has the wrong type.
    DataError
        On bad records (NaN, lengths, shapes, too short, fewer regressor rows per
        submodel than its parameters).
    ValueError
        On bad options (non-positive temperature, segments out of range,
        ``lo >= hi``, unknown Hessian).
    SizeLimitError
        When one IPOPT iteration would exceed ``max_work`` (an RBF-SVM gate
        evaluates every support vector at every step; an MLP gate on
        thousands of samples); the message names the faster options.

    Warns
    -----
    ConvergenceWarning
        If IPOPT does not report success (e.g. iteration limit: raise
        ``max_iter``; not when ``patience`` stopped it), or the solution did
        not lower the cost (the held-out cost, with ``validation``) and the
        starting model was kept.
    """
    t_start = time.perf_counter()
    smooth = _smooth_start(model, temperature)
    n_starts = check_int(n_starts, "n_starts", minimum=1)
    start_scale = check_real(start_scale, "start_scale", minimum=0.0)
    problem = RefineProblem(smooth, u, y, segments=segments, reg=reg, output_bounds=output_bounds,
                            max_iter=max_iter, tol=tol, refine_gate=refine_gate, refine_initial=refine_initial,
                            hessian=hessian, validation=validation, patience=patience,
                            stable_margin=stable_margin,
                            max_work=MAX_REFINE_WORK if max_work is None else max_work)
    rng = as_generator(random_state)
    runs: list[RefineRun] = []
    for run in range(n_starts):
        result = problem.solve(problem.p_start if run == 0 else problem.perturbed_start(rng, start_scale))
        logger.info("refine run %d: %s, %d iterations, cost %.6g -> %.6g, held-out %.6g -> %.6g",
                    run, result.status, result.iterations, problem.initial_cost, result.cost,
                    problem.initial_validation_cost, result.key if problem.has_validation else float("nan"))
        runs.append(result)
    return _result(problem, min(runs, key=lambda r: r.key), t_start)  # the first of the lowest keys


def _smooth_start(model: PWARX | SmoothPWARX, temperature: float | None) -> SmoothPWARX:
    """The smooth model at the refinement temperature (the model's own, or 1.0 for a hard model)."""
    if isinstance(model, PWARX):
        return SmoothPWARX.from_pwarx(model, 1.0 if temperature is None else temperature)
    if isinstance(model, SmoothPWARX):
        return model if temperature is None else model.with_temperature(temperature)
    raise TypeError(f"model must be a PWARX or a SmoothPWARX, got {type(model).__name__}")


def _result(problem: RefineProblem, best: RefineRun, t_start: float) -> RefineResult:
    """The :class:`RefineResult` of the kept run: acceptance, warnings, free-run RMS errors."""
    validating = problem.has_validation
    if not best.success and not best.stopped_early:
        warnings.warn(
            f"IPOPT stopped with status {best.status!r} after {best.iterations} iterations; the model is "
            "refined only as far as it got (raise max_iter, loosen tol, or use more segments)",
            ConvergenceWarning,
            stacklevel=3,
        )
    smooth, U, Y, n0 = problem.start, problem.U, problem.Y, problem.n0
    initial_cost = problem.initial_cost
    accepted = bool(best.parameters is not None and np.isfinite(best.cost) and best.cost <= initial_cost)
    if accepted:
        refined = smooth.with_parameters(best.parameters)
        y_init, final_cost, chosen = best.y_init, best.cost, best.best_iteration
        val_final = problem.heldout_cost(best.parameters) if validating else float("nan")
    else:
        what = (f"held-out cost (start: {problem.initial_validation_cost:.6g})" if validating
                else f"simulation cost (start: {initial_cost:.6g})")
        warnings.warn(
            f"refinement did not lower the {what}: the starting model is returned (try more "
            "segments, a larger reg or another temperature)",
            ConvergenceWarning,
            stacklevel=3,
        )
        refined, y_init, final_cost, chosen = smooth, Y[:n0].copy(), initial_cost, -1
        val_final = problem.initial_validation_cost
    T = Y.shape[0]
    rmse0 = float(np.sqrt(initial_cost * T / max(T - n0, 1)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = refined.simulate(U, y_init)
    rmse1 = float(np.sqrt(np.mean((sim[n0:] - Y[n0:]) ** 2))) if np.all(np.isfinite(sim)) else float("inf")
    seconds = time.perf_counter() - t_start
    logger.info("refine: %d segments, %d iterations, %.1f s, status %s, RMS %.4g -> %.4g",
                problem.segments, best.iterations, seconds, best.status, rmse0, rmse1)
    return RefineResult(
        model=refined, start=smooth, y_init=y_init, initial_cost=float(initial_cost),
        final_cost=float(final_cost), initial_rmse=rmse0, final_rmse=rmse1, cost_history=best.cost_history,
        iterations=best.iterations, seconds=seconds, status=best.status, success=best.success,
        accepted=accepted, temperature=float(smooth.temperature), segments=int(problem.segments),
        max_gap=best.max_gap, initial_validation_cost=float(problem.initial_validation_cost),
        validation_cost=float(val_final), validation_history=best.validation_history,
        best_iteration=int(chosen), stopped_early=best.stopped_early,
    )
