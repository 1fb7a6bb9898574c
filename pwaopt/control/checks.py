"""Checks shared by the controllers: a fitted PWARX model (:func:`check_model`) and an input box (:func:`as_box`).

Used by :class:`~pwaopt.control.OneStepAhead`, :class:`~pwaopt.control.PredictiveControl`,
the shooting NLPs and :mod:`pwaopt.analysis`, so that every controller reads a model
and its bounds the same way.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pwaopt._validation import as_array, check_int
from pwaopt.exceptions import DataError, NotFittedError

__all__ = ["as_box", "check_histories", "check_model", "check_rate", "sized_vector"]


def check_model(model: Any) -> tuple[np.ndarray, Any, int, int, str, int]:
    """Read ``(theta, classifier, na, nb, regressor, n_u)`` from a fitted PWARX model, checked.

    The controllers of chapter 4 use the affine submodels ``theta_`` of (4.1),
    the classifier ``sigma = h(x)`` of (4.2) and the regressor layout.

    Parameters
    ----------
    model : pwaopt.PWARX
        A fitted model (``theta_``, ``classifier_``, ``na``, ``nb``, ``regressor``,
        optionally ``n_u_``).

    Returns
    -------
    theta : ndarray of shape (n_models, d)
    classifier : pwaopt.classifiers.Classifier
    na, nb : int
    regressor : {"standard", "modified"}
    n_u : int

    Raises
    ------
    TypeError
        If ``model`` or its classifier is not of the expected kind.
    NotFittedError
        If the model is not fitted.
    DataError
        If ``theta_`` holds NaN or infinite values.
    ValueError
        If the orders, the regressor or the classifier's shape do not agree, or
        the model has no ``u(t)`` term (``nb < 1``: it cannot be controlled).
    """
    needed = ("na", "nb", "regressor")
    if not all(hasattr(model, k) for k in needed) or isinstance(model, (np.ndarray, dict)):
        raise TypeError(
            "model must be a fitted pwaopt.PWARX (with na, nb, regressor, theta_, classifier_), "
            f"got {type(model).__name__}"
        )
    try:
        theta = model.theta_
        classifier = model.classifier_
    except AttributeError:
        raise NotFittedError(
            f"this {type(model).__name__} is not fitted yet: call fit (or PWARX.from_parts) first"
        ) from None
    na = check_int(model.na, "model.na", minimum=0)
    nb = check_int(model.nb, "model.nb", minimum=0)
    regressor = str(model.regressor)
    if regressor not in ("standard", "modified"):
        raise ValueError(f"model.regressor must be 'standard' or 'modified', got {regressor!r}")
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    if not np.all(np.isfinite(theta)):
        raise DataError("model.theta_ holds NaN or infinite values")
    if nb < 1:
        raise ValueError(f"the model has no u(t) term (nb={nb}): it cannot be controlled")
    n_u = getattr(model, "n_u_", None)
    if n_u is None:
        n_u, rem = divmod(theta.shape[1] - 1 - na, nb)
        if rem or n_u < 1:
            raise ValueError(f"cannot infer the number of inputs from theta_ of shape {theta.shape}")
    n_u = check_int(n_u, "model.n_u_", minimum=1)
    if not hasattr(classifier, "scores") or not hasattr(classifier, "n_classes_"):
        raise TypeError(
            "model.classifier_ must be a fitted pwaopt.classifiers classifier, "
            f"got {type(classifier).__name__}"
        )
    n_feat = na + (nb if regressor == "standard" else nb - 1) * n_u
    if int(classifier.n_features_in_) != n_feat:
        raise ValueError(
            f"model.classifier_ takes {classifier.n_features_in_} features, but a {regressor!r} "
            f"regressor with na={na}, nb={nb}, n_u={n_u} has {n_feat}"
        )
    if int(classifier.n_classes_) != theta.shape[0]:
        raise ValueError(
            f"model.classifier_ has {classifier.n_classes_} modes but theta_ has {theta.shape[0]} rows"
        )
    return theta, classifier, na, nb, regressor, n_u


def as_box(value: Any, n_u: int, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)``, each of shape (n_u,), from a pair of scalars or arrays (input bounds, search ranges).

    Parameters
    ----------
    value : (lower, upper)
        Bounds, broadcast to ``n_u`` entries; infinite entries are allowed.
    n_u : int
        Number of inputs.
    name : str
        Argument name for the error messages.

    Raises
    ------
    ValueError
        If ``value`` is not a pair, a bound does not have one entry or
        ``n_u``, a lower bound exceeds its upper bound, or a bound is
        infinite on the wrong side (a lower bound of +inf, an upper of -inf:
        no input satisfies it).
    DataError
        If a bound is NaN.
    """
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (lower, upper), got {value!r}") from None
    bounds = []
    for side, b in (("lower", lo), ("upper", hi)):
        arr = np.asarray(b, dtype=float)
        if arr.size not in (1, n_u) or arr.ndim > 1:
            raise ValueError(f"{name}: the {side} bound must be a number or one entry per input ({n_u}), "
                             f"got shape {arr.shape}")
        bounds.append(np.broadcast_to(arr.reshape(-1), (n_u,)).copy())
    lo, hi = bounds
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
        raise DataError(f"{name} holds NaN")
    if np.any(lo > hi):
        raise ValueError(f"{name}: lower must be <= upper, got {lo} and {hi}")
    if np.any(lo == np.inf) or np.any(hi == -np.inf):
        raise ValueError(f"{name}: a lower bound of +inf or an upper bound of -inf admits no input, got {lo} and {hi}")
    return lo, hi


