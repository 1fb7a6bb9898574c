"""Switched ARX models as a hidden Markov model, fitted by Baum-Welch EM.

The comparison method "HMM EM" of the thesis's Table 3.9, after reference
[24] (Haruno, Wolpert and Kawato, "MOSAIC model for sensorimotor learning and
control", *Neural Computation* 13, 2001), which treats the modes as the
hidden states of a Markov chain and learns the experts and the transition
probabilities with the EM (Baum-Welch) algorithm.  The model:

* hidden mode ``s(t) in {0..N-1}``, a Markov chain with initial probabilities
  ``pi_i = P(s(0) = i)`` and transition matrix ``A_ij = P(s(t+1) = j | s(t) = i)``;
* given the mode, ``y(t+1) = phi(t)^T theta_i + e(t)``, ``e(t) ~ N(0, sigma_i^2)``
  white, one variance per mode.

Baum-Welch (Rabiner 1989, "A tutorial on hidden Markov models", Proc. IEEE
77(2), eqs. (19)-(27), (37)-(40a)) alternates

* **E-step**, the forward-backward recursions in the log domain,
  ``log alpha_t(j) = log b_t(j) + logsumexp_i(log alpha_{t-1}(i) + log A_ij)``,
  ``log beta_t(i) = logsumexp_j(log A_ij + log b_{t+1}(j) + log beta_{t+1}(j))``,
  with ``b_t(j) = N(y(t+1); phi(t)^T theta_j, sigma_j^2)``; they give the
  posteriors ``gamma_t(i) = P(s(t) = i | data)`` and the expected transition
  counts ``sum_t xi_t(i, j)``;
* **M-step**, the maximiser of the expected complete-data log-likelihood:
  ``theta_i`` by least squares weighted by ``gamma_t(i)``;
  ``sigma_i^2 = sum_t gamma_t(i) e_i(t)^2 / sum_t gamma_t(i)``;
  ``A_ij = sum_t xi_t(i, j) / sum_{t < T-1} gamma_t(i)``; ``pi = gamma_0``;

which never decreases the likelihood.  Several random starts are run and the
one with the largest log-likelihood is kept.  :func:`hmm_viterbi` gives the
most probable mode sequence.

Numerics and choices:

* the recursions are evaluated as scaled prefix products of the matrices
  ``A diag(b_t)`` (a parallel scan, O(log T) vectorised steps, see
  :func:`forward_backward`), each with its log scale, instead of T Python
  steps of :func:`scipy.special.logsumexp` (80 us each); the sums over time
  and states use :func:`scipy.special.logsumexp`;
* the variances are floored at ``var_floor * var(Y)`` (default 1e-10): on
  noiseless data a mode's variance would go to zero and the likelihood to
  infinity;
* transition probabilities are floored at ``1e-12`` (then renormalised) so
  that no mode becomes unreachable after a start that did not use it;
* random starts (``init="normal"``): Gaussian parameter vectors scaled to the
  data as in :func:`pwaopt.identification.assignment.random_parameters`, the
  variances the mean of ``min_i e_i(t)^2``, ``A`` and ``pi`` uniform.  One
  such start recovered noiseless PWA system 1 (T = 100) for 20 of 20 seeds
  and the four modes of (2.54) (T = 300) for 16 of 20; starts fitted to d
  random samples (``init="samples"``) for 10 and 6 of 20 (they often collapse
  to one model fitted twice).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.special import logsumexp

from pwaopt._validation import (
    as_array,
    as_generator,
    check_choice,
    check_declared,
    check_real,
)
from pwaopt.exceptions import ConvergenceWarning, DataError
from pwaopt.identification.assignment import (
    check_switched_data,
    lstsq_with_rank,
    random_parameters,
)
from pwaopt.identification.base import METHOD_OPTIONS, SwitchedFit, register_method

__all__ = ["HMMFit", "fit_hmm", "forward_backward", "hmm_em", "hmm_log_emissions", "hmm_viterbi"]

_LOG_2PI = float(np.log(2.0 * np.pi))
#: Floor of the transition probabilities (see the module docstring).
MIN_TRANSITION = 1e-12


@dataclass(frozen=True)
class HMMFit:
    """A switched ARX hidden Markov model fitted by Baum-Welch.

    Attributes
    ----------
    theta : ndarray of shape (N, d)
        Parameters of the modes.
    sigma2 : ndarray of shape (N,)
        Output-noise variance of each mode.
    transition : ndarray of shape (N, N)
        ``transition[i, j] = P(s(t+1) = j | s(t) = i)``; rows sum to one.
    initial : ndarray of shape (N,)
        ``P(s(0) = i)``.
    log_likelihood : float
        Log-likelihood of the data at the returned parameters.
    log_likelihood_history : ndarray
        Log-likelihood at the start and after each EM iteration of the best start.
    start_log_likelihoods : ndarray
        Final log-likelihood of every random start.
    posteriors : ndarray of shape (T, N)
        ``gamma_t(i) = P(s(t) = i | all data)``.
    labels : ndarray of int, shape (T,)
        Most probable mode sequence (Viterbi).
    n_iter : int
        EM iterations of the best start.
    converged : bool
        Whether the best start met the tolerance before ``max_iter``.
    """

    theta: np.ndarray
    sigma2: np.ndarray
    transition: np.ndarray
    initial: np.ndarray
    log_likelihood: float
    log_likelihood_history: np.ndarray
    start_log_likelihoods: np.ndarray
    posteriors: np.ndarray
    labels: np.ndarray
    n_iter: int
    converged: bool


def hmm_log_emissions(Phi: np.ndarray, Y: np.ndarray, theta: np.ndarray, sigma2: np.ndarray) -> np.ndarray:
    """``log b_t(i) = log N(y(t+1); phi(t)^T theta_i, sigma_i^2)``, shape (T, N)."""
    E = Y[:, None] - Phi @ theta.T
    return -0.5 * (_LOG_2PI + np.log(sigma2)[None, :] + E * E / sigma2[None, :])


def _prefix_products(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Scaled prefix products ``M[0] @ M[1] @ ... @ M[t]`` of non-negative matrices.

    A Hillis-Steele scan: ``ceil(log2 T)`` rounds of batched matrix products
    instead of T sequential steps.  Each product is kept divided by its
    largest entry, the log of the divisors in ``log_scale``, so nothing
    over- or underflows.

    Returns
    -------
    P : ndarray of shape (T, N, N)
        Products with largest entry 1.
    log_scale : ndarray of shape (T,)
        ``log`` of the factor removed from each product.
    """
    tiny = np.finfo(float).tiny
    s = np.maximum(M.max(axis=(1, 2)), tiny)
    P = M / s[:, None, None]
    log_scale = np.log(s)
    T = M.shape[0]
    k = 1
    while k < T:
        Q = P[:-k] @ P[k:]
        s = np.maximum(Q.max(axis=(1, 2)), tiny)
        P[k:] = Q / s[:, None, None]
        log_scale[k:] = log_scale[:-k] + log_scale[k:] + np.log(s)
        k *= 2
    return P, log_scale


