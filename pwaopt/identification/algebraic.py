"""The algebraic (GPCA) method for switched ARX models, the baseline [77] of section 2.4.5.

Vidal, Soatto, Ma and Sastry (CDC 2003, the thesis's reference [77]) eliminate
the unknown switching sequence algebraically.  For a switched linear regression
``y(t+1) = phi(t)^T theta_m`` with N modes, write

    z(t) = [y(t+1), -phi(t)]   (dimension K = d + 1),   b_m = [1, theta_m],

so that ``b_m^T z(t) = e_m(t)`` is the identification error (2.10) of mode m and
vanishes for the active mode.  Hence every sample satisfies the *hybrid
decoupling constraint* (HDC)

    p(z) = prod_{m=0}^{N-1} b_m^T z = c^T nu_N(z) = 0,

where ``nu_N`` is the Veronese embedding of degree N: the vector of all
``M = binom(N + K - 1, N)`` monomials of degree N in the entries of z.  The HDC is
linear in the *hybrid parameters* c, which are estimated from the embedded data
matrix ``L = [nu_N(z(0)), ..., nu_N(z(T-1))]^T`` (``L c = 0``).  The coefficient
of ``y(t+1)^N`` is the product of the first entries of the b_m, i.e. 1, which
fixes the scale of c; the remaining ``M - 1`` coefficients solve a linear least-
squares problem (exact without noise, the least-squares estimate with noise).

Each b_m is then recovered by polynomial differentiation: at a point z on the
m-th hyperplane only, ``grad p(z) = prod_{j != m}(b_j^T z) b_m`` is parallel to b_m.
The points are chosen among the data with the heuristic of generalised PCA
(Vidal, Ma and Sastry): the first minimises the first-order distance
``|p(z)| / ||grad p(z)||`` to the zero set of p, each later one minimises

    (|p(z)| / ||grad p(z)|| + delta) / (prod_{found j} |b_j^T z| / ||b_j|| + delta),

i.e. it lies close to the zero set of p and far from the hyperplanes already
found.  Dividing the gradient by its first entry gives ``[1, theta_m]``.

The number of monomials grows quickly (binom(8, 4) = 70 for the four second-
order modes of (2.54), the "69 parameters" of section 2.4.5, against 16 in the
switched system), and so does the noise sensitivity the thesis reports in its
Tables 2.3-2.4.  The embedded matrix is refused when it would hold more than
:data:`MAX_EMBEDDED_ENTRIES` numbers.
"""

from __future__ import annotations

import time
from itertools import combinations_with_replacement
from math import comb

import numpy as np

from pwaopt._validation import as_array, check_choice, check_int, check_real
from pwaopt.exceptions import DataError, RankDeficientError
from pwaopt.identification.assignment import (
    check_switched_data,
    checked_assignment_cost,
    one_solution_fit,
)
from pwaopt.identification.base import SwitchedFit, register_method

__all__ = [
    "HDC_SOLVERS",
    "MAX_EMBEDDED_ENTRIES",
    "algebraic",
    "hdc_coefficients",
    "monomial_exponents",
    "n_monomials",
    "veronese",
    "veronese_gradient",
]

#: Largest number of entries (rows x monomials) of the embedded data matrix
#: ``L`` that :func:`algebraic` builds: 2e7 float64 numbers, i.e. 160 MB.
#: Override per call with ``max_entries``.
MAX_EMBEDDED_ENTRIES: int = 20_000_000

#: Solvers of :func:`hdc_coefficients`.
HDC_SOLVERS: tuple[str, ...] = ("fixed", "svd")


def n_monomials(n_vars: int, degree: int) -> int:
    """Number of monomials of degree ``degree`` in ``n_vars`` variables, binom(n + K - 1, n).

    Parameters
    ----------
    n_vars : int
        Number of variables K (``d + 1`` for the HDC of a d-dimensional regressor).
    degree : int
        Degree n of the monomials (the number of modes N for the HDC).

    Returns
    -------
    int
        ``binom(degree + n_vars - 1, degree)``.
    """
    n_vars = check_int(n_vars, "n_vars", minimum=1)
    degree = check_int(degree, "degree", minimum=0)
    return comb(degree + n_vars - 1, degree)


