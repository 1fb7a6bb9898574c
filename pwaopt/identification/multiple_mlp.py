"""Multiple multilayer perceptrons trained by weighted back-propagation (section 2.6).

A switched system with nonlinear subsystems (2.62) is approximated by N
multilayer perceptrons (MLPs), one per subsystem (2.63).  The N networks are
trained together by minimising the geometric-mean cost (2.55) by gradient
descent: for network ``m`` the errors of the other networks are frozen into a
weight, and the update is ordinary back-propagation whose output local
gradient is weighted (Appendix A, (A.28)),

* ``weighting="product"``:    ``delta_m = w_m^2 e_m`` with
  ``w_m^2 = prod_{j != m} e_j^2`` -- (2.65), (2.66);
* ``weighting="normalized"``: ``delta_m = w_m^2 / sum_j w_j^2 * e_m`` -- (2.67).

The weights are computed in the log domain, ``log e_j^2`` floored at
``log(1e-300)``, and the normalisation uses ``logsumexp``, so that many
networks and very large or very small errors never under- or overflow.

Two training modes are offered:

* ``mode="batch"``: one gradient step per epoch on the mean weighted loss over
  all samples, fully vectorised with numpy over samples and networks;
* ``mode="sequential"``: one step per sample, samples shuffled every epoch (the
  stochastic gradient of Appendix A).  The per-sample update (A.27)-(A.29) of
  all N networks is built once as a CasADi expression graph and folded over
  the samples of an epoch (``casadi.Function.fold``), so an epoch is one call
  into compiled code instead of a Python loop over samples.

Beyond the thesis, training can hold out part of the TRAINING data and stop
when the weighted loss (2.64) on it stops improving, keeping the best weights
(``early_stopping``, the rule of scikit-learn's ``MLPRegressor``), and can run
``n_init`` random initialisations, keeping the one of least held-out (or, without
early stopping, training) loss -- the same best-of-starts rule as ``po.lgm``.

Unlike (A.3)-(A.7) the neurons have biases (a constant input), without which a
sigmoid network cannot place its transitions freely.
"""

from __future__ import annotations

import logging
import math
import numbers
import os
import tempfile
import time
import warnings
from typing import Any, Sequence

import numpy as np
from sklearn.base import BaseEstimator

from pwaopt._validation import as_array, check_choice, check_int, check_real
from pwaopt.exceptions import ConvergenceWarning, DataError, NotFittedError
from pwaopt.identification.weights import ABS_E_FLOOR, log_e2, log_weights, logsumexp, normalized_log_weights

__all__ = ["MultipleMLP"]

logger = logging.getLogger(__name__)

#: Product weights (2.66) are capped at ``exp(_LOG_W_CAP)`` = 1e300.
_LOG_W_CAP = math.log(1e300)
#: Largest argument of ``exp`` that does not overflow.
_LOG_MAX = math.log(np.finfo(np.float64).max)

_WEIGHTINGS = ("normalized", "product")
_MODES = ("batch", "sequential")
_SCHEDULES = ("constant", "inverse")


# --------------------------------------------------------------------------
# numerical kernels (private; used by the estimator and by the tests)
# --------------------------------------------------------------------------


def _safe_exp(log_value: float) -> float:
    """``exp(log_value)``, returning ``inf`` instead of overflowing."""
    if log_value > _LOG_MAX:
        return math.inf
    return math.exp(log_value)


def _sigmoid(v: np.ndarray) -> np.ndarray:
    """Sigmoid (A.1), ``1 / (1 + exp(-v))``, as ``(1 + tanh(v/2)) / 2`` (no overflow)."""
    return 0.5 + 0.5 * np.tanh(0.5 * v)


def _log_weights(E: np.ndarray, weighting: str) -> np.ndarray:
    """Log of the squared weights of (2.66) or (2.67).

    Parameters
    ----------
    E : ndarray of shape (N, ...)
        Errors ``e_m = y - y_hat_m``, networks along axis 0.
    weighting : {"product", "normalized"}
        ``"product"`` gives ``log w_m^2 = sum_{j != m} log e_j^2`` (2.65),
        capped at ``log(1e300)``; ``"normalized"`` gives
        ``log(w_m^2 / sum_j w_j^2)`` (2.67) through ``logsumexp``.

    Returns
    -------
    ndarray, same shape as ``E``
    """
    L = log_e2(E)
    if weighting == "normalized":
        return normalized_log_weights(L)
    return np.minimum(log_weights(L), _LOG_W_CAP)


