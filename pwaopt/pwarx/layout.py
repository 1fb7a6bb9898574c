"""The regressor layout of a PWARX model: where each signal sits in x(t) and phi(t).

``x(t) = [y(t), ..., y(t-na+1), u(t), ..., u(t-nb+1)]`` (pwaopt's order
convention, see :mod:`pwaopt.regressors`; the thesis's n_a, n_b are one
less), ``phi(t) = [x(t); 1]`` (3.3), and the classifier's input: x(t)
(Classifier I, (3.11)) or the modified regressor x~(t) without u(t)
(Classifier II, (3.13)).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pwaopt._validation import as_array, check_choice, check_int
from pwaopt.exceptions import DataError

__all__ = ["REGRESSORS", "RegressorLayout", "regressor_layout"]

#: Kinds of classifier input: ``"modified"`` x~(t) (Classifier II) or ``"standard"`` x(t) (Classifier I).
REGRESSORS: tuple[str, ...] = ("modified", "standard")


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
