"""How long a free run of a hard PWARX model can follow its plant: Lyapunov exponent and predictability horizon.

Between switches, a hard PWARX model (3.3), (3.9) is the linear recursion
``y(t+1) = a_1 y(t) + ... + a_na y(t-na+1) + (input and affine terms)`` of
its active submodel, so an error ``e(t)`` in the past outputs of a free run
propagates as ``e(t+1) = A_sigma(t) e(t)`` with the companion matrix

    A_m = [[a_1, a_2, ..., a_na], [1, 0, ..., 0], ..., [0, ..., 1, 0]]

of submodel ``m``.  Along a record whose regressors the model assigns the
modes ``sigma(1..n)``, the *finite-time largest Lyapunov exponent*

    lambda = (1/n) log || A_sigma(n) ... A_sigma(1) v ||,   ||v|| = 1,

computed by renormalising ``v`` at every step (its direction converges to
the most expanding one whatever the start, for almost every ``v``), is the
mean growth rate of such errors per sample.  With ``lambda > 0`` the
recursion is chaotic on that record: a relative error ``eps`` grows to
``tolerance`` in about ``log(tolerance / eps) / lambda`` samples (the
*predictability horizon*), whoever estimated the model and however exactly.
PWA system 1 of the thesis (3.18) has slopes 2 and -1.5: ``lambda`` is
0.47 on its chapter-3 record, so a free run started one rounding error
(2.2e-16) away from the plant's stays within 1e-3 of it for about 61 samples
and not for 100 (``pwa-regions`` study).

What is not counted (documented limits): errors that move a regressor
across a boundary change the mode sequence and can grow faster than
``lambda`` says; saturated outputs (``output_limits``) stop an error, which
the companion matrices ignore.  So the horizon is an upper bound on how long
a free run can follow the plant, not a promise that it will.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pwaopt.exceptions import DataError
from pwaopt.regressors import arx_regressors

__all__ = ["MACHINE_EPSILON", "lyapunov_exponent", "predictability_horizon"]

#: Relative size of one rounding error of a 64-bit float: the smallest error a free run can start from.
MACHINE_EPSILON: float = float(np.finfo(np.float64).eps)


def _companions(theta: np.ndarray, na: int) -> np.ndarray:
    """Companion matrices ``A_m`` (module docstring) of the autoregressive parts, shape (N, na, na)."""
    n_models = theta.shape[0]
    A = np.zeros((n_models, na, na))
    A[:, 0, :] = theta[:, :na]
    A[:, 1:, :-1] = np.eye(na - 1)  # the shift of the past outputs (empty for na = 1)
    return A


def lyapunov_exponent(model: Any, u: Any, y: Any) -> float:
    """Finite-time largest Lyapunov exponent of a hard PWARX model along a record (module docstring).

    Parameters
    ----------
    model : PWARX
        A fitted hard model (``theta_``, ``mode``, ``classifier_input``).
    u, y : array_like
        The record whose regressors give the mode sequence (measured outputs,
        as for :meth:`~pwaopt.pwarx.PWARX.predict`).

    Returns
    -------
    float
        ``lambda`` per sample; ``-inf`` if the product of the companion
        matrices vanishes (a mode without autoregressive part, or ``na = 0``:
        an output error then does not propagate at all).

    Raises
    ------
    NotFittedError
        If the model is not fitted.
    DataError
        On NaN/inf or a record too short to form a regressor.
    """
    model._check_fitted()
    na = int(model.na)
    if na == 0:
        return -math.inf
    reg = arx_regressors(u, y, na, int(model.nb))
    if reg.X.shape[0] == 0:
        raise DataError("u and y form no regressor: the record is too short")
    modes = np.atleast_1d(model.mode(model.classifier_input(reg.X)))
    A = _companions(np.asarray(model.theta_, dtype=float), na)
    v = np.full(na, 1.0 / math.sqrt(na))
    total = 0.0
    for m in modes:
        v = A[m] @ v
        norm = float(np.linalg.norm(v))
        if norm == 0.0:
            return -math.inf
        total += math.log(norm)
        v /= norm
    return total / len(modes)


def predictability_horizon(model: Any, u: Any, y: Any, *, tolerance: float = 1e-3,
                           start_error: float = MACHINE_EPSILON) -> float:
    """Samples a free run can follow its plant before a ``start_error`` grows to ``tolerance`` (module docstring).

    Parameters
    ----------
    model : PWARX
        A fitted hard model.
    u, y : array_like
        The record whose mode sequence gives the exponent
        (:func:`lyapunov_exponent`); the estimation record, for a rule that
        does not look at test data.
    tolerance : float, default 1e-3
        Relative error at which the free run counts as having left the plant.
    start_error : float, default :data:`MACHINE_EPSILON`
        Relative error at the start (one rounding error by default).

    Returns
    -------
    float
        ``floor(log(tolerance / start_error) / lambda)`` samples for
        ``lambda > 0``; ``inf`` when errors do not grow (``lambda <= 0``).

    Raises
    ------
    ValueError
        Unless ``0 < start_error < tolerance``.
    """
    if not (0.0 < start_error < tolerance) or not math.isfinite(tolerance):
        raise ValueError(f"need 0 < start_error < tolerance (finite), got start_error={start_error!r}, "
                         f"tolerance={tolerance!r}")
    lam = lyapunov_exponent(model, u, y)
    if lam <= 0.0:
        return math.inf
    return float(math.floor(math.log(tolerance / start_error) / lam))