def _forward(
    weights: Sequence[np.ndarray], biases: Sequence[np.ndarray], X: np.ndarray
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Outputs of all N networks (A.3)-(A.8) and the hidden activations.

    ``weights[l]`` has shape ``(N, n_in, n_out)``, ``biases[l]`` ``(N, n_out)``;
    the last layer is linear with one output.  Returns ``(Y_hat, acts)`` with
    ``Y_hat`` of shape ``(N, n)`` and ``acts[l]`` of shape ``(N, n, n_l)``.
    """
    acts: list[np.ndarray] = []
    A: np.ndarray = X
    for W, b in zip(weights[:-1], biases[:-1]):
        A = _sigmoid(np.matmul(A, W) + b[:, None, :])
        acts.append(A)
    out = np.matmul(A, weights[-1])[..., 0] + biases[-1]
    return out, acts


def _weighted_loss(
    weights: Sequence[np.ndarray],
    biases: Sequence[np.ndarray],
    X: np.ndarray,
    y: np.ndarray,
    weighting: str,
) -> float:
    """Mean over samples of ``1/2 sum_m p_m^2 e_m^2`` (2.64), in the log domain."""
    E = y[None, :] - _forward(weights, biases, X)[0]
    log_terms = _log_weights(E, weighting) + log_e2(E)
    return _safe_exp(math.log(0.5) + logsumexp(log_terms).item() - math.log(X.shape[0]))


def _weighted_loss_grad(
    weights: Sequence[np.ndarray],
    biases: Sequence[np.ndarray],
    X: np.ndarray,
    y: np.ndarray,
    weighting: str,
    log_p2: np.ndarray | None = None,
) -> tuple[float, list[np.ndarray], list[np.ndarray], np.ndarray]:
    """Weighted loss and its gradient by weighted back-propagation.

    The loss is the mean over the ``n`` samples of
    ``1/2 sum_m p_m^2 e_m^2`` (2.64), where the weights ``p_m^2`` are held fixed
    (they are computed from the current errors unless ``log_p2`` is given), so
    the gradient is the back-propagation of Appendix A with the output local
    gradient (A.28) ``delta_m = p_m^2 e_m``, (2.66) or (2.67), and hidden local
    gradients (A.29).

    Returns
    -------
    loss : float
        The weighted loss (``inf`` if it overflows).
    grad_w, grad_b : lists of ndarray
        Gradients with respect to ``weights`` and ``biases``.
    log_p2 : ndarray of shape (N, n)
        The log weights used.
    """
    n = X.shape[0]
    out, acts = _forward(weights, biases, X)
    E = y[None, :] - out
    if log_p2 is None:
        log_p2 = _log_weights(E, weighting)
    log_terms = log_p2 + log_e2(E)
    loss = _safe_exp(math.log(0.5) + logsumexp(log_terms).item() - math.log(n))
    delta = np.exp(log_p2) * E  # output local gradient (A.28)
    G = (-delta / n)[:, :, None]  # dLoss / d(output), shape (N, n, 1)
    n_layers = len(weights)
    grad_w: list[np.ndarray] = [np.empty(0)] * n_layers
    grad_b: list[np.ndarray] = [np.empty(0)] * n_layers
    for layer in range(n_layers - 1, -1, -1):
        A_prev = acts[layer - 1] if layer > 0 else X
        grad_w[layer] = np.matmul(np.swapaxes(A_prev, -1, -2), G)
        grad_b[layer] = G.sum(axis=1)
        if layer > 0:
            # hidden local gradient (A.29): back through W, times phi'(v)
            G = np.matmul(G, weights[layer].transpose(0, 2, 1)) * A_prev * (1.0 - A_prev)
    return loss, grad_w, grad_b, log_p2


def _pack(weights: Sequence[np.ndarray], biases: Sequence[np.ndarray]) -> np.ndarray:
    """Flatten the parameters network by network, layer by layer (C order)."""
    n_networks = weights[0].shape[0]
    parts = []
    for m in range(n_networks):
        for W, b in zip(weights, biases):
            parts.append(W[m].ravel())
            parts.append(b[m].ravel())
    return np.concatenate(parts)


def _unpack(
    theta: np.ndarray, sizes: Sequence[int], n_networks: int
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Inverse of :func:`_pack`; ``sizes`` = (n_inputs, n_1, ..., 1)."""
    weights = [np.empty((n_networks, a, b)) for a, b in zip(sizes[:-1], sizes[1:])]
    biases = [np.empty((n_networks, b)) for b in sizes[1:]]
    k = 0
    for m in range(n_networks):
        for W, b in zip(weights, biases):
            size = W.shape[1] * W.shape[2]
            W[m] = theta[k : k + size].reshape(W.shape[1:])
            k += size
            b[m] = theta[k : k + b.shape[1]]
            k += b.shape[1]
    return weights, biases


def _casadi_step(
    sizes: Sequence[int], n_networks: int, weighting: str, opts: dict | None = None
) -> Any:
    """CasADi function ``(theta, x, y, eta) -> theta_next``: one sequential update.

    The update is (A.27) for every layer of every network, with the output
    local gradient (A.28) weighted by (2.66) or (2.67) and the hidden local
    gradients (A.29), using the parameter layout of :func:`_pack`.
    """
    import casadi as ca

    n_params = n_networks * sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:]))
    theta = ca.SX.sym("theta", n_params)
    x = ca.SX.sym("x", sizes[0])
    y = ca.SX.sym("y")
    eta = ca.SX.sym("eta")

    nets = []
    k = 0
    for _ in range(n_networks):
        layers = []
        for a, b in zip(sizes[:-1], sizes[1:]):
            Wt = ca.reshape(theta[k : k + a * b], b, a)  # W^T, (n_out, n_in)
            k += a * b
            bias = theta[k : k + b]
            k += b
            layers.append((Wt, bias))
        inputs = [x]
        for Wt, bias in layers[:-1]:
            inputs.append(1.0 / (1.0 + ca.exp(-(ca.mtimes(Wt, inputs[-1]) + bias))))
        Wt, bias = layers[-1]
        out = ca.mtimes(Wt, inputs[-1]) + bias
        nets.append((layers, inputs, y - out))

    L = [2.0 * ca.log(ca.fmax(ca.fabs(e), ABS_E_FLOOR)) for _, _, e in nets]
    total = sum(L[1:], L[0])
    logw = [total - l_m for l_m in L]
    if weighting == "normalized":
        big = logw[0]
        for v in logw[1:]:
            big = ca.fmax(big, v)
        lse = big + ca.log(sum((ca.exp(v - big) for v in logw[1:]), ca.exp(logw[0] - big)))
        logw = [v - lse for v in logw]
    else:
        logw = [ca.fmin(v, _LOG_W_CAP) for v in logw]

    new = []
    for (layers, inputs, e), lw in zip(nets, logw):
        delta = ca.exp(lw) * e  # (A.28)
        updates = []
        for layer in range(len(layers) - 1, -1, -1):
            Wt, bias = layers[layer]
            a_in = inputs[layer]
            updates.append((Wt + eta * ca.mtimes(delta, a_in.T), bias + eta * delta))  # (A.27)
            if layer > 0:
                delta = ca.mtimes(Wt.T, delta) * a_in * (1.0 - a_in)  # (A.29)
        for Wt_new, b_new in reversed(updates):
            new.append(ca.vec(Wt_new))
            new.append(b_new)
    return ca.Function("wbp_step", [theta, x, y, eta], [ca.vertcat(*new)], opts or {})


