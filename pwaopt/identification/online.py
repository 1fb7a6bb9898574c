"""Online identification of switched linear systems, section 2.5 (2.55)-(2.61).

At each sample the instantaneous geometric-mean cost (2.55)

    J_g = 1/2 e_0^2(t) ... e_{N-1}^2(t),   e_m(t) = y(t+1) - phi(t)^T theta_m(t),

is decreased by one gradient step per model with the other errors frozen as
weights, ``w_m(t) = prod_{j != m} e_j(t)`` (2.56)-(2.58), and the "weighted
learning rate" (2.60):

    theta_m(t+1) = theta_m(t) + a / (c + phi^T phi) * w_m^2 / sum_j w_j^2 * e_m(t) phi(t).

With ``a = c = 1`` this is exactly (2.59)-(2.60); for N = 1 the weight is 1 and
the update is the classical projection algorithm (2.61), which converges for
``0 < a < 2`` and ``c > 0`` (Remark 2.4).

Choices made here:

* **Simultaneous update.**  Section 2.5 defines every ``w_m(t)`` from the errors
  ``e_j(t)`` of the same, current parameters (2.56), (2.59)-(2.60); unlike the
  batch algorithms (2.31), (2.50) it does not re-evaluate the errors of the
  models already updated.  So all N models are updated from the a-priori errors
  of one sample at once.
* **Log domain.**  ``w_m^2`` is a product of N - 1 squared errors, which under-
  or overflows for large N.  The normalised weights are computed as
  ``exp(log w_m^2 - logsumexp_j log w_j^2)`` with ``log w_m^2 =
  sum_{j != m} log e_j^2`` and ``log e_j^2`` floored at ``log(1e-300)``; a model
  that fits a sample exactly then takes (nearly) all the weight of the others.
* **Initial values** are drawn uniformly from [0, 1), as in Table 2.1, unless
  ``theta0`` is given.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator

from pwaopt._validation import as_array, check_int, check_real, check_same_length
from pwaopt.limits import MAX_ABS_VALUE
from pwaopt.exceptions import DataError, NotFittedError
from pwaopt.identification.weights import log_e2, normalized_weights

__all__ = ["OnlineSwitchedLS", "projection_update"]

def _weights(e: np.ndarray) -> np.ndarray:
    """Normalised weights ``w_m^2 / sum_j w_j^2`` of (2.60), computed in the log domain."""
    if e.shape[0] == 1:
        return np.ones(1)
    return normalized_weights(log_e2(e))


def projection_update(
    theta: np.ndarray, phi: np.ndarray, y: float, *, c: float = 1.0, a: float = 1.0
) -> np.ndarray:
    """One step of the weighted projection algorithm (2.59)-(2.61).

    Parameters
    ----------
    theta : ndarray of shape (N, d)
        Current parameters theta_m(t), one model a row.
    phi : ndarray of shape (d,)
        Regressor phi(t).
    y : float
        Target y(t+1).
    c : float, default 1.0
        Constant of the normalisation ``c + phi^T phi`` (2.61), ``c > 0``.
    a : float, default 1.0
        Step gain of (2.61), ``0 < a < 2``.

    Returns
    -------
    ndarray of shape (N, d)
        theta_m(t+1) for every model (a new array; ``theta`` is not modified).
    """
    e = y - theta @ phi
    gain = a / (c + float(phi @ phi))
    return theta + gain * (_weights(e) * e)[:, None] * phi[None, :]


def _random_init(random_state: Any, shape: tuple[int, int]) -> np.ndarray:
    if isinstance(random_state, np.random.RandomState):
        return random_state.random_sample(shape)
    if isinstance(random_state, bool) or random_state is not None and not isinstance(
        random_state, (numbers.Integral, np.random.Generator, np.random.SeedSequence)
    ):
        raise TypeError(
            "random_state must be None, an int, a numpy Generator, SeedSequence or "
            f"RandomState, got {type(random_state).__name__}"
        )
    return np.random.default_rng(random_state).random(shape)


class OnlineSwitchedLS(BaseEstimator):
    """Online gradient (projection) identification of N switched linear models, section 2.5.

    Parameters
    ----------
    n_models : int
        Number of models N.
    c : float, default 1.0
        Constant ``c > 0`` of the normalisation ``c + phi^T phi`` (2.60)-(2.61).
    a : float, default 1.0
        Step gain ``0 < a < 2`` of (2.61); (2.60) uses ``a = 1``.
    theta0 : array_like of shape (n_models, d), optional
        Initial parameters.  By default drawn uniformly from [0, 1) with
        ``random_state`` (the thesis's Table 2.1 starts from such values).
    random_state : None, int, Generator or RandomState, optional
        Seed of the random initial parameters; same seed, same result.
    record_history : bool, default True
        Whether to keep the parameters after every sample in ``history_``.

    Attributes
    ----------
    theta_ : ndarray of shape (n_models, d)
        Current parameter estimates, model m in row m.
    history_ : ndarray of shape (n_seen_ + 1, n_models, d)
        Initial parameters and the parameters after each processed sample
        (only when ``record_history`` is True; a read-only array).
    n_seen_ : int
        Number of samples processed so far (over all calls and passes).
    n_features_in_ : int
        Dimension d of the regressor.

    Notes
    -----
    All models are updated simultaneously from the a-priori errors of a sample,
    see the module docstring.  The update of one sample is
    :func:`projection_update`.

    Examples
    --------
    >>> import numpy as np
    >>> est = OnlineSwitchedLS(n_models=2, random_state=0)
    >>> est = est.partial_fit(np.array([1.0, 2.0]), 3.0)
    >>> est.theta_.shape, est.n_seen_
    ((2, 2), 1)
    """

    def __init__(
        self,
        n_models: int,
        *,
        c: float = 1.0,
        a: float = 1.0,
        theta0: np.ndarray | None = None,
        random_state: Any = None,
        record_history: bool = True,
    ) -> None:
        self.n_models = n_models
        self.c = c
        self.a = a
        self.theta0 = theta0
        self.random_state = random_state
        self.record_history = record_history

    # ------------------------------------------------------------------ fitting

    def fit(self, Phi: np.ndarray, Y: np.ndarray, n_passes: int = 1) -> OnlineSwitchedLS:
        """Start afresh and process the samples ``n_passes`` times, in order.

        Parameters
        ----------
        Phi : array_like of shape (n, d)
            Regressors phi(t), one a row.
        Y : array_like of shape (n,)
            Targets y(t+1).
        n_passes : int, default 1
            Number of passes over the data.

        Returns
        -------
        OnlineSwitchedLS
            ``self``.
        """
        n_passes = check_int(n_passes, "n_passes", minimum=1)
        Phi = as_array(Phi, "Phi", ndim=2, max_abs=MAX_ABS_VALUE)
        Y = as_array(Y, "Y", ndim=1, max_abs=MAX_ABS_VALUE)
        check_same_length(Phi=Phi, Y=Y)
        self._reset()
        for _ in range(n_passes):
            self._process(Phi, Y)
        return self

    def partial_fit(self, phi: np.ndarray, y: Any) -> OnlineSwitchedLS:
        """Process one sample, or a batch of samples in order, continuing from the current state.

        Parameters
        ----------
        phi : array_like of shape (d,) or (n, d)
            One regressor (1-D, with ``y`` a scalar) or n regressors (2-D, with
            ``y`` of shape (n,)).
        y : float or array_like of shape (n,)
            Target(s) y(t+1).

        Returns
        -------
        OnlineSwitchedLS
            ``self``.

        Raises
        ------
        DataError
            For non-finite values, mismatched shapes, or a regressor dimension
            that differs from earlier calls.
        """
        phi = as_array(phi, "phi", ndim=(1, 2), max_abs=MAX_ABS_VALUE)
        if phi.ndim == 1:
            y = as_array(y, "y", ndim=0, max_abs=MAX_ABS_VALUE)
            Phi, Y = phi[None, :], y.reshape(1)
        else:
            Y = as_array(y, "y", ndim=1, max_abs=MAX_ABS_VALUE)
            check_same_length(phi=phi, y=Y)
            Phi = phi
        self._process(Phi, Y)
        return self

    # ------------------------------------------------------------------ internals

    def _reset(self) -> None:
        for name in ("theta_", "history_", "n_seen_", "n_features_in_", "_buffer"):
            if hasattr(self, name):
                delattr(self, name)

    def _check_params(self) -> tuple[int, float, float]:
        n_models = check_int(self.n_models, "n_models", minimum=1)
        c = check_real(self.c, "c", minimum=0.0, strict=True)
        a = check_real(self.a, "a", minimum=0.0, strict=True)
        if a >= 2.0:
            raise ValueError(f"a must be < 2 for the projection algorithm (2.61), got {a}")
        return n_models, c, a

    def _initialise(self, d: int, n_models: int) -> None:
        if self.theta0 is None:
            theta = _random_init(self.random_state, (n_models, d))
        else:
            theta = as_array(self.theta0, "theta0", ndim=2, max_abs=MAX_ABS_VALUE)
            if theta.shape != (n_models, d):
                raise DataError(
                    f"theta0 must have shape ({n_models}, {d}) for n_models={n_models} and "
                    f"d={d}, got {theta.shape}"
                )
        self.theta_ = theta
        self.n_seen_ = 0
        self.n_features_in_ = d
        if self.record_history:
            self._buffer = np.empty((64, n_models, d))
            self._buffer[0] = theta
            self._publish_history()

    def _publish_history(self) -> None:
        view = self._buffer[: self.n_seen_ + 1]
        view.flags.writeable = False
        self.history_ = view

    def _process(self, Phi: np.ndarray, Y: np.ndarray) -> None:
        n_models, c, a = self._check_params()
        n, d = Phi.shape
        if d < 1:
            raise DataError(f"phi must have at least one entry, got shape {Phi.shape}")
        if not hasattr(self, "theta_"):
            self._initialise(d, n_models)
        elif d != self.n_features_in_:
            raise DataError(
                f"phi has {d} entries but earlier samples had {self.n_features_in_}; "
                "call fit to start afresh with a different regressor"
            )
        elif self.theta_.shape[0] != n_models:
            raise DataError(
                f"n_models changed from {self.theta_.shape[0]} to {n_models} since the "
                "first sample; call fit to start afresh"
            )
        theta = self.theta_.copy()
        record = bool(self.record_history)
        if record and not hasattr(self, "_buffer"):
            raise DataError(
                f"record_history was off for the first {self.n_seen_} samples, so history_ cannot hold "
                "every sample: call fit to start afresh with a history"
            )
        if not record:  # a history that stopped would no longer match n_seen_
            for name in ("history_", "_buffer"):
                self.__dict__.pop(name, None)
        if record:
            need = self.n_seen_ + n + 1
            if need > self._buffer.shape[0]:
                bigger = np.empty((max(need, 2 * self._buffer.shape[0]),) + theta.shape)
                bigger[: self.n_seen_ + 1] = self._buffer[: self.n_seen_ + 1]
                self._buffer = bigger
        start = self.n_seen_
        for i in range(n):
            theta = projection_update(theta, Phi[i], float(Y[i]), c=c, a=a)
            if record:
                self._buffer[start + i + 1] = theta
        self.theta_ = theta
        self.n_seen_ = start + n
        if record:
            self._publish_history()

    # ------------------------------------------------------------------ use

    def _check_fitted(self) -> None:
        if not hasattr(self, "theta_"):
            raise NotFittedError(
                f"this {type(self).__name__} has seen no data yet; call fit or partial_fit first"
            )

    def predict(self, Phi: np.ndarray) -> np.ndarray:
        """Predictions ``phi(t)^T theta_m`` of every model.

        Parameters
        ----------
        Phi : array_like of shape (n, d)
            Regressors.

        Returns
        -------
        ndarray of shape (n, n_models)
            Column m holds the predictions of model m.
        """
        self._check_fitted()
        Phi = as_array(Phi, "Phi", ndim=2, max_abs=MAX_ABS_VALUE)
        if Phi.shape[1] != self.n_features_in_:
            raise DataError(
                f"Phi must have {self.n_features_in_} columns, got shape {Phi.shape}"
            )
        return Phi @ self.theta_.T

    def errors(self, Phi: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Identification errors ``e_m(t) = y(t+1) - phi(t)^T theta_m`` (2.10), shape (n, N)."""
        pred = self.predict(Phi)
        Y = as_array(Y, "Y", ndim=1, max_abs=MAX_ABS_VALUE)
        check_same_length(Phi=pred, Y=Y)
        return Y[:, None] - pred
