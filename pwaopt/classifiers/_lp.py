"""Linear programs of the polyhedral classifiers, solved by HiGHS (:func:`._highs.solve`, i.e. ``linprog``'s HiGHS).

* :func:`multicategory_rlp`: the multicategory robust linear program of
  Bennett and Mangasarian (1994), with per-sample costs and an L1 penalty.
* :func:`binary_rlp`: the two-set robust linear program of Bennett and
  Mangasarian (1992), the building block of pairwise separation.
* :func:`hard_margin`: the widest-margin separation of two separable sets,
  the last step of the boundary placement of :mod:`._margin`.
* :func:`interior_radius`, :func:`max_linear`, :func:`reduce_rows`: small
  LPs on polyhedra ``{z : H z <= h}`` used to build and simplify regions.

All constraint matrices are assembled as ``scipy.sparse`` matrices: the
fitting LPs have one row per (sample, competing class) and a few nonzeros per
row, so thousands of samples are solved in well under a second.

References
----------
K. P. Bennett and O. L. Mangasarian, "Robust linear programming
discrimination of two linearly inseparable sets", *Optimization Methods and
Software* 1 (1992) 23-34.

K. P. Bennett and O. L. Mangasarian, "Multicategory discrimination via linear
programming", *Optimization Methods and Software* 3 (1994) 27-39.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
import scipy.sparse as sp

from pwaopt._validation import as_array
from pwaopt.classifiers._highs import LPResult, solve
from pwaopt.exceptions import DataError, SolverError

__all__ = [
    "binary_rlp",
    "box_rows",
    "chebyshev",
    "finish_piece",
    "hard_margin",
    "interior_radius",
    "max_linear",
    "multicategory_rlp",
    "reduce_rows",
    "sample_costs",
]

logger = logging.getLogger(__name__)

#: Radius (in the coordinates of the LP) below which a polyhedron counts as
#: having no interior (a boundary or an empty set).
INTERIOR_TOL: float = 1e-7


#: Status of HiGHS's numerical failures (``linprog``'s code) ("model status Unknown" and the like).
_NUMERICAL: int = 4


def _solve(c: np.ndarray, A: Any, b: np.ndarray, bounds: np.ndarray, presolve: bool = True, **eq: Any) -> LPResult:
    """HiGHS (:func:`._highs.solve`): simplex first, its interior-point method if simplex fails numerically.

    HiGHS's simplex can end with model status "Unknown" on small, feasible,
    bounded LPs over free variables whose polyhedron is long and thin in
    some direction (found on nonlinear system 2, N = 8: a support-function LP
    of 6 unit rows in 4 dimensions, one coordinate with coefficients of
    0.01-0.04, failed with and without presolve and dual simplex; the
    interior-point method with crossover solved it).  Both are tried, in
    that order; the caller decides what a remaining failure means.
    """
    res = solve(c, A, b, bounds, presolve=presolve, **eq)
    if res.status == _NUMERICAL:
        logger.debug("HiGHS simplex: %s; retried with the interior-point method", res.message)
        res = solve(c, A, b, bounds, presolve=presolve, ipm=True, **eq)
    return res


def _checked(res: LPResult, what: str) -> np.ndarray:
    if res.status != 0 or res.x is None:
        raise SolverError(f"HiGHS failed on the {what} LP (status {res.status}): {res.message}")
    return np.asarray(res.x, dtype=np.float64)


def _rlp_dual(
    G: Any, B: Any, cost: np.ndarray, alpha: float, what: str
) -> tuple[np.ndarray, np.ndarray]:
    """Solve a robust LP through its dual; return the primal ``(w, b)``.

    The primal is ``min cost^T e + alpha ||w||_1`` subject to
    ``G^T w + B^T b >= 1 - e``, ``e >= 0`` (one column of ``G`` and ``B`` per
    margin constraint).  Its dual,

        max 1^T lam   s.t.   ||G lam||_inf <= alpha,   B lam = 0,   0 <= lam <= cost,

    has one variable per margin constraint but only ``2 dim(w) + dim(b)``
    rows, and dual simplex solves it an order of magnitude faster than the
    primal when many samples violate their margins (measured: 0.7 s against
    10 s for 4000 samples, 8 classes, d = 4, 10 % wrong labels).  ``G`` and
    ``B`` are sparse (the multicategory LP) or dense (the two-set LP, a few
    dense rows: solved without presolve, which on those only costs time,
    measured 15-19 ms against 30-37 ms per LP of 1000 samples, d = 2, with
    the same solution).  The primal
    solution is read from the constraint marginals (HiGHS returns an optimal
    primal-dual pair): ``w = mu_lower - mu_upper``, ``b = -nu``.
    """
    n_w = G.shape[0]
    dense = isinstance(G, np.ndarray)
    A_ub = np.vstack([G, -G]) if dense else sp.vstack([G, -G], format="csr")
    b_ub = np.full(2 * n_w, float(alpha))
    bounds = np.column_stack([np.zeros(cost.shape[0]), cost])
    res = _solve(-np.ones(cost.shape[0]), A_ub, b_ub, bounds, presolve=not dense, A_eq=B, b_eq=np.zeros(B.shape[0]))
    _checked(res, what)
    mu = np.asarray(res.ineq_marginals, dtype=np.float64)
    w = mu[n_w:] - mu[:n_w]
    b = -np.asarray(res.eq_marginals, dtype=np.float64)
    return w, b


def multicategory_rlp(
    Z: np.ndarray, y: np.ndarray, n_classes: int, cost: np.ndarray, alpha: float
) -> tuple[np.ndarray, np.ndarray]:
    """Multicategory robust LP: affine scores ``s_k(z) = z @ W[:, k] + b[k]``.

    Solves (Bennett and Mangasarian 1994, with sample costs ``c_t`` and an L1
    penalty on the weights)::

        min   sum_t c_t sum_{j != y_t} e_tj  +  alpha * sum_k ||w_k||_1
        s.t.  (w_{y_t} - w_j)^T z_t + b_{y_t} - b_j >= 1 - e_tj,   e_tj >= 0,

    through its dual (see :func:`_rlp_dual`).  On data that argmax-affine
    scores separate, every solution has zero error terms; the penalty then
    picks the one of widest L-infinity margin.

    Parameters
    ----------
    Z : ndarray of shape (T, d)
        Standardised samples.
    y : ndarray of int, shape (T,)
        Class of each sample, in ``0 .. n_classes - 1``.
    n_classes : int
        Number of classes K >= 2.
    cost : ndarray of shape (T,)
        Non-negative cost of each sample's error terms.
    alpha : float
        L1 penalty (>= 0).

    Returns
    -------
    W : ndarray of shape (d, K)
    b : ndarray of shape (K,)

    Raises
    ------
    SolverError
        If HiGHS does not report an optimal solution.
    """
    T, d = Z.shape
    K = n_classes
    # one margin constraint per (sample t, class j != y_t)
    t_idx = np.repeat(np.arange(T), K - 1)
    rank = np.tile(np.arange(K - 1), T)
    i_idx = y[t_idx]
    j_idx = rank + (rank >= i_idx)  # the K-1 classes other than y_t, increasing
    n = T * (K - 1)
    r = np.arange(n)
    zt = Z[t_idx]
    G = sp.csr_matrix(
        (
            np.concatenate([zt.ravel(), -zt.ravel()]),
            (
                np.concatenate(
                    [(i_idx[:, None] * d + np.arange(d)).ravel(), (j_idx[:, None] * d + np.arange(d)).ravel()]
                ),
                np.concatenate([np.repeat(r, d), np.repeat(r, d)]),
            ),
        ),
        shape=(K * d, n),
    )
    B = sp.csr_matrix(
        (np.concatenate([np.ones(n), -np.ones(n)]), (np.concatenate([i_idx, j_idx]), np.concatenate([r, r]))),
        shape=(K, n),
    )
    w, b = _rlp_dual(G, B, np.repeat(cost, K - 1), alpha, "multicategory RLP")
    return w.reshape(K, d).T, b


def binary_rlp(
    Z: np.ndarray, sign: np.ndarray, cost: np.ndarray, alpha: float
) -> tuple[np.ndarray, float]:
    """Robust LP separating two sets: ``a^T z + beta`` positive on ``sign = +1``.

    Solves (Bennett and Mangasarian 1992, with sample costs and an L1
    penalty), through its dual::

        min   sum_t c_t e_t + alpha * ||a||_1
        s.t.  sign_t (a^T z_t + beta) >= 1 - e_t,   e_t >= 0.

    Parameters
    ----------
    Z : ndarray of shape (m, d)
    sign : ndarray of shape (m,), entries +1 or -1
    cost : ndarray of shape (m,), non-negative
    alpha : float, >= 0

    Returns
    -------
    a : ndarray of shape (d,)
    beta : float

    Raises
    ------
    SolverError
        If HiGHS does not report an optimal solution.
    """
    G = np.ascontiguousarray((sign[:, None] * Z).T)
    B = sign.astype(np.float64)[None, :]
    a, beta = _rlp_dual(G, B, cost, alpha, "pairwise RLP")
    return a, float(beta[0])


def hard_margin(Z: np.ndarray, sign: np.ndarray) -> tuple[np.ndarray, float]:
    """Widest L-infinity margin separation of two strictly separable sets: ``a^T z + beta``.

    Solves the hard-margin LP (the limit ``alpha -> 0`` of :func:`binary_rlp`
    on separable data, Bennett and Mangasarian 1992)::

        min  ||a||_1   s.t.   sign_t (a^T z_t + beta) >= 1   for every t,

    through its dual (:func:`_rlp_dual` with unbounded costs).  The margin
    ``1 / ||a||_1`` is the L-infinity distance from the hyperplane to the
    nearest sample, so the hyperplane lies in the middle of the gap between
    the two sets, and the L1 objective prefers sparse (axis-aligned) normals.

    Parameters
    ----------
    Z : ndarray of shape (m, d)
    sign : ndarray of shape (m,), entries +1 or -1, both present

    Raises
    ------
    SolverError
        If HiGHS does not report an optimal solution (the sets are not
        strictly separable: the dual is unbounded).
    """
    G = np.ascontiguousarray((sign[:, None] * Z).T)
    B = sign.astype(np.float64)[None, :]
    a, beta = _rlp_dual(G, B, np.full(sign.shape[0], np.inf), 1.0, "hard-margin")
    return a, float(beta[0])


# ------------------------------------------------------------ polyhedra
def chebyshev(
    H: np.ndarray, h: np.ndarray, cap: float = 1.0, *, on_failure: float | None = None
) -> tuple[float, np.ndarray | None]:
    """Largest ball in ``{z : H z <= h}``: radius (capped at ``cap``) and centre.

    Returns ``(0.0, None)`` for an empty polyhedron; rows with a zero normal
    count as ``0 <= h_k``.  Without rows the centre is the origin.  If
    HiGHS fails (both methods of :func:`_solve`), returns ``(on_failure,
    None)``, or raises :class:`SolverError` when ``on_failure`` is None.
    """
    d = H.shape[1]
    norms = np.linalg.norm(H, axis=1)
    zero = norms == 0
    if np.any(h[zero] < 0):
        return 0.0, None
    H, h, norms = H[~zero], h[~zero], norms[~zero]
    if H.shape[0] == 0:
        return cap, np.zeros(d)
    c = np.zeros(d + 1)
    c[-1] = -1.0
    bounds = np.array([[-np.inf, np.inf]] * d + [[-np.inf, cap]])
    res = _solve(c, np.column_stack([H, norms]), h, bounds)
    if res.status == 2:  # infeasible
        return 0.0, None
    if res.status != 0 and on_failure is not None:
        logger.info("HiGHS failed on a Chebyshev-ball LP (%s); radius taken as %g", res.message, on_failure)
        return float(on_failure), None
    x = _checked(res, "Chebyshev-ball")
    return max(float(x[-1]), 0.0), x[:d]


def interior_radius(H: np.ndarray, h: np.ndarray, cap: float = 1.0, *, on_failure: float | None = None) -> float:
    """Radius of the largest ball in ``{z : H z <= h}``, capped at ``cap`` (0 if empty; see :func:`chebyshev`)."""
    return chebyshev(H, h, cap, on_failure=on_failure)[0]


def max_linear(g: np.ndarray, H: np.ndarray, h: np.ndarray, *, on_failure: float | None = None) -> float:
    """``max g^T z`` over ``{z : H z <= h}``: ``inf`` if unbounded, ``-inf`` if empty.

    If HiGHS fails (both methods of :func:`_solve`), returns ``on_failure``,
    or raises :class:`SolverError` when it is None.
    """
    d = g.shape[0]
    bounds = np.array([[-np.inf, np.inf]] * d)
    if H.shape[0] == 0:
        return 0.0 if not np.any(g) else np.inf
    res = _solve(-g, H, h, bounds)
    if res.status == 2:
        return -np.inf
    if res.status == 3:
        return np.inf
    if res.status != 0 and on_failure is not None:
        logger.info("HiGHS failed on a support-function LP (%s); value taken as %g", res.message, on_failure)
        return float(on_failure)
    x = _checked(res, "support-function")
    return float(g @ x)


def reduce_rows(H: np.ndarray, h: np.ndarray, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Drop the redundant rows of ``H z <= h`` (one LP per row), keeping the polyhedron.

    Duplicate rows (equal after scaling to unit normal) are merged first; a
    row is redundant when the others imply it, i.e. ``max H_k z`` over the
    other rows (and ``H_k z <= h_k + 1``) does not exceed ``h_k + tol``.
    A row whose LP HiGHS cannot solve is kept: a redundant row kept leaves
    the polyhedron as it is, a needed row dropped would enlarge it.
    """
    if H.shape[0] <= 1:
        return H, h
    norms = np.linalg.norm(H, axis=1)
    keep = norms > 0
    H, h, norms = H[keep], h[keep], norms[keep]
    Hn, hn = H / norms[:, None], h / norms
    # merge duplicates: keep the tightest of rows with the same unit normal
    _, inv = np.unique(np.round(Hn, 12), axis=0, return_inverse=True)
    inv = inv.ravel()
    best: dict[int, int] = {}
    for k, g in enumerate(inv):
        if g not in best or hn[k] < hn[best[g]]:
            best[g] = k
    idx = sorted(best.values())
    H, h, Hn, hn = H[idx], h[idx], Hn[idx], hn[idx]
    alive = np.ones(len(idx), dtype=bool)
    for k in range(len(idx)):
        others = alive.copy()
        others[k] = False
        A = np.vstack([Hn[others], Hn[k]])
        b = np.concatenate([hn[others], [hn[k] + 1.0]])
        if max_linear(Hn[k], A, b, on_failure=np.inf) <= hn[k] + tol:
            alive[k] = False
    return H[alive], h[alive]


