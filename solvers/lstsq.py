"""Weighted linear least squares, eqs. (2.2)-(2.5) of the thesis.

The problem is ``min_x sum_i omega_i (b_i - a_i^T x)^2`` with row weights
``omega_i >= 0``.  The thesis writes the weight as ``w(i)^2`` (2.2), so
``omega = w**2``.  Scaling all weights by one positive number leaves the
solution unchanged, which the switched least-squares code uses to keep its
log-domain weights in range.

Two methods are offered:

``"normal"`` (default)
    Cholesky factorisation of the column-equilibrated normal equations:
    one pass over the data (``2 n d^2`` flops), the fastest for tall thin
    problems.  Its accuracy degrades as ``cond(A_w)^2``, so it falls back to
    ``"qr"`` when the estimated condition number of the equilibrated
    Gram matrix exceeds ``1e10``.
``"qr"``
    Column-pivoted QR of the weighted matrix ``diag(sqrt(omega)) A``:
    backward stable, and the rank is read from the diagonal of ``R``.

Rank deficiency (fewer effective rows than unknowns, collinear columns, or
weights that vanish on all but a few rows) raises
:class:`~pwaopt.solvers.RankDeficientError`; no minimum-norm "solution" is
ever returned silently.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from pwaopt.solvers._errors import RankDeficientError

__all__ = ["LstsqResult", "check_lstsq_data", "solve_gram", "solve_grams", "weighted_gram", "weighted_lstsq"]

#: Condition number of the equilibrated Gram matrix above which "normal" falls back to QR.
GRAM_COND_LIMIT = 1e10
#: Relative size of R's diagonal below which a column counts as dependent.
RANK_RTOL = 1e-10
#: The LAPACK Cholesky factorisation, solve and condition estimate of :func:`solve_gram` (float64).
_POTRF, _POTRS, _POCON = scipy.linalg.lapack.dpotrf, scipy.linalg.lapack.dpotrs, scipy.linalg.lapack.dpocon


@dataclass(frozen=True)
class LstsqResult:
    """Solution of a weighted least-squares problem.

    Attributes
    ----------
    x : ndarray of shape (d,)
        The minimiser.
    cond : float
        Estimated 2-norm condition number of the (equilibrated) weighted matrix.
    method : str
        The method that produced ``x`` ("normal" or "qr").
    """

    x: np.ndarray
    cond: float
    method: str


def weighted_gram(A: np.ndarray, b: np.ndarray, omega: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Return ``A^T diag(omega) A`` and ``A^T diag(omega) b`` in one pass over the rows."""
    Aw = A if omega is None else A * omega[:, None]
    return Aw.T @ A, Aw.T @ b


def _check_lapack(info: int, routine: str) -> None:
    if info < 0:
        raise ValueError(f"LAPACK reported an illegal value in argument {-info} of {routine}")


