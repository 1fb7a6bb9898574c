"""k-LinReg: switched linear regression by alternating assignment and least squares.

Lauer, F. (2013). "Estimating the probability of success of a simple algorithm
for switched linear regression." *Nonlinear Analysis: Hybrid Systems* 8,
31-47.  The algorithm is the k-means analogue for hyperplanes: it minimises

    J(theta) = sum_t min_m (y(t+1) - phi(t)^T theta_m)^2

by alternating

1. the assignment of every sample to the model with the smallest squared
   error, ``lambda(t) = argmin_m e_m(t)^2``, and
2. an ordinary least-squares fit of every model to its assigned samples,

until the assignment no longer changes.  Each step cannot increase J, so a
start converges in a finite number of iterations to a local minimum; Lauer
estimates the probability that one random start reaches the global one and
chooses the number of restarts from it.  We run a fixed, documented number of
restarts (:data:`DEFAULT_N_INIT` = 100, the order of magnitude Lauer's
probability model gives for few modes and moderate dimension) and keep the
start with the lowest J.

The helpers it shares with the other baselines are in :mod:`~.assignment`.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np

from pwaopt._validation import as_array, as_generator, check_choice, check_declared
from pwaopt.exceptions import ConvergenceWarning, DataError
from pwaopt.identification.assignment import (
    alternate_assignments,
    check_switched_data,
    lstsq_per_mode,
    random_parameters,
)
from pwaopt.identification.base import METHOD_OPTIONS, SwitchedFit, register_method

__all__ = ["DEFAULT_N_INIT", "klinreg"]

#: Default number of random restarts of :func:`klinreg`.
DEFAULT_N_INIT = 100


def _one_start(
    Phi: np.ndarray, Y: np.ndarray, theta0: np.ndarray, max_iter: int
) -> tuple[np.ndarray, float, list[float], int, bool]:
    theta, _, history, k, converged = alternate_assignments(
        lambda th: (Y[:, None] - Phi @ th.T) ** 2,
        lambda labels, th: lstsq_per_mode(Phi, Y, labels, th)[0],
        theta0.copy(),
        max_iter,
    )
    return theta, history[-1], history, k, converged


@register_method("k-linreg")
def klinreg(
    Phi: Any,
    Y: Any,
    n_models: int,
    *,
    n_init: int = DEFAULT_N_INIT,
    max_iter: int = 100,
    init: str = "normal",
    theta0: Any = None,
    random_state: Any = None,
) -> SwitchedFit:
    """Identify N linear models with k-LinReg (Lauer 2013).

    Alternates the assignment of each sample to the model with the smallest
    squared error and a least-squares fit of each model to its samples
    (the k-LinReg algorithm of Lauer 2013), from ``n_init`` random starts; the start with
    the lowest ``J = sum_t min_m e_m(t)^2`` is returned.

    Parameters
    ----------
    Phi : array_like of shape (T, d)
        Regressors phi(t), one a row (include a column of ones for affine models).
    Y : array_like of shape (T,)
        Targets y(t+1).
    n_models : int
        Number of models N.
    n_init : int, default :data:`DEFAULT_N_INIT` (100)
        Number of random restarts.
    max_iter : int, default 100
        Largest number of assignment/fit iterations per start.
    init : {"normal", "samples"}, default "normal"
        Random starts (see :func:`random_parameters`): Gaussian parameter
        vectors scaled to the data (as in Lauer's random initialisation), or
        exact fits to d random samples.
    theta0 : array_like of shape (N, d), optional
        One given start; ``n_init`` is then ignored.
    random_state : None, int or Generator
        Seed of the random starts.

    Returns
    -------
    SwitchedFit
        ``cost`` is J; ``cost_history`` J after each iteration of the best
        start (entry 0 at the initial assignment); ``start_costs`` the final J
        of every start; ``converged`` whether the best start's assignment
        stopped changing.  A model with fewer than d assigned samples keeps
        its previous parameters.

    Raises
    ------
    DataError
        On NaN/inf, mismatched lengths or ``T < N d``.
    TypeError, ValueError
        On bad option values.

    Warns
    -----
    ConvergenceWarning
        If the best start stopped at ``max_iter``.
    """
    start = time.perf_counter()
    Phi, Y, n_models = check_switched_data(Phi, Y, n_models, method="k-linreg")
    n_init, max_iter = check_declared(METHOD_OPTIONS, n_init=n_init, max_iter=max_iter)
    init = check_choice(init, "init", ("normal", "samples"))
    d = Phi.shape[1]
    rng = as_generator(random_state)
    if theta0 is not None:
        th0 = as_array(theta0, "theta0", ndim=2)
        if th0.shape != (n_models, d):
            raise DataError(f"theta0 must have shape ({n_models}, {d}), got {th0.shape}")
        starts = [th0]
    else:
        starts = [random_parameters(Phi, Y, n_models, init, rng) for _ in range(n_init)]
    results = [_one_start(Phi, Y, th, max_iter) for th in starts]
    costs = [r[1] for r in results]
    best = results[int(np.argmin(costs))]
    theta, cost, history, n_iter, converged = best
    if not converged:
        warnings.warn(
            f"k-linreg: the best start's assignment still changed after max_iter={max_iter} "
            "iterations; increase max_iter",
            ConvergenceWarning,
            stacklevel=2,
        )
    return SwitchedFit(
        theta=theta,
        cost=cost,
        cost_history=np.array(history),
        n_iter=n_iter,
        converged=converged,
        method="k-linreg",
        start_costs=np.array(costs),
        seconds=time.perf_counter() - start,
    )