def sample_costs(groups: np.ndarray, n_groups: int, weight: np.ndarray | None, class_weight: Any) -> np.ndarray:
    """LP costs of the samples: ``weight`` (1 if None), balanced per group if asked, mean 1."""
    w = np.ones(groups.shape[0]) if weight is None else np.asarray(weight, dtype=np.float64)
    if class_weight == "balanced":
        totals = np.bincount(groups, weights=w, minlength=n_groups)
        used = np.count_nonzero(totals > 0)
        w = w * (w.sum() / used) / np.where(totals > 0, totals, 1.0)[groups]
    return w / w.mean()


def finish_piece(
    H: np.ndarray, h: np.ndarray, mean: np.ndarray, scale: np.ndarray, reduce: bool
) -> tuple[np.ndarray, np.ndarray] | None:
    """A piece ``H x <= h`` in original coordinates, optionally reduced.

    The LPs run in standardised coordinates ``z = (x - mean) / scale`` (rows
    ``H diag(scale) z <= h - H mean``), where they are well scaled.  Returns
    ``None`` if ``reduce`` and the piece has no interior (a piece whose
    Chebyshev LP HiGHS cannot solve is kept: an empty piece in the list of
    a mode holds no point, a non-empty one dropped would leave a hole).
    """
    if not reduce:
        return H.copy(), h.copy()
    fixed, value = _flat_coordinates(H, h)
    if np.any(fixed):  # a flat box (lo_i = hi_i): the piece lives in the other coordinates
        return _finish_flat_piece(H, h, mean, scale, fixed, value)
    Hz = H * scale
    hz = h - H @ mean
    if interior_radius(Hz, hz, on_failure=np.inf) <= INTERIOR_TOL:
        return None
    Hz, hz = reduce_rows(Hz, hz)
    return Hz / scale, hz + (Hz / scale) @ mean


