"""Multilayer-perceptron mode classifier (``"mlp"``), the thesis's neural network.

Defaults (kept here, in one place):

* ``hidden_layer_sizes=(20,)``: one hidden layer of 20 units, enough for the
  2-16 regions of the thesis's examples in 2-5 dimensional regressor spaces,
  and a small CasADi graph for Method IV.
* ``activation="tanh"``: smooth (infinitely differentiable), so the Method IV
  constraint ``score_s - score_j >= margin`` has continuous gradients and
  Hessians for IPOPT, and the scores are bounded.  ReLU would give kinks
  (non-differentiable points) that interior-point solvers handle badly.
* ``solver="lbfgs"``: full-batch quasi-Newton, which scikit-learn recommends
  for small data sets (a few thousand samples, as here); it is deterministic
  for a given ``random_state`` (initial weights) and converges faster and
  more tightly than ``adam``.
* ``max_iter=2000``, ``alpha=1e-4`` (L2 penalty, scikit-learn's default).
* Training runs on one BLAS thread: many times faster on a loaded machine
  (:mod:`pwaopt.classifiers.base`, "Threads").

The scores are the pre-softmax logits (centred, see :mod:`pwaopt.classifiers.base`).

Cost-sensitive fitting (``fit(..., sample_weight=w)``) passes the weights to
scikit-learn's ``MLPClassifier.fit``, which takes them from scikit-learn 1.7 on
(the weighted mean of the log-loss); with an older scikit-learn the network is
trained on a weighted bootstrap resample drawn with ``random_state``
(:func:`weighted_resample`), whose expected loss is the same.
"""

from __future__ import annotations

import inspect
import numbers
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
from scipy.special import expit
from sklearn.neural_network import MLPClassifier as _SkMLPClassifier

from pwaopt._validation import check_choice
from pwaopt.classifiers._decode import decode_array
from pwaopt.classifiers._inputs import sklearn_seed
from pwaopt.classifiers.base import Classifier
from pwaopt.exceptions import ModelFileError

__all__ = [
    "DEFAULT_ACTIVATION",
    "DEFAULT_ALPHA",
    "DEFAULT_HIDDEN_LAYER_SIZES",
    "activation",
    "DEFAULT_MAX_ITER",
    "DEFAULT_SOLVER",
    "MLPClassifier",
]

DEFAULT_HIDDEN_LAYER_SIZES: tuple[int, ...] = (20,)
DEFAULT_ACTIVATION: str = "tanh"
DEFAULT_SOLVER: str = "lbfgs"
DEFAULT_ALPHA: float = 1e-4
DEFAULT_MAX_ITER: int = 2000

#: Whether this scikit-learn's ``MLPClassifier.fit`` takes ``sample_weight`` (1.7 and later).
_SK_MLP_WEIGHTS: bool = "sample_weight" in inspect.signature(_SkMLPClassifier.fit).parameters


