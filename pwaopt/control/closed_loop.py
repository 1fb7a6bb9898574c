"""Closed-loop simulation of a plant under a controller stepped once per sample.

Timing convention (the project's, for every controller): ``reference[t]`` is the desired ``y[t]``; at
time ``t`` the controller sees the outputs up to ``y[t]``, the inputs up to
``u[t-1]`` and ``reference[t+1]``, and returns ``u[t]``, which the plant
applies to produce ``y[t+1]``.  At the last step there is no
``reference[T]``; the controller gets ``reference[T-1]`` again, so that
every array of the result shares the reference's length.

Before ``t = 0`` the plant is taken to be at rest: past outputs equal the
first measured output ``y[0]`` and past inputs equal ``u_init``.

Size guard: a run of more than :data:`pwaopt.limits.MAX_STEPS` samples is
refused before anything is allocated (``max_steps`` raises the limit); the
run holds about :data:`pwaopt.limits.BYTES_PER_STEP` bytes per sample and input.

Divergence rule (:func:`pwaopt._validation.divergence_bound`): the loop is
declared diverged at the first sample ``t`` with ``|y(t)|`` above 1e3 times
the largest of ``max |reference|`` and ``|y(0)|`` (1e3 when both are 0), or
``divergence_bound`` when given.  A :class:`~pwaopt.exceptions.DivergenceWarning`
names that sample and the run stops there, as a diverging free run does: the
arrays keep the reference's length, ``y`` holds the measured value at that
sample and NaN after it, ``u`` and ``step_seconds`` are NaN from it on, and
``ClosedLoopResult.diverged_at`` records it (going on would only feed
overflowing values to the controller and the plant).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from pwaopt._validation import (
    as_array,
    as_generator,
    check_int,
    check_limit,
    check_real,
    format_bytes,
    mode_sequence,
)
from pwaopt._validation import divergence_bound as divergence_rule
from pwaopt.control.checks import sized_vector
from pwaopt.exceptions import DataError, DivergenceWarning, SolverError
from pwaopt.limits import BYTES_PER_STEP, MAX_STEPS
from pwaopt.plant import is_randomly_switched

__all__ = ["ClosedLoopResult", "closed_loop"]

#: History handed to a controller that does not declare ``history_length``.
DEFAULT_HISTORY = 8


def _frozen(a: Any, dtype: Any = float) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class ClosedLoopResult:
    """Record of a closed-loop run; every array has the reference's length ``T``.

    Attributes
    ----------
    y : ndarray of shape (T,)
        Measured outputs y(0..T-1) (measurement noise included); NaN after
        ``diverged_at``.
    u : ndarray of shape (T,) or (T, n_u)
        Inputs u(0..T-1); u[t] was chosen at time t for reference[t+1]; NaN
        from ``diverged_at`` on.
    mode : ndarray of int, shape (T,)
        Model mode the controller used at each step (-1 for controllers
        without modes, e.g. PID).
    plant_mode : ndarray of int, shape (T,), or None
        The plant's active subsystem (switched and piecewise-affine plants).
    feasible : ndarray of bool, shape (T,)
        False where the controller used its fallback rule (Methods III/IV).
    step_seconds : ndarray of shape (T,)
        Wall-clock time of each ``controller.step`` call (NaN for steps not run).
    reference : ndarray of shape (T,)
        The reference; ``reference[t]`` is the desired ``y[t]``.
    diverged_at : int or None
        The first sample past the divergence bound, where the run stopped
        (see the module docstring); ``None`` if it stayed within the bound.
    """

    y: np.ndarray
    u: np.ndarray
    mode: np.ndarray
    plant_mode: np.ndarray | None
    feasible: np.ndarray
    step_seconds: np.ndarray
    reference: np.ndarray
    diverged_at: int | None = None

    def __post_init__(self) -> None:
        arrays = {
            "y": _frozen(self.y),
            "u": _frozen(self.u),
            "mode": _frozen(self.mode, int),
            "feasible": _frozen(self.feasible, bool),
            "step_seconds": _frozen(self.step_seconds),
            "reference": _frozen(self.reference),
        }
        if self.plant_mode is not None:
            arrays["plant_mode"] = _frozen(self.plant_mode, int)
        T = arrays["reference"].shape[0]
        for name, arr in arrays.items():
            if arr.ndim == 0 or arr.shape[0] != T:
                raise DataError(f"{name} must have {T} rows like reference, got shape {arr.shape}")
            object.__setattr__(self, name, arr)

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``reference - y``, shape (T,)."""
        return self.reference - self.y

    def tracking_error_variance(self, start: int = 1) -> float:
        """Variance of the tracking error from sample ``start`` on (y[0] is not controlled).

        This is the measure of Table 4.1.  NaN when the run diverged (``y``
        holds NaN after ``diverged_at``), as for the other error measures.
        """
        with np.errstate(over="ignore", invalid="ignore"):
            return float(np.var(self.error[start:]))

    def rms_error(self, start: int = 1) -> float:
        """Root-mean-square tracking error from sample ``start`` on, ``sqrt(mean(e(t)^2))``."""
        with np.errstate(over="ignore", invalid="ignore"):
            return float(np.sqrt(np.mean(self.error[start:] ** 2)))

    def max_abs_error(self, start: int = 1) -> float:
        """Largest ``|reference(t) - y(t)|`` from sample ``start`` on."""
        return float(np.max(np.abs(self.error[start:])))

    @property
    def n_steps_run(self) -> int:
        """Steps the controller ran: ``T``, or ``diverged_at`` when the run stopped there."""
        return int(self.reference.shape[0]) if self.diverged_at is None else int(self.diverged_at)

    @property
    def max_abs_input(self) -> float:
        """Largest ``|u(t)|`` over the steps run (NaN when none ran)."""
        ran = self.n_steps_run
        return float(np.max(np.abs(self.u[:ran]))) if ran else float("nan")

    @property
    def n_mode_switches(self) -> int:
        """Number of changes of the controller's mode between consecutive steps run."""
        return int(np.count_nonzero(np.diff(self.mode[: self.n_steps_run])))

    @property
    def total_seconds(self) -> float:
        """Total controller time (of the steps run)."""
        return float(np.nansum(self.step_seconds))

    @property
    def mean_step_seconds(self) -> float:
        """Mean controller time per step (of the steps run)."""
        return float(np.nanmean(self.step_seconds)) if np.any(np.isfinite(self.step_seconds)) else float("nan")

    @property
    def n_infeasible(self) -> int:
        """Number of steps where the controller fell back to its fallback rule."""
        return int(np.count_nonzero(~self.feasible))


