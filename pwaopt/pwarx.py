"""PWARX models identified in two steps (thesis chapter 3).

A piecewise-affine ARX model (3.1) switches among N affine ARX models::

    y(t+1) = phi(t)^T theta_sigma(t),   phi(t) = [x(t); 1]            (3.3)
    sigma(t) = h(x(t))          Classifier I,  section 3.4.1           (3.9)
    sigma(t) = h(x~(t))         Classifier II, section 3.4.2          (3.10)

with the regressor ``x(t) = [y(t), ..., y(t-na+1), u(t), ..., u(t-nb+1)]``
(pwaopt's order convention, see :mod:`pwaopt.regressors`; the thesis's
n_a, n_b are one less) and the modified regressor x~(t), which drops u(t)
(3.13).  :class:`PWARX` identifies it as the thesis does:

1. the parameters theta_1..theta_N by a first-step switched-regression
   method on phi(t) (LGM, LHM or any method of
   :func:`pwaopt.identification.get_method`), section 3.3;
2. the partition: every training sample is labelled by the model with the
   smallest ``|e_j(t)|`` and a classifier (:mod:`pwaopt.classifiers`) is
   trained on x(t) or x~(t), section 3.4.

Output limits (beyond the thesis): with ``output_limits=(lo, hi)`` every
prediction is saturated, ``y(t+1) = min(hi, max(lo, phi(t)^T theta_sigma(t)))``,
for a plant whose output is known to saturate (a tank's overflow level, an
actuator-limited speed).  The model stays piecewise affine: on the part of a
region where the affine submodel exceeds ``hi`` the constant submodel
``y(t+1) = hi`` is active.  ``fit`` then leaves the targets at or beyond a
limit out of both steps: such a target says only that the affine value is
beyond the limit (a censored sample), not what it is.

The model predicts one step ahead (:meth:`PWARX.predict`), simulates in
free run (:meth:`PWARX.simulate`), exports itself as a CasADi graph
(:meth:`PWARX.to_casadi`) and is saved as versioned, checksummed JSON
(:meth:`PWARX.save`, :meth:`PWARX.load`); no pickle.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import logging
import numbers
import os
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from sklearn.base import BaseEstimator, clone

from pwaopt import classifiers as _classifiers
from pwaopt._validation import as_array, as_generator, as_signal, check_choice, check_int, check_limits
from pwaopt.classifiers.base import Classifier
from pwaopt.exceptions import DataError, ModelFileError, NotFittedError, SimulationDivergedWarning
from pwaopt.identification import SwitchedFit, get_method
from pwaopt.metrics import fit_percent
from pwaopt.regressors import add_constant, arx_regressors, first_index

__all__ = [
    "FILE_FORMAT",
    "FORMAT_VERSION",
    "PWARX",
    "REGRESSORS",
    "RegressorLayout",
    "SimulationDivergedWarning",
    "regressor_layout",
    "saturate",
]

logger = logging.getLogger(__name__)

#: The ``"format"`` field of a saved model file.
FILE_FORMAT = "pwaopt.PWARX"
#: Version of the file layout written by :meth:`PWARX.save`.
FORMAT_VERSION = 1
#: Kinds of classifier input: ``"modified"`` x~(t) (Classifier II) or ``"standard"`` x(t) (Classifier I).
REGRESSORS: tuple[str, ...] = ("modified", "standard")
#: Score kinds of :meth:`PWARX.score`.
SCORE_KINDS: tuple[str, ...] = ("one-step", "simulation")
#: A free run is declared diverged when ``|y|`` exceeds this (before float overflow).
DIVERGENCE_LIMIT = 1e150

_TOP_KEYS = ("format", "format_version", "params", "n_u", "theta", "classifier", "fit", "labels",
             "written_by", "sha256")
_PARAM_KEYS = ("n_models", "na", "nb", "method", "classifier", "regressor", "method_options",
               "classifier_options", "random_state", "output_limits")
#: Entries of ``params`` a file may lack (files written before they existed): their defaults.
_OPTIONAL_PARAMS = {"output_limits": None}
_FIT_KEYS = ("method", "cost", "cost_history", "n_iter", "converged", "start_costs", "seconds")


# --------------------------------------------------------------------------- layout
@dataclass(frozen=True)
class RegressorLayout:
    """Where each signal sits in the regressor x(t), and what the classifier sees.

    ``x(t) = [y(t), ..., y(t-na+1), u(t), ..., u(t-nb+1)]`` where each u-lag is
    a block of ``n_u`` entries ``u_1, ..., u_q`` (see :mod:`pwaopt.regressors`);
    ``phi(t) = [x(t); 1]`` so ``theta[:, n_x]`` is the affine term.

    Attributes
    ----------
    na, nb, n_u : int
        Orders and number of inputs.
    regressor : {"modified", "standard"}
        Classifier input: x~(t) (3.13) or x(t) (3.11).
    """

    na: int
    nb: int
    n_u: int
    regressor: str

    @property
    def n_x(self) -> int:
        """Length of x(t): ``na + nb * n_u``."""
        return self.na + self.nb * self.n_u

    @property
    def n_phi(self) -> int:
        """Length of phi(t) = [x(t); 1], the number of parameters per model."""
        return self.n_x + 1

    @property
    def y_index(self) -> np.ndarray:
        """Positions of y(t), ..., y(t-na+1) in x(t)."""
        return np.arange(self.na)

    @property
    def u_now_index(self) -> np.ndarray:
        """Positions of u(t) (its ``n_u`` entries) in x(t); empty when ``nb == 0``."""
        return self.u_lag_index(0) if self.nb >= 1 else np.arange(0)

    @property
    def u_past_index(self) -> np.ndarray:
        """Positions of u(t-1), ..., u(t-nb+1) in x(t)."""
        return np.arange(self.na + self.n_u, self.n_x) if self.nb >= 1 else np.arange(0)

    def u_lag_index(self, lag: int) -> np.ndarray:
        """Positions of u(t - lag) in x(t), ``0 <= lag < nb``."""
        lag = check_int(lag, "lag", minimum=0)
        if lag >= self.nb:
            raise ValueError(f"lag must be < nb={self.nb}, got {lag}")
        start = self.na + lag * self.n_u
        return np.arange(start, start + self.n_u)

    @property
    def classifier_index(self) -> np.ndarray:
        """Positions in x(t) of the classifier's input (all of x, or x~ = x without u(t))."""
        if self.regressor == "standard":
            return np.arange(self.n_x)
        return np.concatenate([self.y_index, self.u_past_index]).astype(int)

    @property
    def n_classifier(self) -> int:
        """Length of the classifier's input."""
        return int(self.classifier_index.size)

    def assemble(self, y_lags: Any, u_lags: Any) -> np.ndarray:
        """Build x(t) from ``[y(t), ..., y(t-na+1)]`` and ``[u(t), ..., u(t-nb+1)]``.

        Parameters
        ----------
        y_lags : array_like of shape (na,)
        u_lags : array_like of shape (nb,) or (nb, n_u)
            Row ``k`` is u(t-k).

        Returns
        -------
        ndarray of shape (n_x,)
        """
        yl = as_array(y_lags, "y_lags", ndim=(0, 1)).reshape(-1)
        ul = as_array(u_lags, "u_lags", ndim=(0, 1, 2)).reshape(-1)
        if yl.size != self.na:
            raise DataError(f"y_lags must have {self.na} entries (na), got {yl.size}")
        if ul.size != self.nb * self.n_u:
            raise DataError(
                f"u_lags must have nb * n_u = {self.nb * self.n_u} entries, got {ul.size}"
            )
        return np.concatenate([yl, ul])


