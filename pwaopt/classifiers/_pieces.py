"""The pieces, pairwise hyperplanes and decision-DAG leaves behind the ``"pairwise"`` and ``"polyhedral"`` kinds.

:class:`PieceFitter` holds the convex pieces of every mode, fits one robust LP
hyperplane per pair of pieces of different modes (:func:`~._lp.binary_rlp`,
then placed in the middle of the gap between the two pieces' samples by
:func:`~._margin.place_boundary`), assigns points by the decision DAG (:func:`dag_assign`), and splits pieces by
weighted 2-means; :func:`dag_leaves` enumerates the non-empty cells of the DAG by HiGHS
feasibility LPs and :func:`irredundant` removes their redundant rows.  The
scheme is described in :mod:`pwaopt.classifiers.polyhedral`.  The hyperplane of a
pair (:func:`separating_hyperplane`) is remembered for the last few distinct LPs,
so a fit that repeats another's pairs on the same samples solves them once.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from typing import Any

import casadi as ca
import numpy as np

from pwaopt.classifiers._lp import (
    INTERIOR_TOL,
    binary_rlp,
    chebyshev,
    max_linear,
    sample_costs,
)
from pwaopt.classifiers._margin import place_boundary

__all__ = ["PieceFitter", "cmax", "cmin", "cond_rows", "dag_assign", "dag_leaves", "irredundant", "piece_pairs",
           "separating_hyperplane", "weighted_kmeans"]

#: Normals shorter than this (relative) count as zero: the LP put every sample
#: on one side, and the pair's "hyperplane" is the constant sign of its offset.
_ZERO_NORMAL: float = 1e-10
#: Slack of the redundancy test of the leaves' rows.
_IMPLIED_TOL: float = 1e-9


def cmin(terms: list[Any]) -> Any:
    return terms[0] if len(terms) == 1 else ca.mmin(ca.vertcat(*terms))


def cmax(terms: list[Any]) -> Any:
    return terms[0] if len(terms) == 1 else ca.mmax(ca.vertcat(*terms))


def dag_assign(modes: np.ndarray, normals: np.ndarray, offsets: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """Piece (index into ``modes``) that the decision DAG gives every row of ``Z``.

    The DAG of :mod:`pwaopt.classifiers.polyhedral` over the pieces sorted by
    mode: the remaining pieces are a run ``[lo, hi]``; while ``modes[lo] !=
    modes[hi]``, ``lo`` wins (``hi`` is dropped) where ``h_{lo,hi}(z) >= 0``,
    else ``lo`` is dropped.  Vectorised over the rows, at most ``P - 1`` steps;
    no LP, so it is what ``predict`` uses (the leaves of :func:`dag_leaves`
    are the cells of these paths, needed only for scores and regions).

    Parameters
    ----------
    modes : ndarray of int, shape (P,)
        Mode of each piece, non-decreasing.
    normals, offsets : ndarrays of shape (n_pairs, d) and (n_pairs,)
        Hyperplanes ``h_pq(z) = normals[k] @ z + offsets[k]`` of the pairs
        :func:`piece_pairs` ``(modes)``, in that order.
    Z : ndarray of shape (n, d)
        Standardised points.
    """
    P, n = modes.size, Z.shape[0]
    lo = np.zeros(n, dtype=np.int64)
    if P < 2:
        return lo
    pairs = piece_pairs(modes)
    index = np.full((P, P), -1, dtype=np.int64)
    index[pairs[:, 0], pairs[:, 1]] = np.arange(pairs.shape[0])
    Hall = Z @ normals.T + offsets
    hi = np.full(n, P - 1, dtype=np.int64)
    rows = np.arange(n)
    for _ in range(P - 1):
        active = modes[lo] != modes[hi]
        if not np.any(active):
            break
        a_wins = Hall[rows, np.maximum(index[lo, hi], 0)] >= 0
        hi = np.where(active & a_wins, hi - 1, hi)
        lo = np.where(active & ~a_wins, lo + 1, lo)
    return lo


def dag_leaves(
    modes: np.ndarray, normals: np.ndarray, offsets: np.ndarray
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Non-empty cells of the decision DAG over the pieces (sorted by mode).

    Depth-first over the DAG: the list of remaining pieces is always a
    contiguous run ``[a, b]`` of the sorted pieces; while ``modes[a] !=
    modes[b]`` the pair ``(a, b)`` splits the cell into ``h_ab >= 0`` (``b``
    dropped) and ``h_ab <= 0`` (``a`` dropped), each kept if it has an
    interior (Chebyshev LP, in standardised coordinates).  Returns the piece
    that ends each leaf and its irredundant rows ``(pair index, sign)``.
    A cell whose LP HiGHS cannot solve is kept (at worst an empty leaf, which
    holds no point and has no positive score; dropping a non-empty one would
    leave a hole in the partition).
    """
    P = modes.size
    if P == 0:
        return np.zeros(0, dtype=np.int64), []
    d = normals.shape[1]
    pairs = piece_pairs(modes)
    index = {(int(p), int(q)): k for k, (p, q) in enumerate(pairs)}
    ends: list[int] = []
    conds: list[np.ndarray] = []
    stack: list[tuple[int, int, list[tuple[int, int]]]] = [(0, P - 1, [])]
    while stack:
        a, b, cond = stack.pop()
        if modes[a] == modes[b]:
            ends.append(a)
            conds.append(irredundant(cond, normals, offsets, d))
            continue
        k = index[(a, b)]
        for sign, na, nb in ((-1, a + 1, b), (1, a, b - 1)):  # pushed so that "a wins" is explored first
            new = cond + [(k, sign)]
            H, h = cond_rows(new, normals, offsets, d)
            if chebyshev(H, h, on_failure=np.inf)[0] > INTERIOR_TOL:
                stack.append((na, nb, new))
    order = np.argsort(np.asarray(ends), kind="stable")
    return np.asarray(ends, dtype=np.int64)[order], [conds[i] for i in order]


