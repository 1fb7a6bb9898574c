"""Boundary placement: a pairwise hyperplane moved into the middle of the gap its samples leave.

The soft-margin robust LP (:func:`~._lp.binary_rlp`) trades each sample's
margin violation against the L1 norm of the normal.  Where the two sets
leave only a narrow gap, separating them needs a long normal, and the LP
prefers to violate (even misclassify) the few samples at the edge of the gap,
so the denser side pushes the hyperplane into the sparser one (measured on
the ``dead-zone`` system of the ``pwa-regions`` study: the boundary
``|u| = 0.4`` fitted at ``u = -0.397``, beyond the nearest correctly
labelled training sample of the inner mode at ``u = -0.39795``).
:func:`place_boundary` corrects the LP's hyperplane in three steps, none of
which misclassifies a training sample that the LP classifies correctly:

1. **offset** (normal fixed): the offsets that keep every sample the LP
   classifies correctly on its side form an interval around the LP's offset;
   inside it, the sub-interval that classifies the largest weight of the
   remaining samples correctly is taken (ties: the one nearest the LP's
   offset), and its midpoint;
2. **normal and offset** (:func:`~._lp.hard_margin`): on the samples the
   step-1 hyperplane classifies correctly (strictly separable by
   construction), the widest L-infinity margin hyperplane, i.e. the middle
   of the gap between the two sets; the L1 objective keeps the preference
   for sparse normals.  It is solved on the samples nearest the hyperplane
   first and re-solved with every violated constraint added until all hold
   (an active-set scheme: the optimum has at most ``d + 1`` supporting
   samples), so its LPs stay small.  Steps 1-2 are repeated with the new
   normal (at most :data:`_MAX_GROW` rounds) while step 1 gains samples:
   the set only grows, and on separable data whose LP normal no offset
   separates, the later rounds separate all.  If at most ``8 (d + 1)``
   samples are then left misclassified (or one side has no correctly
   classified sample), the hard-margin LP on all samples is tried (its
   active set starting from those left and the nearest of the others; kept
   if it separates all);
3. **sparse normal**: a coordinate whose weight in that normal is at most
   :data:`SPARSE_RATIO` of the largest (standardised coordinates) is
   dropped, smallest first, if the widest-margin hyperplane without it still
   separates the same samples.  Thresholds on one signal are common in PWA
   systems, and a max-margin normal tilts towards the few samples at the
   edges of a narrow gap (measured on ``dead-zone``: weights of 0.003 of the
   largest on y(t-1), which moved the boundary across a test sample; a
   weight of 0.17 on a tilted boundary of a test partition, kept).

Protocol history: step 3 was added after the first ``pwa-regions`` runs
with steps 1-2 (``dead-zone`` test errors caused by such tilts), first
without the :data:`SPARSE_RATIO` bound, which the exact-recovery test
on separable data with an empty band of 0.03 around every boundary showed
dropping a real weight (0.17 of the largest; the region accuracy on the
band fell from 99.3 % to 98.6 %); the bound 0.05 was then set from those
two weights, before the study was run with it.  The repeated rounds of
steps 1-2 and the final all-sample LP were added after the full study run,
when the property test (every sample of pairwise-separable data, with
weights down to 1e-3 near the boundaries, classified correctly) found data
whose LP normal needed a turn that step 1 cannot make.

If the LP violates no sample's margin, its hyperplane is returned as it is:
it then solves the hard-margin LP of step 2 too (a soft-LP solution without
error terms is feasible for it, and no feasible one has a shorter normal),
so the steps could only break ties.  If a step cannot be applied (an LP that
HiGHS fails or that finds the samples inseparable), the hyperplane of the
step before is returned.
"""

from __future__ import annotations

import numpy as np

from pwaopt.classifiers._lp import hard_margin
from pwaopt.exceptions import SolverError

__all__ = ["centred_offset", "place_boundary"]

#: Step 3 tries to drop a coordinate whose weight is at most this share of the largest (standardised).
SPARSE_RATIO: float = 0.05
#: Samples per side in the first active set of the hard-margin LP, per dimension + 1.
_FIRST_ACTIVE: int = 8
#: Rounds of the active-set scheme before giving up (keeping the step-1 hyperplane).
_MAX_ROUNDS: int = 8
#: Largest number of rounds of steps 1-2.
_MAX_GROW: int = 3
#: Relative slack of the check that a hard-margin constraint holds.
_FEAS_TOL: float = 1e-6


