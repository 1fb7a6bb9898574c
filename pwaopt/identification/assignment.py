"""Helpers shared by the assignment-based switched-regression baselines.

The input check of every first-step method's ``(Phi, Y, n_models)``, the
min-over-modes assignment cost, (weighted) least squares per mode, random
starting parameters on the data's scale, the alternation "assign every
sample to its best model, refit each model on its samples" (k-LinReg,
clustering's k-means, the Bayesian method's refinement), and the result of a
method that finds a single solution.  Used by :mod:`~.klinreg`,
:mod:`~.algebraic`, :mod:`~.bayesian`, :mod:`~.clustering`, :mod:`~.hmm_em`
and :mod:`~.mip`.
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np

from pwaopt._validation import as_array, check_choice, check_int, check_same_length
from pwaopt.exceptions import DataError
from pwaopt.limits import MAX_ABS_VALUE
from pwaopt.identification.base import SwitchedFit
from pwaopt.solvers import solve_gram, weighted_gram

__all__ = [
    "alternate_assignments",
    "assignment_cost",
    "check_switched_data",
    "checked_assignment_cost",
    "data_scale",
    "lstsq_per_mode",
    "lstsq_with_rank",
    "one_solution_fit",
    "random_parameters",
    "regressor_positions",
]


def check_switched_data(
    Phi: Any, Y: Any, n_models: Any, *, method: str, min_per_model: int | None = None
) -> tuple[np.ndarray, np.ndarray, int]:
    """Validate the common inputs of a first-step method.

    Parameters
    ----------
    Phi : array_like of shape (T, d)
    Y : array_like of shape (T,)
    n_models : int, at least 1
    method : str
        Name used in the messages.
    min_per_model : int, optional
        Samples needed per model; default ``d`` (so ``T >= n_models * d``).

    Returns
    -------
    Phi, Y : ndarray
        Float copies.
    n_models : int

    Raises
    ------
    TypeError, ValueError
        For a non-integer or non-positive ``n_models``.
    DataError
        On NaN/inf, values beyond :data:`pwaopt.limits.MAX_ABS_VALUE` in magnitude
        (the methods square and sum the data), wrong dimensions, mismatched lengths
        or too few samples.
    """
    n_models = check_int(n_models, "n_models", minimum=1)
    Phi = as_array(Phi, "Phi", ndim=2, max_abs=MAX_ABS_VALUE)
    Y = as_array(Y, "Y", ndim=1, max_abs=MAX_ABS_VALUE)
    T = check_same_length(Phi=Phi, Y=Y)
    d = Phi.shape[1]
    if d < 1:
        raise DataError(f"Phi must have at least one column, got shape {Phi.shape}")
    need = n_models * (d if min_per_model is None else min_per_model)
    if T < need:
        raise DataError(
            f"{method} needs at least {need} samples for {n_models} model(s) with "
            f"{d} parameters each, got T={T}"
        )
    return Phi, Y, n_models


def assignment_cost(Phi: Any, Y: Any, theta: Any, norm: str = "l2") -> float:
    """Cost of the best assignment: ``sum_t min_m |e_m(t)|^p``, p = 1 or 2.

    This is the objective of k-LinReg (``"l2"``) and of the mixed-integer
    formulation of Roll, Bemporad and Ljung (2004) (``"l1"`` or ``"l2"``):
    every sample is explained by the model that fits it best.

    Parameters
    ----------
    Phi : array_like of shape (T, d)
    Y : array_like of shape (T,)
    theta : array_like of shape (N, d)
    norm : {"l1", "l2"}, default "l2"

    Returns
    -------
    float
    """
    norm = check_choice(norm, "norm", ("l1", "l2"))
    Phi = as_array(Phi, "Phi", ndim=2)
    Y = as_array(Y, "Y", ndim=1)
    theta = as_array(theta, "theta", ndim=2)
    check_same_length(Phi=Phi, Y=Y)
    if theta.shape[1] != Phi.shape[1] or theta.shape[0] < 1:
        raise DataError(f"theta must have at least one model (row) and {Phi.shape[1]} columns, got shape "
                        f"{theta.shape}")
    return checked_assignment_cost(Phi, Y, theta, norm)


def checked_assignment_cost(Phi: np.ndarray, Y: np.ndarray, theta: np.ndarray, norm: str = "l2") -> float:
    """:func:`assignment_cost` of arrays already checked."""
    E = np.abs(Y[:, None] - Phi @ theta.T)
    if norm == "l2":
        E = E * E
    return float(np.sum(np.min(E, axis=1)))


def one_solution_fit(
    theta: np.ndarray,
    cost: float,
    *,
    method: str,
    started: float,
    n_iter: int = 0,
    start_costs: Any = None,
) -> SwitchedFit:
    """The :class:`SwitchedFit` of a method that computes one solution, not a descent.

    Its cost is the whole ``cost_history``; ``start_costs`` defaults to ``[cost]``
    and ``seconds`` runs from ``started`` (a :func:`time.perf_counter` reading).
    """
    return SwitchedFit(
        theta=theta,
        cost=cost,
        cost_history=np.array([cost]),
        n_iter=n_iter,
        converged=True,
        method=method,
        start_costs=np.array([cost] if start_costs is None else start_costs),
        seconds=time.perf_counter() - started,
    )


def lstsq_with_rank(A: np.ndarray, b: np.ndarray, w: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """(Weighted) least squares and the rank of the (weighted) matrix.

    The normal equations are solved by Cholesky after equilibration
    (:func:`pwaopt.solvers.solve_gram`) when they are well conditioned;
    otherwise the minimum-norm solution of :func:`numpy.linalg.lstsq` on the
    weighted data is returned with its numerical rank.
    """
    G, g = weighted_gram(A, b, w)
    res = solve_gram(G, g)
    if res is not None:
        return res.x, A.shape[1]
    if w is not None:
        sw = np.sqrt(w)
        A = A * sw[:, None]
        b = b * sw
    x, _, rank, _ = np.linalg.lstsq(A, b, rcond=None)
    return x, int(rank)


def lstsq_per_mode(
    Phi: np.ndarray,
    Y: np.ndarray,
    labels: np.ndarray,
    previous: np.ndarray,
    weights: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares fit of every model to the samples assigned to it.

    Parameters
    ----------
    Phi : ndarray of shape (T, d)
    Y : ndarray of shape (T,)
    labels : ndarray of int, shape (T,)
        Model of each sample, in ``0..N-1``.
    previous : ndarray of shape (N, d)
        Parameters kept for a model whose samples do not determine it
        (fewer than d samples, or rank deficient); not modified.
    weights : ndarray of shape (T,), optional
        Non-negative sample weights (weighted least squares).

    Returns
    -------
    theta : ndarray of shape (N, d)
    updated : ndarray of bool, shape (N,)
        Which models were refitted.
    """
    n_models, d = previous.shape
    theta = previous.copy()
    updated = np.zeros(n_models, dtype=bool)
    for m in range(n_models):
        idx = np.flatnonzero(labels == m)
        if idx.size < d:
            continue
        w = None if weights is None else weights[idx]
        x, rank = lstsq_with_rank(Phi[idx], Y[idx], w)
        if rank == d:
            theta[m] = x
            updated[m] = True
    return theta, updated