def monomial_exponents(n_vars: int, degree: int) -> np.ndarray:
    """Exponent table of the Veronese embedding ``nu_degree`` in ``n_vars`` variables.

    Parameters
    ----------
    n_vars : int
        Number of variables K.
    degree : int
        Degree n.

    Returns
    -------
    ndarray of int, shape (binom(n + K - 1, n), K)
        Row j holds the exponents of monomial j, in degree-lexicographic order:
        row 0 is ``z_0^n`` (the ``y(t+1)^N`` term of the HDC), the last row
        ``z_{K-1}^n``.  Every row sums to ``degree``.
    """
    n_vars = check_int(n_vars, "n_vars", minimum=1)
    degree = check_int(degree, "degree", minimum=0)
    combos = list(combinations_with_replacement(range(n_vars), degree))
    table = np.zeros((len(combos), n_vars), dtype=np.int64)
    for row, combo in enumerate(combos):
        for var in combo:
            table[row, var] += 1
    return table


def _monomials(Z: np.ndarray, exponents: np.ndarray) -> np.ndarray:
    """Evaluate the monomials of ``exponents`` (M, K) at the rows of Z (T, K): (T, M)."""
    T, K = Z.shape
    top = int(exponents.max(initial=0))
    # powers[k][:, p] = Z[:, k] ** p for p = 0..top (0 ** 0 = 1)
    out = np.ones((T, exponents.shape[0]))
    for k in range(K):
        powers = Z[:, k : k + 1] ** np.arange(top + 1)
        out *= powers[:, exponents[:, k]]
    return out


def veronese(Z: np.ndarray, degree: int) -> np.ndarray:
    """Veronese embedding ``nu_degree(z)`` of every row of Z.

    Parameters
    ----------
    Z : array_like of shape (T, K)
        Points, one a row.
    degree : int
        Degree n of the embedding.

    Returns
    -------
    ndarray of shape (T, binom(n + K - 1, n))
        The monomials of :func:`monomial_exponents` evaluated at each point.
    """
    Z = as_array(Z, "Z", ndim=2)
    return _monomials(Z, monomial_exponents(Z.shape[1], degree))


def veronese_gradient(Z: np.ndarray, coefficients: np.ndarray, degree: int) -> np.ndarray:
    """Gradient of the polynomial ``p(z) = c^T nu_degree(z)`` at every row of Z.

    Computed analytically from the exponent table: ``d z^e / d z_k = e_k z^(e - u_k)``.

    Parameters
    ----------
    Z : array_like of shape (T, K)
        Points, one a row.
    coefficients : array_like of shape (binom(n + K - 1, n),)
        Coefficients c of the polynomial, in the order of :func:`monomial_exponents`.
    degree : int
        Degree n of the polynomial.

    Returns
    -------
    ndarray of shape (T, K)
        Row t is ``grad p(z_t)``.
    """
    Z = as_array(Z, "Z", ndim=2)
    exps = monomial_exponents(Z.shape[1], degree)
    c = as_array(coefficients, "coefficients", ndim=1)
    if c.shape[0] != exps.shape[0]:
        raise DataError(
            f"coefficients must have {exps.shape[0]} entries for degree {degree} in "
            f"{Z.shape[1]} variables, got shape {c.shape}"
        )
    return _gradient(Z, c, exps)


def _gradient(Z: np.ndarray, c: np.ndarray, exps: np.ndarray) -> np.ndarray:
    T, K = Z.shape
    grad = np.zeros((T, K))
    for k in range(K):
        factor = exps[:, k]
        keep = factor > 0
        if not np.any(keep):
            continue
        reduced = exps[keep].copy()
        reduced[:, k] -= 1
        grad[:, k] = _monomials(Z, reduced) @ (factor[keep] * c[keep])
    return grad


