"""One-step-ahead control laws (4.9), (4.10) of the thesis, for any orders.

In pwaopt's order convention (:mod:`pwaopt.regressors`) the prediction of
mode ``s`` is, (4.7),

.. math::

    \\hat y(t+1) = \\theta_s^T \\varphi(t)
    = \\sum_{k=0}^{n_a-1} a_{s,k} y(t-k) + b_{s,0}^T u(t)
      + \\sum_{k=1}^{n_b-1} b_{s,k}^T u(t-k) + c_s,

with ``theta_s = [a_{s,0..na-1}, b_{s,0}, ..., b_{s,nb-1}, c_s]`` (each
``b_{s,k}`` has ``n_u`` entries).  Writing

.. math::

    e_s(t) = r(t+1) - \\Big(\\sum_k a_{s,k} y(t-k) + \\sum_{k \\ge 1} b_{s,k}^T u(t-k) + c_s\\Big)

(the bracket of (4.9), i.e. the part of the prediction that u(t) cannot
change), the one-step-ahead law (4.9), which makes ``yhat(t+1) = r(t+1)``, is
``u(t) = e_s / b_{s,0}``, and the weighted law (4.10), which minimises
``J = (yhat(t+1) - r(t+1))^2 + lambda u(t)^2`` (4.11), is

.. math::

    u(t) = \\frac{b_{s,0} e_s}{b_{s,0}^2 + \\lambda}.                       \\qquad (4.10)

With several inputs the minimiser of (4.11), ``lambda ||u||^2``, is
``u = b_{s,0} e_s / (b_{s,0}^T b_{s,0} + lambda)`` (the push-through identity
``(b b^T + lambda I)^{-1} b = b / (b^T b + lambda)``); for ``lambda = 0`` this
is the minimum-norm solution of ``b^T u = e``.  A zero ``b_{s,0}`` with
``lambda = 0`` gives ``u = 0`` (the minimum-norm choice; u has no effect).

Input bounds and rate limits ``|u(t) - u(t-1)| <= rate`` are applied by
:func:`project_input` (clipping).  For one input this is the exact
minimiser of the convex (4.11) over the admissible interval; for several
inputs it is an approximation (the QP solver of the controller is exact).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pwaopt._validation import check_real

__all__ = [
    "LawParameters",
    "admissible_box",
    "one_step_ahead",
    "one_step_cost",
    "project_input",
    "split_theta",
    "weighted_one_step_ahead",
]


@dataclass(frozen=True)
class LawParameters:
    """The parameters of all modes, split as the laws use them.

    Attributes
    ----------
    B : ndarray of shape (N, n_u)
        ``b_{s,0}``, the coefficients of u(t).
    R : ndarray of shape (N, na + (nb - 1) n_u + 1)
        The other coefficients, acting on ``[x~(t); 1]`` (x~ is the modified
        regressor (4.4), x(t) without u(t)).
    na, nb, n_u : int
        Orders and number of inputs.
    """

    B: np.ndarray
    R: np.ndarray
    na: int
    nb: int
    n_u: int

    def free_response(self, x_mod: np.ndarray) -> np.ndarray:
        """``c_s = theta_s^T phi(t)`` with u(t) = 0, for every mode: (N,)."""
        return self.R[:, :-1] @ x_mod + self.R[:, -1]


def split_theta(theta: np.ndarray, na: int, nb: int, n_u: int = 1) -> LawParameters:
    """Split ``theta`` (N, na + nb n_u + 1) into the u(t) block and the rest.

    Raises
    ------
    ValueError
        If ``nb < 1`` (u(t) does not enter the model) or the width is wrong.
    """
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    if nb < 1:
        raise ValueError(f"the model has no u(t) term (nb={nb}): it cannot be controlled")
    d = na + nb * n_u + 1
    if theta.shape[1] != d:
        raise ValueError(
            f"theta must have {d} columns for na={na}, nb={nb}, n_u={n_u} "
            f"(phi = [x; 1]), got shape {theta.shape}"
        )
    u_cols = np.arange(na, na + n_u)
    rest = np.setdiff1d(np.arange(d), u_cols)
    return LawParameters(
        B=theta[:, u_cols].copy(), R=theta[:, rest].copy(), na=na, nb=nb, n_u=n_u
    )


def _x_mod(y_past: np.ndarray, u_past: np.ndarray, na: int, nb: int, n_u: int) -> np.ndarray:
    y_past = np.asarray(y_past, dtype=float).reshape(-1)
    u_past = np.asarray(u_past, dtype=float).reshape(-1)
    if y_past.shape != (na,):
        raise ValueError(f"y_past must hold [y(t), ..., y(t-{na - 1})], shape ({na},), got {y_past.shape}")
    if u_past.shape != ((nb - 1) * n_u,):
        raise ValueError(
            f"u_past must hold [u(t-1), ..., u(t-{nb - 1})], shape ({(nb - 1) * n_u},), "
            f"got {u_past.shape}"
        )
    return np.concatenate([y_past, u_past])


def weighted_one_step_ahead(
    theta_s: np.ndarray,
    y_past: np.ndarray,
    u_past: np.ndarray,
    r_next: float,
    *,
    na: int,
    nb: int,
    lam: float = 0.0,
    n_u: int = 1,
) -> np.ndarray:
    """The weighted one-step-ahead law (4.10) for one mode.

    Parameters
    ----------
    theta_s : array_like of shape (na + nb n_u + 1,)
        Parameters of the mode, for ``phi = [x; 1]``.
    y_past : array_like of shape (na,)
        ``[y(t), ..., y(t-na+1)]``.
    u_past : array_like of shape ((nb-1) n_u,)
        ``[u(t-1), ..., u(t-nb+1)]`` (each lag's ``n_u`` inputs together).
    r_next : float
        Reference r(t+1).
    na, nb : int
        Orders.
    lam : float, default 0.0
        Input weight lambda >= 0 of (4.11); 0 gives (4.9).
    n_u : int, default 1
        Number of inputs.

    Returns
    -------
    ndarray of shape (n_u,)
        ``u(t) = b e / (b^T b + lambda)``.
    """
    lam = check_real(lam, "lam", minimum=0.0)
    par = split_theta(np.asarray(theta_s, dtype=float).reshape(1, -1), na, nb, n_u)
    x_mod = _x_mod(y_past, u_past, na, nb, n_u)
    e = float(r_next) - float(par.free_response(x_mod)[0])
    b = par.B[0]
    den = float(b @ b) + float(lam)
    if den <= 0.0:
        return np.zeros(n_u)
    return b * e / den


def one_step_ahead(
    theta_s: np.ndarray,
    y_past: np.ndarray,
    u_past: np.ndarray,
    r_next: float,
    *,
    na: int,
    nb: int,
    n_u: int = 1,
) -> np.ndarray:
    """The one-step-ahead law (4.9): ``u(t) = e / b`` so that ``yhat(t+1) = r(t+1)``.

    Same arguments as :func:`weighted_one_step_ahead` with ``lam = 0``.
    """
    return weighted_one_step_ahead(theta_s, y_past, u_past, r_next, na=na, nb=nb, lam=0.0, n_u=n_u)


def one_step_cost(
    theta_s: np.ndarray,
    y_past: np.ndarray,
    u_past: np.ndarray,
    u: np.ndarray,
    r_next: float,
    *,
    na: int,
    nb: int,
    lam: float = 0.0,
    n_u: int = 1,
) -> float:
    """The cost (4.11) ``(yhat(t+1) - r(t+1))^2 + lambda ||u(t)||^2`` of an input (``lam >= 0``)."""
    lam = check_real(lam, "lam", minimum=0.0)
    par = split_theta(np.asarray(theta_s, dtype=float).reshape(1, -1), na, nb, n_u)
    x_mod = _x_mod(y_past, u_past, na, nb, n_u)
    u = np.asarray(u, dtype=float).reshape(n_u)
    err = float(par.free_response(x_mod)[0] + par.B[0] @ u) - float(r_next)
    return err * err + float(lam) * float(u @ u)


def admissible_box(
    u_prev: np.ndarray | None,
    lower: np.ndarray,
    upper: np.ndarray,
    rate_limit: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray]:
    """The admissible box of u(t): bounds intersected with ``|u(t) - u(t-1)| <= rate``.

    When the rate box and the bounds do not intersect (u(t-1) outside the
    bounds by more than the rate), the box collapses onto the bound nearest
    to the rate box.
    """
    lo = np.array(lower, dtype=float)
    hi = np.array(upper, dtype=float)
    if rate_limit is not None and u_prev is not None:
        lo = np.maximum(lo, u_prev - rate_limit)
        hi = np.minimum(hi, u_prev + rate_limit)
        bad = lo > hi
        if np.any(bad):
            edge = np.where(u_prev > upper, upper, lower)
            lo = np.where(bad, edge, lo)
            hi = np.where(bad, edge, hi)
    return lo, hi


def project_input(u: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Clip ``u`` into ``[lower, upper]`` (elementwise); exact for one input (convex (4.11))."""
    return np.minimum(np.maximum(u, lower), upper)