def regressor_positions(Phi: np.ndarray) -> np.ndarray:
    """The non-constant columns of Phi (all of Phi when none varies).

    The constant of an affine model carries no position, so distances in
    regressor space are measured on the columns that vary.
    """
    varying = np.ptp(Phi, axis=0) > 0
    return Phi[:, varying] if np.any(varying) else Phi


def data_scale(Phi: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Per-parameter scale ``rms(Y) / rms(Phi[:, k])`` of the random starts."""
    rms_y = float(np.sqrt(np.mean(Y * Y)))
    rms_phi = np.sqrt(np.mean(Phi * Phi, axis=0))
    rms_y = rms_y if rms_y > 0 else 1.0
    return np.where(rms_phi > 0, rms_y / np.where(rms_phi > 0, rms_phi, 1.0), 1.0)


def random_parameters(
    Phi: np.ndarray, Y: np.ndarray, n_models: int, init: str, rng: np.random.Generator
) -> np.ndarray:
    """Random initial parameters of the baseline methods.

    ``"normal"``: ``theta_m[k] ~ N(0, s_k^2)`` with ``s_k = rms(Y) / rms(Phi[:, k])``,
    so that each regressor term alone can explain outputs of the data's size.
    ``"samples"``: ``theta_m`` is the least-squares fit to ``d`` samples drawn
    at random without replacement (exact interpolation without noise).
    """
    T, d = Phi.shape
    if init == "normal":
        return rng.standard_normal((n_models, d)) * data_scale(Phi, Y)
    theta = rng.standard_normal((n_models, d)) * data_scale(Phi, Y)
    for m in range(n_models):
        idx = rng.choice(T, size=min(d, T), replace=False)
        x, rank = lstsq_with_rank(Phi[idx], Y[idx])
        if rank == d:
            theta[m] = x
    return theta


def alternate_assignments(
    losses: Callable[[np.ndarray], np.ndarray],
    refit: Callable[[np.ndarray, np.ndarray], np.ndarray],
    params: np.ndarray,
    max_iter: int,
) -> tuple[np.ndarray, np.ndarray, list[float], int, bool]:
    """k-means-style alternation of assignment and refit until the assignment settles.

    Every sample is assigned to the column of ``losses(params)`` (shape (T, N))
    with the smallest value, then ``params = refit(labels, params)``; this is
    repeated until the assignment no longer changes or ``max_iter`` refits.

    Returns
    -------
    params : ndarray
        After the last refit.
    labels : ndarray of int, shape (T,)
        The assignment under the returned ``params``.
    history : list of float
        ``sum_t min_m losses[t, m]`` at the start and after each refit.
    n_iter : int
        Number of refits.
    converged : bool
        Whether the assignment stopped changing before ``max_iter``.
    """
    L = losses(params)
    labels = np.argmin(L, axis=1)
    history = [float(np.sum(np.min(L, axis=1)))]
    converged = False
    k = 0
    for k in range(1, max_iter + 1):
        params = refit(labels, params)
        L = losses(params)
        new = np.argmin(L, axis=1)
        history.append(float(np.sum(np.min(L, axis=1))))
        if np.array_equal(new, labels):
            converged = True
            break
        labels = new
    return params, labels, history, k, converged