def regressor_layout(na: int, nb: int, n_u: int = 1, regressor: str = "standard") -> RegressorLayout:
    """The :class:`RegressorLayout` of orders ``na``, ``nb`` with ``n_u`` inputs.

    Raises
    ------
    TypeError, ValueError
        On non-integer or negative orders, ``na + nb == 0``, ``n_u < 1`` or an
        unknown ``regressor``.
    """
    na = check_int(na, "na", minimum=0)
    nb = check_int(nb, "nb", minimum=0)
    if na + nb == 0:
        raise ValueError("na + nb must be at least 1")
    n_u = check_int(n_u, "n_u", minimum=1)
    check_choice(regressor, "regressor", REGRESSORS)
    return RegressorLayout(na=na, nb=nb, n_u=n_u, regressor=regressor)


# --------------------------------------------------------------------------- helpers
def _argmax_select(scores: Any, values: Sequence[Any]) -> Any:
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


def _limits_to_json(limits: Any) -> list[float | None] | None:
    if limits is None:
        return None
    lo, hi = check_limits(limits, "output_limits")
    return [None if lo == -np.inf else lo, None if hi == np.inf else hi]


def _to_json_value(value: Any, where: str) -> Any:
    """Convert option values to plain JSON (numpy arrays and tuples become lists)."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        v = float(value)
        if not np.isfinite(v):
            raise TypeError(f"{where} is not finite")
        return v
    if isinstance(value, np.ndarray):
        return _to_json_value(value.tolist(), where)
    if isinstance(value, (list, tuple)):
        return [_to_json_value(v, where) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _to_json_value(v, f"{where}[{k!r}]") for k, v in value.items()}
    raise TypeError(f"{where} of type {type(value).__name__} has no JSON form")


def _options_to_json(options: Mapping[str, Any] | None, name: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in (options or {}).items():
        try:
            out[str(key)] = _to_json_value(value, f"{name}[{key!r}]")
        except TypeError as exc:
            warnings.warn(
                f"{exc}: it is left out of the saved file (the fitted model is saved in full; "
                "only a refit would miss it)",
                UserWarning,
                stacklevel=3,
            )
    return out


def _float_to_json(v: float) -> float | str:
    v = float(v)
    if np.isfinite(v):
        return v
    return "nan" if np.isnan(v) else ("inf" if v > 0 else "-inf")


def _float_from_json(v: Any, key: str) -> float:
    if isinstance(v, str) and v in ("nan", "inf", "-inf"):
        return float(v)
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise ModelFileError(f"{key!r} must be a number, got {v!r}")
    return float(v)


def _canonical(doc: Mapping[str, Any]) -> bytes:
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False).encode("ascii")


def _checksum(doc: Mapping[str, Any]) -> str:
    return hashlib.sha256(_canonical(doc)).hexdigest()


def _reject_constant(name: str) -> None:
    raise ModelFileError(f"model file holds the non-finite JSON constant {name}")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise ModelFileError(f"model file repeats the key {k!r}")
        out[k] = v
    return out


def _decode_matrix(value: Any, key: str, shape: tuple[int, int]) -> np.ndarray:
    if not isinstance(value, list) or not all(isinstance(r, list) for r in value):
        raise ModelFileError(f"{key!r} must be a list of rows (shape {shape})")
    for row in value:
        for v in row:
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                raise ModelFileError(f"{key!r} must hold only numbers, found {v!r}")
    try:
        arr = np.array(value, dtype=np.float64)
    except ValueError:
        raise ModelFileError(f"{key!r} is not a rectangular array") from None
    if arr.shape != shape:
        raise ModelFileError(f"{key!r} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelFileError(f"{key!r} holds NaN or infinite values")
    return arr


def _linear_classifier(W: Any, b: Any, n_models: int, n_features: int) -> Classifier:
    """A ``"logistic"`` classifier with the given affine scores ``x @ W.T + b`` (no fit)."""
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


# ------------------------------------------------ shared by PWARX and SmoothPWARX
def _check_theta(theta: Any, layout: RegressorLayout) -> np.ndarray:
    """``theta`` as an (N, n_phi) array, N >= 1, or a :class:`DataError` naming the orders."""
    th = as_array(theta, "theta", ndim=2)
    if th.shape[0] < 1 or th.shape[1] != layout.n_phi:
        raise DataError(
            f"theta must have shape (N, {layout.n_phi}) for na={layout.na}, nb={layout.nb}, "
            f"n_u={layout.n_u}, got {th.shape}"
        )
    return th


def _json_seed(random_state: Any) -> int | None:
    """``random_state`` if it is an int seed (the only kind with a JSON form), else None."""
    if isinstance(random_state, numbers.Integral) and not isinstance(random_state, bool):
        return int(random_state)
    return None


def _check_regressors(X: Any, layout: RegressorLayout) -> np.ndarray:
    """Standard regressor rows ``X`` as an (n, n_x) array, or a :class:`DataError`."""
    X = as_array(X, "X", ndim=2)
    if X.shape[1] != layout.n_x:
        raise DataError(f"X must have {layout.n_x} columns (the regressor x(t)), got shape {X.shape}")
    return X


def _predict_record(model: Any, u: Any, y: Any) -> np.ndarray:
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


def _check_free_run(model: Any, u: Any, y_init: Any) -> tuple[np.ndarray, np.ndarray]:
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


def _free_run(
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


def _read_json(path: str | os.PathLike[str]) -> Any:
    """The JSON document of a model file (NaN/inf and repeated keys rejected), or ModelFileError."""
    with open(path, "rb") as fh:
        raw = fh.read()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ModelFileError(f"{os.fspath(path)!r} is not UTF-8 text") from None
    try:
        return json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as exc:
        raise ModelFileError(f"{os.fspath(path)!r} is not valid JSON: {exc}") from None


def _write_json(doc: Mapping[str, Any], path: str | os.PathLike[str]) -> None:
    text = json.dumps(doc, indent=1, allow_nan=False)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text + "\n")


def _verify_checksum(doc: Mapping[str, Any], what: str) -> None:
    """Raise ModelFileError unless ``doc["sha256"]`` is the checksum of the rest of ``doc``."""
    stored = doc["sha256"]
    try:
        actual = _checksum({k: v for k, v in doc.items() if k != "sha256"})
    except (TypeError, ValueError) as exc:
        raise ModelFileError(f"{what} content is not canonical JSON: {exc}") from None
    if not isinstance(stored, str) or not hmac.compare_digest(stored, actual):
        raise ModelFileError(
            f"{what} checksum mismatch: the content was modified after it was saved "
            "(or the file is corrupted)"
        )


# --------------------------------------------------------------------------- estimator
class PWARX(BaseEstimator):
    """Piecewise-affine ARX model identified in two steps (thesis chapter 3).

    Parameters
    ----------
    n_models : int, default 4
        Number of affine submodels N.
    na, nb : int, default 2
        Numbers of output and input terms of x(t) (pwaopt's convention: the
        thesis's n_a + 1 and n_b + 1).
    method : str, default "lhm"
        First-step method (section 3.3): ``"lhm"`` (least harmonic mean,
        the least noise-sensitive), ``"lgm"`` or any name of
        :func:`pwaopt.identification.method_names`.
    classifier : str or Classifier, default "mlp"
        Second-step classifier (section 3.4): ``"mlp"``, ``"svm"``,
        ``"linear-svm"`` or ``"logistic"`` (see :mod:`pwaopt.classifiers`),
        or an unfitted :class:`~pwaopt.classifiers.Classifier` (cloned).
    regressor : {"modified", "standard"}, default "modified"
        Classifier input: the modified regressor x~(t) without u(t)
        (Classifier II, (3.13), which keeps one-step-ahead control cheap) or
        the standard x(t) (Classifier I, (3.11)).  The parameters always use
        the full phi(t) (Remark 3.1).
    method_options : dict, optional
        Keyword options of the first-step method (e.g. ``n_init``,
        ``max_iter``); unset options keep the method's defaults.
    classifier_options : dict, optional
        Hyperparameters of the classifier (e.g. ``hidden_layer_sizes``).
    random_state : int, numpy Generator or None
        Seed of both steps (random starts and classifier initialisation):
        same seed, same model.
    output_limits : (lo, hi), optional
        Known saturation of the output: predictions and free runs are
        clipped to ``[lo, hi]`` (either side ``None`` for no limit), and
        ``fit`` leaves the targets at or beyond a limit out (module docstring).

    Attributes
    ----------
    theta_ : ndarray of shape (n_models, na + nb * n_u + 1)
        Row ``m``: parameters of submodel ``m``, ``y(t+1) = phi(t)^T theta_[m]``.
    fit_ : SwitchedFit or None
        Result of the first step (``None`` for :meth:`from_parts`).
    classifier_ : Classifier
        The fitted mode classifier ``sigma = h(x)`` or ``h(x~)``.
    labels_ : ndarray of int or None
        Mode of every training regressor, ``argmin_j |e_j(t)|`` (section 3.4)
        (of those whose target is within ``output_limits``).
    n_u_ : int
        Number of inputs seen in ``fit``.
    n_iter_ : int
        Sweeps of the first-step method.

    Examples
    --------
    >>> plant = po.models.get("nl2")
    >>> u = po.signals.uniform(4001, -2.2, 2.2, random_state=0)
    >>> m = po.PWARX(n_models=4, na=2, nb=2, random_state=0).fit(u, plant.simulate(u))
    >>> u_test = po.signals.input_3_26(300)
    >>> m.score(u_test, plant.simulate(u_test))           # one-step Fit (3.34), in %
    """

    def __init__(
        self,
        n_models: int = 4,
        na: int = 2,
        nb: int = 2,
        method: str = "lhm",
        classifier: str | Classifier = "mlp",
        regressor: str = "modified",
        method_options: Mapping[str, Any] | None = None,
        classifier_options: Mapping[str, Any] | None = None,
        random_state: Any = None,
        output_limits: tuple[float | None, float | None] | None = None,
    ) -> None:
        self.n_models = n_models
        self.na = na
        self.nb = nb
        self.method = method
        self.classifier = classifier
        self.regressor = regressor
        self.method_options = method_options
        self.classifier_options = classifier_options
        self.random_state = random_state
        self.output_limits = output_limits

    # ------------------------------------------------------------------ checks
    def _check_params(self) -> None:
        check_int(self.n_models, "n_models", minimum=1)
        regressor_layout(self.na, self.nb, 1, self.regressor)
        if not isinstance(self.method, str):
            raise TypeError(f"method must be a method name (str), got {type(self.method).__name__}")
        get_method(self.method)  # ValueError listing the known names
        if isinstance(self.classifier, str):
            if self.classifier not in _classifiers.names():
                raise ValueError(
                    f"classifier must be one of {', '.join(map(repr, _classifiers.names()))} "
                    f"or a Classifier, got {self.classifier!r}"
                )
        elif not isinstance(self.classifier, Classifier):
            raise TypeError(
                f"classifier must be a name or a Classifier, got {type(self.classifier).__name__}"
            )
        for name in ("method_options", "classifier_options"):
            opts = getattr(self, name)
            if opts is not None and not isinstance(opts, Mapping):
                raise TypeError(f"{name} must be a dict or None, got {type(opts).__name__}")
            if opts and "random_state" in opts:
                raise ValueError(
                    f"{name} must not set random_state: PWARX(random_state=...) seeds both steps"
                )
        if self.method_options and "n_models" in self.method_options:
            raise ValueError("method_options must not set n_models: use PWARX(n_models=...)")
        if self.classifier_options and "n_classes" in self.classifier_options:
            raise ValueError("classifier_options must not set n_classes: it is n_models")
        check_limits(self.output_limits, "output_limits")

    @property
    def limits(self) -> tuple[float, float]:
        """``output_limits`` as floats, ``(-inf, inf)`` when there are none."""
        return check_limits(self.output_limits, "output_limits")

    def _check_fitted(self) -> None:
        if not hasattr(self, "theta_"):
            raise NotFittedError(
                "this PWARX is not fitted yet: call fit(u, y), PWARX.load(path) or PWARX.from_parts(...)"
            )

    def _make_classifier(self, seed: int) -> Classifier:
        opts = dict(self.classifier_options or {})
        if isinstance(self.classifier, Classifier):
            clf = clone(self.classifier)
            if opts:
                clf.set_params(**opts)
            if "random_state" in clf.get_params(deep=False) and clf.get_params()["random_state"] is None:
                clf.set_params(random_state=seed)
            return clf
        return _classifiers.get(self.classifier, random_state=seed, **opts)

    # --------------------------------------------------------------------- fit
    def fit(self, u: Any, y: Any) -> PWARX:
        """Identify the PWARX model from an input-output record (sections 3.3-3.4).

        Parameters
        ----------
        u : array_like of shape (T,) or (T, n_u)
            Input record, time along axis 0.
        y : array_like of shape (T,) or (T, 1)
            Output record (single output).

        Returns
        -------
        self

        Raises
        ------
        DataError
            On NaN/inf, mismatched lengths, several outputs, or fewer
            regressors than parameters per model.
        ValueError, TypeError
            On bad parameters (unknown method or classifier, negative orders,
            ...).

        Warns
        -----
        ConvergenceWarning
            From the first-step method or the classifier when they stop at
            their iteration limit.
        """
        self._check_params()
        layout = regressor_layout(self.na, self.nb, 1, self.regressor)
        reg = arx_regressors(u, y, layout.na, layout.nb)
        n_u = (reg.X.shape[1] - layout.na) // layout.nb if layout.nb else as_signal(u, "u").shape[1]
        layout = regressor_layout(layout.na, layout.nb, n_u, self.regressor)
        lo, hi = self.limits
        inside = (reg.Y > lo) & (reg.Y < hi)  # censored targets (at a limit) are left out
        X, Y = reg.X[inside], reg.Y[inside]
        Phi = add_constant(X)
        n_rows, d = Phi.shape
        if n_rows < d:
            if not inside.all():
                raise DataError(
                    f"only {n_rows} of {inside.size} targets lie strictly inside output_limits="
                    f"{self.output_limits} (the others are censored and left out), but each model has "
                    f"{d} parameters: need at least {d} targets inside the limits"
                )
            raise DataError(
                f"u and y give {n_rows} regressors but each model has {d} parameters: "
                f"need at least {d + first_index(layout.na, layout.nb) + 1} samples"
            )
        Xc = X[:, layout.classifier_index]
        if Xc.shape[1] == 0:
            raise ValueError(
                f"the modified regressor is empty for na={layout.na}, nb={layout.nb}: "
                "use regressor='standard' or larger orders"
            )
        rng = as_generator(self.random_state)
        seed_method, seed_clf = (int(s) for s in rng.integers(0, 2**31 - 1, size=2))
        fit = get_method(self.method)(
            Phi, Y, self.n_models, random_state=seed_method, **dict(self.method_options or {})
        )
        labels = fit.labels(Phi, Y)
        clf = self._make_classifier(seed_clf).fit(Xc, labels, n_classes=self.n_models)
        logger.debug(
            "PWARX fit: %s (%d sweeps, %.3g s), %s classifier on %d samples",
            self.method, fit.n_iter, fit.seconds, clf.kind, n_rows,
        )
        self.fit_ = fit
        self.theta_ = np.array(fit.theta, dtype=float)
        self.labels_ = np.asarray(labels, dtype=np.int64)
        self.classifier_ = clf
        self.n_u_ = int(n_u)
        self.n_iter_ = int(fit.n_iter)
        return self

    @classmethod
    def from_parts(
        cls,
        theta: Any,
        classifier: Classifier | tuple[Any, Any] | None,
        na: int,
        nb: int,
        regressor: str = "modified",
        *,
        n_u: int = 1,
        method: str = "lhm",
        random_state: Any = None,
        output_limits: tuple[float | None, float | None] | None = None,
    ) -> PWARX:
        """A fitted model from known parameters and a known partition.

        Parameters
        ----------
        theta : array_like of shape (N, na + nb * n_u + 1)
            Submodel parameters, rows as :attr:`theta_`.
        classifier : Classifier, (W, b) or None
            A fitted classifier on the classifier input (x or x~) with
            ``n_classes_ == N``; or the affine scores ``s(x) = W x + b``
            (``W`` of shape (N, n_classifier), ``b`` of shape (N,)), kept as a
            ``"logistic"`` classifier; ``None`` only when N = 1.
        na, nb : int
            Orders of x(t).
        regressor : {"modified", "standard"}, default "modified"
            Classifier input.
        n_u : int, default 1
            Number of inputs.
        method : str, default "lhm"
            Recorded as the model's ``method`` parameter (used by a refit).
        random_state : optional
            Recorded as the model's ``random_state``.
        output_limits : (lo, hi), optional
            Output saturation (see :class:`PWARX`).

        Returns
        -------
        PWARX
            With ``fit_ = None`` and ``labels_ = None``.

        Raises
        ------
        DataError
            If the shapes of ``theta`` or the classifier do not match the orders.
        TypeError
            If ``classifier`` is of the wrong kind.
        """
        layout = regressor_layout(na, nb, n_u, regressor)
        th = _check_theta(theta, layout)
        n_models = th.shape[0]
        if classifier is None:
            if n_models != 1:
                raise TypeError("classifier may be None only for a single model (N = 1)")
            clf = _linear_classifier(
                np.zeros((1, layout.n_classifier)), np.zeros(1), 1, layout.n_classifier
            )
        elif isinstance(classifier, tuple) and len(classifier) == 2:
            clf = _linear_classifier(classifier[0], classifier[1], n_models, layout.n_classifier)
        elif isinstance(classifier, Classifier):
            if not hasattr(classifier, "score_weights_"):
                raise NotFittedError("from_parts needs a fitted classifier")
            clf = classifier
        else:
            raise TypeError(
                f"classifier must be a fitted Classifier, a (W, b) pair or None, got {type(classifier).__name__}"
            )
        if clf.n_classes_ != n_models or clf.n_features_in_ != layout.n_classifier:
            raise DataError(
                f"the classifier must have {n_models} classes and {layout.n_classifier} input features "
                f"({regressor} regressor), got {clf.n_classes_} and {clf.n_features_in_}"
            )
        model = cls(
            n_models=n_models, na=layout.na, nb=layout.nb, method=method, classifier=clf.kind,
            regressor=regressor, random_state=random_state, output_limits=output_limits,
        )
        model._check_params()
        model.theta_ = th
        model.classifier_ = clf
        model.fit_ = None
        model.labels_ = None
        model.n_u_ = layout.n_u
        model.n_iter_ = 0
        return model

    # ---------------------------------------------------------------- layout
    @property
    def regressor_layout(self) -> RegressorLayout:
        """The :class:`RegressorLayout` of the fitted model (where u(t) sits in x, ...)."""
        self._check_fitted()
        return regressor_layout(self.na, self.nb, self.n_u_, self.regressor)

    @property
    def n_start(self) -> int:
        """Number of initial outputs a free run needs: ``max(na, nb, 1)``."""
        return max(int(self.na), int(self.nb), 1)

    def classifier_input(self, X: Any) -> np.ndarray:
        """Select the classifier's input (x or x~) from standard regressor rows.

        Parameters
        ----------
        X : array_like of shape (n, n_x)
            Standard regressors x(t).

        Returns
        -------
        ndarray of shape (n, n_classifier)
        """
        layout = self.regressor_layout
        return _check_regressors(X, layout)[:, layout.classifier_index]

    # --------------------------------------------------------------- predict
    def mode(self, x: Any) -> np.ndarray | int:
        """Active submodel sigma = h(.) of classifier-input rows (3.9).

        Parameters
        ----------
        x : array_like of shape (n_classifier,) or (n, n_classifier)
            Classifier inputs: x~(t) for ``regressor="modified"``, x(t) for
            ``"standard"`` (use :meth:`classifier_input` to select them from x(t)).

        Returns
        -------
        int or ndarray of int64, shape (n,)
            Modes numbered from 0.
        """
        self._check_fitted()
        X = as_array(x, "x", ndim=(1, 2))
        single = X.ndim == 1
        X2 = X.reshape(1, -1) if single else X
        n_c = self.regressor_layout.n_classifier
        if X2.shape[1] != n_c:
            raise DataError(
                f"x must have {n_c} columns (the {self.regressor} regressor), got shape {X.shape}"
            )
        m = self.classifier_.predict(X2)
        return int(m[0]) if single else m

    def predict_from_regressors(self, X: Any) -> np.ndarray:
        """One-step predictions ``phi(t)^T theta_h(.)`` of standard regressor rows.

        Parameters
        ----------
        X : array_like of shape (n, n_x)
            Standard regressors x(t) (rows as :func:`pwaopt.arx_regressors` builds them).

        Returns
        -------
        ndarray of shape (n,)
            Predictions of y(t+1); the numpy twin of :meth:`to_casadi`.
        """
        Xc = self.classifier_input(X)
        X = as_array(X, "X", ndim=2)
        modes = self.classifier_.predict(Xc)
        return saturate(np.einsum("ij,ij->i", add_constant(X), self.theta_[modes]), self.limits)

    def _check_u(self, U: np.ndarray) -> None:
        if U.shape[1] != self.n_u_:
            raise DataError(f"u must have {self.n_u_} input column(s) (n_u_), got shape {U.shape}")

    def predict(self, u: Any, y: Any) -> np.ndarray:
        """One-step-ahead prediction of a record: ``y_hat(t+1) = phi(t)^T theta_sigma(t)``.

        Parameters
        ----------
        u : array_like of shape (T,) or (T, n_u)
        y : array_like of shape (T,) or (T, 1)
            Measured outputs, used to build the regressors.

        Returns
        -------
        ndarray of the shape of ``y``
            ``y_hat[t]`` predicts ``y[t]`` from data up to ``t - 1``; the first
            ``max(na, nb)`` entries are NaN (no regressor exists).

        Raises
        ------
        DataError
            On NaN, mismatched lengths, a wrong number of inputs or a record
            too short to form a regressor.
        """
        self._check_fitted()
        return _predict_record(self, u, y)

    def simulate(self, u: Any, y_init: Any) -> np.ndarray:
        """Free-run simulation: the model's own past outputs feed its regressor.

        Parameters
        ----------
        u : array_like of shape (T,) or (T, n_u)
            Input record.
        y_init : array_like of shape (n_start,)
            The first ``max(na, nb)`` outputs y(0), ..., y(n_start - 1)
            (past inputs come from ``u``).

        Returns
        -------
        ndarray of shape (T,)
            ``y[:n_start] = y_init``, then ``y(t+1) = phi(t)^T theta_h(.)`` with
            phi(t) built from simulated outputs.

        Warns
        -----
        SimulationDivergedWarning
            If the run exceeds ``DIVERGENCE_LIMIT`` in magnitude; the rest
            of the output is NaN.
        """
        self._check_fitted()
        U, y0 = _check_free_run(self, u, y_init)
        theta_x, theta_c = self.theta_[:, :-1], self.theta_[:, -1]
        lo, hi = self.limits

        def argmax_submodel(s: np.ndarray, x: np.ndarray) -> float:
            m = int(np.argmax(s))
            return min(hi, max(lo, float(theta_x[m] @ x + theta_c[m])))

        return _free_run(self, U, y0, argmax_submodel)

    def score(self, u: Any, y: Any, kind: str = "one-step") -> float:
        """Fit (3.27) in percent of the model on a record.

        Parameters
        ----------
        u, y : array_like
            Test record (as for :meth:`predict`).
        kind : {"one-step", "simulation"}, default "one-step"
            One-step-ahead predictions, or a free run started from the first
            ``max(na, nb)`` measured outputs.  Both are scored on the
            samples ``t >= max(na, nb)``.

        Returns
        -------
        float
            ``100 (1 - ||y - y_hat|| / ||y - mean(y)||)``; ``-inf`` when the
            free run diverged.
        """
        check_choice(kind, "kind", SCORE_KINDS)
        self._check_fitted()
        y_arr = as_array(y, "y", ndim=(1, 2))
        if y_arr.ndim == 2 and y_arr.shape[1] != 1:
            raise DataError(f"y must have one output column, got shape {y_arr.shape}")
        yv = y_arr.reshape(-1)
        n0 = self.n_start
        if kind == "one-step":
            return float(fit_percent(yv, self.predict(u, yv)))
        U = as_signal(u, "u")
        if U.shape[0] != yv.shape[0]:
            raise DataError(f"u and y must have the same number of rows: u has {U.shape[0]}, y has {yv.shape[0]}")
        if yv.shape[0] < n0 + 1:
            raise DataError(f"y needs at least {n0 + 1} samples for a free run, got {yv.shape[0]}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SimulationDivergedWarning)
            sim = self.simulate(U, yv[:n0])
        if not np.all(np.isfinite(sim)):
            return -np.inf
        return float(fit_percent(yv[n0:], sim[n0:]))

    # ------------------------------------------------------------------ CasADi
    def _symbol(self, symbol: str) -> Any:
        if symbol not in ("SX", "MX"):
            raise ValueError(f"symbol must be 'SX' or 'MX', got {symbol!r}")
        return ca.SX if symbol == "SX" else ca.MX

    def to_casadi(self, symbol: str = "SX") -> ca.Function:
        """The whole one-step predictor as ``casadi.Function('pwarx', [x], [y_next, s])``.

        ``s`` is the score vector of the classifier (on x~(t) = x(t) without
        u(t) for Classifier II, so ``s`` does not depend on the u(t) entries
        then), and ``y_next = phi(x)^T theta_argmax(s)`` with the first
        index on ties (saturated to ``output_limits``), exactly as
        :meth:`predict_from_regressors`.

        Parameters
        ----------
        symbol : {"SX", "MX"}, default "SX"

        Returns
        -------
        casadi.Function
            Input ``x`` (n_x, 1), the standard regressor; outputs ``y_next``
            (1, 1) and ``s`` (n_models, 1).
        """
        self._check_fitted()
        sym = self._symbol(symbol)
        layout = self.regressor_layout
        x = sym.sym("x", layout.n_x)
        s = self.classifier_.to_casadi(self._classifier_part(x, layout))
        phi = ca.vertcat(x, 1)
        preds = [ca.dot(ca.DM(row), phi) for row in self.theta_]
        y_next = saturate(_argmax_select(s, preds), self.limits)
        return ca.Function("pwarx", [x], [y_next, s], ["x"], ["y_next", "s"])

    @staticmethod
    def _classifier_part(x: Any, layout: RegressorLayout) -> Any:
        idx = [int(i) for i in layout.classifier_index]
        if len(idx) == layout.n_x:
            return x
        return ca.vertcat(*[x[i] for i in idx])

    def classifier_casadi(self, symbol: str = "SX") -> ca.Function:
        """The score vector alone, ``casadi.Function('scores', [x], [s])``, x the standard regressor."""
        self._check_fitted()
        sym = self._symbol(symbol)
        layout = self.regressor_layout
        x = sym.sym("x", layout.n_x)
        s = self.classifier_.to_casadi(self._classifier_part(x, layout))
        return ca.Function("scores", [x], [s], ["x"], ["s"])

    # --------------------------------------------------------------- persistence
    def to_dict(self) -> dict[str, Any]:
        """The JSON document of :meth:`save` (with its ``sha256`` checksum)."""
        self._check_fitted()
        params = {
            "n_models": int(self.n_models),
            "na": int(self.na),
            "nb": int(self.nb),
            "method": str(self.method),
            "classifier": self.classifier_.kind,
            "regressor": str(self.regressor),
            "method_options": _options_to_json(self.method_options, "method_options"),
            "classifier_options": _options_to_json(self.classifier_options, "classifier_options"),
            "random_state": _json_seed(self.random_state),
        }
        if self.output_limits is not None:  # written only when set: files without limits stay readable by
            params["output_limits"] = _limits_to_json(self.output_limits)  # pwaopt versions before it
        fit = None
        if self.fit_ is not None:
            f = self.fit_
            fit = {
                "method": f.method,
                "cost": _float_to_json(f.cost),
                "cost_history": [_float_to_json(c) for c in f.cost_history],
                "n_iter": int(f.n_iter),
                "converged": bool(f.converged),
                "start_costs": [_float_to_json(c) for c in f.start_costs],
                "seconds": float(f.seconds),
            }
        from pwaopt import __version__

        doc: dict[str, Any] = {
            "format": FILE_FORMAT,
            "format_version": FORMAT_VERSION,
            "params": params,
            "n_u": int(self.n_u_),
            "theta": self.theta_.tolist(),
            "classifier": self.classifier_.to_dict(),
            "fit": fit,
            "labels": None if self.labels_ is None else [int(v) for v in self.labels_],
            "written_by": f"pwaopt {__version__}",
        }
        doc["sha256"] = _checksum(doc)
        return doc

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the fitted model as versioned JSON with a SHA-256 checksum (no pickle).

        The file holds the format name and version, every parameter, theta,
        the classifier's :meth:`~pwaopt.classifiers.Classifier.to_dict`, the
        first-step summary and the training labels; ``sha256`` is the hash of
        the canonical JSON (sorted keys, no spaces) of everything else, so
        :meth:`load` detects any change.  Floats are written exactly.
        """
        _write_json(self.to_dict(), path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> PWARX:
        """Read a model written by :meth:`save`.

        Raises
        ------
        ModelFileError
            If the file is not JSON, lacks or repeats entries, has an unknown
            format or version, a checksum that does not match its content
            (tampered or corrupted), wrong shapes or non-finite numbers.
        OSError
            If the file cannot be read.
        """
        return cls.from_dict(_read_json(path))

    @classmethod
    def from_dict(cls, doc: Any) -> PWARX:
        """Rebuild a model from :meth:`to_dict` output (checks as :meth:`load`)."""
        if not isinstance(doc, dict):
            raise ModelFileError(f"a PWARX model file must hold a JSON object, got {type(doc).__name__}")
        if doc.get("format") != FILE_FORMAT:
            raise ModelFileError(f"not a PWARX model file: 'format' is {doc.get('format')!r}, expected {FILE_FORMAT!r}")
        version = doc.get("format_version")
        if isinstance(version, bool) or version != FORMAT_VERSION:
            raise ModelFileError(
                f"unsupported PWARX format_version {version!r}; this pwaopt reads {FORMAT_VERSION}"
            )
        missing = [k for k in _TOP_KEYS if k not in doc]
        if missing:
            raise ModelFileError(f"PWARX model file lacks entries {missing}")
        unknown = sorted(set(doc) - set(_TOP_KEYS))
        if unknown:
            raise ModelFileError(f"PWARX model file has unknown entries {unknown}")
        _verify_checksum(doc, "PWARX model file")

        params = doc["params"]
        if not isinstance(params, dict):
            raise ModelFileError("'params' must be a JSON object")
        missing = [k for k in _PARAM_KEYS if k not in params and k not in _OPTIONAL_PARAMS]
        unknown = sorted(set(params) - set(_PARAM_KEYS))
        if missing or unknown:
            raise ModelFileError(f"'params' lacks {missing} / has unknown {unknown}")
        for key in ("method_options", "classifier_options"):
            if not isinstance(params[key], dict):
                raise ModelFileError(f"params[{key!r}] must be a JSON object")
        rs = params["random_state"]
        if rs is not None and (isinstance(rs, bool) or not isinstance(rs, int)):
            raise ModelFileError(f"params['random_state'] must be an integer or null, got {rs!r}")
        limits = params.get("output_limits", _OPTIONAL_PARAMS["output_limits"])
        if limits is not None:
            if not isinstance(limits, list) or len(limits) != 2:
                raise ModelFileError(f"params['output_limits'] must be null or a [lo, hi] list, got {limits!r}")
            limits = tuple(limits)
        model = cls(**{**params, "output_limits": limits})
        try:
            model._check_params()
        except (TypeError, ValueError) as exc:
            raise ModelFileError(f"invalid PWARX parameters in the file: {exc}") from None
        n_u = doc["n_u"]
        if isinstance(n_u, bool) or not isinstance(n_u, int) or n_u < 1:
            raise ModelFileError(f"'n_u' must be a positive integer, got {n_u!r}")
        layout = regressor_layout(model.na, model.nb, n_u, model.regressor)
        theta = _decode_matrix(doc["theta"], "theta", (model.n_models, layout.n_phi))
        clf = _classifiers.from_dict(doc["classifier"])
        if clf.kind != model.classifier:
            raise ModelFileError(
                f"the classifier is of kind {clf.kind!r} but params say {model.classifier!r}"
            )
        if clf.n_classes_ != model.n_models or clf.n_features_in_ != layout.n_classifier:
            raise ModelFileError(
                f"the classifier must have {model.n_models} classes and {layout.n_classifier} features, "
                f"got {clf.n_classes_} and {clf.n_features_in_}"
            )
        fit = cls._fit_from_json(doc["fit"], theta)
        labels = doc["labels"]
        if labels is not None:
            if not isinstance(labels, list) or not all(
                isinstance(v, int) and not isinstance(v, bool) and 0 <= v < model.n_models for v in labels
            ):
                raise ModelFileError(f"'labels' must be a list of mode indices in 0..{model.n_models - 1}")
            labels = np.asarray(labels, dtype=np.int64)
        model.theta_ = theta
        model.classifier_ = clf
        model.fit_ = fit
        model.labels_ = labels
        model.n_u_ = n_u
        model.n_iter_ = 0 if fit is None else fit.n_iter
        return model

    @staticmethod
    def _fit_from_json(f: Any, theta: np.ndarray) -> SwitchedFit | None:
        if f is None:
            return None
        if not isinstance(f, dict) or sorted(f) != sorted(_FIT_KEYS):
            raise ModelFileError(f"'fit' must be null or an object with the entries {list(_FIT_KEYS)}")
        for key in ("cost_history", "start_costs"):
            if not isinstance(f[key], list):
                raise ModelFileError(f"fit[{key!r}] must be a list")
        n_iter = f["n_iter"]
        if isinstance(n_iter, bool) or not isinstance(n_iter, int) or n_iter < 0:
            raise ModelFileError(f"fit['n_iter'] must be a non-negative integer, got {n_iter!r}")
        if not isinstance(f["converged"], bool) or not isinstance(f["method"], str):
            raise ModelFileError("fit['converged'] must be a boolean and fit['method'] a string")
        return SwitchedFit(
            theta=theta.copy(),
            cost=_float_from_json(f["cost"], "cost"),
            cost_history=np.array([_float_from_json(c, "cost_history") for c in f["cost_history"]]),
            n_iter=n_iter,
            converged=f["converged"],
            method=f["method"],
            start_costs=np.array([_float_from_json(c, "start_costs") for c in f["start_costs"]]),
            seconds=_float_from_json(f["seconds"], "seconds"),
        )
