"""The result type shared by every switched-regression method, and their registry.

Every first-step method (LGM, LHM, the algebraic method and the baselines)
is a function ``method(Phi, Y, n_models, *, random_state=None, **options)``
returning a :class:`SwitchedFit`, registered under a name with
:func:`register_method` so that :class:`pwaopt.PWARX` can use any of them, by
name or as an object (:class:`~pwaopt.identification.methods.Method`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from pwaopt._registry import Registry
from pwaopt._validation import Constraint, as_array, check_same_length
from pwaopt.exceptions import DataError

__all__ = ["METHOD_OPTIONS", "SwitchedFit", "SwitchedMethod", "get_method", "method_names", "register_method"]


@dataclass(frozen=True)
class SwitchedFit:
    """Parameters of N affine (or linear) models fitted to switched data.

    Attributes
    ----------
    theta : ndarray of shape (n_models, d)
        Row ``m`` holds the parameters of model ``m``: ``y = phi^T theta[m]``.
    cost : float
        Final value of the method's cost (e.g. (2.8) for LGM, (2.9) for LHM).
    cost_history : ndarray of shape (n_iter + 1,)
        The cost at the start (entry 0) and after each sweep.
    n_iter : int
        Number of sweeps (iterations) performed.
    converged : bool
        Whether the stopping tolerance was met before ``max_iter``.
    method : str
        Name of the method that produced the fit.
    theta_history : ndarray of shape (n_iter + 1, n_models, d) or None
        Parameters at the start and after each sweep, when recorded.
    start_costs : ndarray of shape (n_init,)
        Final cost of every random start; the best one is returned.
    seconds : float
        Wall time of the whole fit.
    """

    theta: np.ndarray
    cost: float
    cost_history: np.ndarray
    n_iter: int
    converged: bool
    method: str
    theta_history: np.ndarray | None = None
    start_costs: np.ndarray = field(default_factory=lambda: np.empty(0))
    seconds: float = 0.0

    def __post_init__(self) -> None:
        theta = np.asarray(self.theta, dtype=float)
        if theta.ndim != 2 or theta.shape[0] < 1:
            raise DataError(f"theta must be 2-D (n_models, d) with at least one model, got shape {theta.shape}")
        hist = np.asarray(self.cost_history, dtype=float).ravel()
        if self.theta_history is not None:
            th = np.asarray(self.theta_history, dtype=float)
            if th.ndim != 3 or th.shape[1:] != theta.shape:
                raise DataError(
                    f"theta_history must have shape (k, {theta.shape[0]}, {theta.shape[1]}), "
                    f"got {th.shape}"
                )
            object.__setattr__(self, "theta_history", th)
        object.__setattr__(self, "theta", theta)
        object.__setattr__(self, "cost_history", hist)
        object.__setattr__(self, "start_costs", np.asarray(self.start_costs, float).ravel())

    @property
    def n_models(self) -> int:
        """Number of models N."""
        return int(self.theta.shape[0])

    def errors(self, Phi: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Identification errors ``e_m(t) = y(t+1) - phi(t)^T theta_m`` (2.10), shape (T, N)."""
        Phi = as_array(Phi, "Phi", ndim=2)
        Y = as_array(Y, "Y", ndim=1)
        check_same_length(Phi=Phi, Y=Y)
        if Phi.shape[1] != self.theta.shape[1]:
            raise DataError(
                f"Phi must have {self.theta.shape[1]} columns, got shape {Phi.shape}"
            )
        return Y[:, None] - Phi @ self.theta.T

    def labels(self, Phi: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Mode of each sample: the model with the smallest ``|e_m(t)|`` (section 3.4)."""
        return np.argmin(np.abs(self.errors(Phi, Y)), axis=1)


class SwitchedMethod(Protocol):
    """Signature of a registered first-step method."""

    def __call__(
        self, Phi: np.ndarray, Y: np.ndarray, n_models: int, **options: object
    ) -> SwitchedFit: ...


_METHODS: Registry[SwitchedMethod] = Registry("identification method")

#: Options shared by several first-step methods and what they must be (checked for every method
#: that has the option: LGM, LHM, k-LinReg, HMM-EM, clustering, Bayesian).
METHOD_OPTIONS: dict[str, Constraint] = {
    "n_init": Constraint("int", minimum=1),
    "max_iter": Constraint("int", minimum=1),
    "tol": Constraint("real", minimum=0.0),
}


def register_method(name: str) -> Callable[[SwitchedMethod], SwitchedMethod]:
    """Register a first-step method under ``name`` (decorator)."""
    return _METHODS.decorator(name)


def get_method(name: str) -> SwitchedMethod:
    """Return the registered method called ``name`` (a ValueError lists the known ones)."""
    return _METHODS.get(name)


def method_names() -> list[str]:
    """Names of the registered first-step methods."""
    return _METHODS.names()