def centred_offset(p: np.ndarray, sign: np.ndarray, cost: np.ndarray, beta: float) -> float | None:
    """Step 1 of the module docstring: the new offset for projections ``p = Z @ a``.

    Sample ``t`` is correct iff ``sign_t (p_t + beta) > 0``.  Returns None if
    one side has no correctly classified sample.
    """
    q = -p  # sample t is correct iff beta > q_t (sign +1) or beta < q_t (sign -1)
    pos, neg = sign > 0, sign < 0
    ok = sign * (p + beta) > 0
    if not (np.any(ok & pos) and np.any(ok & neg)):
        return None
    lo, hi = float(q[ok & pos].max()), float(q[ok & neg].min())
    inside = ~ok & (q > lo) & (q < hi)  # errors that some offset in (lo, hi) corrects
    if not np.any(inside):
        return 0.5 * (lo + hi)
    order = np.argsort(q[inside], kind="stable")
    qs, ss, cs = q[inside][order], sign[inside][order], cost[inside][order]
    edges = np.concatenate([[lo], qs, [hi]])
    # error of the sub-interval (edges[k], edges[k+1]): positives at or right of it, negatives at or left of it
    right_pos = np.concatenate([np.cumsum((cs * (ss > 0))[::-1])[::-1], [0.0]])
    left_neg = np.concatenate([[0.0], np.cumsum(cs * (ss < 0))])
    err = right_pos + left_neg
    width = np.diff(edges)
    mids = 0.5 * (edges[:-1] + edges[1:])
    valid = width > 0
    best = err[valid].min()
    cand = np.flatnonzero(valid & (err <= best + 1e-12 * max(1.0, abs(best))))
    k = cand[np.argmin(np.abs(mids[cand] - beta))]
    return float(mids[k])


def _widest(
    Z: np.ndarray, sign: np.ndarray, margin: np.ndarray, rounds: int = _MAX_ROUNDS, extra: np.ndarray | None = None
) -> tuple[np.ndarray, float] | None:
    """:func:`~._lp.hard_margin` on all of ``Z`` by the active-set scheme, or None if it fails.

    ``margin`` orders the first active set (the samples nearest a
    separating hyperplane first).  None when the samples are not strictly
    separable, HiGHS fails, or the rounds run out.
    """
    first = _FIRST_ACTIVE * (Z.shape[1] + 1)
    pos, neg = np.flatnonzero(sign > 0), np.flatnonzero(sign < 0)
    active = np.concatenate([pos[np.argsort(margin[pos])[:first]], neg[np.argsort(margin[neg])[:first]]])
    if extra is not None:
        active = np.union1d(active, extra)
    for _ in range(rounds):
        try:
            w, b = hard_margin(Z[active], sign[active])
        except SolverError:
            return None
        m = sign * (Z @ w + b)
        bad = m < 1.0 - _FEAS_TOL * (1.0 + np.abs(Z) @ np.abs(w) + abs(b))
        if not np.any(bad):
            return (w, b) if np.all(m > 0) else None
        active = np.union1d(active, np.flatnonzero(bad))
    return None


def place_boundary(
    Z: np.ndarray, sign: np.ndarray, cost: np.ndarray, a: np.ndarray, beta: float
) -> tuple[np.ndarray, float]:
    """The LP's hyperplane ``a^T z + beta`` placed in the middle of the gap (module docstring).

    Parameters
    ----------
    Z : ndarray of shape (m, d)
        Standardised samples of the two sets.
    sign : ndarray of shape (m,), entries +1 or -1
    cost : ndarray of shape (m,), non-negative
        Weights of the samples (step 1's weighted error).
    a, beta : ndarray of shape (d,), float
        The soft LP's hyperplane (``a = 0`` when the LP puts every sample on
        one side: then only the all-sample LP of step 2 is tried).

    Returns
    -------
    a, beta
        The placed hyperplane (not normalised).  Every sample that ``(a,
        beta)`` classifies correctly (positive ``sign_t (a^T z_t + beta)``) is
        classified correctly by it.
    """
    if np.min(sign * (Z @ a + beta)) >= 1.0 - _FEAS_TOL:
        return a, beta  # no margin violated: the LP's hyperplane is already the widest-margin one
    kept = sign * (Z @ a + beta) > 0  # the samples (a, beta) classifies correctly
    placed = False  # whether (a, beta) is a widest-margin hyperplane of the samples ``kept``
    for _ in range(_MAX_GROW):
        b1 = centred_offset(Z @ a, sign, cost, beta)
        if b1 is None:
            break
        margin = sign * (Z @ a + b1)
        S = margin > 0
        if placed and np.count_nonzero(S) <= np.count_nonzero(kept):
            break  # no sample gained: the widest-margin hyperplane of the last round is final
        best = _widest(Z[S], sign[S], margin[S])
        if best is None:
            beta, kept = b1, S
            break
        (a, beta), kept, placed = best, S, True
    left = np.flatnonzero(~kept)
    if 0 < left.size <= _FIRST_ACTIVE * (Z.shape[1] + 1):  # the few left may be separable with a turn
        every = _widest(Z, sign, sign * (Z @ a + beta), extra=left)
        if every is not None:
            (a, beta), kept, placed = every, np.ones_like(kept), True
    if not placed:
        return a, beta
    Zs, ss = Z[kept], sign[kept]
    ms = ss * (Zs @ a + beta)
    w, b = a, beta
    # step 3: drop the small coordinates the separation of S does not need, smallest first
    keep = np.ones(Z.shape[1], dtype=bool)
    small = np.abs(w) <= SPARSE_RATIO * np.abs(w).max()
    for i in np.argsort(np.abs(w)):
        if not small[i]:
            break
        keep[i] = False
        trial = _widest(Zs[:, keep], ss, ms)
        if trial is None:
            keep[i] = True
            continue
        w = np.zeros_like(w)
        w[keep], b = trial
    return w, b
