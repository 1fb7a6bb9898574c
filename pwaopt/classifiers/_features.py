"""The scores ``S_i`` of the polyhedral partitions, vectorised over pairs, pieces and leaves.

:class:`~pwaopt.classifiers.polyhedral.PairwiseClassifier` scores mode ``i`` by
``S_i = max(max_{p in i} sigma_p, max_{l in i} tau_l)`` with ``sigma_p =
min_q h_pq`` and ``tau_l`` the least signed distance to the rows of leaf ``l``
(the module docstring of :mod:`~pwaopt.classifiers.polyhedral`).  Written as
loops over pairs and leaves, one free-run step of an N = 8 model (about 30
pairs, 100 leaves) cost 0.27 ms, most of a hard model's simulation.  Here the
minima and maxima are gathers from index tables built once per fitted
partition: ``G = [h, -h, +inf]`` holds every signed distance and a padding
column, ``sigma`` and ``tau`` are minima of gathered columns of ``G``, and
``S`` is a maximum of gathered columns of ``[sigma, tau, -inf]``.  Minima and
maxima of the same numbers in another order are the same floats, so the
scores are identical to the loops' (tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FeatureTables", "feature_tables", "partition_scores"]


@dataclass(frozen=True)
class FeatureTables:
    """Index tables of a fitted partition (module docstring).

    Attributes
    ----------
    piece_rows : ndarray of int, shape (n_pieces, m)
        Columns of ``G`` whose minimum is ``sigma_p`` (padded with the ``+inf`` column).
    leaf_rows : ndarray of int, shape (n_leaves, m')
        Columns of ``G`` whose minimum is ``tau_l`` (padded likewise).
    mode_items : ndarray of int, shape (n_modes, m'')
        Columns of ``[sigma, tau, -inf]`` whose maximum is ``S_i`` (padded with the ``-inf`` column).
    """

    piece_rows: np.ndarray
    leaf_rows: np.ndarray
    mode_items: np.ndarray


def _padded(rows: list[list[int]], pad: int) -> np.ndarray:
    width = max((len(r) for r in rows), default=0) or 1
    out = np.full((len(rows), width), pad, dtype=np.int64)
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
    return out


def feature_tables(
    piece_modes: np.ndarray, pairs: np.ndarray, leaf_modes: np.ndarray, leaf_conditions: list[np.ndarray]
) -> FeatureTables:
    """The tables of a partition: pieces' modes, pairs ``(p, q)``, leaves' modes and rows ``(pair, sign)``."""
    n_pairs, n_pieces = pairs.shape[0], piece_modes.size
    inf_col = 2 * n_pairs
    piece: list[list[int]] = [[] for _ in range(n_pieces)]
    for k, (p, q) in enumerate(pairs):
        piece[int(p)].append(k)  # h_pq, positive on p's side
        piece[int(q)].append(n_pairs + k)  # h_qp = -h_pq
    leaves = [[int(k) if sgn > 0 else n_pairs + int(k) for k, sgn in cond] for cond in leaf_conditions]
    modes = np.unique(piece_modes)
    items: list[list[int]] = [[] for _ in modes]
    for p, m in enumerate(piece_modes):
        items[int(np.searchsorted(modes, m))].append(p)
    for j, m in enumerate(leaf_modes):
        items[int(np.searchsorted(modes, m))].append(n_pieces + j)
    return FeatureTables(piece_rows=_padded(piece, inf_col), leaf_rows=_padded(leaves, inf_col),
                         mode_items=_padded(items, n_pieces + len(leaves)))


def partition_scores(H: np.ndarray, tables: FeatureTables) -> np.ndarray:
    """Scores ``S`` (n, n_modes) from the signed distances ``H`` (n, n_pairs) to every pair's hyperplane."""
    n = H.shape[0]
    G = np.concatenate([H, -H, np.full((n, 1), np.inf)], axis=1)
    sigma = G[:, tables.piece_rows].min(axis=2)
    tau = G[:, tables.leaf_rows].min(axis=2) if tables.leaf_rows.shape[0] else np.zeros((n, 0))
    items = np.concatenate([sigma, tau, np.full((n, 1), -np.inf)], axis=1)
    return items[:, tables.mode_items].max(axis=2)
