"""Cost-sensitive region fitting: misclassification costs and label cleaning.

The labels of the region step are the submodels with the smallest error
(thesis section 3.4).  Where two submodels predict almost the same output a
sample's label says little, and misclassifying it costs little: what matters
for the hard PWARX model is the prediction error caused by a wrong region.
:func:`misclassification_costs` turns the per-model errors into that cost,
:func:`misclassification_weights` into the robust (saturated) sample weights
to pass as ``sample_weight`` to any classifier's ``fit``, and
:func:`clean_labels` relabels ambiguous samples by their neighbours, and
:func:`cost_sensitive_labels` does both for a region fit
(``PWARX(refinement="cost-sensitive")``).

Examples
--------
>>> E = Y[:, None] - Phi @ theta.T               # (T, N) errors of every submodel
>>> weight = misclassification_weights(E)          # saturated costs, in [0, 1]
>>> labels = clean_labels(X, misclassification_costs(E, per_mode=True))
>>> clf = classifiers.get("pairwise").fit(X, labels, N, sample_weight=weight)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.neighbors import NearestNeighbors

from pwaopt._validation import as_array, check_int, check_real
from pwaopt.exceptions import DataError
from pwaopt.limits import MAX_ABS_VALUE

__all__ = ["clean_labels", "cost_sensitive_labels", "misclassification_costs", "misclassification_weights"]

#: Default ambiguity threshold of :func:`clean_labels`, relative to the median cost.
DEFAULT_AMBIGUITY: float = 0.05
#: Default quantile of :func:`misclassification_weights` at which the weight saturates.
DEFAULT_SATURATION: float = 0.25
#: Default number of neighbours of :func:`clean_labels`.
DEFAULT_NEIGHBORS: int = 10


def misclassification_costs(
    E: Any, *, squared: bool = False, per_mode: bool = False
) -> np.ndarray:
    """Cost of assigning each sample to the wrong region.

    With ``e_j(t)`` the error of submodel ``j`` at sample ``t`` and
    ``e_(1)^2 <= e_(2)^2`` its two smallest squared errors, the cost of a
    sample is ``c_t = e_(2)(t)^2 - e_(1)(t)^2``: the least increase of the
    squared one-step prediction error if the partition sends ``t`` to any
    other submodel than its best.  Samples where two submodels agree (the
    intersection of their hyperplanes, e.g. the boundary of a continuous PWA
    map) cost nothing and do not steer the partition.

    Parameters
    ----------
    E : array_like of shape (T, N)
        Errors ``y(t) - phi(t)^T theta_j`` of every submodel ``j`` (any sign),
        or their squares with ``squared=True``.  ``N >= 2``.
    squared : bool, default False
        Whether ``E`` already holds squared (non-negative) errors.
    per_mode : bool, default False
        Return the full matrix ``C[t, j] = e_j(t)^2 - min_k e_k(t)^2`` (the
        cost of sending ``t`` to submodel ``j``; zero at the best one)
        instead of the gap to the second best.

    Returns
    -------
    ndarray of shape (T,) (or (T, N) with ``per_mode``)
        Non-negative costs, in the squared units of the output.

    Raises
    ------
    DataError
        If ``E`` is not 2-D with at least one row and two columns, holds
        NaN/inf or a magnitude beyond :data:`pwaopt.limits.MAX_ABS_VALUE`, or
        is negative with ``squared=True``.

    References
    ----------
    The cost-sensitive view follows the weighting of samples by their
    classification confidence in G. Ferrari-Trecate, M. Muselli, D. Liberati
    and M. Morari, "A clustering technique for the identification of
    piecewise affine systems", *Automatica* 39 (2003) 205-217 (thesis ref.
    [20]), and the region step of A. Bemporad, "A piecewise linear regression
    and classification algorithm with application to learning and model
    predictive control of hybrid systems", *IEEE TAC* 68 (2023) (PARC),
    which fits the partition to the prediction error rather than to labels.
    """
    E = as_array(E, "E", ndim=2, min_rows=1, max_abs=MAX_ABS_VALUE)
    if E.shape[1] < 2:
        raise DataError(
            f"E must hold the errors of at least 2 submodels (T, N >= 2), got shape {E.shape}"
        )
    if squared:
        if np.any(E < 0):
            raise DataError("E holds negative entries but squared=True (squared errors are >= 0)")
        S = E
    else:
        S = E * E
    best = S.min(axis=1)
    if per_mode:
        return S - best[:, None]
    second = np.partition(S, 1, axis=1)[:, 1]
    return second - best


def misclassification_weights(
    E: Any, *, squared: bool = False, quantile: float = DEFAULT_SATURATION
) -> np.ndarray:
    """Sample weights for the region fit: misclassification costs, saturated.

    ``w_t = min(c_t / c_q, 1)`` with ``c_t`` from :func:`misclassification_costs`
    and ``c_q`` its ``quantile``-quantile: samples where two submodels nearly
    agree (the cheapest ``quantile`` of them) weigh in proportion to their
    cost, every other sample weighs 1.  This is what to pass as
    ``sample_weight``: the raw costs are heavy-tailed (a few samples far from
    where the submodels cross cost orders of magnitude more than the rest),
    and every classifier here minimises a surrogate of the misclassification
    cost (hinge slacks, log-loss) in which such samples dominate, so with raw
    costs the fit sacrifices many moderately costly samples to a few extreme
    ones.  Saturating keeps the part that matters, "points where submodels
    agree do not steer the partition", and bounds every sample's influence.

    Measured (LHM submodels, 3000 samples; one-step / free-run Fit on a
    sinusoidal test input, weights none / raw costs / saturated at 0.25):
    on a 3-region PWARX system with x = [y(t), y(t-1), u(t)],
    ``"pairwise"`` 78/61, 80/74, 86/84 %; ``"mlp"`` 70/51, 73/55, 93/91 %;
    ``"rlp"`` 71/53, 64/50, 80/69 %.  On NL1 (3.24), N = 8, where the label
    regions are curved, raw costs broke the convex kinds (``"rlp"`` one-step
    63 % -> 14 %) and saturated ones did not (63 %; ``"pairwise"`` 42 % -> 63 %).
    ``"logistic"`` did best unweighted on both.

    Parameters
    ----------
    E : array_like of shape (T, N)
        Errors of every submodel (or their squares with ``squared=True``).
    squared : bool, default False
        Whether ``E`` holds squared errors.
    quantile : float in (0, 1], default 0.25
        Fraction of the samples (the cheapest) whose weight is below 1.

    Returns
    -------
    ndarray of shape (T,)
        Weights in [0, 1] (all ones if the quantile cost is 0 and every cost
        is positive; zeros where a cost is 0).

    Raises
    ------
    DataError
        As :func:`misclassification_costs`.
    ValueError
        If ``quantile`` is not in (0, 1].
    """
    q = check_real(quantile, "quantile", minimum=0.0, strict=True)
    if q > 1.0:
        raise ValueError(f"quantile must lie in (0, 1], got {quantile!r}")
    c = misclassification_costs(E, squared=squared)
    ref = float(np.quantile(c, q))
    if ref <= 0.0:
        return (c > 0).astype(np.float64)
    return np.minimum(c / ref, 1.0)


def clean_labels(
    X: Any,
    mode_costs: Any,
    *,
    n_neighbors: int = DEFAULT_NEIGHBORS,
    threshold: float | None = None,
    ambiguity: float = DEFAULT_AMBIGUITY,
) -> np.ndarray:
    """Labels of the samples, ambiguous ones decided by the vote of their neighbours.

    The label of sample ``t`` is its best submodel, ``argmin_j C[t, j]``.  A
    sample is *ambiguous* when another submodel explains it almost as well:
    its second-smallest cost is at most the threshold.  Ferrari-Trecate et
    al. (2003) attribute such points, consistent with several submodels,
    through their neighbourhood in the regressor space; here an ambiguous
    sample takes, among the submodels *consistent* with it (``C[t, j] <=
    threshold``), the one with the largest vote of its ``n_neighbors``
    nearest samples (standardised Euclidean distance, itself excluded), each
    neighbour voting for its own best submodel with its confidence (its
    misclassification cost), so confident neighbours outvote ambiguous ones.
    A sample is never given a submodel that explains it badly, and votes use
    the uncleaned labels (one pass, independent of the sample order).

    Parameters
    ----------
    X : array_like of shape (T, n)
        Regressors (the classifier's input).
    mode_costs : array_like of shape (T, N)
        ``C[t, j]``, the cost of sending sample ``t`` to submodel ``j``:
        ``misclassification_costs(E, per_mode=True)`` (zero at the best).
        Only differences along a row matter, so the squared errors ``E**2``
        themselves give the same labels.
    n_neighbors : int, default 10
        Neighbours consulted per ambiguous sample.
    threshold : float, optional
        Absolute cost up to which a submodel is consistent with a sample; by
        default ``ambiguity`` times the median misclassification cost.
    ambiguity : float, default 0.05
        Relative threshold used when ``threshold`` is None.

    Returns
    -------
    ndarray of int64, shape (T,)
        The cleaned labels (a new array; the inputs are not modified).

    Raises
    ------
    DataError
        On NaN/inf, wrong shapes or lengths, negative costs.
    ValueError, TypeError
        On a bad ``n_neighbors``, ``threshold`` or ``ambiguity``.

    References
    ----------
    G. Ferrari-Trecate, M. Muselli, D. Liberati and M. Morari, "A clustering
    technique for the identification of piecewise affine systems",
    *Automatica* 39 (2003) 205-217 (thesis ref. [20]).
    """
    X = as_array(X, "X", ndim=2, min_rows=1)
    C = as_array(mode_costs, "mode_costs", ndim=2)
    if C.shape[0] != X.shape[0]:
        raise DataError(
            f"X and mode_costs must have the same number of rows, got {X.shape[0]} and {C.shape[0]}"
        )
    if C.shape[1] < 2:
        raise DataError(f"mode_costs must have a column per submodel (T, N >= 2), got shape {C.shape}")
    if np.any(C < 0):
        raise DataError(f"mode_costs must be non-negative, got minimum {C.min():g}")
    k = check_int(n_neighbors, "n_neighbors", minimum=1)
    labels = np.argmin(C, axis=1).astype(np.int64)
    S = np.sort(C, axis=1)
    confidence = S[:, 1] - S[:, 0]
    if threshold is None:
        amb = check_real(ambiguity, "ambiguity", minimum=0.0)
        thr = amb * float(np.median(confidence))
    else:
        thr = check_real(threshold, "threshold", minimum=0.0)
    out = labels.copy()
    ambiguous = np.flatnonzero(confidence <= thr)
    T = X.shape[0]
    if ambiguous.size == 0 or T < 2:
        return out
    std = X.std(axis=0)
    Z = (X - X.mean(axis=0)) / np.where(std > 0, std, 1.0)
    k = min(k, T - 1)
    _, idx = NearestNeighbors(n_neighbors=k + 1).fit(Z).kneighbors(Z[ambiguous])
    consistent = C[ambiguous] - S[ambiguous, :1] <= thr  # (n_amb, N)
    for row, t in enumerate(ambiguous):
        nb = idx[row][idx[row] != t][:k]
        votes = np.bincount(labels[nb], weights=confidence[nb], minlength=C.shape[1])
        votes = np.where(consistent[row], votes, -1.0)
        if votes.max() > 0:
            out[t] = int(np.argmax(votes))
    return out


def cost_sensitive_labels(X: Any, E: Any) -> tuple[np.ndarray, np.ndarray | None]:
    """Labels and sample weights of the cost-sensitive region fit (issue 12, after Ferrari-Trecate et al.).

    With ``E`` the errors of every submodel: the labels are :func:`clean_labels`
    of the classifier inputs ``X`` (a sample that several submodels explain
    almost equally well takes the vote of its neighbours), the weights
    :func:`misclassification_weights` of ``E`` (what a wrong region costs in
    prediction error, saturated).  With one submodel, or when no sample's cost
    is positive (identical submodels), the labels are the best submodels,
    ``argmin_j |e_j(t)|``, and the weights None (equal).  This is the region
    fit of ``PWARX(refinement="cost-sensitive")``.

    Parameters
    ----------
    X : array_like of shape (T, n)
        Classifier inputs.
    E : array_like of shape (T, N)
        Errors ``y(t) - phi(t)^T theta_j`` of every submodel.

    Returns
    -------
    labels : ndarray of int64, shape (T,)
    weights : ndarray of shape (T,) or None

    Raises
    ------
    DataError
        As :func:`misclassification_costs` and :func:`clean_labels`.

    Notes
    -----
    The cleaning was kept by a rule written before its evaluation (on the
    training distribution of ``pwa-regions``' own systems, seeds 0-2, the
    ``"mlp"`` and ``"pairwise"`` kinds; docs/investigations.md, "2026-12-22
    cost-sensitive two steps"): mean free-run Fit 82.89 % with it, 82.13 %
    with the weights alone, 80.65 % unweighted.
    """
    E = as_array(E, "E", ndim=2, min_rows=1, max_abs=MAX_ABS_VALUE)
    X = as_array(X, "X", ndim=2, min_rows=1)
    if X.shape[0] != E.shape[0]:
        raise DataError(f"X and E must have the same number of rows (samples), got {X.shape[0]} and {E.shape[0]}")
    best = np.argmin(np.abs(E), axis=1)
    if E.shape[1] < 2:
        return best, None
    weight = misclassification_weights(E)
    if not np.any(weight > 0):
        return best, None
    return clean_labels(X, misclassification_costs(E, per_mode=True)), weight
