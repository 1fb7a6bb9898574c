"""Numerical kernels shared by the hard and the smooth PWARX models.

The one-step predictor of a record, the free-run loop (the gate is passed
in: argmax for :class:`~pwaopt.pwarx.PWARX`, softmax for
:class:`~pwaopt.pwarx.SmoothPWARX`), the checks of their arguments, and
the CasADi selection and saturation of a prediction.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from typing import Any

import casadi as ca
import numpy as np

from pwaopt._validation import as_array, as_signal
from pwaopt.exceptions import DataError, SimulationDivergedWarning
from pwaopt.pwarx.layout import RegressorLayout
from pwaopt.regressors import arx_regressors

__all__ = [
    "DIVERGENCE_LIMIT",
    "argmax_select",
    "check_free_run",
    "check_regressors",
    "check_theta",
    "free_run",
    "predict_record",
    "saturate",
]

#: A free run is declared diverged when ``|y|`` exceeds this (before float overflow).
DIVERGENCE_LIMIT = 1e150


def argmax_select(scores: Any, values: Sequence[Any]) -> Any:
    """CasADi expression of ``values[argmax(scores)]`` (first index on ties, as numpy)."""
    best = scores[0]
    out = values[0]
    for j in range(1, len(values)):
        better = scores[j] > best
        out = ca.if_else(better, values[j], out)
        best = ca.if_else(better, scores[j], best)
    return out


def saturate(value: Any, limits: tuple[float, float]) -> Any:
    """``min(hi, max(lo, value))`` of a number, a numpy array or a CasADi expression.

    ``limits`` is a pair from :func:`~pwaopt._validation.check_limits`
    (infinite sides are no limit).
    """
    lo, hi = limits
    if isinstance(value, (ca.SX, ca.MX, ca.DM)):
        if lo > -np.inf:
            value = ca.fmax(value, lo)
        return ca.fmin(value, hi) if hi < np.inf else value
    return np.clip(value, lo, hi)


def check_theta(theta: Any, layout: RegressorLayout) -> np.ndarray:
    """``theta`` as an (N, n_phi) array, N >= 1, or a :class:`DataError` naming the orders."""
    th = as_array(theta, "theta", ndim=2)
    if th.shape[0] < 1 or th.shape[1] != layout.n_phi:
        raise DataError(
            f"theta must have shape (N, {layout.n_phi}) for na={layout.na}, nb={layout.nb}, "
            f"n_u={layout.n_u}, got {th.shape}"
        )
    return th


def check_regressors(X: Any, layout: RegressorLayout) -> np.ndarray:
    """Standard regressor rows ``X`` as an (n, n_x) array, or a :class:`DataError`."""
    X = as_array(X, "X", ndim=2)
    if X.shape[1] != layout.n_x:
        raise DataError(f"X must have {layout.n_x} columns (the regressor x(t)), got shape {X.shape}")
    return X


def predict_record(model: Any, u: Any, y: Any) -> np.ndarray:
    """One-step predictions of a record through ``model.predict_from_regressors``.

    ``model`` is a fitted PWARX or SmoothPWARX; ``y_hat[t]`` predicts ``y[t]``
    and the first ``max(na, nb)`` entries are NaN.
    """
    model._check_u(as_signal(u, "u"))
    y_arr = as_array(y, "y", ndim=(1, 2))
    reg = arx_regressors(u, y_arr, model.na, model.nb)
    out = np.full(y_arr.shape[0], np.nan)
    out[reg.t + 1] = model.predict_from_regressors(reg.X)
    return out.reshape(y_arr.shape)


def check_free_run(model: Any, u: Any, y_init: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``(U, y0)`` of a free run of ``model`` (a PWARX or SmoothPWARX)."""
    U = as_signal(u, "u")
    model._check_u(U)
    n0 = model.n_start
    y0 = as_array(y_init, "y_init", ndim=(0, 1, 2)).reshape(-1)
    if y0.size != n0:
        raise DataError(f"y_init must hold the first max(na, nb) = {n0} outputs, got {y0.size} value(s)")
    if U.shape[0] < n0:
        raise DataError(f"u needs at least {n0} samples (max(na, nb)), got {U.shape[0]}")
    return U, y0


def free_run(
    model: Any, U: np.ndarray, y0: np.ndarray, output: Callable[[np.ndarray, np.ndarray], float]
) -> np.ndarray:
    """Free run of ``model`` (a PWARX or SmoothPWARX) from checked ``U`` and ``y0``.

    At each step the regressor ``x`` is built from the simulated outputs, the
    classifier's scores ``s`` of its input (x or x~) are computed, and
    ``output(s, x)`` gives y(t+1): the argmax submodel for the hard model,
    the softmax-weighted mixture for the smooth one.  Stops with a
    :class:`SimulationDivergedWarning` (attributed to the caller of the
    model's ``simulate``) once ``|y|`` exceeds ``DIVERGENCE_LIMIT``.
    """
    T, n0 = U.shape[0], model.n_start
    na, nb = int(model.na), int(model.nb)
    y = np.full(T, np.nan)
    y[:n0] = y0
    clf = model.classifier_
    idx = model.regressor_layout.classifier_index
    mean, scale = clf.mean_, clf.scale_
    W, b = clf.score_weights_, clf.score_bias_
    Uf = U[::-1]  # reversed once, so each step slices the lags in order
    x = np.empty(na + nb * U.shape[1])
    for t in range(n0 - 1, T - 1):
        x[:na] = y[t - na + 1 : t + 1][::-1]
        if nb:
            r = T - 1 - t
            x[na:] = Uf[r : r + nb].ravel()
        z = (x[idx] - mean) / scale
        s = clf._features(z[None, :])[0] @ W + b
        y_next = output(s, x)
        if not abs(y_next) < DIVERGENCE_LIMIT:
            warnings.warn(
                f"free-run simulation diverged at t={t + 1} (|y| > {DIVERGENCE_LIMIT:g}); "
                "the remaining outputs are NaN",
                SimulationDivergedWarning,
                stacklevel=3,
            )
            break
        y[t + 1] = y_next
    return y