def hdc_coefficients(L: np.ndarray, *, solver: str = "fixed") -> np.ndarray:
    """Hybrid parameters c from the embedded data matrix, ``L c = 0``.

    Parameters
    ----------
    L : ndarray of shape (T, M)
        Embedded data matrix, column 0 the ``y(t+1)^N`` monomial.
    solver : {"fixed", "svd"}, default "fixed"
        ``"fixed"`` (the paper's choice): fix ``c_0 = 1`` and solve
        ``L[:, 1:] c[1:] = -L[:, 0]`` by least squares.  ``"svd"``: the right
        singular vector of the smallest singular value, scaled so that ``c_0 = 1``.

    Returns
    -------
    ndarray of shape (M,)
        The coefficients, with ``c[0] == 1``.

    Raises
    ------
    RankDeficientError
        If the data do not determine c (the null space of L is more than one-
        dimensional, or the SVD solution has ``c_0 = 0``).
    """
    check_choice(solver, "solver", HDC_SOLVERS)
    M = L.shape[1]
    if solver == "fixed":
        A = L[:, 1:]
        rhs = -L[:, 0]
        # equilibrate the columns: the LS minimiser is unchanged, the conditioning better
        norms = np.linalg.norm(A, axis=0)
        norms[norms == 0.0] = 1.0
        sol, _, rank, _ = np.linalg.lstsq(A / norms, rhs, rcond=None)
        if rank < M - 1:
            raise RankDeficientError(
                f"the embedded data matrix has rank {rank} in its {M - 1} columns of "
                "unknown coefficients: the data do not determine the hybrid decoupling "
                "polynomial; use more, or more exciting, data"
            )
        return np.concatenate([[1.0], sol / norms])
    # with T = M - 1 rows the thin SVD has only T right singular vectors, none of them the null vector:
    # zero rows (which leave the singular vectors as they are) make it M x M without a T x T U
    padded = np.vstack([L, np.zeros((max(M - L.shape[0], 0), M))])
    _, s, vt = np.linalg.svd(padded, full_matrices=False)
    rank = int(np.count_nonzero(s > s[0] * M * np.finfo(float).eps)) if s.size else 0
    if rank < M - 1:
        raise RankDeficientError(
            f"the embedded data matrix has a null space of dimension {M - rank} > 1: the data do "
            "not determine the hybrid decoupling polynomial"
        )
    c = vt[-1]
    if abs(c[0]) <= np.finfo(float).eps * np.linalg.norm(c):
        raise RankDeficientError(
            "the smallest singular vector has no y(t+1)^N term; cannot normalise the "
            "hybrid decoupling polynomial"
        )
    return c / c[0]


