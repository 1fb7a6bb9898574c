"""Schur stability of the submodels' autoregressive parts, with a margin.

Submodel ``m`` of a PWARX model (3.3) is
``y(t+1) = a_1 y(t) + ... + a_na y(t-na+1) + (input and affine terms)``,
so its autoregressive part is stable (Schur) when every root of the
characteristic polynomial ``z^na - a_1 z^(na-1) - ... - a_na`` lies inside
the unit disc.  With a margin ``delta`` in [0, 1) the roots must lie in the
disc of radius ``r = 1 - delta``.  Stable submodels do not make a switched
system stable, but a free run can then only diverge through the switching.

Parameterisation (choice, for any ``na``): the reflection (PARCOR)
coefficients ``k_1, ..., k_na`` of the Levinson step-up recursion.  Writing
``c(z) = 1 + c_1 z^-1 + ... + c_na z^-na`` with ``c_i = -a_i / r^i`` (the
polynomial of the roots divided by ``r``)::

    c^(0) = 1,   c^(m)_i = c^(m-1)_i + k_m c^(m-1)_(m-i)  (0 < i < m),   c^(m)_m = k_m

every root of ``c`` lies in the closed unit disc iff ``|k_m| <= 1`` for every
``m`` (strictly inside iff ``|k_m| < 1``; Schur-Cohn), so the box
``-1 <= k_m <= 1`` is exactly the set of autoregressive parts with spectral
radius ``<= r``.  The map is polynomial, hence a CasADi expression that IPOPT
differentiates, with simple bounds instead of constraints.
:func:`reflection_from_ar` inverts it (step-down recursion), after moving any
root outside the radius onto it (:func:`project_stable`).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from pwaopt._validation import as_array, check_real
from pwaopt.exceptions import DataError
from pwaopt.solvers.plugins import nlp_solver

__all__ = [
    "StableParameters",
    "ar_from_reflection",
    "check_margin",
    "project_stable",
    "reflection_from_ar",
    "spectral_radius",
    "stable_weighted_lstsq",
    "within_radius",
]

#: Relative shrink of roots projected onto the stability radius, so that the
#: step-down recursion (which divides by ``1 - k^2``) stays finite.
_PROJECTION_SHRINK = 1e-6


def check_margin(margin: Any, name: str = "stable_margin") -> float:
    """``margin`` as a float in [0, 1), or a ValueError/TypeError naming ``name``."""
    value = check_real(margin, name, minimum=0.0)
    if value >= 1.0:
        raise ValueError(f"{name} must be < 1 (the roots must lie in the disc of radius 1 - {name}), got {value}")
    return value


def _ar(a: Any) -> np.ndarray:
    return as_array(a, "a", ndim=1)


def spectral_radius(a: Any) -> float:
    """Largest root modulus of ``z^n - a_1 z^(n-1) - ... - a_n`` (0 for ``n = 0``)."""
    a = _ar(a)
    if a.size == 0:
        return 0.0
    return float(np.max(np.abs(np.roots(np.concatenate([[1.0], -a])))))


def project_stable(a: Any, margin: float) -> np.ndarray:
    """The autoregressive coefficients with every root of modulus above ``r = 1 - margin`` moved onto ``r``.

    Roots keep their angle (conjugate pairs stay pairs, so the coefficients
    stay real); roots already inside are unchanged, so a stable ``a`` is
    returned as it is.
    """
    a = _ar(a)
    r = 1.0 - check_margin(margin)
    if a.size == 0 or spectral_radius(a) <= r * (1.0 - _PROJECTION_SHRINK):
        return a.copy()
    roots = np.roots(np.concatenate([[1.0], -a]))
    mod = np.abs(roots)

    def projected(radius: float) -> np.ndarray:
        cap = radius * (1.0 - _PROJECTION_SHRINK)
        return -np.real(np.poly(np.where(mod > cap, roots / np.where(mod > 0, mod, 1.0) * cap, roots)))[1:]

    return _certified(projected, margin)  # roots projected together are multiple: rounding must not undo it


def reflection_from_ar(a: Any, margin: float) -> np.ndarray:
    """Reflection coefficients ``k`` (each in [-1, 1]) of ``a``, after :func:`project_stable`.

    ``ar_from_reflection(reflection_from_ar(a, margin), margin)`` returns
    ``a`` (to rounding) when its spectral radius is below ``1 - margin``.
    """
    a = np.asarray(a, dtype=float).ravel()
    k = _step_down(a, margin)
    if k is None:  # not inside the box (Schur-Cohn test failed): project first
        k = _step_down(project_stable(a, margin), margin, clip=True)
    return k


def _step_down(a: np.ndarray, margin: float, clip: bool = False) -> np.ndarray | None:
    """The step-down recursion (Schur-Cohn test) of ``a`` scaled by ``1 - margin``.

    Returns the reflection coefficients, or ``None`` when one has ``|k| >= 1``
    (``a`` is not strictly inside the box) unless ``clip``, which clips them to
    [-1, 1] instead.  Running it on ``a`` itself, rather than after a root-based
    stability check, keeps near-multiple roots close to the circle exact: numpy's
    roots of such polynomials err by about eps^(1/n).
    """
    n = a.size
    r = 1.0 - margin
    c = -a / r ** np.arange(1, n + 1)
    k = np.zeros(n)
    for m in range(n, 0, -1):
        km = float(c[m - 1])
        if not abs(km) < 1.0:
            if not clip:
                return None
            km = float(np.clip(km, -1.0, 1.0))
        k[m - 1] = km
        if m > 1:
            prev = c[: m - 1]
            den = 1.0 - km * km
            c = (prev - km * prev[::-1]) / den if den > 0.0 else prev
    return k


#: Reflection coefficients of the floating-point step-down this far inside [-1, 1] certify a polynomial
#: without the exact test (rounding moves them by far less).
_SAFE_REFLECTION = 1.0 - 1e-6
#: Relative shrinks of the radius tried, in turn, until the rounded coefficients are certified.
_CERTIFY_SHRINKS = (0.0, 1e-12, 1e-9, 1e-6, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3)


def _inside_exactly(a: np.ndarray, r: float) -> bool:
    """Whether every root of ``z^n - a_1 z^(n-1) - ... - a_n`` (``a`` as the floats it holds) lies strictly
    inside the disc of radius ``r``: the step-down recursion in exact rational arithmetic."""
    from fractions import Fraction

    rr = Fraction(r)
    c = [-Fraction(float(v)) / rr ** (i + 1) for i, v in enumerate(a)]
    for m in range(len(c), 0, -1):
        km = c[m - 1]
        if not abs(km) < 1:
            return False
        if m > 1:
            prev = c[: m - 1]
            den = 1 - km * km
            c = [(prev[i] - km * prev[m - 2 - i]) / den for i in range(m - 1)]
    return True


def within_radius(a: Any, margin: float) -> bool:
    """Whether the autoregressive part ``a`` has every root strictly inside the disc of radius ``1 - margin``.

    Decided for the floating-point coefficients themselves: by the step-down recursion in floats when
    its reflection coefficients are clearly inside (``|k| < 1 - 1e-6``), else in exact rational
    arithmetic.  numpy's roots of near-multiple roots err by about ``eps^(1/n)`` (measured: radius
    0.8034 by ``np.roots`` for an exact 0.8026), which decides nothing near the circle.
    """
    a = np.asarray(a, dtype=float).ravel()
    if a.size == 0:
        return True
    k = _step_down(a, margin)
    if k is not None and np.all(np.abs(k) < _SAFE_REFLECTION):
        return True
    return _inside_exactly(a, 1.0 - margin)


def _certified(make: Any, margin: float) -> np.ndarray:
    """``make(radius)`` at the radius ``1 - margin`` shrunk by the first of :data:`_CERTIFY_SHRINKS` whose
    rounded coefficients are :func:`within_radius` (the last one tried if none is)."""
    r = 1.0 - margin
    for shrink in _CERTIFY_SHRINKS:
        a = make(r * (1.0 - shrink))
        if within_radius(a, margin):
            return a
    return a


def ar_from_reflection(k: Any, margin: float) -> Any:
    """Autoregressive coefficients ``a`` from reflection coefficients ``k`` (step-up recursion).

    Works on numpy arrays and on CasADi columns (SX/MX), so the same map
    builds the NLP of :func:`pwaopt.pwarx.refine.refine` and its numpy
    evaluation.

    Returns
    -------
    ndarray or casadi expression of the length of ``k``
        ``a_1, ..., a_na``: spectral radius at most ``1 - margin`` whenever
        every ``|k_m| <= 1`` (numeric ``k`` is clipped to [-1, 1] first).
    """
    r = 1.0 - margin
    symbolic = isinstance(k, (ca.SX, ca.MX, ca.DM))
    n = int(k.shape[0]) if symbolic else int(np.asarray(k).size)
    # numeric k: clipped to [-1, 1] (IPOPT relaxes its bounds by about 1e-8)
    kk = [k[i] for i in range(n)] if symbolic else list(np.clip(np.asarray(k, dtype=float).ravel(), -1.0, 1.0))
    c: list[Any] = []
    for m in range(n):
        c = [c[i] + kk[m] * c[m - 1 - i] for i in range(m)] + [kk[m]]
    if symbolic:
        a = [-(r ** (i + 1)) * c[i] for i in range(n)]
        return ca.vertcat(*a) if a else type(k)(0, 1)
    # on the circle (|k| = 1) rounding can put near-multiple roots outside by r eps^(1/n): the radius is
    # then shrunk until the float coefficients are inside (:func:`within_radius`); elsewhere unchanged
    return _certified(lambda radius: np.array([-(radius ** (i + 1)) * c[i] for i in range(n)], dtype=float),
                      margin)


def stable_weighted_lstsq(
    Phi: np.ndarray, Y: np.ndarray, weight: np.ndarray, na: int, margin: float, theta0: np.ndarray
) -> np.ndarray:
    """Weighted least squares with the first ``na`` parameters (the AR part) Schur-stable with ``margin``.

    Minimises ``sum_t w_t (Y_t - Phi_t theta)^2`` over ``theta = [a; rest]``
    with ``a = ar_from_reflection(k, margin)``, ``-1 <= k <= 1``: the
    unconstrained solution when it is stable enough, else IPOPT started from
    the better of ``theta0`` and the unconstrained solution, both projected
    onto the stable set.

    Parameters
    ----------
    Phi : ndarray of shape (n, d)
        Rows ``phi(t) = [y(t), ..., y(t-na+1), u-lags, 1]``.
    Y : ndarray of shape (n,)
    weight : ndarray of shape (n,), non-negative
    na : int
        Number of autoregressive parameters (the first ``na`` columns).
    margin : float
        Stability margin in [0, 1).
    theta0 : ndarray of shape (d,)
        A starting point (e.g. the previous estimate).

    Returns
    -------
    ndarray of shape (d,)
    """
    if Phi.ndim != 2 or Y.shape != (Phi.shape[0],) or weight.shape != Y.shape or theta0.shape != (Phi.shape[1],):
        raise DataError(
            f"Phi (n, d), Y (n,), weight (n,) and theta0 (d,) must agree, got {Phi.shape}, {Y.shape}, "
            f"{weight.shape} and {theta0.shape}"
        )
    sw = np.sqrt(weight)
    A, b = Phi * sw[:, None], Y * sw
    theta_ls = np.linalg.lstsq(A, b, rcond=None)[0]
    if na == 0 or within_radius(theta_ls[:na], margin):
        return theta_ls
    d = Phi.shape[1]
    q = ca.MX.sym("q", d)
    theta = ca.vertcat(ar_from_reflection(q[:na], margin), q[na:])
    res = ca.mtimes(ca.DM(A), theta) - ca.DM(b)
    solver = nlp_solver("stable_lstsq", "ipopt", {"x": q, "f": ca.sumsqr(res)},
                        {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.max_iter": 200})
    lbx = np.full(d, -np.inf)
    ubx = np.full(d, np.inf)
    lbx[:na], ubx[:na] = -1.0, 1.0
    starts = []
    for th in (theta0, theta_ls):
        starts.append(np.concatenate([reflection_from_ar(th[:na], margin), th[na:]]))
    f = ca.Function("f", [q], [ca.sumsqr(res)])
    x0 = min(starts, key=lambda s: float(f(s)))
    sol = solver(x0=x0, lbx=lbx, ubx=ubx)
    x = np.asarray(sol["x"]).ravel()
    if float(f(x)) > float(f(x0)):  # a failed solve never makes it worse than its start
        x = x0
    return np.concatenate([ar_from_reflection(x[:na], margin), x[na:]])


class StableParameters:
    """The parameter vector of a smooth PWARX model with Schur-stable submodels (for :func:`~pwaopt.pwarx.refine.refine`).

    The free vector ``q`` has the layout of ``p`` (:meth:`SmoothPWARX.parameters`:
    theta row by row, then the gate), except that the first ``na`` entries
    of every theta row hold reflection coefficients ``k`` in [-1, 1] instead
    of the autoregressive coefficients; :meth:`to_p` maps them back with
    :func:`ar_from_reflection`, so every ``q`` within :meth:`bounds` gives
    submodels of spectral radius at most ``1 - margin``.

    Parameters
    ----------
    n_models, n_phi, na : int
        Shape of theta and the number of autoregressive parameters per row.
    n_parameters : int
        Length of ``p``.
    margin : float
        Stability margin in [0, 1).
    """

    def __init__(self, n_models: int, n_phi: int, na: int, n_parameters: int, margin: float) -> None:
        self.n_models, self.n_phi, self.na = int(n_models), int(n_phi), int(na)
        self.n_parameters = int(n_parameters)
        self.margin = check_margin(margin)

    def _rows(self) -> list[int]:
        return [m * self.n_phi for m in range(self.n_models)]

    def to_q(self, p: np.ndarray) -> np.ndarray:
        """``q`` of a numeric ``p`` (unstable AR parts are first projected onto the stable set)."""
        q = np.array(p, dtype=float)
        for r in self._rows():
            q[r : r + self.na] = reflection_from_ar(q[r : r + self.na], self.margin)
        return q

    def to_p(self, q: Any) -> Any:
        """``p`` of ``q``: a numpy vector or a CasADi column."""
        if not isinstance(q, (ca.SX, ca.MX, ca.DM)):
            p = np.array(q, dtype=float)
            for r in self._rows():
                p[r : r + self.na] = ar_from_reflection(p[r : r + self.na], self.margin)
            return p
        parts: list[Any] = []
        pos = 0
        for r in self._rows():
            if r > pos:
                parts.append(q[pos:r])
            parts.append(ar_from_reflection(q[r : r + self.na], self.margin))
            pos = r + self.na
        if pos < self.n_parameters:
            parts.append(q[pos:])
        return ca.vertcat(*parts)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of ``q``: [-1, 1] on the reflection coefficients, free elsewhere."""
        lo = np.full(self.n_parameters, -np.inf)
        hi = np.full(self.n_parameters, np.inf)
        for r in self._rows():
            lo[r : r + self.na] = -1.0
            hi[r : r + self.na] = 1.0
        return lo, hi
