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

from pwaopt import classifiers as _classifiers
from pwaopt._validation import as_array, as_signal, check_choice, divergence_bound
from pwaopt.classifiers.base import Classifier
from pwaopt.exceptions import DataError, DivergenceWarning, NotFittedError
from pwaopt.metrics import fit_percent
from pwaopt.pwarx.layout import RegressorLayout
from pwaopt.regressors import arx_regressors

__all__ = [
    "SCORE_KINDS",
    "affine_classifier",
    "argmax_select",
    "check_free_run",
    "check_regressors",
    "check_theta",
    "classifier_part",
    "free_run",
    "free_run_bound",
    "hard_predictor_casadi",
    "partition_from_parts",
    "predict_record",
    "saturate",
    "score_record",
    "scores_casadi",
    "simulation_cost",
]


#: Score kinds of :meth:`PWARX.score`.
SCORE_KINDS: tuple[str, ...] = ("one-step", "simulation")


def affine_classifier(W: Any, b: Any, n_models: int, n_features: int) -> Classifier:
    """A ``"logistic"`` classifier with the given affine scores ``x @ W.T + b`` (no fit; for ``PWARX.from_parts``)."""
    W = as_array(W, "classifier W", ndim=2)
    b = as_array(b, "classifier b", ndim=1)
    if W.shape != (n_models, n_features) or b.shape != (n_models,):
        raise DataError(
            f"linear classifier scores need W of shape ({n_models}, {n_features}) and b of shape "
            f"({n_models},), got {W.shape} and {b.shape}"
        )
    # centre the scores over the modes (changes neither argmax nor score differences)
    W = W - W.mean(axis=0, keepdims=True)
    b = b - b.mean()
    d = {
        "kind": "logistic",
        "format_version": _classifiers.FORMAT_VERSION,
        "params": {},
        "n_classes": n_models,
        "n_features": n_features,
        "present_classes": list(range(n_models)),
        "mean": [0.0] * n_features,
        "scale": [1.0] * n_features,
        "score_weights": W.T.tolist(),
        "score_bias": b.tolist(),
    }
    return _classifiers.from_dict(d)


def partition_from_parts(classifier: Any, n_models: int, layout: RegressorLayout) -> Classifier:
    """The fitted classifier of ``PWARX.from_parts`` and ``SmoothPWARX``: a Classifier, affine scores ``(W, b)``, or None (N = 1)."""
    if classifier is None:
        if n_models != 1:
            raise TypeError("classifier may be None only for a single model (N = 1)")
        clf = affine_classifier(
            np.zeros((1, layout.n_classifier)), np.zeros(1), 1, layout.n_classifier
        )
    elif isinstance(classifier, tuple) and len(classifier) == 2:
        clf = affine_classifier(classifier[0], classifier[1], n_models, layout.n_classifier)
    elif isinstance(classifier, Classifier):
        if not hasattr(classifier, "score_weights_"):
            raise NotFittedError("the model needs a fitted classifier: fit it first (or pass (W, b) scores)")
        clf = classifier
    else:
        raise TypeError(
            f"classifier must be a fitted Classifier, a (W, b) pair or None, got {type(classifier).__name__}"
        )
    if clf.n_classes_ != n_models or clf.n_features_in_ != layout.n_classifier:
        raise DataError(
            f"the classifier must have {n_models} classes and {layout.n_classifier} input features "
            f"({layout.regressor} regressor), got {clf.n_classes_} and {clf.n_features_in_}"
        )
    return clf