@register_method("algebraic")
def algebraic(
    Phi: np.ndarray,
    Y: np.ndarray,
    n_models: int,
    *,
    solver: str = "fixed",
    delta: float = 1e-6,
    max_entries: int = MAX_EMBEDDED_ENTRIES,
    random_state: object = None,
) -> SwitchedFit:
    """Identify N linear models with the algebraic HDC method of [77] (section 2.4.5).

    Parameters
    ----------
    Phi : array_like of shape (T, d)
        Regressors phi(t), one a row (include a column of ones for affine models).
    Y : array_like of shape (T,)
        Targets y(t+1).
    n_models : int
        Number of modes N (the degree of the hybrid decoupling polynomial).
    solver : {"fixed", "svd"}, default "fixed"
        How the hybrid parameters are estimated, see :func:`hdc_coefficients`.
    delta : float, default 1e-6
        Regularising constant of the point-selection heuristic, relative to
        the (scaled, order-one) data.
    max_entries : int, default :data:`MAX_EMBEDDED_ENTRIES`
        Largest allowed size ``T * M`` of the embedded data matrix.
    random_state : None, int or Generator, optional
        Accepted for the common method signature; the method is deterministic.

    Returns
    -------
    SwitchedFit
        ``theta`` (N, d), in the order the modes were recovered; ``cost`` the
        sum over samples of ``min_m e_m(t)^2``; ``cost_history`` of length 1;
        ``n_iter`` 0; ``converged`` True; ``method`` ``"algebraic"``.

    Raises
    ------
    DataError
        If the data are not finite, of mismatched lengths, fewer than the
        ``M - 1`` unknown hybrid parameters, or if the embedded matrix would
        exceed ``max_entries``.
    RankDeficientError
        If the data do not determine the hybrid decoupling polynomial.
    TypeError, ValueError
        For a non-integer or non-positive ``n_models`` or an unknown option.

    Notes
    -----
    The data are scaled variable by variable before embedding
    (``z_k -> z_k / rms(z_k)``), which maps hyperplanes to hyperplanes and
    leaves the ``"fixed"`` least-squares solution unchanged while keeping the
    monomials of comparable size.  The ``"svd"`` solution is computed in the
    scaled coordinates.
    """
    del random_state  # deterministic
    start = time.perf_counter()
    solver = check_choice(solver, "solver", HDC_SOLVERS)
    delta = check_real(delta, "delta", minimum=0.0, strict=True)
    max_entries = check_int(max_entries, "max_entries", minimum=1)
    # the sample count is checked below against the hybrid parameters, not per model
    Phi, Y, n_models = check_switched_data(Phi, Y, n_models, method="algebraic", min_per_model=0)
    T, d = Phi.shape
    K = d + 1
    M = n_monomials(K, n_models)
    if T * M > max_entries:
        raise DataError(
            f"the embedded data matrix would be {T} x {M} = {T * M} entries "
            f"(binom({n_models} + {K} - 1, {n_models}) = {M} monomials of degree "
            f"{n_models} in {K} variables), more than max_entries={max_entries}; "
            "use fewer modes, a shorter regressor or fewer samples"
        )
    if T < M - 1:
        raise DataError(
            f"the algebraic method needs at least {M - 1} samples to estimate the "
            f"{M - 1} free coefficients of the hybrid decoupling polynomial "
            f"(binom({n_models} + {K} - 1, {n_models}) = {M} monomials), got {T}"
        )

    Z = np.column_stack([Y, -Phi])
    scale = np.sqrt(np.mean(Z**2, axis=0))
    scale[scale == 0.0] = 1.0
    Zs = Z / scale
    exps = monomial_exponents(K, n_models)
    L = _monomials(Zs, exps)
    c = hdc_coefficients(L, solver=solver)

    normals = _recover_normals(Zs, L @ c, _gradient(Zs, c, exps), n_models, delta)
    B = normals / scale  # back to the original coordinates: b = D^{-1} b'
    if np.any(np.abs(B[:, 0]) <= np.finfo(float).tiny):
        raise RankDeficientError(
            "a recovered normal vector has no y(t+1) component; the data do not "
            "determine the modes"
        )
    theta = B[:, 1:] / B[:, :1]

    return one_solution_fit(
        theta, checked_assignment_cost(Phi, Y, theta), method="algebraic", started=start
    )


def _recover_normals(
    Z: np.ndarray, p: np.ndarray, grad: np.ndarray, n_models: int, delta: float
) -> np.ndarray:
    """Normals b_m (unit length, scaled coordinates) by polynomial differentiation.

    ``p`` (T,) and ``grad`` (T, K) are the polynomial and its gradient at the
    rows of Z.  Returns an (N, K) array.
    """
    gnorm = np.linalg.norm(grad, axis=1)
    usable = gnorm > np.finfo(float).eps * max(float(gnorm.max(initial=0.0)), 1.0)
    if not np.any(usable):
        raise RankDeficientError(
            "the gradient of the hybrid decoupling polynomial vanishes at every sample"
        )
    dist = np.full(p.shape, np.inf)
    dist[usable] = np.abs(p[usable]) / gnorm[usable]
    normals = np.empty((n_models, Z.shape[1]))
    # product of the distances to the hyperplanes found so far
    far = np.ones(p.shape)
    for m in range(n_models):
        if m == 0:
            score = dist
        else:
            score = (dist + delta) / (far + delta)
        t = int(np.argmin(score))
        b = grad[t] / gnorm[t]
        normals[m] = b
        far = far * np.abs(Z @ b)
    return normals
