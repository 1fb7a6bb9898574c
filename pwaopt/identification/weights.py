"""The weights of the geometric- and harmonic-mean costs, in the log domain (chapter 2).

LGM (2.20), the online algorithm (2.56)-(2.60) and the multiple MLPs
(2.65)-(2.67) weight the error of model m at a sample by the product of the
other models' squared errors, ``w_m^2 = prod_{j != m} e_j^2``; LHM's weights
(2.40) are the same products normalised by their sum.  With N models the
product under- or overflows a float for large or small errors, so every
method computes it here, in logs:

* ``log e^2 = 2 log max(|e|, 1e-150)``, i.e. ``e^2`` floored at
  :data:`E2_FLOOR` = 1e-300 (a model that fits a sample exactly then takes
  nearly all the weight of the others, and nothing divides by zero);
* ``log w_m^2 = sum_j log e_j^2 - log e_m^2`` (:func:`log_weights`);
* the normalised ``w_m^2 / sum_j w_j^2`` through the largest log
  (:func:`normalized_log_weights`, :func:`normalized_weights`).

A weighted least-squares solution is unchanged when all weights are scaled,
so the normalised form loses nothing.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "ABS_E_FLOOR",
    "E2_FLOOR",
    "LOG_E2_FLOOR",
    "inv_e2",
    "log_e2",
    "log_weights",
    "logsumexp",
    "normalized_log_weights",
    "normalized_weights",
]

#: Squared errors are floored here before logs and inverses.
E2_FLOOR = 1e-300
#: ``|e|`` is floored here, so that ``2 log |e|`` is floored at ``log(E2_FLOOR)``.
ABS_E_FLOOR = 1e-150
#: ``log(E2_FLOOR)``.
LOG_E2_FLOOR = math.log(E2_FLOOR)


def log_e2(E: np.ndarray) -> np.ndarray:
    """``log e^2`` of every entry, floored at :data:`LOG_E2_FLOOR`; never overflows."""
    return 2.0 * np.log(np.maximum(np.abs(E), ABS_E_FLOOR))


def inv_e2(E: np.ndarray) -> np.ndarray:
    """``1 / e^2`` of every entry, ``e^2`` floored at :data:`E2_FLOOR` (LHM's terms (2.9))."""
    return 1.0 / np.maximum(E * E, E2_FLOOR)


def logsumexp(a: np.ndarray, axis: int | None = None) -> np.ndarray:
    """``log(sum(exp(a)))`` along ``axis`` (kept, length 1), shifted by the maximum.

    An empty or all ``-inf`` slice gives ``-inf``, and one holding ``+inf``
    gives ``+inf``, without floating-point warnings.
    """
    big = a.max(axis=axis, keepdims=True, initial=-np.inf)
    shift = np.where(np.isfinite(big), big, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = shift + np.log(np.exp(a - shift).sum(axis=axis, keepdims=True))
    return np.where(np.isfinite(big), out, big)


def log_weights(L: np.ndarray, axis: int = 0) -> np.ndarray:
    """``log w_m^2 = sum_{j != m} log e_j^2`` from ``L = log e^2``, models along ``axis``."""
    return L.sum(axis=axis, keepdims=True) - L


def normalized_log_weights(L: np.ndarray, axis: int = 0) -> np.ndarray:
    """``log(w_m^2 / sum_j w_j^2)`` from ``L = log e^2``, models along ``axis`` ((2.60), (2.67))."""
    logw = log_weights(L, axis)
    return logw - logsumexp(logw, axis=axis)


def normalized_weights(L: np.ndarray, axis: int = 0) -> np.ndarray:
    """``w_m^2 / sum_j w_j^2`` from ``L = log e^2``, models along ``axis`` ((2.40), (2.60), (2.67))."""
    logw = log_weights(L, axis)
    w = np.exp(logw - logw.max(axis=axis, keepdims=True))
    return w / w.sum(axis=axis, keepdims=True)
