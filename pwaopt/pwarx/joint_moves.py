"""Moves of the joint refinement's partition step (:mod:`pwaopt.pwarx.joint`): local relabelling and split-merge.

Local relabelling
    The partition step moves a sample to the submodel of least loss.  Over
    all N submodels that submodel may be one whose region is far away: on a
    smooth nonlinear system an affine submodel extrapolates well, by chance,
    along curves far from its region, and the labels then interleave in
    patches that no polyhedral partition draws; the refitted partition lands
    far from the current one and the cost jumps.  ``"local"`` moves restrict
    the choice of sample ``t`` to the regions that hold it or one of its
    :data:`NEIGHBOURS` nearest samples (Euclidean distance of the
    standardised classifier inputs):

        best(t) = argmin_{j in A(t)} rho(e_j(t)),   A(t) = {sigma(s) : s = t or s in kNN(t)},

    so a region grows only across its boundary, as in a region-growing
    step, and every candidate partition is a small deformation of the
    current one.

Split-merge escapes
    Local moves converge to a partition whose boundaries are locally best,
    but which may spend regions badly: two regions on a part of the space
    where one affine model would do, one region on a part that needs two (a
    local minimum of the kind k-means has; the escape is the split-and-merge
    move of the k-means literature).  :func:`split_merge_labels` removes the
    region ``m`` whose samples the other submodels fit with the least extra
    loss (its samples go to the submodel of least loss among the others) and
    splits the region ``s`` of largest total loss after that merge at the
    median of its samples' first principal direction (standardised inputs),
    giving one half the freed label ``m``.  The joint refinement refits the
    submodels and the partition on these labels, descends again, and keeps
    the result only if its cost is lower.

Global polish (``"local-global"``, the default)
    Local moves cannot give a region back to a submodel that lost every
    sample near it, and split-merge trials try only the pair
    :func:`escape_pairs` ranks first, so a mode can stay lost (measured on
    a 4-region development system, mode shares 0.29, 0.10, 0.25, 0.36: local
    moves put two submodels on one mode, and the 0.10 mode's submodel is
    0.27 off; after the polish 0.005; the regression test
    ``test_the_global_polish_recovers_a_mode_that_local_moves_lose``).  After
    the local descent and its split-merge trials, one more descent with
    ``"global"`` moves starts from the best iterate; it is kept only if it
    lowers the cost, so the result's cost is never above the local
    descent's.  It does not recover every lost mode: on a system whose
    smallest mode holds 6.4 % of the samples and has dynamics near a
    neighbour's, only ``"global"`` moves from the start do
    (docs/investigations.md, 2026-12-22 battery).  Protocol: a rule
    written before its runs (adopt iff, on 40 development systems of the
    issue's shapes and of ``pwa-random``'s generator not used by any study,
    with free runs on fresh records of the training input's distribution,
    the mean Fit of the fair cases rose by 0.5 points, no fewer of them
    reached 97 %, and nonlinear system 1's one-step Fit fell by at most 0.5
    points): +0.76 points over 12 fair cases, 6 at 97 % against 5,
    nonlinear system 1 unchanged (91.55 %).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["MOVES", "NEIGHBOURS", "escape_pairs", "local_best", "neighbour_index", "split_merge_labels",
           "standardised"]

#: Kinds of partition move (module docstring): the restricted choice, the best of all submodels, or the
#: restricted choice followed by one descent with the best of all (kept if it lowers the cost).
MOVES: tuple[str, ...] = ("local", "global", "local-global")
#: Nearest samples whose regions a sample may move to (choice: a few times the 2 n_c + 1 neighbours
#: that surround a point in n_c dimensions, so that every adjacent region is reachable from a sample
#: at its boundary).
NEIGHBOURS: int = 10


def standardised(C: np.ndarray) -> np.ndarray:
    """``(C - mean) / std`` column by column (a constant column is only centred)."""
    std = C.std(axis=0)
    return (C - C.mean(axis=0)) / np.where(std > 0, std, 1.0)


def neighbour_index(Z: np.ndarray, k: int = NEIGHBOURS) -> np.ndarray:
    """Rows ``[t, its k nearest samples]`` of ``Z`` (n, n_c): int array of shape (n, min(k, n - 1) + 1)."""
    k = min(k, Z.shape[0] - 1)
    _, idx = cKDTree(Z).query(Z, k=k + 1)
    return np.asarray(idx, dtype=np.int64).reshape(Z.shape[0], k + 1)


def local_best(R: np.ndarray, modes: np.ndarray, neighbours: np.ndarray | None) -> np.ndarray:
    """Submodel of least loss of every sample among the regions of its neighbours (all with ``None``).

    ``R`` (n, N) holds the losses ``rho(e_j(t))``, ``modes`` the current
    region of every sample, ``neighbours`` the rows of :func:`neighbour_index`.
    """
    if neighbours is None:
        return np.argmin(R, axis=1)
    allowed = np.zeros(R.shape, dtype=bool)
    allowed[np.arange(R.shape[0])[:, None], modes[neighbours]] = True
    return np.argmin(np.where(allowed, R, np.inf), axis=1)


def escape_pairs(R: np.ndarray, modes: np.ndarray) -> list[tuple[int, int]]:
    """Split-merge trials ``(merge, split)``, the cheapest merge first (module docstring).

    The extra loss of merging region ``m`` is ``sum_{sigma(t) = m} (min_{j != m}
    R[t, j] - R[t, m])``; for each ``m`` the region to split is the one of
    largest total loss once ``m``'s samples have moved.  A region without
    samples costs nothing to merge; only a region whose samples the other
    submodels fit better than its own (a negative extra loss) comes before it.
    """
    n_models = R.shape[1]
    if n_models < 2:
        return []
    pairs: list[tuple[float, int, int]] = []
    for m in range(n_models):
        labels = _merged(R, modes, m)
        own = R[np.arange(R.shape[0]), labels]
        extra = float(own[modes == m].sum() - R[modes == m, m].sum())
        totals = np.bincount(labels, weights=own, minlength=n_models)
        totals[m] = -np.inf
        pairs.append((extra, m, int(np.argmax(totals))))
    return [(m, s) for _, m, s in sorted(pairs)]


def _merged(R: np.ndarray, modes: np.ndarray, m: int) -> np.ndarray:
    """``modes`` with the samples of region ``m`` moved to their least-loss other submodel."""
    others = R.copy()
    others[:, m] = np.inf
    return np.where(modes == m, np.argmin(others, axis=1), modes)


def split_merge_labels(R: np.ndarray, modes: np.ndarray, Z: np.ndarray, merge: int, split: int) -> np.ndarray | None:
    """Labels after merging region ``merge`` away and splitting ``split`` in two (module docstring).

    The half of ``split``'s samples above the median of their first
    principal component (of ``Z``, standardised inputs) takes the label
    ``merge``.  ``None`` when the region to split has fewer than two samples.
    """
    labels = _merged(R, modes, merge)
    idx = np.flatnonzero(labels == split)
    if idx.size < 2:
        return None
    Zs = Z[idx] - Z[idx].mean(axis=0)
    direction = np.linalg.svd(Zs, full_matrices=False)[2][0]
    direction = direction * np.sign(direction[np.argmax(np.abs(direction))])  # SVD's sign is arbitrary: fix it
    proj = Zs @ direction
    upper = proj > np.median(proj)
    if not np.any(upper) or np.all(upper):
        return None
    labels[idx[upper]] = merge
    return labels