def check_histories(y_history: Any, u_history: Any, n_y: int, nb: int, n_u: int) -> tuple[np.ndarray, np.ndarray]:
    """The past outputs and inputs a controller steps on, checked: ``y`` (k,) and ``u`` (k', n_u).

    Parameters
    ----------
    y_history : array_like of shape (k,) or (k, 1)
        ``..., y(t-1), y(t)``: at least ``n_y`` of them.
    u_history : array_like of shape (k',) or (k', n_u)
        ``..., u(t-1)``: at least ``nb - 1`` of them.
    n_y, nb, n_u : int
        Outputs needed, input terms of x(t) and inputs of the model.

    Raises
    ------
    DataError
        Naming the history, its shape and how many samples it needs.
    """
    y = np.asarray(y_history, dtype=float)
    if y.ndim == 2 and y.shape[1] == 1:
        y = y[:, 0]
    if y.ndim != 1:
        raise DataError(f"y_history must be 1-D (time along axis 0), got shape {np.shape(y_history)}")
    if y.shape[0] < n_y:
        raise DataError(f"y_history needs at least {n_y} outputs (..., y(t-1), y(t)), got {y.shape[0]}")
    u = np.asarray(u_history, dtype=float)
    if u.ndim == 1 and (n_u == 1 or u.shape[0] == 0):
        u = u.reshape(-1, 1) if n_u == 1 else u.reshape(0, n_u)
    if u.ndim != 2 or u.shape[1] != n_u:
        want = "(k,) or (k, 1)" if n_u == 1 else f"(k, {n_u})"
        raise DataError(f"u_history must have shape {want}, got {np.shape(u_history)}")
    if u.shape[0] < nb - 1:
        raise DataError(f"u_history needs at least nb-1={nb - 1} inputs (..., u(t-1)), got {u.shape[0]}")
    return y, u


def check_rate(rate_limit: Any, n_u: int) -> np.ndarray | None:
    """``rate_limit`` as ``n_u`` positive bounds on ``|u(t) - u(t-1)|`` (a number for every input), or None.

    Raises
    ------
    ValueError
        If it has neither one entry nor ``n_u``, or an entry is not positive (NaN included).
    """
    if rate_limit is None:
        return None
    rate = np.asarray(rate_limit, dtype=float)
    if rate.size not in (1, n_u) or rate.ndim > 1:
        raise ValueError(f"rate_limit must be a number or one entry per input ({n_u}), got shape {rate.shape}")
    rate = np.broadcast_to(rate.reshape(-1), (n_u,)).copy()
    if np.any(np.isnan(rate)) or not np.all(rate > 0):
        raise ValueError(f"rate_limit must be positive, got {rate_limit!r}")
    return rate


def sized_vector(value: Any, name: str, n: int, what: str, *, scalar_ok: bool = False) -> np.ndarray:
    """``value`` as a finite vector of ``n`` entries (a number repeated if ``scalar_ok``), or a DataError naming it."""
    arr = as_array(value, name, ndim=(0, 1)).reshape(-1)
    if scalar_ok and arr.size == 1:
        arr = np.repeat(arr, n)
    if arr.shape != (n,):
        raise DataError(f"{name} must have one entry per {what} ({n}){' or be a number' if scalar_ok else ''}, "
                        f"got shape {np.shape(value)}")
    return arr
