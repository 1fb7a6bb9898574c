"""Clustering-based identification of PWARX models (Ferrari-Trecate et al. 2003).

Ferrari-Trecate, G., Muselli, M., Liberati, D. and Morari, M. (2003). "A
clustering technique for the identification of piecewise affine systems."
*Automatica* 39, 205-217 (reference [20] of the thesis, compared in its
Table 3.9).  The procedure, with the paper's notation:

1. **Local data sets.**  For every sample k, ``C_k`` holds the c samples whose
   regressors x are nearest to ``x_k`` (Euclidean distance, ``x_k`` itself
   included).  A local set that contains samples of one mode only is *pure*,
   the others are *mixed*.
2. **Local models.**  Least squares on ``C_k`` gives ``theta_k^LS`` and its
   estimated covariance ``V_k = SSR_k / (c - d) (Phi_k^T Phi_k)^-1``; the mean
   regressor ``m_k`` and the scatter ``Q_k = sum_{x in C_k} (x - m_k)(x - m_k)^T``
   describe where the local set lies.
3. **Feature vectors** ``xi_k = [theta_k^LS; m_k]`` with covariance
   ``R_k = diag(V_k, Q_k)`` and confidence weight
   ``w_k = 1 / sqrt((2 pi)^p det R_k)``: mixed local sets have large SSR,
   hence small weights.
4. **Weighted k-means** in feature space: minimise
   ``J = sum_i sum_{k in D_i} ||xi_k - mu_i||^2_{R_k^-1}``, alternating the
   assignment of every feature vector to the nearest centre in its own metric
   ``R_k^-1`` and the centre update
   ``mu_i = (sum_{k in D_i} R_k^-1)^-1 sum_{k in D_i} R_k^-1 xi_k``;
   several random restarts, the lowest J kept.
5. **Parameters.**  Sample k belongs to cluster i when ``xi_k`` does; each
   theta_i is the least-squares fit to the samples of its cluster, weighted
   by ``w_k`` (the paper's weighted least squares; ``weighted=False`` gives
   plain least squares).

The regions are then estimated by the PWARX classifier from the labels of the
fitted models (step 6 of the paper is the classifier of :class:`pwaopt.PWARX`).

Choices where the paper leaves room (documented defaults):

* ``c`` defaults to ``2 d + 1`` (d = number of parameters per model): the
  smallest sizes with ``c > d`` give noisy local estimates, large ones many
  mixed sets; the paper tunes c per example, and so does the thesis
  ("carefully chosen");
* the regressor space of step 1 is made of the non-constant columns of Phi
  (the constant of an affine model carries no position);
* ``R_k`` is regularised to ``R_k + reg * diag(s^2)``, s the spread of each
  feature over all samples, because ``V_k = 0`` for pure sets of noiseless
  data (infinite confidence); the default ``reg = 1e-8`` leaves noisy data
  unchanged in practice;
* the restarts of the k-means draw initial centres with the k-means++ rule on
  the standardised features.

The method needs the data of one mode to be connected in regressor space: it
is meant for piecewise-affine systems, not for randomly switched ones such as
(2.54), whose modes share the regressor space.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from sklearn.neighbors import NearestNeighbors

from pwaopt._validation import as_generator, check_declared, check_int, check_real
from pwaopt.exceptions import ConvergenceWarning, DataError
from pwaopt.identification.assignment import (
    alternate_assignments,
    check_switched_data,
    lstsq_with_rank,
    regressor_positions,
)
from pwaopt.identification.base import METHOD_OPTIONS, SwitchedFit, register_method

__all__ = ["LocalFeatures", "clustering", "local_features"]

_LOG_2PI = float(np.log(2.0 * np.pi))


@dataclass(frozen=True)
class LocalFeatures:
    """Feature vectors of the local data sets (steps 1-3 of Ferrari-Trecate et al.).

    Attributes
    ----------
    xi : ndarray of shape (T, d + n_x)
        ``[theta_k^LS; m_k]`` for every sample k.
    R_inv : ndarray of shape (T, p, p)
        Inverse of the (regularised) covariance ``R_k``, p = d + n_x.
    log_weight : ndarray of shape (T,)
        ``log w_k = -(p log 2 pi + log det R_k) / 2``.
    neighbours : ndarray of int, shape (T, c)
        Indices of the local data set ``C_k``.
    ssr : ndarray of shape (T,)
        Sum of squared residuals of the local fit.
    """

    xi: np.ndarray
    R_inv: np.ndarray
    log_weight: np.ndarray
    neighbours: np.ndarray
    ssr: np.ndarray


def local_features(Phi: Any, Y: Any, c: int, *, reg: float = 1e-8) -> LocalFeatures:
    """Local data sets, local least squares and feature vectors (steps 1-3).

    Parameters
    ----------
    Phi : array_like of shape (T, d)
    Y : array_like of shape (T,)
    c : int
        Size of each local data set, ``d < c <= T``.
    reg : float, default 1e-8
        Relative regularisation of ``R_k`` (see the module docstring).

    Returns
    -------
    LocalFeatures
    """
    Phi, Y, _ = check_switched_data(Phi, Y, 1, method="clustering")
    T, d = Phi.shape
    c = check_int(c, "c", minimum=d + 1)
    if c > T:
        raise DataError(f"c={c} nearest neighbours need at least {c} samples, got T={T}")
    reg = check_real(reg, "reg", minimum=0.0)
    X = regressor_positions(Phi)
    nn = NearestNeighbors(n_neighbors=c).fit(X)
    _, idx = nn.kneighbors(X)
    P = Phi[idx]  # (T, c, d)
    yl = Y[idx]  # (T, c)
    pinv = np.linalg.pinv(P)  # (T, d, c)
    theta = np.einsum("tdc,tc->td", pinv, yl)
    res = yl - np.einsum("tcd,td->tc", P, theta)
    ssr = np.sum(res * res, axis=1)
    V = (ssr / (c - d))[:, None, None] * (pinv @ np.swapaxes(pinv, 1, 2))
    Xl = X[idx]  # (T, c, n_x)
    m = Xl.mean(axis=1)
    D = Xl - m[:, None, :]
    Q = np.swapaxes(D, 1, 2) @ D
    xi = np.concatenate([theta, m], axis=1)
    p = xi.shape[1]
    nth = theta.shape[1]
    R = np.zeros((T, p, p))
    R[:, :nth, :nth] = V
    R[:, nth:, nth:] = Q
    spread = np.std(xi, axis=0)
    spread = np.where(spread > 0, spread, 1.0)
    R[:, np.arange(p), np.arange(p)] += reg * spread**2 + np.finfo(float).tiny
    sign, logdet = np.linalg.slogdet(R)
    if np.any(sign <= 0):
        raise DataError(
            "a local covariance R_k is not positive definite; increase reg "
            f"(now {reg}) or c (now {c})"
        )
    R_inv = np.linalg.inv(R)
    log_w = -0.5 * (p * _LOG_2PI + logdet)
    return LocalFeatures(xi=xi, R_inv=R_inv, log_weight=log_w, neighbours=idx, ssr=ssr)


def _distances(xi: np.ndarray, R_inv: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """``||xi_k - mu_i||^2_{R_k^-1}`` for all k, i: shape (T, N)."""
    D = xi[:, None, :] - centres[None, :, :]  # (T, N, p)
    return np.einsum("tnp,tpq,tnq->tn", D, R_inv, D)


def _centres(xi: np.ndarray, R_inv: np.ndarray, labels: np.ndarray, old: np.ndarray) -> np.ndarray:
    centres = old.copy()
    for i in range(old.shape[0]):
        sel = labels == i
        if not np.any(sel):
            continue
        S = R_inv[sel].sum(axis=0)
        s = np.einsum("tpq,tq->p", R_inv[sel], xi[sel])
        try:
            centres[i] = np.linalg.solve(S, s)
        except np.linalg.LinAlgError:
            centres[i] = np.linalg.lstsq(S, s, rcond=None)[0]
    return centres


def _kmeanspp(xi: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """k-means++ initial centres on the standardised features."""
    s = np.std(xi, axis=0)
    Z = (xi - xi.mean(axis=0)) / np.where(s > 0, s, 1.0)
    T = Z.shape[0]
    chosen = [int(rng.integers(T))]
    d2 = np.sum((Z - Z[chosen[0]]) ** 2, axis=1)
    for _ in range(1, n):
        total = float(d2.sum())
        k = int(rng.integers(T)) if total <= 0 else int(rng.choice(T, p=d2 / total))
        chosen.append(k)
        d2 = np.minimum(d2, np.sum((Z - Z[k]) ** 2, axis=1))
    return xi[chosen].copy()


def _weighted_kmeans(
    xi: np.ndarray, R_inv: np.ndarray, n: int, max_iter: int, rng: np.random.Generator
) -> tuple[np.ndarray, float, list[float], int, bool]:
    _, labels, history, k, converged = alternate_assignments(
        lambda centres: _distances(xi, R_inv, centres),
        lambda labels, centres: _centres(xi, R_inv, labels, centres),
        _kmeanspp(xi, n, rng),
        max_iter,
    )
    return labels, history[-1], history, k, converged


@register_method("clustering")
def clustering(
    Phi: Any,
    Y: Any,
    n_models: int,
    *,
    c: int | None = None,
    n_init: int = 10,
    max_iter: int = 100,
    weighted: bool = True,
    reg: float = 1e-8,
    random_state: Any = None,
) -> SwitchedFit:
    """Identify N affine models with the clustering procedure of Ferrari-Trecate et al. (2003).

    Parameters
    ----------
    Phi : array_like of shape (T, d)
        Regressors phi(t), one a row (with a column of ones for affine models).
    Y : array_like of shape (T,)
        Targets y(t+1).
    n_models : int
        Number of models (clusters) N.
    c : int, optional
        Size of the local data sets; default ``2 d + 1``; must satisfy
        ``d < c <= T``.
    n_init : int, default 10
        Restarts of the weighted k-means.
    max_iter : int, default 100
        Largest number of k-means iterations per restart.
    weighted : bool, default True
        Weight the final least squares by the confidences ``w_k``.
    reg : float, default 1e-8
        Relative regularisation of the local covariances.
    random_state : None, int or Generator
        Seed of the k-means restarts.

    Returns
    -------
    SwitchedFit
        ``cost`` is the k-means objective J of the best restart,
        ``cost_history`` its values per iteration, ``start_costs`` J of every
        restart.  A cluster with too few samples to fit its model keeps the
        least-squares fit to all data.

    Raises
    ------
    DataError
        On NaN/inf, mismatched lengths, ``T < N d`` or ``c > T``.
    TypeError, ValueError
        On bad option values (e.g. ``c <= d``).

    Warns
    -----
    ConvergenceWarning
        If the best k-means restart stopped at ``max_iter``.
    """
    start = time.perf_counter()
    Phi, Y, n_models = check_switched_data(Phi, Y, n_models, method="clustering")
    d = Phi.shape[1]
    c = 2 * d + 1 if c is None else c
    n_init, max_iter = check_declared(METHOD_OPTIONS, n_init=n_init, max_iter=max_iter)
    feats = local_features(Phi, Y, c, reg=reg)
    rng = as_generator(random_state)
    runs = [_weighted_kmeans(feats.xi, feats.R_inv, n_models, max_iter, rng) for _ in range(n_init)]
    costs = np.array([r[1] for r in runs])
    labels, cost, history, n_iter, converged = runs[int(np.argmin(costs))]
    if not converged:
        warnings.warn(
            f"clustering: the weighted k-means stopped at max_iter={max_iter} before its "
            "assignment settled; increase max_iter",
            ConvergenceWarning,
            stacklevel=2,
        )
    theta_all, _ = lstsq_with_rank(Phi, Y)
    theta = np.tile(theta_all, (n_models, 1))
    for i in range(n_models):
        idx = np.flatnonzero(labels == i)
        if idx.size < d:
            continue
        wi = None
        if weighted:
            lw = feats.log_weight[idx]
            wi = np.exp(lw - lw.max())
        x, rank = lstsq_with_rank(Phi[idx], Y[idx], wi)
        if rank < d and wi is not None:
            x, rank = lstsq_with_rank(Phi[idx], Y[idx])
        if rank == d:
            theta[i] = x
    return SwitchedFit(
        theta=theta,
        cost=cost,
        cost_history=np.array(history),
        n_iter=n_iter,
        converged=converged,
        method="clustering",
        start_costs=costs,
        seconds=time.perf_counter() - start,
    )