def weighted_resample(
    Z: np.ndarray, y: np.ndarray, weight: np.ndarray, random_state: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Bootstrap resample of ``(Z, y)``, sample ``t`` drawn with probability ``weight_t / sum``.

    The fallback of cost-sensitive fitting for estimators without
    ``sample_weight``: the expected weighted loss of the resample equals the
    weighted loss of the data.  Deterministic for an int ``random_state``.
    Every mode present in ``y`` keeps at least one sample (its heaviest), so
    the fitted classifier has the same score columns.
    """
    rng = np.random.default_rng(sklearn_seed(random_state))
    idx = rng.choice(Z.shape[0], size=Z.shape[0], p=weight / weight.sum())
    missing = np.setdiff1d(np.unique(y), np.unique(y[idx]))
    extra = [int(np.flatnonzero(y == k)[np.argmax(weight[y == k])]) for k in missing]
    idx = np.concatenate([idx, np.asarray(extra, dtype=np.int64)])
    return Z[idx], y[idx]


#: Hidden-layer activations implemented in numpy and CasADi.
ACTIVATIONS: tuple[str, ...] = ("tanh", "relu", "logistic", "identity")


def activation(name: str, h: np.ndarray) -> np.ndarray:
    """The hidden-layer activation ``name`` (``activation_`` of a fitted MLP: tanh, relu, logistic, identity) of ``h``."""
    if name == "tanh":
        return np.tanh(h)
    if name == "relu":
        return np.maximum(h, 0.0)
    if name == "logistic":
        return expit(h)
    return h


def _act_casadi(name: str, h: Any) -> Any:
    if name == "tanh":
        return ca.tanh(h)
    if name == "relu":
        return ca.fmax(h, 0)
    if name == "logistic":
        return 1 / (1 + ca.exp(-h))
    return h


class MLPClassifier(Classifier):
    """Mode classifier by a multilayer perceptron (scikit-learn ``MLPClassifier``).

    Parameters
    ----------
    n_classes : int, optional
        Total number of modes (may instead be given to :meth:`fit`).
    hidden_layer_sizes : tuple of int, default (20,)
        Units per hidden layer.
    activation : {"tanh", "relu", "logistic", "identity"}, default "tanh"
        Hidden-layer activation.
    solver : {"lbfgs", "adam", "sgd"}, default "lbfgs"
        Training algorithm.
    alpha : float, default 1e-4
        L2 penalty.
    max_iter : int, default 2000
        Maximum number of training iterations.
    random_state : int, numpy Generator or None
        Seed of the initial weights; same seed, same classifier.

    Attributes
    ----------
    activation_ : str
        Activation used by the fitted network (fixed at fit time).
    hidden_weights_ : list of ndarray
        Weights of the hidden layers, ``(n_in, n_out)`` each:
        ``h_next = act(h @ W + b)``.
    hidden_biases_ : list of ndarray
        Their biases.

    Notes
    -----
    ``scores(x)`` is the network's output layer before the softmax (logistic
    unit with two modes, giving ``(-z/2, z/2)``), centred over the trained
    modes.  See :class:`pwaopt.classifiers.base.Classifier` for the other
    attributes.
    """

    kind = "mlp"
    is_linear = False
    _binary_factor = 0.5
    _one_blas_thread = True

    def __init__(
        self,
        n_classes: int | None = None,
        *,
        hidden_layer_sizes: tuple[int, ...] = DEFAULT_HIDDEN_LAYER_SIZES,
        activation: str = DEFAULT_ACTIVATION,
        solver: str = DEFAULT_SOLVER,
        alpha: float = DEFAULT_ALPHA,
        max_iter: int = DEFAULT_MAX_ITER,
        random_state: Any = None,
    ) -> None:
        self.n_classes = n_classes
        self.hidden_layer_sizes = hidden_layer_sizes
        self.activation = activation
        self.solver = solver
        self.alpha = alpha
        self.max_iter = max_iter
        self.random_state = random_state

    def _check_hyperparameters(self) -> None:
        check_choice(self.activation, "activation", ACTIVATIONS)
        sizes = self.hidden_layer_sizes
        if not isinstance(sizes, (tuple, list)) or not sizes or not all(
                isinstance(n, numbers.Integral) and not isinstance(n, bool) and n >= 1 for n in sizes):
            raise TypeError(f"hidden_layer_sizes must be a tuple of positive ints (e.g. (20,)), got {sizes!r}")

    def _fit_estimator(
        self,
        Z: np.ndarray,
        y: np.ndarray,
        present: np.ndarray,
        sample_weight: np.ndarray | None = None,
    ) -> tuple[Any, np.ndarray, np.ndarray]:
        est = _SkMLPClassifier(
            hidden_layer_sizes=tuple(self.hidden_layer_sizes),
            activation=self.activation,
            solver=self.solver,
            alpha=self.alpha,
            max_iter=self.max_iter,
            random_state=sklearn_seed(self.random_state),
        )
        if sample_weight is None:
            est.fit(Z, y)
        elif _SK_MLP_WEIGHTS:
            est.fit(Z, y, sample_weight=sample_weight)
        else:  # scikit-learn < 1.7: weighted bootstrap resample of the same size
            Zr, yr = weighted_resample(Z, y, sample_weight, self.random_state)
            est.fit(Zr, yr)
        self.activation_ = self.activation
        self.hidden_weights_ = [np.array(w, dtype=np.float64) for w in est.coefs_[:-1]]
        self.hidden_biases_ = [np.array(b, dtype=np.float64) for b in est.intercepts_[:-1]]
        return est, est.coefs_[-1], est.intercepts_[-1]

    def _fit_constant(self, Z: np.ndarray) -> int:
        self.activation_ = self.activation
        self.hidden_weights_ = []
        self.hidden_biases_ = []
        return Z.shape[1]

    def _features(self, Z: np.ndarray) -> np.ndarray:
        h = Z
        for W, b in zip(self.hidden_weights_, self.hidden_biases_):
            h = activation(self.activation_, h @ W + b)
        return h

    def _features_casadi(self, z: Any) -> Any:
        h = z
        for W, b in zip(self.hidden_weights_, self.hidden_biases_):
            h = _act_casadi(self.activation_, ca.mtimes(ca.DM(W.T), h) + ca.DM(b))
        return h

    def _params_to_json(self) -> dict[str, Any]:
        params = super()._params_to_json()
        params["hidden_layer_sizes"] = [int(n) for n in params["hidden_layer_sizes"]]
        return params

    @classmethod
    def _params_from_json(cls, params: Mapping[str, Any]) -> dict[str, Any]:
        out = dict(params)
        if "hidden_layer_sizes" in out:
            sizes = out["hidden_layer_sizes"]
            if not isinstance(sizes, list) or not all(
                isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in sizes
            ):
                raise ModelFileError("'hidden_layer_sizes' must be a list of positive integers")
            out["hidden_layer_sizes"] = tuple(sizes)
        return out

    def _kind_to_dict(self) -> dict[str, Any]:
        return {
            "activation": self.activation_,
            "hidden_weights": [w.tolist() for w in self.hidden_weights_],
            "hidden_biases": [b.tolist() for b in self.hidden_biases_],
        }

    def _kind_from_dict(self, d: Mapping[str, Any], n_features: int) -> int:
        for key in ("activation", "hidden_weights", "hidden_biases"):
            if key not in d:
                raise ModelFileError(f"'mlp' classifier dict lacks the entry {key!r}")
        if d["activation"] not in ACTIVATIONS:
            raise ModelFileError(
                f"'activation' must be one of {ACTIVATIONS}, got {d['activation']!r}"
            )
        weights, biases = d["hidden_weights"], d["hidden_biases"]
        if not isinstance(weights, list) or not isinstance(biases, list):
            raise ModelFileError("'hidden_weights' and 'hidden_biases' must be lists of layers")
        if len(weights) != len(biases):
            raise ModelFileError(
                f"'hidden_weights' has {len(weights)} layers but 'hidden_biases' has {len(biases)}"
            )
        n_in = n_features
        ws: list[np.ndarray] = []
        bs: list[np.ndarray] = []
        for i, (w, b) in enumerate(zip(weights, biases)):
            W = decode_array({f"hidden_weights[{i}]": w}, f"hidden_weights[{i}]", (n_in, None))
            n_out = W.shape[1]
            if n_out == 0:
                raise ModelFileError(f"hidden layer {i} has no units")
            bs.append(decode_array({f"hidden_biases[{i}]": b}, f"hidden_biases[{i}]", (n_out,)))
            ws.append(W)
            n_in = n_out
        sizes = tuple(int(W.shape[1]) for W in ws)
        if ws and (sizes != tuple(self.hidden_layer_sizes) or d["activation"] != self.activation):  # no layers: one mode
            raise ModelFileError(
                f"the network ({sizes}, {d['activation']!r}) is not the one its hyperparameters describe "
                f"(hidden_layer_sizes={tuple(self.hidden_layer_sizes)}, activation={self.activation!r})"
            )
        self.activation_ = str(d["activation"])
        self.hidden_weights_ = ws
        self.hidden_biases_ = bs
        return n_in