def solve_grams(G: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Solve a stack of normal equations ``G[b] x = g[b]`` by Cholesky after equilibration.

    The arithmetic of each system is the one :func:`solve_gram` documents
    (which is this function for one system); the equilibration runs on the
    whole stack at once and LAPACK once per system.

    Parameters
    ----------
    G : ndarray of shape (B, d, d)
    g : ndarray of shape (B, d)

    Returns
    -------
    x : ndarray of shape (B, d)
        The solutions; NaN rows where a system is singular or too ill
        conditioned for the normal equations (see :func:`solve_gram`).
    cond : ndarray of shape (B,)
        Estimated 2-norm condition number of each equilibrated weighted
        matrix (NaN where ``x`` is).

    Raises
    ------
    ValueError
        If LAPACK reports an illegal argument (a bug, never a property of the data).
    """
    diag = np.diagonal(G, axis1=1, axis2=2)
    rows = np.flatnonzero(np.all(diag > 0.0, axis=1))  # the others are singular: not scaled, not solved
    s = 1.0 / np.sqrt(diag[rows])
    Gs = np.asarray(G[rows] * s[:, :, None] * s[:, None, :], dtype=np.float64)
    gs = np.asarray(g[rows] * s, dtype=np.float64)
    x = np.full(g.shape, np.nan)
    cond = np.full(g.shape[0], np.nan)
    for i, k in enumerate(rows):
        # LAPACK directly: what cho_factor / cho_solve(check_finite=False) call, bit for bit,
        # without their wrappers' checks, which cost half of a small solve (LHM solves 8000 per fit).
        c, info = _POTRF(Gs[i], lower=False, clean=False)
        _check_lapack(info, "POTRF")
        if info > 0:  # a leading minor is not positive definite
            continue
        # Condition estimate of the equilibrated Gram matrix from its Cholesky factor: the ratio of R's
        # diagonal (a lower bound, which a Kahan-like R keeps near 1e4 at cond 1e16) and LAPACK's 1-norm
        # estimate (POCON); the larger decides.
        r = np.abs(np.diag(c))
        cond_gram = (r.max() / r.min()) ** 2 if r.min() > 0 else np.inf
        if np.isfinite(cond_gram) and cond_gram <= GRAM_COND_LIMIT:
            rcond, info = _POCON(c, float(np.max(np.sum(np.abs(Gs[i]), axis=0))))
            _check_lapack(info, "POCON")
            cond_gram = max(cond_gram, 1.0 / rcond if rcond > 0 else np.inf)
        if not np.isfinite(cond_gram) or cond_gram > GRAM_COND_LIMIT:
            continue
        z, info = _POTRS(c, gs[i], lower=False)
        _check_lapack(info, "POTRS")
        xk = s[i] * z
        if np.all(np.isfinite(xk)):
            x[k], cond[k] = xk, np.sqrt(cond_gram)
    return x, cond


def solve_gram(G: np.ndarray, g: np.ndarray) -> LstsqResult | None:
    """Solve the normal equations ``G x = g`` by Cholesky after equilibration.

    Returns None (instead of a doubtful answer) when ``G`` is singular or its
    equilibrated condition number exceeds :data:`GRAM_COND_LIMIT`; the caller
    then falls back to QR on the weighted data.  Computed in float64 (what
    every caller passes), by the LAPACK routines ``cho_factor`` and
    ``cho_solve`` call, with the same result to the bit.

    Raises
    ------
    ValueError
        If LAPACK reports an illegal argument (a bug, never a property of the data).
    """
    x, cond = solve_grams(G[None], g[None])
    if np.isnan(cond[0]):
        return None
    return LstsqResult(x=x[0], cond=float(cond[0]), method="normal")


def _solve_qr(A: np.ndarray, b: np.ndarray, omega: np.ndarray | None) -> LstsqResult:
    if omega is None:
        Aw, bw = A, b
    else:
        sw = np.sqrt(omega)
        Aw, bw = A * sw[:, None], b * sw
    d = A.shape[1]
    Q, R, perm = scipy.linalg.qr(Aw, mode="economic", pivoting=True, check_finite=False)
    rdiag = np.abs(np.diag(R))
    tol = RANK_RTOL * (rdiag[0] if rdiag.size else 0.0)
    rank = int(np.count_nonzero(rdiag > tol)) if rdiag.size and rdiag[0] > 0 else 0
    if rank < d:
        raise RankDeficientError(
            f"weighted least-squares problem is rank deficient: rank {rank} < {d} unknowns "
            f"({np.count_nonzero(omega) if omega is not None else A.shape[0]} rows with "
            "non-zero weight); add data, excite the system more, or drop regressors"
        )
    z = scipy.linalg.solve_triangular(R, Q.T @ bw, check_finite=False)
    x = np.empty(d)
    x[perm] = z
    return LstsqResult(x=x, cond=float(rdiag[0] / rdiag[-1]), method="qr")


def check_lstsq_data(
    A: np.ndarray, b: np.ndarray, omega: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``A`` (n, d), ``b`` (n,) and ``omega`` (n,) or None as float arrays, finite, weights non-negative.

    Raises
    ------
    ValueError
        On a shape mismatch, non-finite data or weights, or a negative weight.
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    if A.ndim != 2 or b.ndim != 1 or A.shape[0] != b.shape[0]:
        raise ValueError(f"A must be (n, d) and b (n,); got A {A.shape} and b {b.shape}")
    if omega is not None:
        omega = np.asarray(omega, dtype=float)
        if omega.shape != b.shape:
            raise ValueError(f"omega must have shape {b.shape}, got {omega.shape}")
        if not np.all(np.isfinite(omega) & (omega >= 0.0)):
            raise ValueError("omega must be non-negative and finite")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
        raise ValueError("A and b must be finite")
    return A, b, omega


def weighted_lstsq(
    A: np.ndarray,
    b: np.ndarray,
    omega: np.ndarray | None = None,
    *,
    method: str = "normal",
) -> LstsqResult:
    """Solve ``min_x sum_i omega_i (b_i - a_i^T x)^2`` (eq. 2.3).

    Parameters
    ----------
    A : ndarray of shape (n, d)
        Regression matrix (rows ``phi(x(i))^T``).
    b : ndarray of shape (n,)
        Targets ``y(i+1)``.
    omega : ndarray of shape (n,), optional
        Non-negative row weights (the thesis's ``w(i)^2``).  Only their ratios
        matter.  ``None`` means ordinary least squares.
    method : {"normal", "qr"}, default "normal"
        See the module docstring.

    Returns
    -------
    LstsqResult

    Raises
    ------
    ValueError
        On shape mismatch, non-finite data or negative weights.
    RankDeficientError
        When the weighted problem has no unique solution.
    """
    if method not in ("normal", "qr"):
        raise ValueError(f"method must be 'normal' or 'qr', got {method!r}")
    A, b, omega = check_lstsq_data(A, b, omega)
    if A.shape[0] < A.shape[1]:
        raise RankDeficientError(
            f"{A.shape[0]} rows cannot determine {A.shape[1]} unknowns"
        )
    if method == "normal":
        res = solve_gram(*weighted_gram(A, b, omega))
        if res is not None:
            return res
    return _solve_qr(A, b, omega)