def cond_rows(
    cond: list[tuple[int, int]], normals: np.ndarray, offsets: np.ndarray, d: int
) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``H z <= h`` of the conditions ``sign * h_k(z) >= 0``."""
    if not cond:
        return np.zeros((0, d)), np.zeros(0)
    k = np.array([c[0] for c in cond])
    sg = np.array([c[1] for c in cond], dtype=np.float64)
    return -sg[:, None] * normals[k], sg * offsets[k]


def irredundant(
    cond: list[tuple[int, int]], normals: np.ndarray, offsets: np.ndarray, d: int
) -> np.ndarray:
    """The conditions of a cell without those the others imply (at least one kept).

    A condition whose support-function LP HiGHS cannot solve is kept: a
    redundant row kept leaves the cell as it is.
    """
    alive = list(range(len(cond)))
    for i in range(len(cond)):
        others = [cond[j] for j in alive if j != i]
        if not others:
            break
        H, h = cond_rows(others, normals, offsets, d)
        k, sg = cond[i]
        g, o = -sg * normals[k], sg * offsets[k]
        # row i (g z <= o) is redundant if max g z over the others (and g z <= o + 1) is <= o
        if not np.any(g):
            redundant = o >= 0  # a constant row: always true (an empty cell never gets here)
        else:
            top = max_linear(g, np.vstack([H, g]), np.concatenate([h, [o + 1.0]]), on_failure=np.inf)
            redundant = top <= o + _IMPLIED_TOL
        if redundant:
            alive.remove(i)
    if not alive:
        alive = [0]
    return np.array([cond[j] for j in alive], dtype=np.int64).reshape(-1, 2)


def weighted_kmeans(
    Z: np.ndarray, w: np.ndarray, k: int, seed: Any, n_init: int = 4, max_iter: int = 100
) -> np.ndarray:
    """Labels of a weighted k-means (k-means++ starts, Lloyd iterations, best of ``n_init``).

    A small numpy implementation: scikit-learn's ``KMeans`` starts OpenMP
    threads whose start-up dominates on the few hundred to few thousand
    points of a piece (measured: 0.3 s per run on 1000 points on a shared
    2-core machine, against milliseconds here).  Deterministic for an int seed.
    """
    rng = np.random.default_rng(seed)
    best_lab, best_sse = np.zeros(Z.shape[0], dtype=np.int64), np.inf
    p_w = w / w.sum()
    for _ in range(n_init):
        centres = [Z[rng.choice(Z.shape[0], p=p_w)]]
        for _ in range(1, k):
            d2 = np.min([np.sum((Z - c) ** 2, axis=1) for c in centres], axis=0) * w
            if d2.sum() <= 0:
                break
            centres.append(Z[rng.choice(Z.shape[0], p=d2 / d2.sum())])
        C = np.array(centres)
        lab = np.zeros(Z.shape[0], dtype=np.int64)
        for it in range(max_iter):
            D = ((Z[:, None, :] - C[None, :, :]) ** 2).sum(axis=2)
            new = np.argmin(D, axis=1)
            if it > 0 and np.array_equal(new, lab):
                break
            lab = new
            for c in range(C.shape[0]):
                m = lab == c
                if np.any(m):
                    C[c] = np.average(Z[m], axis=0, weights=w[m])
        sse = float((w * ((Z - C[lab]) ** 2).sum(axis=1)).sum())
        if sse < best_sse:
            best_lab, best_sse = lab, sse
    return best_lab


def piece_pairs(modes: np.ndarray) -> np.ndarray:
    """Pairs (p, q), p < q, of pieces of different modes, in row-major order."""
    P = modes.size
    out = [(p, q) for p in range(P) for q in range(p + 1, P) if modes[p] != modes[q]]
    return np.array(out, dtype=np.int64).reshape(-1, 2)


#: Hyperplanes of the last pairwise LPs, by a hash of their data (:func:`separating_hyperplane`).
_RECENT: OrderedDict[bytes, tuple[np.ndarray, float]] = OrderedDict()
#: How many :data:`_RECENT` keeps (least recently used dropped).
_RECENT_SIZE: int = 256
#: Guards :data:`_RECENT` when fits run in threads (the HiGHS objects of :mod:`._highs` are per thread already).
_RECENT_LOCK = threading.Lock()


def _lp_key(Zs: np.ndarray, sign: np.ndarray, cost: np.ndarray, alpha: float) -> bytes:
    h = hashlib.blake2b(digest_size=20)
    h.update(np.asarray(Zs.shape, dtype=np.int64).tobytes())
    for arr in (Zs, sign, cost, np.float64(alpha)):
        h.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
    return h.digest()


def separating_hyperplane(Zs: np.ndarray, sign: np.ndarray, cost: np.ndarray, alpha: float) -> tuple[np.ndarray, float]:
    """Unit normal and offset separating ``sign = +1`` from ``-1``: robust LP, then boundary placement.

    :func:`~._lp.binary_rlp` with ``alpha``, placed by
    :func:`~._margin.place_boundary`, scaled to a unit normal (a normal of
    relative length below ``_ZERO_NORMAL``: zero, with the offset's sign).
    The same data give the same hyperplane, so the results of the last
    :data:`_RECENT_SIZE` distinct LPs are kept by a hash of their data and
    returned again: the ``"pairwise-select"`` rule
    (:mod:`pwaopt.classifiers.selected`) fits ``"pairwise"`` and then its
    probe, whose first pairs are the same LPs on the same samples
    (nonlinear system 1, N = 8, one PWARX fit: 56 of 728 pairwise LPs).
    """
    key = _lp_key(Zs, sign, cost, alpha)
    with _RECENT_LOCK:
        hit = _RECENT.get(key)
        if hit is not None:
            _RECENT.move_to_end(key)
            return hit[0].copy(), hit[1]
    a, beta = place_boundary(Zs, sign, cost, *binary_rlp(Zs, sign, cost, alpha))
    norm = float(np.linalg.norm(a))
    if norm <= _ZERO_NORMAL * (1.0 + abs(beta)):
        out = (np.zeros_like(a), 1.0 if beta >= 0 else -1.0)
    else:
        out = (a / norm, beta / norm)
    with _RECENT_LOCK:
        _RECENT[key] = (out[0].copy(), out[1])
        if len(_RECENT) > _RECENT_SIZE:
            _RECENT.popitem(last=False)
    return out


class PieceFitter:
    """The pieces of the fit and the pairwise LPs between them (cached per pair)."""

    def __init__(
        self, Z: np.ndarray, cls: np.ndarray, w: np.ndarray, alpha: float, class_weight: Any, seed: Any
    ) -> None:
        self.Z, self.cls, self.w = Z, cls, w
        self.alpha, self.class_weight, self.seed = alpha, class_weight, seed
        self.mode: list[int] = []
        self.idx: list[np.ndarray] = []
        self.alive: list[int] = []
        self.lp: dict[tuple[int, int], tuple[np.ndarray, float]] = {}

    def add_piece(self, mode: int, idx: np.ndarray) -> int:
        self.mode.append(int(mode))
        self.idx.append(np.asarray(idx, dtype=np.int64))
        p = len(self.mode) - 1
        self.alive.append(p)
        return p

    def kmeans(self, idx: np.ndarray, k: int) -> list[np.ndarray]:
        """``idx`` split into at most ``k`` non-empty clusters (weighted k-means in z)."""
        k = min(k, idx.size)
        if k <= 1:
            return [idx]
        lab = weighted_kmeans(self.Z[idx], self.w[idx], k, self.seed)
        return [idx[lab == c] for c in range(k) if np.any(lab == c)]

    def _pair(self, p: int, q: int) -> tuple[np.ndarray, float]:
        key = (p, q)
        if key not in self.lp:
            ip, iq = self.idx[p], self.idx[q]
            Zs = np.vstack([self.Z[ip], self.Z[iq]])
            sign = np.concatenate([np.ones(ip.size), -np.ones(iq.size)])
            group = np.concatenate([np.zeros(ip.size, dtype=np.int64), np.ones(iq.size, dtype=np.int64)])
            cost = sample_costs(group, 2, np.concatenate([self.w[ip], self.w[iq]]), self.class_weight)
            self.lp[key] = separating_hyperplane(Zs, sign, cost, self.alpha)
        return self.lp[key]

    def fit_pairs(self) -> None:
        for i, p in enumerate(self.alive):
            for q in self.alive[i + 1 :]:
                if self.mode[p] != self.mode[q]:
                    self._pair(min(p, q), max(p, q))

    def assign(self) -> np.ndarray:
        """Piece that the decision DAG over the alive pieces gives every sample."""
        order = sorted(self.alive, key=lambda p: (self.mode[p], p))
        modes, normals, offsets = self.export()
        return np.asarray(order, dtype=np.int64)[dag_assign(modes, normals, offsets, self.Z)]

    def error(self) -> float:
        """Weighted training error of the decision DAG."""
        mode = np.asarray(self.mode, dtype=np.int64)
        return float(self.w[mode[self.assign()] != self.cls].sum())

    def piece_errors(self) -> dict[int, float]:
        """Weighted error each piece is involved in: its samples lost, others' samples taken."""
        mode = np.asarray(self.mode, dtype=np.int64)
        got = self.assign()
        wrong = mode[got] != self.cls
        taken = np.bincount(got[wrong], weights=self.w[wrong], minlength=len(self.mode))
        return {
            p: float(self.w[self.idx[p]][wrong[self.idx[p]]].sum() + taken[p]) for p in self.alive
        }

    def split(self, p: int, parts: list[np.ndarray]) -> list[int]:
        self.alive.remove(p)
        children = [self.add_piece(self.mode[p], idx) for idx in parts]
        self.fit_pairs()
        return children

    def undo_split(self, p: int, children: list[int]) -> None:
        for c in children:
            self.alive.remove(c)
        self.alive.append(p)
        self.alive.sort()

    def redo_split(self, p: int, children: list[int]) -> None:
        """Apply a split tried before (its pairwise LPs are cached)."""
        self.alive.remove(p)
        self.alive.extend(children)
        self.alive.sort()

    def export(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Alive pieces sorted by mode; normals and offsets in canonical pair order."""
        order = sorted(self.alive, key=lambda p: (self.mode[p], p))
        modes = np.array([self.mode[p] for p in order], dtype=np.int64)
        pairs = piece_pairs(modes)
        d = self.Z.shape[1]
        normals = np.zeros((pairs.shape[0], d))
        offsets = np.zeros(pairs.shape[0])
        for k, (a, b) in enumerate(pairs):
            p, q = order[a], order[b]
            n, o = self._pair(min(p, q), max(p, q))
            s = 1.0 if p < q else -1.0
            normals[k], offsets[k] = s * n, s * o
        return modes, normals, offsets
