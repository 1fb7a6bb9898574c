"""Discrete PID baseline (Table 4.1 of the thesis) and its tuning on a plant model.

The thesis compares its PWARX controller on the robotic arm with "a PID-type
controller [whose] parameters are properly tuned" (section 4.5.1) without
giving the gains.  :func:`tune_pid` tunes them the same way for every run:
it minimises the tracking-error variance of the closed loop on the plant
model and the reference with :func:`scipy.optimize.minimize` (Nelder-Mead).

The law, in positional form with conditional integration (anti-windup)::

    e(t) = r(t) - y(t)
    u(t) = u_offset + kp e(t) + ki ts sum_{k <= t} e(k) + kd (e(t) - e(t-1)) / ts

clipped to ``u_bounds``; the integral is not updated when the clipped
output is saturated in the direction of the error.  With ``preview=True``
the controller uses r(t+1) in place of r(t) (one sample of reference
preview, which the one-step-ahead controller also has).
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize

from pwaopt._validation import check_int, check_real
from pwaopt.exceptions import DivergenceWarning

__all__ = ["PID", "PIDStep", "tune_pid"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class PIDStep:
    """What one :meth:`PID.step` did (``mode`` is -1: a PID has no modes)."""

    u: float
    mode: int = -1
    feasible: bool = True


class PID:
    """Discrete PID controller with the :class:`~pwaopt.control.OneStepAhead` stepping interface.

    Parameters
    ----------
    kp, ki, kd : float
        Proportional, integral and derivative gains.
    ts : float, default 1.0
        Sampling time.
    u_offset : float, default 0.0
        Constant added to the output (the input that holds the plant at rest).
    u_bounds : (lower, upper), optional
        Output limits.
    preview : bool, default False
        Use r(t+1) instead of r(t) in the error.
    """

    history_length = 1

    def __init__(
        self,
        kp: float,
        ki: float = 0.0,
        kd: float = 0.0,
        *,
        ts: float = 1.0,
        u_offset: float = 0.0,
        u_bounds: tuple[float, float] | None = None,
        preview: bool = False,
    ) -> None:
        self.kp = check_real(kp, "kp")
        self.ki = check_real(ki, "ki")
        self.kd = check_real(kd, "kd")
        self.ts = check_real(ts, "ts", minimum=0.0, strict=True)
        self.u_offset = check_real(u_offset, "u_offset")
        if u_bounds is None:
            self._lo, self._hi = -math.inf, math.inf
        else:
            lo, hi = (float(v) for v in u_bounds)
            if not lo <= hi:
                raise ValueError(f"u_bounds: lower must be <= upper, got {u_bounds!r}")
            self._lo, self._hi = lo, hi
        self.u_bounds = u_bounds
        if not isinstance(preview, (bool, np.bool_)):
            raise TypeError(f"preview must be True or False, got {preview!r}")
        self.preview = bool(preview)
        self.reset()

    def reset(self) -> None:
        """Clear the integral, the previous error and the stored reference."""
        self._integral = 0.0
        self._e_prev: float | None = None
        self._r_now: float | None = None
        self.last_step: PIDStep | None = None

    def step(self, y_history: Any, u_history: Any, r_next: float) -> float:
        """Compute u(t) from y(t) (the last entry of ``y_history``) and the reference.

        ``u_history`` is not used.  Without preview, r(t) is the ``r_next``
        of the previous call (the first call uses its own ``r_next``).
        """
        ys = np.asarray(y_history, dtype=float).reshape(-1)
        if ys.size == 0:
            from pwaopt.exceptions import DataError

            raise DataError("y_history needs at least 1 output (y(t)), got 0")
        y = float(ys[-1])
        r_next = float(r_next)
        if not (math.isfinite(y) and math.isfinite(r_next)):
            from pwaopt.exceptions import DataError

            raise DataError(f"PID needs finite y(t) and r_next, got y={y}, r_next={r_next}")
        r = r_next if (self.preview or self._r_now is None) else self._r_now
        self._r_now = r_next
        e = r - y
        de = 0.0 if self._e_prev is None else (e - self._e_prev) / self.ts
        integral = self._integral + e * self.ts
        raw = self.u_offset + self.kp * e + self.ki * integral + self.kd * de
        u = min(max(raw, self._lo), self._hi)
        if u == raw or (u > raw) == (e > 0):  # not saturated against the error
            self._integral = integral
        self._e_prev = e
        self.last_step = PIDStep(u)
        return u


def tune_pid(
    plant: Any,
    reference: Any,
    *,
    ts: float | None = None,
    u_offset: float = 0.0,
    u_bounds: tuple[float, float] | None = None,
    x0: Any = None,
    u_init: Any = 0.0,
    preview: bool = False,
    start: tuple[float, float, float] = (0.5, 0.1, 0.0),
    maxiter: int = 300,
    skip: int = 1,
) -> PID:
    """Tune the gains of a :class:`PID` on ``plant`` by minimising the tracking-error variance.

    Parameters
    ----------
    plant : pwaopt.plant.Plant
        Plant model simulated in the loop.
    reference : array_like of shape (T,)
        Reference to track (``reference[t]`` is the desired y[t]).
    ts : float, optional
        Sampling time; default ``plant.ts``.
    u_offset, u_bounds, preview
        Passed to :class:`PID`.
    x0, u_init
        Passed to :func:`pwaopt.control.closed_loop.closed_loop`.
    start : (kp, ki, kd)
        Initial gains of Nelder-Mead.
    maxiter : int, default 300
        Maximum Nelder-Mead iterations.
    skip : int, default 1
        Samples left out of the variance at the start.

    Returns
    -------
    PID
        The tuned controller; ``tuned_variance_`` holds the variance reached.
    """
    from pwaopt.control.closed_loop import closed_loop

    maxiter = check_int(maxiter, "maxiter", minimum=1)
    ts = float(plant.ts) if ts is None else check_real(ts, "ts", minimum=0.0, strict=True)
    ref = np.asarray(reference, dtype=float)
    penalty = 1e6 * (1.0 + float(np.var(ref)))

    def make(gains: np.ndarray) -> PID:
        return PID(*map(float, gains), ts=ts, u_offset=u_offset, u_bounds=u_bounds, preview=preview)

    def objective(gains: np.ndarray) -> float:
        if not np.all(np.isfinite(gains)):
            return penalty
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", DivergenceWarning)  # a diverging candidate is penalised, not reported
            try:
                res = closed_loop(plant, make(gains), ref, x0=x0, u_init=u_init)
            except (ValueError, ArithmeticError, RuntimeError):
                return penalty
            err = res.error[skip:]
            if not np.all(np.isfinite(err)) or np.max(np.abs(err)) > 1e3 * (1.0 + np.ptp(ref)):
                return penalty
            return float(np.var(err))

    x_start = np.asarray(start, dtype=float)
    # bad inputs (reference, x0, u_init, start) fail here, not as penalised candidates of the search;
    # a start whose loop diverges or fails numerically is only a poor start
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", DivergenceWarning)
        try:
            closed_loop(plant, make(x_start), ref, x0=x0, u_init=u_init)
        except (ArithmeticError, RuntimeError):
            pass
    simplex = np.vstack([x_start] + [x_start + np.eye(3)[k] * max(0.2, abs(x_start[k])) for k in range(3)])
    opt = minimize(
        objective,
        x_start,
        method="Nelder-Mead",
        options={"maxiter": maxiter, "xatol": 1e-4, "fatol": 1e-9, "initial_simplex": simplex},
    )
    pid = make(opt.x)
    pid.tuned_variance_ = float(opt.fun)
    logger.info("tuned PID gains kp=%.4g ki=%.4g kd=%.4g, variance %.4g", *opt.x, opt.fun)
    return pid