def closed_loop(
    plant: Any,
    controller: Any,
    reference: Any,
    *,
    noise: float = 0.0,
    random_state: Any = None,
    modes: Any = None,
    x0: Any = None,
    u_init: Any = 0.0,
    reset: bool = True,
    max_steps: int = MAX_STEPS,
    divergence_bound: float | None = None,
) -> ClosedLoopResult:
    """Simulate ``plant`` under ``controller`` tracking ``reference``.

    Parameters
    ----------
    plant : pwaopt.plant.Plant
        Single-output plant (``initial_state``, ``step``, ``output``,
        ``mode_of``, ``n_modes``, ``n_u``).
    controller : object
        Has ``step(y_history, u_history, r_next) -> u`` (e.g.
        :class:`pwaopt.control.OneStepAhead`, :class:`pwaopt.control.PID`);
        optionally ``reset()``, ``history_length`` and ``last_step`` (with
        ``mode`` and ``feasible``).
    reference : array_like of shape (T,)
        Desired outputs; ``reference[t]`` is the desired ``y[t]``.
    noise : float, default 0.0
        Standard deviation of white Gaussian measurement noise on y (seen
        by the controller and recorded).
    random_state : None, int or numpy.random.Generator
        Source of the random modes of a randomly switched plant (drawn
        first, equiprobable) and of the noise.
    modes : array_like of int, shape (T,), optional
        The switching signal of a randomly switched plant (from 0).
    x0 : array_like, optional
        Initial plant state; default ``plant.initial_state()``.
    u_init : float or array_like of shape (n_u,), default 0.0
        Input taken as applied before t = 0 (the plant at rest), e.g. pi for
        the robotic arm held upright.
    reset : bool, default True
        Call ``controller.reset()`` first.
    max_steps : int, default MAX_STEPS (10**6)
        Longest reference accepted (checked before anything is allocated).
    divergence_bound : float, optional
        ``|y|`` above which the loop is declared diverged; default 1e3 times
        ``max(max |reference|, |y(0)|)`` (see the module docstring).

    Returns
    -------
    ClosedLoopResult

    Warns
    -----
    DivergenceWarning
        At the first sample past the divergence bound, where the run stops.

    Raises
    ------
    SizeLimitError
        If the reference is longer than ``max_steps``.
    TypeError
        If the plant or the controller lacks the needed methods.
    DataError
        On a NaN/inf or wrongly shaped reference, bad ``modes``.
    ValueError
        On a multi-output plant, ``modes`` for a plant that is not randomly
        switched, or modes out of range.
    SolverError
        If the controller returns a non-finite input.
    """
    for attr in ("initial_state", "step", "output", "n_u"):
        if not hasattr(plant, attr):
            raise TypeError(f"plant must implement pwaopt.plant.Plant (no {attr!r}), got {type(plant).__name__}")
    if not callable(getattr(controller, "step", None)):
        raise TypeError(
            f"controller must have a step(y_history, u_history, r_next) method, got {type(controller).__name__}"
        )
    max_steps = check_int(max_steps, "max_steps", minimum=1)
    n_ref = int(np.shape(reference)[0]) if np.ndim(reference) else 1
    n_bytes = n_ref * BYTES_PER_STEP * max(1, int(plant.n_u))
    check_limit(n_ref, max_steps, f"closed_loop: a reference of {n_ref} steps (about {format_bytes(n_bytes)})",
                "max_steps (pwaopt control --max-steps)")
    if divergence_bound is not None:
        divergence_bound = check_real(divergence_bound, "divergence_bound", minimum=0.0, strict=True)
    ref = as_array(reference, "reference", ndim=(1, 2))
    if ref.ndim == 2:
        if ref.shape[1] != 1:
            raise DataError(f"reference must have shape (T,) or (T, 1), got {ref.shape}")
        ref = ref[:, 0]
    T = ref.shape[0]
    if T < 1:
        raise DataError("reference needs at least 1 sample, got 0")
    noise = check_real(noise, "noise", minimum=0.0)
    n_u = int(plant.n_u)
    if int(getattr(plant, "n_y", 1)) != 1:
        raise ValueError(f"closed_loop needs a single-output plant, got n_y={plant.n_y}")
    rng = as_generator(random_state)
    random_switch = is_randomly_switched(plant)
    if random_switch:
        sig = mode_sequence(modes, T, int(plant.n_modes), rng, like="reference")
    elif modes is not None:
        raise ValueError(f"modes applies only to randomly switched plants; {type(plant).__name__} sets its own mode")
    else:
        sig = None
    state_switched = plant.n_modes is not None and not random_switch
    u0 = sized_vector(u_init, "u_init", n_u, "input", scalar_ok=True)

    if reset and callable(getattr(controller, "reset", None)):
        controller.reset()
    P = int(getattr(controller, "history_length", DEFAULT_HISTORY))
    x = plant.initial_state() if x0 is None else np.array(x0, dtype=float)

    def measure(state: np.ndarray) -> float:
        yv = float(np.asarray(plant.output(state), dtype=float).reshape(-1)[0])
        return yv + noise * float(rng.standard_normal()) if noise > 0 else yv

    ybuf = np.full(P + T, np.nan)
    ubuf = np.full((P + T, n_u), np.nan)
    ubuf[:P] = u0
    mode = np.full(T, -1, dtype=int)
    feasible = np.ones(T, dtype=bool)
    plant_mode = np.full(T, -1, dtype=int) if (random_switch or state_switched) else None
    seconds = np.full(T, np.nan)
    single = n_u == 1
    bound = divergence_bound
    diverged_at = None
    for t in range(T):
        yt = measure(x)
        if t == 0:
            ybuf[: P + 1] = yt
            if bound is None:
                bound = divergence_rule(ref, yt)
        else:
            ybuf[P + t] = yt
        if not abs(yt) <= bound:
            diverged_at = t
            warnings.warn(
                f"closed loop diverged at sample t={t}: |y(t)| = {abs(yt):.3g} exceeds the bound {bound:.3g} "
                f"({'given' if divergence_bound is not None else '1e3 x max(|reference|, |y(0)|)'}); "
                f"the run stops (y after t={t} and u from t={t} on are NaN)",
                DivergenceWarning,
                stacklevel=2,
            )
            break
        r_next = ref[t + 1] if t + 1 < T else ref[T - 1]
        y_hist = ybuf[t : P + t + 1]
        u_hist = ubuf[t : P + t, 0] if single else ubuf[t : P + t]
        start = time.perf_counter()
        ut = controller.step(y_hist, u_hist, r_next)
        seconds[t] = time.perf_counter() - start
        uv = np.asarray(ut, dtype=float).reshape(-1)
        if uv.shape != (n_u,) or not np.all(np.isfinite(uv)):
            raise SolverError(f"controller returned u(t)={ut!r} at t={t}: expected {n_u} finite value(s)")
        ubuf[P + t] = uv
        info = getattr(controller, "last_step", None)
        if info is not None:
            mode[t] = int(getattr(info, "mode", -1))
            feasible[t] = bool(getattr(info, "feasible", True))
        if random_switch:
            plant_mode[t] = sig[t]
            x = plant.step(x, uv, mode=int(sig[t]))
        else:
            if state_switched:
                m = plant.mode_of(x, uv)
                plant_mode[t] = -1 if m is None else int(m)
            x = plant.step(x, uv)
    u_out = ubuf[P:, 0].copy() if single else ubuf[P:].copy()
    return ClosedLoopResult(
        y=ybuf[P:].copy(),
        u=u_out,
        mode=mode,
        plant_mode=plant_mode,
        feasible=feasible,
        step_seconds=seconds,
        reference=ref,
        diverged_at=diverged_at,
    )