def forward_backward(
    log_b: np.ndarray, transition: np.ndarray, initial: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """Forward-backward recursions in the log domain (Rabiner 1989, (19)-(25)).

    ``log alpha_t`` and ``log beta_t`` are computed from the products of the
    matrices ``A diag(b_s)`` with :func:`_prefix_products`, after shifting
    every row of ``log_b`` by its maximum (the shifts are added back in the
    log domain); this equals the sequential recursions (tested against them)
    at a cost of O(log T) vectorised steps instead of T Python steps.

    Parameters
    ----------
    log_b : ndarray of shape (T, N)
        Log emission densities.
    transition : ndarray of shape (N, N)
        Transition matrix with strictly positive entries (as :func:`fit_hmm` keeps it).
    initial : ndarray of shape (N,)
        Initial probabilities, strictly positive.

    Returns
    -------
    gamma : ndarray of shape (T, N)
        Posterior mode probabilities.
    xi_sum : ndarray of shape (N, N)
        Expected numbers of transitions ``sum_t xi_t(i, j)``.
    log_likelihood : float
    """
    T, N = log_b.shape
    log_A = np.log(transition)
    shift = log_b.max(axis=1)
    b = np.exp(log_b - shift[:, None])  # largest entry of every row is 1
    csum = np.cumsum(shift)
    la = np.empty((T, N))
    lb = np.zeros((T, N))
    v0 = initial * b[0]
    with np.errstate(divide="ignore"):
        la[0] = np.log(v0) + shift[0]
        if T > 1:
            M = transition[None, :, :] * b[1:, None, :]  # A diag(b_s), s = 1..T-1
            P, ls = _prefix_products(M)
            la[1:] = np.log(v0 @ P) + ls[:, None] + csum[1:, None]
            # beta_t = M_{t+1} ... M_{T-1} 1: prefix products of the reversed transposes
            Pr, lsr = _prefix_products(np.swapaxes(M[::-1], 1, 2))
            lb[:-1] = (np.log(Pr.sum(axis=1)) + lsr[:, None])[::-1] + (csum[-1] - csum[:-1])[:, None]
    loglik = float(logsumexp(la[-1]))
    log_gamma = la + lb
    log_gamma -= logsumexp(log_gamma, axis=1, keepdims=True)
    gamma = np.exp(log_gamma)
    if T > 1:
        lx = la[:-1, :, None] + log_A[None, :, :] + (log_b[1:] + lb[1:])[:, None, :] - loglik
        xi_sum = np.exp(logsumexp(lx, axis=0))
    else:
        xi_sum = np.zeros((N, N))
    return gamma, xi_sum, loglik


def _forward_backward_sequential(
    log_b: np.ndarray, transition: np.ndarray, initial: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """The textbook log-domain recursions, one time step at a time (reference for tests)."""
    T, N = log_b.shape
    log_A = np.log(transition)
    la = np.empty((T, N))
    lb = np.zeros((T, N))
    la[0] = np.log(initial) + log_b[0]
    for t in range(1, T):
        la[t] = log_b[t] + logsumexp(la[t - 1][:, None] + log_A, axis=0)
    for t in range(T - 2, -1, -1):
        lb[t] = logsumexp(log_A + (log_b[t + 1] + lb[t + 1])[None, :], axis=1)
    loglik = float(logsumexp(la[-1]))
    log_gamma = la + lb - loglik
    lx = la[:-1, :, None] + log_A[None, :, :] + (log_b[1:] + lb[1:])[:, None, :] - loglik
    return np.exp(log_gamma), np.exp(logsumexp(lx, axis=0)), loglik


def _viterbi(log_b: np.ndarray, transition: np.ndarray, initial: np.ndarray) -> np.ndarray:
    T, N = log_b.shape
    log_A = np.log(transition)
    delta = np.log(initial) + log_b[0]
    psi = np.zeros((T, N), dtype=np.int64)
    for t in range(1, T):
        scores = delta[:, None] + log_A
        psi[t] = np.argmax(scores, axis=0)
        delta = scores[psi[t], np.arange(N)] + log_b[t]
    path = np.empty(T, dtype=np.int64)
    path[-1] = int(np.argmax(delta))
    for t in range(T - 1, 0, -1):
        path[t - 1] = psi[t, path[t]]
    return path


def hmm_viterbi(
    Phi: Any, Y: Any, theta: Any, sigma2: Any, transition: Any, initial: Any
) -> np.ndarray:
    """Most probable mode sequence of a switched ARX HMM (Viterbi, log domain).

    Parameters
    ----------
    Phi : array_like of shape (T, d)
    Y : array_like of shape (T,)
    theta : array_like of shape (N, d)
    sigma2 : array_like of shape (N,)
        Positive variances.
    transition : array_like of shape (N, N)
        Row-stochastic transition matrix.
    initial : array_like of shape (N,)
        Initial probabilities.

    Returns
    -------
    ndarray of int, shape (T,)
        ``argmax_{s(0..T-1)} P(s | data)``, modes numbered from 0.

    Raises
    ------
    DataError
        On NaN/inf or mismatched shapes, a non-positive variance, or a
        ``transition`` / ``initial`` that is not a probability distribution
        (negative entries, or a row or the vector not summing to 1 within 1e-9).
    """
    theta = as_array(theta, "theta", ndim=2)
    Phi, Y, _ = check_switched_data(Phi, Y, 1, method="hmm_viterbi", min_per_model=1)
    N, d = theta.shape
    if Phi.shape[1] != d:
        raise DataError(f"Phi must have {d} columns for theta of shape {theta.shape}, got {Phi.shape}")
    sigma2 = as_array(sigma2, "sigma2", ndim=1)
    A = as_array(transition, "transition", ndim=2)
    p0 = as_array(initial, "initial", ndim=1)
    if sigma2.shape != (N,) or A.shape != (N, N) or p0.shape != (N,):
        raise DataError(
            f"sigma2, transition and initial must have shapes ({N},), ({N}, {N}), ({N},); "
            f"got {sigma2.shape}, {A.shape}, {p0.shape}"
        )
    if np.any(sigma2 <= 0):
        raise DataError("sigma2 must be positive")
    for name, P in (("transition", A), ("initial", p0)):
        if np.any(P < 0) or not np.allclose(P.sum(axis=-1), 1.0, rtol=0.0, atol=1e-9):
            raise DataError(f"{name} must hold probabilities (non-negative, "
                            f"{'each row summing' if P.ndim == 2 else 'summing'} to 1)")
    with np.errstate(divide="ignore"):
        return _viterbi(hmm_log_emissions(Phi, Y, theta, sigma2), A, p0)


def _floor_rows(P: np.ndarray) -> np.ndarray:
    P = np.maximum(P, MIN_TRANSITION)
    return P / P.sum(axis=-1, keepdims=True)


def _em_start(
    Phi: np.ndarray,
    Y: np.ndarray,
    theta: np.ndarray,
    floor: float,
    max_iter: int,
    tol: float,
) -> dict[str, Any]:
    T, d = Phi.shape
    N = theta.shape[0]
    E2 = (Y[:, None] - Phi @ theta.T) ** 2
    sigma2 = np.full(N, max(float(np.mean(np.min(E2, axis=1))), floor))
    A = np.full((N, N), 1.0 / N)
    p0 = np.full(N, 1.0 / N)
    gamma, xi_sum, ll = forward_backward(hmm_log_emissions(Phi, Y, theta, sigma2), A, p0)
    history = [ll]
    converged = False
    k = 0
    for k in range(1, max_iter + 1):
        # M-step
        for i in range(N):
            x, rank = lstsq_with_rank(Phi, Y, gamma[:, i])
            if rank == d:
                theta[i] = x
        E2 = (Y[:, None] - Phi @ theta.T) ** 2
        mass = gamma.sum(axis=0)
        sigma2 = np.maximum(
            np.divide((gamma * E2).sum(axis=0), mass, out=np.full(N, floor), where=mass > 0), floor
        )
        if T > 1:
            A = _floor_rows(xi_sum / np.maximum(xi_sum.sum(axis=1, keepdims=True), np.finfo(float).tiny))
        p0 = _floor_rows(gamma[0])
        # E-step
        gamma, xi_sum, ll = forward_backward(hmm_log_emissions(Phi, Y, theta, sigma2), A, p0)
        history.append(ll)
        if abs(history[-1] - history[-2]) <= tol * (1.0 + abs(history[-1])):
            converged = True
            break
    return dict(theta=theta, sigma2=sigma2, A=A, p0=p0, gamma=gamma, ll=ll, history=history,
                n_iter=k, converged=converged)


def fit_hmm(
    Phi: Any,
    Y: Any,
    n_models: int,
    *,
    n_init: int = 5,
    max_iter: int = 200,
    tol: float = 1e-8,
    var_floor: float = 1e-10,
    init: str = "normal",
    random_state: Any = None,
) -> HMMFit:
    """Fit a switched ARX hidden Markov model by Baum-Welch EM from several starts.

    Parameters
    ----------
    Phi : array_like of shape (T, d)
        Regressors phi(t), one a row.
    Y : array_like of shape (T,)
        Targets y(t+1), in time order (the Markov chain runs along the rows).
    n_models : int
        Number of modes (hidden states) N.
    n_init : int, default 5
        Number of random starts; the largest final log-likelihood wins.
    max_iter : int, default 200
        Largest number of EM iterations per start.
    tol : float, default 1e-8
        Stop when the log-likelihood changes by at most ``tol (1 + |L|)``.
    var_floor : float, default 1e-10
        Variances are kept at or above ``var_floor * var(Y)``.
    init : {"normal", "samples"}, default "normal"
        Random initial parameters (see :func:`pwaopt.identification.assignment.random_parameters`).
    random_state : None, int or Generator
        Seed of the random starts.

    Returns
    -------
    HMMFit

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
    Phi, Y, n_models = check_switched_data(Phi, Y, n_models, method="hmm-em")
    n_init, max_iter, tol = check_declared(METHOD_OPTIONS, n_init=n_init, max_iter=max_iter, tol=tol)
    var_floor = check_real(var_floor, "var_floor", minimum=0.0, strict=True)
    init = check_choice(init, "init", ("samples", "normal"))
    vy = float(np.var(Y))
    floor = max(var_floor * (vy if vy > 0 else 1.0), np.finfo(float).tiny)  # tiny data: no zero variance
    rng = as_generator(random_state)
    runs = [
        _em_start(Phi, Y, random_parameters(Phi, Y, n_models, init, rng), floor, max_iter, tol)
        for _ in range(n_init)
    ]
    lls = np.array([r["ll"] for r in runs])
    best = runs[int(np.argmax(lls))]
    if not best["converged"]:
        warnings.warn(
            f"hmm-em: the log-likelihood still changed after max_iter={max_iter} EM "
            "iterations; increase max_iter or tol",
            ConvergenceWarning,
            stacklevel=2,
        )
    labels = _viterbi(hmm_log_emissions(Phi, Y, best["theta"], best["sigma2"]), best["A"], best["p0"])
    return HMMFit(
        theta=best["theta"],
        sigma2=best["sigma2"],
        transition=best["A"],
        initial=best["p0"],
        log_likelihood=float(best["ll"]),
        log_likelihood_history=np.array(best["history"]),
        start_log_likelihoods=lls,
        posteriors=best["gamma"],
        labels=labels,
        n_iter=int(best["n_iter"]),
        converged=bool(best["converged"]),
    )


@register_method("hmm-em")
def hmm_em(
    Phi: Any,
    Y: Any,
    n_models: int,
    *,
    n_init: int = 5,
    max_iter: int = 200,
    tol: float = 1e-8,
    var_floor: float = 1e-10,
    init: str = "normal",
    random_state: Any = None,
) -> SwitchedFit:
    """Identify N ARX modes as the states of a hidden Markov model (Baum-Welch EM, [24]).

    Runs :func:`fit_hmm` (see it for the parameters) and returns its
    parameters as a :class:`SwitchedFit` whose ``cost`` is the negative
    log-likelihood, ``cost_history`` its values per EM iteration and
    ``start_costs`` the negative log-likelihood of every start.  Use
    :func:`fit_hmm` for the variances, the transition matrix, the posteriors
    and the Viterbi labels.
    """
    start = time.perf_counter()
    fit = fit_hmm(
        Phi, Y, n_models, n_init=n_init, max_iter=max_iter, tol=tol, var_floor=var_floor,
        init=init, random_state=random_state,
    )
    return SwitchedFit(
        theta=fit.theta,
        cost=-fit.log_likelihood,
        cost_history=-fit.log_likelihood_history,
        n_iter=fit.n_iter,
        converged=fit.converged,
        method="hmm-em",
        start_costs=-fit.start_log_likelihoods,
        seconds=time.perf_counter() - start,
    )
