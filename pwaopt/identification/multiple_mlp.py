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
import time
import warnings
from typing import Any, Sequence

import numpy as np
from sklearn.base import BaseEstimator

from pwaopt._validation import as_array, as_generator, check_choice, check_int, check_real
from pwaopt.limits import MAX_ABS_VALUE
from pwaopt.exceptions import ConvergenceWarning, DataError, NotFittedError
from pwaopt.identification._mlp_kernels import (
    forward,
    safe_exp,
)
from pwaopt.identification._mlp_training import (
    Monitor,
    sequential_step,
    train_batch,
    train_sequential,
)
from pwaopt.identification.weights import log_e2, logsumexp

__all__ = ["MultipleMLP"]

logger = logging.getLogger(__name__)


_WEIGHTINGS = ("normalized", "product")
_MODES = ("batch", "sequential")
_SCHEDULES = ("constant", "inverse")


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
        X = as_array(X, "X", ndim=2, max_abs=MAX_ABS_VALUE)
        if X.shape[1] != self.n_features_in_:
            raise DataError(
                f"X must have {self.n_features_in_} columns (features), got shape {X.shape}"
            )
        return X

    def _check_y(self, y: Any, n: int) -> np.ndarray:
        y = as_array(y, "y", ndim=(1, 2), max_abs=MAX_ABS_VALUE)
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
        rng = as_generator(self.random_state)  # a bad random_state is named before any work
        X = as_array(X, "X", ndim=2, max_abs=MAX_ABS_VALUE)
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

        step = sequential_step(sizes, n_networks, self.weighting, self.jit) if self.mode == "sequential" else None
        runs: list[tuple[tuple, Monitor]] = []
        scores: list[float] = []
        for _ in range(int(self.n_init)):
            weights, biases = [], []
            for a, b in zip(sizes[:-1], sizes[1:]):
                limit = math.sqrt(6.0 / (a + b))
                weights.append(rng.uniform(-limit, limit, size=(n_networks, a, b)))
                biases.append(rng.uniform(-limit, limit, size=(n_networks, b)))
            monitor = Monitor(val, self.weighting, int(self.n_iter_no_change), float(self.tol))
            if step is None:
                result = train_batch(weights, biases, Xs, ys, rates, self.weighting, monitor)
            else:
                result = train_sequential(
                    weights, biases, Xs, ys, rates, sizes, n_networks, rng, step, self.weighting, monitor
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
        out, _ = forward(self.weights_, self.biases_, (X - self.x_mean_) / self.x_scale_)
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
        return log_j if log else safe_exp(log_j)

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