def score_record(model: Any, u: Any, y: Any, kind: str = "one-step") -> float:
    """Fit (3.27) in percent of a fitted PWARX or SmoothPWARX on a record (see :meth:`PWARX.score`).

    ``kind="one-step"`` scores the one-step predictions, ``"simulation"`` a
    free run started from the first ``max(na, nb)`` measured outputs, both
    over the samples ``t >= max(na, nb)``; ``-inf`` when the free run diverged.
    """
    check_choice(kind, "kind", SCORE_KINDS)
    y_arr = as_array(y, "y", ndim=(1, 2))
    if y_arr.ndim == 2 and y_arr.shape[1] != 1:
        raise DataError(f"y must have one output column, got shape {y_arr.shape}")
    yv = y_arr.reshape(-1)
    n0 = model.n_start
    if kind == "one-step":
        return float(fit_percent(yv, model.predict(u, yv)))
    U = as_signal(u, "u")
    if U.shape[0] != yv.shape[0]:
        raise DataError(f"u and y must have the same number of rows: u has {U.shape[0]}, y has {yv.shape[0]}")
    if yv.shape[0] < n0 + 1:
        raise DataError(f"y needs at least {n0 + 1} samples for a free run, got {yv.shape[0]}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DivergenceWarning)
        sim = model.simulate(U, yv[:n0])
    if not np.all(np.isfinite(sim)):
        return -np.inf
    return float(fit_percent(yv[n0:], sim[n0:]))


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
    if y_init is None:
        raise DataError(
            f"y_init is required: the first max(na, nb) = {n0} outputs y(0..{n0 - 1}) start the free run"
        )
    y0 = as_array(y_init, "y_init", ndim=(0, 1, 2)).reshape(-1)
    if y0.size != n0:
        raise DataError(f"y_init must hold the first max(na, nb) = {n0} outputs, got {y0.size} value(s)")
    if U.shape[0] < n0:
        raise DataError(f"u needs at least {n0} samples (max(na, nb)), got {U.shape[0]}")
    return U, y0


def free_run_bound(model: Any, y0: np.ndarray) -> float:
    """The divergence bound of a free run of ``model`` started from ``y0``.

    pwaopt's one divergence rule (:func:`pwaopt._validation.divergence_bound`):
    ``DIVERGENCE_FACTOR`` (1e3) times the largest ``|y|`` of the data the run
    is compared with.  A fitted model stores that bound for its training
    outputs (``divergence_bound_``, kept in its file); a model that never saw
    data (``from_parts`` without ``divergence_bound``, files written before
    pwaopt 0.2) uses the initial outputs ``y0`` instead, with a scale of at
    least 1 (initial outputs near zero say nothing about the scale).
    """
    stored = getattr(model, "divergence_bound_", None)
    return float(stored) if stored is not None else divergence_bound(y0, 1.0)


def free_run(
    model: Any, U: np.ndarray, y0: np.ndarray, output: Callable[[np.ndarray, np.ndarray], float]
) -> np.ndarray:
    """Free run of ``model`` (a PWARX or SmoothPWARX) from checked ``U`` and ``y0``.

    At each step the regressor ``x`` is built from the simulated outputs, the
    classifier's scores ``s`` of its input (x or x~) are computed, and
    ``output(s, x)`` gives y(t+1): the argmax submodel for the hard model,
    the softmax-weighted mixture for the smooth one.  The run stops at the
    first sample whose output is not finite or exceeds :func:`free_run_bound`
    in magnitude: that sample and the rest are NaN, and a
    :class:`~pwaopt.exceptions.DivergenceWarning` (attributed to the caller
    of the model's ``simulate``) names the sample and the bound.
    """
    T, n0 = U.shape[0], model.n_start
    na, nb = int(model.na), int(model.nb)
    bound = free_run_bound(model, y0)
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
        with np.errstate(over="ignore", invalid="ignore"):
            y_next = output(s, x)
        if not abs(y_next) <= bound:
            warnings.warn(
                f"free-run simulation diverged at sample t={t + 1}: |y| = {abs(y_next):.3g} exceeds the bound "
                f"{bound:.3g} (1e3 x the largest |y| of the training data, or of y_init and 1 for a model "
                "without it); y[t:] is NaN",
                DivergenceWarning,
                stacklevel=3,
            )
            break
        y[t + 1] = y_next
    return y


def _symbol(symbol: str) -> Any:
    if symbol not in ("SX", "MX"):
        raise ValueError(f"symbol must be 'SX' or 'MX', got {symbol!r}")
    return ca.SX if symbol == "SX" else ca.MX


def classifier_part(x: Any, layout: RegressorLayout) -> Any:
    """The classifier's input (x, or x~ without u(t)) of a CasADi regressor column ``x``."""
    idx = [int(i) for i in layout.classifier_index]
    if len(idx) == layout.n_x:
        return x
    return ca.vertcat(*[x[i] for i in idx])


def scores_casadi(model: Any, symbol: str = "SX") -> ca.Function:
    """``casadi.Function('scores', [x], [s])`` of a fitted PWARX, ``x`` the standard regressor."""
    sym = _symbol(symbol)
    layout = model.regressor_layout
    x = sym.sym("x", layout.n_x)
    s = model.classifier_.to_casadi(classifier_part(x, layout))
    return ca.Function("scores", [x], [s], ["x"], ["s"])


def hard_predictor_casadi(model: Any, symbol: str = "SX") -> ca.Function:
    """``casadi.Function('pwarx', [x], [y_next, s])`` of a fitted PWARX (see :meth:`PWARX.to_casadi`)."""
    sym = _symbol(symbol)
    layout = model.regressor_layout
    x = sym.sym("x", layout.n_x)
    s = model.classifier_.to_casadi(classifier_part(x, layout))
    phi = ca.vertcat(x, 1)
    preds = [ca.dot(ca.DM(row), phi) for row in model.theta_]
    y_next = saturate(argmax_select(s, preds), model.limits)
    return ca.Function("pwarx", [x], [y_next, s], ["x"], ["y_next", "s"])


def simulation_cost(model: Any, u: Any, y: Any, y_init: Any = None) -> float:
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
