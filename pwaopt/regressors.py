"""ARX regressors, in pwaopt's order convention.

``na`` and ``nb`` count terms, as MATLAB's ``arx`` does::

    x(t)  = [y(t), ..., y(t-na+1), u(t), ..., u(t-nb+1)]   predicts y(t+1)
    x~(t) = [y(t), ..., y(t-na+1), u(t-1), ..., u(t-nb+1)]  (modified regressor)
    phi(t) = [x(t); 1]

The thesis's n_a, n_b are one less (its nonlinear system 2 has
``x = [y(t), y(t-1), u(t), u(t-1)]``, i.e. ``na=2, nb=2``).  The modified
regressor x~(t) drops u(t) (section 3.4.2, Classifier II).  With several
inputs, the u-block repeats each lag for every input: ``u_1(t), ..., u_q(t),
u_1(t-1), ...``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pwaopt._validation import as_signal, check_int, check_same_length
from pwaopt.exceptions import DataError

__all__ = ["Regression", "add_constant", "arx_regressors", "first_index"]


@dataclass(frozen=True)
class Regression:
    """Regressors and targets built from an input-output record.

    Attributes
    ----------
    X : ndarray of shape (n, na + nb * n_u)
        Standard regressors x(t).
    X_mod : ndarray of shape (n, na + (nb - 1) * n_u)
        Modified regressors x~(t) (u(t) removed).
    Y : ndarray of shape (n,)
        Targets y(t+1).
    t : ndarray of shape (n,)
        Time index ``t`` of each row (so ``Y[i] = y[t[i] + 1]``).
    """

    X: np.ndarray
    X_mod: np.ndarray
    Y: np.ndarray
    t: np.ndarray


def first_index(na: int, nb: int) -> int:
    """First time ``t`` at which x(t) exists: ``max(na, nb) - 1`` (0 if both are 0)."""
    return max(na, nb, 1) - 1


def _check_orders(na: int, nb: int) -> tuple[int, int]:
    na = check_int(na, "na", minimum=0)
    nb = check_int(nb, "nb", minimum=0)
    if na + nb == 0:
        raise ValueError("na + nb must be at least 1")
    return na, nb


def arx_regressors(u: np.ndarray, y: np.ndarray, na: int, nb: int) -> Regression:
    """Build the ARX regressors x(t), x~(t) and targets y(t+1) of a record.

    Parameters
    ----------
    u : array_like of shape (T,) or (T, n_u)
        Input record, time along axis 0.
    y : array_like of shape (T,) or (T, 1)
        Output record (single output).
    na, nb : int
        Numbers of output and input terms (see the module docstring).

    Returns
    -------
    Regression
        Rows for ``t = max(na, nb) - 1, ..., T - 2``.

    Raises
    ------
    DataError
        On non-finite values, mismatched lengths, several outputs, or a record
        too short to form one regressor.
    """
    na, nb = _check_orders(na, nb)
    u2 = as_signal(u, "u")
    y2 = as_signal(y, "y")
    T = check_same_length(u=u2, y=y2)
    if y2.shape[1] != 1:
        raise DataError(f"y must have one output column, got shape {y2.shape}")
    t0 = first_index(na, nb)
    n = T - 1 - t0
    if n < 1:
        raise DataError(
            f"u and y need at least {t0 + 2} samples for na={na}, nb={nb}, got {T}"
        )
    t = np.arange(t0, T - 1)
    ycols = [y2[t - k, 0] for k in range(na)]
    ucols = [u2[t - k, j] for k in range(nb) for j in range(u2.shape[1])]
    X = np.column_stack(ycols + ucols)
    n_u = u2.shape[1]
    kept = ycols + ucols[n_u:]  # x~(t) (3.13): x(t) without u(t); with nb = 0 there is no u(t) to drop
    X_mod = np.column_stack(kept) if kept else np.empty((n, 0))
    return Regression(X=X, X_mod=X_mod, Y=y2[t + 1, 0].copy(), t=t)


def add_constant(X: np.ndarray) -> np.ndarray:
    """Return ``Phi = [X, 1]``, the affine regressor phi(t) = [x(t); 1]."""
    X = np.asarray(X, dtype=float)
    return np.column_stack([X, np.ones(X.shape[0])])