class _Monitor:
    """Early stopping on held-out training samples (inactive when ``val`` is None).

    After every epoch :meth:`stop` evaluates the weighted loss (2.64) on the
    held-out samples, remembers the weights of its best value, and asks to
    stop once ``patience`` epochs have passed without the loss falling below
    ``(1 - tol)`` times the best.  :meth:`final` returns the best weights (the
    last ones when inactive).
    """

    def __init__(
        self, val: tuple[np.ndarray, np.ndarray] | None, weighting: str, patience: int, tol: float
    ) -> None:
        self.val, self.weighting, self.patience, self.tol = val, weighting, patience, tol
        self.curve: list[float] = []
        self.best_loss = math.inf
        self.best_epoch = 0
        self.best_params: tuple[list[np.ndarray], list[np.ndarray]] | None = None
        self._since_reset = 0
        self._reset_level = math.inf

    def stop(self, weights: list[np.ndarray], biases: list[np.ndarray], epoch: int) -> bool:
        if self.val is None:
            return False
        loss = _weighted_loss(weights, biases, self.val[0], self.val[1], self.weighting)
        self.curve.append(loss)
        if loss < self.best_loss:
            self.best_loss, self.best_epoch = loss, epoch
            self.best_params = ([W.copy() for W in weights], [b.copy() for b in biases])
        if loss < (1.0 - self.tol) * self._reset_level:
            self._reset_level = loss
            self._since_reset = 0
        else:
            self._since_reset += 1
        return self._since_reset >= self.patience

    def final(
        self, weights: list[np.ndarray], biases: list[np.ndarray]
    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        if self.best_params is None:
            return weights, biases
        return self.best_params


# --------------------------------------------------------------------------
# the estimator
# --------------------------------------------------------------------------


class MultipleMLP(BaseEstimator):
    """N multilayer perceptrons trained together by weighted back-propagation.

    Each network has one or two hidden layers of sigmoid neurons (A.1) and one
    linear output (A.2), (A.8).  All networks are trained at once to minimise
    the geometric-mean cost (2.55), each by back-propagation with its output
    local gradient weighted by the errors of the others, (2.66) or (2.67)
    (section 2.6.1, Appendix A), so that each network specialises on one
    subsystem of a switched nonlinear system (2.62)-(2.63).

    Parameters
    ----------
    n_networks : int, default 3
        Number of networks N (>= 1).
    hidden : tuple of int, default (9,)
        Sizes of the one or two hidden layers (the thesis uses one layer of 9).
    weighting : {"normalized", "product"}, default "normalized"
        ``"normalized"`` weights the output local gradient by
        ``w_m^2 / sum_j w_j^2`` (2.67), between 0 and 1, robust to noise;
        ``"product"`` by ``w_m^2 = prod_{j != m} e_j^2`` (2.66), which is the
        exact gradient of (2.55).  Both are computed in the log domain.
    mode : {"sequential", "batch"}, default "sequential"
        ``"sequential"``: one step per sample, samples shuffled every epoch
        (the stochastic gradient of Appendix A, used by the thesis), evaluated
        by a CasADi fold.  ``"batch"``: one step per epoch along the mean
        gradient over all samples (vectorised numpy).  An epoch of sequential
        mode makes ``n_samples`` updates and costs more (measured for 1000
        samples, 3 networks of 9 nodes: about 2.5 ms per epoch, 0.8 ms with
        ``jit=True``, against 0.35 ms in batch mode), but it learns far more
        per epoch: with the thesis's learning rate 0.1, batch mode needs many
        more than 20,000 epochs (or a larger ``learning_rate``) to specialise.
    epochs : int, default 20000
        Number of passes over the data (the thesis uses 20000).
    learning_rate : float, default 0.1
        Initial learning rate eta (> 0); the thesis uses 0.1.
    learning_rate_schedule : {"constant", "inverse"}, default "constant"
        ``"constant"``: eta at every epoch; ``"inverse"``:
        ``eta / (1 + decay * epoch)`` (a Robbins-Monro schedule: the steps sum
        to infinity, their squares do not, so stochastic updates on noisy data
        settle instead of jittering around the minimum at a constant rate).
    decay : float, default 1e-3
        Decay rate of the ``"inverse"`` schedule (>= 0).
    early_stopping : bool, default False
        Hold out ``validation_fraction`` of the training samples (chosen at
        random, not trained on), evaluate the weighted loss (2.64) on them
        after every epoch, stop when it has not fallen below
        ``(1 - tol)`` times its best value for ``n_iter_no_change`` epochs, and
        keep the weights of the best epoch.
    validation_fraction : float, default 0.1
        Fraction of the samples held out for early stopping, in (0, 1).
    n_iter_no_change : int, default 10
        Patience of early stopping, in epochs (>= 1).
    tol : float, default 1e-4
        Relative improvement of the held-out loss that resets the patience (>= 0).
    n_init : int, default 1
        Number of random initialisations (>= 1); the one of least held-out
        loss (with ``early_stopping``) or least final training loss is kept.
    standardize : bool, default True
        Standardise inputs and output (zero mean, unit variance, kept in the
        model), which makes ``learning_rate`` independent of the data's units.
    jit : bool, default False
        Compile the sequential update to C with CasADi's JIT (needs a C
        compiler; falls back to CasADi's virtual machine with a warning).
    random_state : int, numpy.random.Generator or None, default None
        Seed of the weight initialisation and of the sample shuffling; the
        same seed gives the same result.

    Attributes
    ----------
    weights_ : list of ndarray
        ``weights_[l]`` of shape ``(N, n_in, n_out)``: the weights ``w_ji`` of
        layer ``l+1`` of every network ((A.3), (A.5), (A.7)), in standardised
        units.
    biases_ : list of ndarray
        ``biases_[l]`` of shape ``(N, n_out)``.
    loss_curve_ : ndarray of shape (n_iter_,)
        Mean weighted loss ``1/2 sum_m p_m^2 e_m^2`` (2.64) over the samples
        at each epoch, in standardised units (for ``"normalized"`` this is
        ``N/2`` times the harmonic mean of the squared errors).
    n_iter_ : int
        Number of epochs run (fewer than ``epochs`` if training diverged or
        stopped early) by the initialisation kept.
    validation_curve_ : ndarray of shape (n_iter_,)
        Held-out weighted loss at each epoch (empty without ``early_stopping``).
    best_epoch_ : int
        Epoch (from 1) whose weights are kept.
    init_scores_ : ndarray of shape (n_init,)
        Selection score of every initialisation (held-out or training loss).
    labels_ : ndarray of shape (n_samples,)
        :meth:`assign` of the training data.
    n_features_in_ : int
        Number of inputs.
    x_mean_, x_scale_ : ndarray of shape (n_features_in_,)
        Input standardisation (zeros and ones when ``standardize=False``).
    y_mean_, y_scale_ : float
        Output standardisation.
    fit_seconds_ : float
        Wall time of :meth:`fit`.

    Notes
    -----
    The neurons have biases, unlike (A.3)-(A.7).  Weights are initialised
    uniformly in ``+-sqrt(6 / (n_in + n_out))`` independently for each network,
    which breaks the symmetry between them.  In batch mode the step is
    ``eta`` times the mean over samples of the per-sample update (A.27).

    Examples
    --------
    >>> import numpy as np
    >>> from pwaopt.identification.multiple_mlp import MultipleMLP
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(size=(200, 1)); s = rng.integers(2, size=200)
    >>> y = np.where(s == 0, np.sin(3 * X[:, 0]), -X[:, 0])
    >>> net = MultipleMLP(n_networks=2, hidden=(5,), epochs=200, random_state=0).fit(X, y)
    >>> net.predict(X).shape
    (200, 2)
    """

    def __init__(
        self,
        n_networks: int = 3,
        hidden: Sequence[int] = (9,),
        *,
        weighting: str = "normalized",
        mode: str = "sequential",
        epochs: int = 20000,
        learning_rate: float = 0.1,
        learning_rate_schedule: str = "constant",
        decay: float = 1e-3,
        early_stopping: bool = False,
        validation_fraction: float = 0.1,
        n_iter_no_change: int = 10,
        tol: float = 1e-4,
        n_init: int = 1,
        standardize: bool = True,
        jit: bool = False,
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        self.n_networks = n_networks
        self.hidden = hidden
        self.weighting = weighting
        self.mode = mode
        self.epochs = epochs
        self.learning_rate = learning_rate
        self.learning_rate_schedule = learning_rate_schedule
        self.decay = decay
        self.early_stopping = early_stopping
        self.validation_fraction = validation_fraction
        self.n_iter_no_change = n_iter_no_change
        self.tol = tol
        self.n_init = n_init
        self.standardize = standardize
        self.jit = jit
        self.random_state = random_state

    # ------------------------------------------------------------------ checks

    def _check_params(self) -> tuple[int, tuple[int, ...]]:
        if isinstance(self.n_networks, bool) or not isinstance(self.n_networks, numbers.Integral):
            raise TypeError(
                f"n_networks must be an integer, got {type(self.n_networks).__name__}"
            )
        if self.n_networks < 1:
            raise DataError(f"n_networks must be >= 1, got {self.n_networks}")
        if isinstance(self.hidden, (numbers.Integral, str, bytes)) or not isinstance(
            self.hidden, Sequence
        ):
            raise TypeError(
                f"hidden must be a tuple of 1 or 2 layer sizes, got {self.hidden!r}"
            )
        if len(self.hidden) not in (1, 2):
            raise ValueError(
                f"hidden must hold 1 or 2 layer sizes, got {len(self.hidden)}: {self.hidden!r}"
            )
        hidden = tuple(check_int(h, "hidden layer size", minimum=1) for h in self.hidden)
        check_choice(self.weighting, "weighting", _WEIGHTINGS)
        check_choice(self.mode, "mode", _MODES)
        check_choice(self.learning_rate_schedule, "learning_rate_schedule", _SCHEDULES)
        check_int(self.epochs, "epochs", minimum=1)
        check_real(self.learning_rate, "learning_rate", minimum=0.0, strict=True)
        check_real(self.decay, "decay", minimum=0.0)
        if not isinstance(self.early_stopping, (bool, np.bool_)):
            raise TypeError(
                f"early_stopping must be a bool, got {type(self.early_stopping).__name__}"
            )
        fraction = check_real(self.validation_fraction, "validation_fraction", minimum=0.0, strict=True)
        if fraction >= 1.0:
            raise ValueError(f"validation_fraction must be < 1, got {fraction}")
        check_int(self.n_iter_no_change, "n_iter_no_change", minimum=1)
        check_real(self.tol, "tol", minimum=0.0)
        check_int(self.n_init, "n_init", minimum=1)
        return int(self.n_networks), hidden

    def _check_X(self, X: Any) -> np.ndarray:
        X = as_array(X, "X", ndim=2)
        if X.shape[1] != self.n_features_in_:
            raise DataError(
                f"X must have {self.n_features_in_} columns (features), got shape {X.shape}"
            )
        return X

    def _check_y(self, y: Any, n: int) -> np.ndarray:
        y = as_array(y, "y", ndim=(1, 2))
        if y.ndim == 2:
            if y.shape[1] != 1:
                raise DataError(f"y must have shape ({n},) or ({n}, 1), got {y.shape}")
            y = y[:, 0]
        if y.shape[0] != n:
            raise DataError(f"y must have shape ({n},) to match X's {n} rows, got {y.shape}")
        return y

    def _check_fitted(self) -> None:
        if not hasattr(self, "weights_"):
            raise NotFittedError(
                f"This {type(self).__name__} instance is not fitted yet; call 'fit' first"
            )

    # --------------------------------------------------------------- training

    def fit(self, X: Any, y: Any) -> MultipleMLP:
        """Train the N networks on samples ``(X[i], y[i])`` of a switched system.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features)
            Network inputs, e.g. the regressor ``x(t) = [y(t), u(t)]`` of (2.68).
        y : array_like of shape (n_samples,) or (n_samples, 1)
            Targets, e.g. ``y(t+1)``.

        Returns
        -------
        self : MultipleMLP

        Raises
        ------
        DataError
            If ``X`` or ``y`` hold NaN/inf, have the wrong shape, fewer than
            ``max(2, n_networks)`` samples, or ``n_networks < 1``.

        Warns
        -----
        ConvergenceWarning
            If training diverges (the loss or the weights become non-finite;
            the last finite weights are kept) or a network ends up matching no
            training sample.
        """
        t_start = time.perf_counter()
        n_networks, hidden = self._check_params()
        X = as_array(X, "X", ndim=2)
        n, n_features = X.shape
        min_samples = max(2, n_networks)
        if n < min_samples:
            raise DataError(
                f"X needs at least {min_samples} samples (rows) for {n_networks} networks, got {n}"
            )
        if n_features < 1:
            raise DataError(f"X must have at least one column, got shape {X.shape}")
        y = self._check_y(y, n)

        if self.standardize:
            x_mean, x_scale = X.mean(axis=0), X.std(axis=0)
            x_scale = np.where(x_scale > 0, x_scale, 1.0)
            y_mean, y_scale = float(y.mean()), float(y.std())
            y_scale = y_scale if y_scale > 0 else 1.0
        else:
            x_mean, x_scale = np.zeros(n_features), np.ones(n_features)
            y_mean, y_scale = 0.0, 1.0
        Xs = (X - x_mean) / x_scale
        ys = (y - y_mean) / y_scale

        rng = np.random.default_rng(self.random_state)
        sizes = (n_features, *hidden, 1)
        epochs = int(self.epochs)
        rates = float(self.learning_rate) * np.ones(epochs)
        if self.learning_rate_schedule == "inverse":
            rates = rates / (1.0 + float(self.decay) * np.arange(epochs))

        val: tuple[np.ndarray, np.ndarray] | None = None
        if self.early_stopping:
            n_val = int(round(float(self.validation_fraction) * n))
            if n_val < 1 or n - n_val < min_samples:
                raise DataError(
                    f"validation_fraction={self.validation_fraction} of {n} samples leaves "
                    f"{n_val} held-out and {n - n_val} training samples; need >= 1 and "
                    f">= {min_samples}"
                )
            perm = rng.permutation(n)
            val = (Xs[perm[:n_val]], ys[perm[:n_val]])
            Xs, ys = Xs[perm[n_val:]], ys[perm[n_val:]]

        step = self._sequential_step(sizes, n_networks) if self.mode == "sequential" else None
        runs: list[tuple[tuple, _Monitor]] = []
        scores: list[float] = []
        for _ in range(int(self.n_init)):
            weights, biases = [], []
            for a, b in zip(sizes[:-1], sizes[1:]):
                limit = math.sqrt(6.0 / (a + b))
                weights.append(rng.uniform(-limit, limit, size=(n_networks, a, b)))
                biases.append(rng.uniform(-limit, limit, size=(n_networks, b)))
            monitor = _Monitor(val, self.weighting, int(self.n_iter_no_change), float(self.tol))
            if step is None:
                result = self._train_batch(weights, biases, Xs, ys, rates, monitor)
            else:
                result = self._train_sequential(
                    weights, biases, Xs, ys, rates, sizes, n_networks, rng, step, monitor
                )
            score = monitor.best_loss if val is not None else (result[2][-1] if result[2] else math.inf)
            scores.append(score)
            runs.append((result, monitor))
        (weights, biases, losses, diverged), monitor = runs[int(np.argmin(scores))]

        self.n_features_in_ = n_features
        self.x_mean_, self.x_scale_ = x_mean, x_scale
        self.y_mean_, self.y_scale_ = y_mean, y_scale
        self.weights_, self.biases_ = weights, biases
        self.loss_curve_ = np.asarray(losses, dtype=float)
        self.n_iter_ = len(losses)
        self.validation_curve_ = np.asarray(monitor.curve, dtype=float)
        self.best_epoch_ = monitor.best_epoch if val is not None else self.n_iter_
        self.init_scores_ = np.asarray(scores, dtype=float)
        self.labels_ = self.assign(X, y)
        self.fit_seconds_ = time.perf_counter() - t_start

        if diverged:
            warnings.warn(
                f"weighted back-propagation diverged at epoch {self.n_iter_ + 1} "
                f"(non-finite loss or weights); the last finite weights are kept. "
                f"Reduce learning_rate (now {self.learning_rate}), use "
                f"weighting='normalized' or standardize=True",
                ConvergenceWarning,
                stacklevel=2,
            )
        unused = np.setdiff1d(np.arange(n_networks), self.labels_)
        if unused.size:
            warnings.warn(
                f"network(s) {unused.tolist()} match no training sample: they did not "
                f"specialise on a subsystem. Try more epochs, another random_state "
                f"or fewer networks",
                ConvergenceWarning,
                stacklevel=2,
            )
        logger.info(
            "MultipleMLP: %d epochs (%s, %s) in %.2f s, final loss %.3g",
            self.n_iter_,
            self.mode,
            self.weighting,
            self.fit_seconds_,
            self.loss_curve_[-1] if self.n_iter_ else float("nan"),
        )
        return self

    def _train_batch(
        self,
        weights: list[np.ndarray],
        biases: list[np.ndarray],
        Xs: np.ndarray,
        ys: np.ndarray,
        rates: np.ndarray,
        monitor: _Monitor,
    ) -> tuple[list[np.ndarray], list[np.ndarray], list[float], bool]:
        """Full-batch gradient descent on the mean weighted loss."""
        losses: list[float] = []
        log_every = max(1, len(rates) // 10)
        with np.errstate(over="ignore", invalid="ignore"):
            for k, eta in enumerate(rates):
                loss, gw, gb, _ = _weighted_loss_grad(weights, biases, Xs, ys, self.weighting)
                if not math.isfinite(loss):
                    return (*monitor.final(weights, biases), losses, True)
                new_w = [W - eta * g for W, g in zip(weights, gw)]
                new_b = [b - eta * g for b, g in zip(biases, gb)]
                if not all(np.all(np.isfinite(a)) for a in (*new_w, *new_b)):
                    losses.append(loss)
                    return (*monitor.final(weights, biases), losses, True)
                weights, biases = new_w, new_b
                losses.append(loss)
                if (k + 1) % log_every == 0:
                    logger.debug("epoch %d: weighted loss %.6g", k + 1, loss)
                if monitor.stop(weights, biases, k + 1):
                    break
        return (*monitor.final(weights, biases), losses, False)

    def _sequential_step(self, sizes: tuple[int, ...], n_networks: int) -> Any:
        """The CasADi per-sample update, JIT-compiled if ``jit`` (see :func:`_casadi_step`)."""
        if self.jit:
            # Generated C and shared objects go to a private temporary folder
            # (CasADi's default is the working directory), removed with it once
            # the compiled step is loaded (a loaded shared object needs no file).
            with tempfile.TemporaryDirectory(prefix="pwaopt-jit-") as jit_dir:
                jit_opts = {
                    "jit": True, "compiler": "shell", "jit_name": "mlp_step", "jit_temp_suffix": True,
                    "jit_cleanup": False, "jit_options": {"flags": ["-O2"], "directory": jit_dir + os.sep},
                }
                try:
                    return _casadi_step(sizes, n_networks, self.weighting, jit_opts)
                except RuntimeError as exc:  # no C compiler
                    warnings.warn(
                        f"CasADi JIT compilation failed ({exc}); using the virtual machine",
                        UserWarning,
                        stacklevel=4,
                    )
        return _casadi_step(sizes, n_networks, self.weighting)

    def _train_sequential(
        self,
        weights: list[np.ndarray],
        biases: list[np.ndarray],
        Xs: np.ndarray,
        ys: np.ndarray,
        rates: np.ndarray,
        sizes: tuple[int, ...],
        n_networks: int,
        rng: np.random.Generator,
        step: Any,
        monitor: _Monitor,
    ) -> tuple[list[np.ndarray], list[np.ndarray], list[float], bool]:
        """Per-sample updates, shuffled every epoch, folded by CasADi."""
        n = Xs.shape[0]
        epoch_fn = step.fold(n)
        theta = _pack(weights, biases)
        losses: list[float] = []
        log_every = max(1, len(rates) // 10)
        XT = np.ascontiguousarray(Xs.T)
        with np.errstate(over="ignore", invalid="ignore"):
            for k, eta in enumerate(rates):
                order = rng.permutation(n)
                new_theta = np.asarray(
                    epoch_fn(theta, XT[:, order], ys[None, order], np.full((1, n), eta))
                ).ravel()
                if not np.all(np.isfinite(new_theta)):
                    return (*monitor.final(*_unpack(theta, sizes, n_networks)), losses, True)
                w, b = _unpack(new_theta, sizes, n_networks)
                loss = _weighted_loss(w, b, Xs, ys, self.weighting)
                if not math.isfinite(loss):
                    return (*monitor.final(*_unpack(theta, sizes, n_networks)), losses, True)
                theta = new_theta
                losses.append(loss)
                if (k + 1) % log_every == 0:
                    logger.debug("epoch %d: weighted loss %.6g", k + 1, loss)
                if monitor.stop(w, b, k + 1):
                    break
        return (*monitor.final(*_unpack(theta, sizes, n_networks)), losses, False)

    # ------------------------------------------------------------- prediction

    def predict(self, X: Any) -> np.ndarray:
        """Output of every network.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features_in_)

        Returns
        -------
        ndarray of shape (n_samples, n_networks)
            Column ``m`` is ``y_hat_m`` of network ``m`` (A.8), in the units of y.
        """
        self._check_fitted()
        X = self._check_X(X)
        out, _ = _forward(self.weights_, self.biases_, (X - self.x_mean_) / self.x_scale_)
        return out.T * self.y_scale_ + self.y_mean_

    def predict_network(self, X: Any, m: int) -> np.ndarray:
        """Output of network ``m`` (numbered from 0).

        Returns
        -------
        ndarray of shape (n_samples,)
        """
        self._check_fitted()
        n_networks = self.weights_[0].shape[0]
        m = check_int(m, "m", minimum=0)
        if m >= n_networks:
            raise ValueError(f"m must be < n_networks = {n_networks}, got {m}")
        return self.predict(X)[:, m]

    def _errors(self, X: Any, y: Any) -> np.ndarray:
        self._check_fitted()
        X = self._check_X(X)
        y = self._check_y(y, X.shape[0])
        return y[:, None] - self.predict(X)

    def assign(self, X: Any, y: Any) -> np.ndarray:
        """Network with the smallest absolute error for each sample.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features_in_)
        y : array_like of shape (n_samples,)

        Returns
        -------
        ndarray of int, shape (n_samples,)
            Labels in ``0 .. n_networks - 1``.
        """
        return np.argmin(np.abs(self._errors(X, y)), axis=1)

    def cost(self, X: Any, y: Any, *, log: bool = False) -> float:
        """Geometric-mean cost (2.55) summed over the samples.

        ``J = sum_i 1/2 prod_m e_m^2(i)``, computed as
        ``exp(logsumexp_i(log 1/2 + sum_m log e_m^2(i)))`` with ``log e^2``
        floored at ``log(1e-300)``, so it neither under- nor overflows in the
        intermediate products (``inf`` only if ``J`` itself exceeds the largest
        float).

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features_in_)
        y : array_like of shape (n_samples,)
        log : bool, default False
            Return ``log J`` instead, which is always finite.

        Returns
        -------
        float
        """
        L = log_e2(self._errors(X, y)).sum(axis=1)
        log_j = math.log(0.5) + logsumexp(L).item()
        return log_j if log else _safe_exp(log_j)

    def to_casadi(self, name: str = "multiple_mlp") -> Any:
        """The N networks as a CasADi function ``x -> y_hat`` for control code.

        Returns
        -------
        casadi.Function
            One input ``x`` of shape ``(n_features_in_, 1)`` and one output
            ``y`` of shape ``(n_networks, 1)``, entry ``m`` being network
            ``m``'s prediction in the units of y (standardisation included).
            It is built from SX expressions, so it can be differentiated
            (``casadi.jacobian``) and embedded in NLPs.
        """
        self._check_fitted()
        import casadi as ca

        x = ca.SX.sym("x", self.n_features_in_)
        xs = (x - ca.DM(self.x_mean_)) / ca.DM(self.x_scale_)
        outs = []
        for m in range(self.weights_[0].shape[0]):
            a = xs
            for W, b in zip(self.weights_[:-1], self.biases_[:-1]):
                a = 1.0 / (1.0 + ca.exp(-(ca.mtimes(ca.DM(W[m].T), a) + ca.DM(b[m]))))
            out = ca.mtimes(ca.DM(self.weights_[-1][m].T), a) + float(self.biases_[-1][m, 0])
            outs.append(out * self.y_scale_ + self.y_mean_)
        return ca.Function(name, [x], [ca.vertcat(*outs)], ["x"], ["y"])
