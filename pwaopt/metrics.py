"""Accuracy measures of the thesis: Fit (3.27), Delta_theta (3.19), sigma_eps^2 (3.20).

Estimated subsystems come out in an arbitrary order, so parameter errors are
taken after matching estimated to true subsystems (:func:`match_models`): the
permutation minimising the total squared parameter error, found exactly by
the Hungarian algorithm (``scipy.optimize.linear_sum_assignment``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from pwaopt._validation import as_array
from pwaopt.exceptions import DataError

__all__ = ["delta_theta", "fit_percent", "match_models", "max_parameter_error", "rmse", "sigma_eps2"]


def _pair(y: Any, y_hat: Any, names: tuple[str, str] = ("y", "y_hat")) -> tuple[np.ndarray, np.ndarray]:
    a = as_array(y, names[0], ndim=(1, 2), allow_nonfinite=True)
    b = as_array(y_hat, names[1], ndim=(1, 2), allow_nonfinite=True)
    if a.shape != b.shape:
        raise DataError(f"{names[0]} and {names[1]} must have the same shape, got {a.shape} and {b.shape}")
    if np.any(np.isinf(a)):
        raise DataError(f"{names[0]} holds an infinite value (NaN marks a missing sample)")
    return a, b


def _present(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The samples where neither signal is NaN (missing); an infinite prediction stays, as the error it is."""
    ok = ~(np.isnan(a) | np.isnan(b))
    if not np.any(ok):
        raise DataError("y and y_hat share no sample that is not NaN")
    return ok


def fit_percent(y: Any, y_hat: Any) -> float | np.ndarray:
    """Fit (3.27): ``100 (1 - ||y_hat - y|| / ||y - mean(y)||)`` in percent.

    Samples where either signal is NaN (e.g. where no regressor exists for a
    one-step prediction) are left out; an infinite ``y_hat`` (a prediction
    that diverged) gives ``-inf``.  A NaN cannot say why it is there: the
    NaN tail of a free run that diverged (``PWARX.simulate``) would be left
    out too, so score free runs with ``PWARX.score(..., kind="simulation")``,
    which gives ``-inf`` for them.  For 2-D input one Fit per column is
    returned.

    Raises
    ------
    DataError
        If the shapes differ, ``y`` holds an infinite value, no sample
        remains, or ``y`` is constant.
    """
    a, b = _pair(y, y_hat)
    if a.ndim == 2:
        return np.array([fit_percent(a[:, j], b[:, j]) for j in range(a.shape[1])])
    ok = _present(a, b)
    a, b = a[ok], b[ok]
    den = np.linalg.norm(a - a.mean())
    if den == 0.0:
        raise DataError("Fit is undefined for a constant y")
    return float(100.0 * (1.0 - np.linalg.norm(b - a) / den))


def rmse(y: Any, y_hat: Any) -> float:
    """Root-mean-square error over the samples where neither signal is NaN (inf for a diverged ``y_hat``)."""
    a, b = _pair(y, y_hat)
    ok = _present(a, b)
    return float(np.sqrt(np.mean((a[ok] - b[ok]) ** 2)))


def match_models(theta_hat: Any, theta_true: Any) -> np.ndarray:
    """Match estimated to true subsystems up to permutation.

    Parameters
    ----------
    theta_hat : array_like of shape (N_hat, d)
    theta_true : array_like of shape (N, d)

    Returns
    -------
    ndarray of shape (N,)
        ``perm[i]`` is the row of ``theta_hat`` matched to true subsystem ``i``
        (requires ``N_hat >= N``; extra estimated models stay unmatched).
    """
    th = as_array(theta_hat, "theta_hat", ndim=2)
    tt = as_array(theta_true, "theta_true", ndim=2)
    if th.shape[1] != tt.shape[1]:
        raise DataError(f"theta_hat and theta_true need the same number of columns, got {th.shape} and {tt.shape}")
    if th.shape[0] < tt.shape[0]:
        raise DataError(f"theta_hat has {th.shape[0]} models, fewer than the {tt.shape[0]} true ones")
    cost = ((tt[:, None, :] - th[None, :, :]) ** 2).sum(axis=2)
    rows, cols = linear_sum_assignment(cost)
    perm = np.empty(tt.shape[0], dtype=int)
    perm[rows] = cols
    return perm


def delta_theta(theta_hat: Any, theta_true: Any) -> float:
    """Delta_theta (3.19): ``max_i min_j ||theta_hat_i - theta_j|| / ||theta_j||``.

    Every estimated model is compared with its nearest true subsystem, as the
    thesis writes it (no one-to-one matching is imposed).
    """
    th = as_array(theta_hat, "theta_hat", ndim=2)
    tt = as_array(theta_true, "theta_true", ndim=2)
    if th.shape[1] != tt.shape[1]:
        raise DataError(f"theta_hat and theta_true need the same number of columns, got {th.shape} and {tt.shape}")
    norms = np.linalg.norm(tt, axis=1)
    if np.any(norms == 0):
        raise DataError("Delta_theta is undefined for a true parameter vector of zeros")
    rel = np.linalg.norm(th[:, None, :] - tt[None, :, :], axis=2) / norms[None, :]
    return float(np.max(np.min(rel, axis=1)))


def max_parameter_error(theta_hat: Any, theta_true: Any) -> float:
    """Largest absolute parameter error after matching: ``max |theta_hat - theta|``."""
    th = as_array(theta_hat, "theta_hat", ndim=2)
    tt = as_array(theta_true, "theta_true", ndim=2)
    return float(np.max(np.abs(th[match_models(th, tt)] - tt)))


def sigma_eps2(y: Any, y_hat: Any, labels: Any) -> float:
    """sigma_eps^2 (3.20)-(3.21): mean over models of each model's mean squared residual.

    ``1/N sum_i SSR_Fi / |F_i|`` where ``F_i`` holds the samples classified to
    model ``i`` and ``SSR_Fi`` is the sum of their squared one-step residuals.
    Models to which no sample is classified are left out of the mean (the
    thesis does not say; an empty ``F_i`` makes its term undefined).  Samples
    where ``y`` or ``y_hat`` is NaN (e.g. the first outputs of a one-step
    prediction, which have no regressor) are left out, as :func:`fit_percent`
    leaves them out; an infinite ``y_hat`` gives ``inf``.

    Parameters
    ----------
    y : array_like of shape (T,)
        True targets y(t+1).
    y_hat : array_like of shape (T,)
        One-step predictions of the classified model.
    labels : array_like of int, shape (T,)
        Model classified at each sample.
    """
    a, b = _pair(y, y_hat)
    lab = np.asarray(labels)
    if lab.shape != a.shape or a.ndim != 1:
        raise DataError(f"y, y_hat and labels must be 1-D of one length, got {a.shape} and {lab.shape}")
    ok = _present(a, b)  # as fit_percent: no residual where no prediction exists
    a, b, lab = a[ok], b[ok], lab[ok]
    terms = [np.mean((a[lab == k] - b[lab == k]) ** 2) for k in np.unique(lab)]
    return float(np.mean(terms))