def _flat_coordinates(H: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates that rows ``x_i <= c`` and ``-x_i <= -c`` fix to ``c`` (a box with ``lo_i = hi_i``)."""
    d = H.shape[1]
    fixed, value = np.zeros(d, dtype=bool), np.zeros(d)
    axis = np.count_nonzero(H, axis=1) == 1
    for i in range(d):
        up = axis & (H[:, i] > 0)
        dn = axis & (H[:, i] < 0)
        if np.any(up) and np.any(dn):
            top = np.min(h[up] / H[up, i])
            bottom = np.max(h[dn] / H[dn, i])
            if top == bottom:
                fixed[i], value[i] = True, top
    return fixed, value


def _finish_flat_piece(
    H: np.ndarray, h: np.ndarray, mean: np.ndarray, scale: np.ndarray, fixed: np.ndarray, value: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`finish_piece` with the ``fixed`` coordinates substituted: interior and reduction in the others,
    then the rows ``x_i = value_i`` put back (as two inequalities each)."""
    free = ~fixed
    Hf, hf = H[:, free], h - H[:, fixed] @ value[fixed]
    lone = ~np.any(Hf, axis=1)  # rows on the fixed coordinates only: now constants 0 <= hf
    if np.any(hf[lone] < -INTERIOR_TOL * (1.0 + np.abs(h[lone]))):
        return None
    Hf, hf = Hf[~lone], hf[~lone]
    d, n_free = H.shape[1], int(np.count_nonzero(free))
    rows, rhs = np.zeros((0, d)), np.zeros(0)
    if n_free:
        Hz = Hf * scale[free]
        hz = hf - Hf @ mean[free]
        if interior_radius(Hz, hz, on_failure=np.inf) <= INTERIOR_TOL:
            return None
        Hz, hz = reduce_rows(Hz, hz)
        Ho = Hz / scale[free]
        rows = np.zeros((Ho.shape[0], d))
        rows[:, free] = Ho
        rhs = hz + Ho @ mean[free]
    eye = np.eye(d)[fixed]
    return np.vstack([rows, eye, -eye]), np.concatenate([rhs, value[fixed], -value[fixed]])


def box_rows(bounds: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``H x <= h`` of the box ``bounds = (lo, hi)`` in ``n`` dimensions (none for ``None``)."""
    if bounds is None:
        return np.zeros((0, n)), np.zeros(0)
    if not isinstance(bounds, (tuple, list)) or len(bounds) != 2:
        raise TypeError(f"bounds must be a pair (lo, hi), got {type(bounds).__name__}")
    ends = []
    for k in (0, 1):
        end = as_array(bounds[k], f"bounds[{k}]", ndim=(0, 1), allow_nonfinite=True)
        if end.size not in (1, n):
            raise DataError(f"bounds[{k}] must be a number or have {n} entries (one per feature), got shape "
                            f"{end.shape}")
        ends.append(np.broadcast_to(end.reshape(-1), (n,)))
    lo, hi = ends
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
        raise DataError(f"bounds must satisfy lo <= hi without NaN, got lo={lo}, hi={hi}")
    eye = np.eye(n)
    up, dn = np.isfinite(hi), np.isfinite(lo)
    return np.vstack([eye[up], -eye[dn]]), np.concatenate([hi[up], -lo[dn]])
