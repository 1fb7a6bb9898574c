"""The laws (4.10), costs (4.11) and classifier check of every mode, in the form a stepping controller needs.

:class:`SwitchedLaw` is built once per controller from a fitted model's
parameters and classifier and then evaluated at every step: the part
``e_s(t)`` of the prediction that u(t) cannot change, the clipped law and its
cost for one mode or all of them, lower bounds of each mode's cost over a
box, and the check of section 4.3.4 that the classifier picks mode ``s`` at
x(t) with a given u(t) by at least ``margin``.  Method I-V
(:mod:`pwaopt.control.controller`) and the Method IV searches
(:mod:`pwaopt.control.method_iv`) share it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pwaopt.control._scores import FastScores
from pwaopt.control.laws import split_theta

__all__ = ["SwitchedLaw"]


class SwitchedLaw:
    """Laws (4.10) and costs (4.11) of all N modes, and the Method IV classifier check.

    Parameters
    ----------
    theta : ndarray of shape (N, na + nb * n_u + 1)
        The submodels, ``y(t+1) = phi(t)^T theta_s``.
    na, nb, n_u : int
        Orders and number of inputs.
    lam : float
        Input weight lambda >= 0 of (4.10)/(4.11).
    classifier : pwaopt.classifiers.Classifier
        The fitted mode classifier (on x(t) or x~(t)).
    margin : float
        Method IV constraint ``score_s - score_j >= margin``.
    """

    def __init__(self, theta: np.ndarray, na: int, nb: int, n_u: int, lam: float, classifier: Any,
                 margin: float) -> None:
        self.theta = np.array(theta, dtype=float)
        self.na, self.nb, self.n_u = na, nb, n_u
        self.lam = lam
        self.margin = margin
        self.n_modes = int(self.theta.shape[0])
        self.n_x = na + nb * n_u
        law = split_theta(self.theta, na, nb, n_u)
        self.B = law.B
        self.R = law.R[:, :-1].copy()
        self.c = law.R[:, -1].copy()
        self.den = np.sum(self.B**2, axis=1) + lam
        # law (4.10) as u = gain_s * e_s; a zero denominator gives u = 0 (minimum norm)
        self.gain = np.where(
            self.den[:, None] > 0.0, self.B / np.where(self.den > 0.0, self.den, 1.0)[:, None], 0.0
        )
        self.gain1 = self.gain[:, 0].copy()
        self.b1 = self.B[:, 0].copy()
        self.fast = FastScores(classifier)
        self.others = [np.delete(np.arange(self.n_modes), s) for s in range(self.n_modes)]
        self._arange = np.arange(self.n_modes)

    def error(self, x_mod: np.ndarray, r: float) -> np.ndarray:
        """``e_s(t) = r(t+1) - (free response of mode s)``, the bracket of (4.9), for every mode: (N,)."""
        return r - (self.R @ x_mod + self.c)

    def laws(self, e: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Law (4.10) for every mode, clipped to ``[lo, hi]``: inputs (N, n_u) and costs (4.11) (N,)."""
        U = np.minimum(np.maximum(self.gain * e[:, None], lo), hi)
        res = np.sum(self.B * U, axis=1) - e
        return U, res * res + self.lam * np.sum(U * U, axis=1)

    def law(self, s: int, e: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, float]:
        """Law (4.10) of mode ``s``, clipped to ``[lo, hi]``, and its cost (4.11)."""
        es = float(e[s])
        if self.n_u == 1:  # plain floats: a step of Methods I and V costs microseconds
            v = self.gain1[s] * es
            lo0, hi0 = float(lo[0]), float(hi[0])
            v = lo0 if v < lo0 else (hi0 if v > hi0 else v)
            res = float(self.b1[s]) * v - es
            return np.array([v]), res * res + self.lam * v * v
        us = np.minimum(np.maximum(self.gain[s] * es, lo), hi)
        res = float(self.B[s] @ us) - es
        return us, res * res + self.lam * float(us @ us)

    def cost(self, s: int, e: np.ndarray, us: np.ndarray) -> float:
        """Cost (4.11) of input ``us`` for mode ``s``."""
        res = float(self.B[s] @ us) - e[s]
        return res * res + self.lam * float(us @ us)

    def lower_bounds(self, e: np.ndarray, L: np.ndarray, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Starting points (the clipped law) and valid lower bounds of every mode's cost over ``[L, H]``."""
        den = self.den
        Uc = np.minimum(np.maximum(self.gain * e[:, None], L), H)
        if self.n_u == 1:  # the clipped vertex minimises the convex cost on the interval
            res = self.b1 * Uc[:, 0] - e
            lb = res * res + self.lam * Uc[:, 0] ** 2
        else:  # unconstrained minimum lam e^2 / (b^T b + lam)
            lb = np.where(den > 0.0, self.lam * e * e / np.where(den > 0.0, den, 1.0), e * e)
        return Uc, lb

    def full_x(self, x_mod: np.ndarray, U: np.ndarray) -> np.ndarray:
        """The standard regressors x(t) of ``x~(t)`` with each row of ``U`` (m, n_u) as u(t): (m, n_x)."""
        na, n_u = self.na, self.n_u
        X = np.empty((U.shape[0], self.n_x))
        X[:, :na] = x_mod[:na]
        X[:, na : na + n_u] = U
        X[:, na + n_u :] = x_mod[na:]
        return X

    def own_margin(self, S: np.ndarray) -> np.ndarray:
        """``S[s, s] - max_{j != s} S[s, j] - margin`` for scores ``S`` (N, N), row s at mode s's point."""
        if self.n_modes == 1:
            return np.full(1, np.inf)
        ar = self._arange
        own = S[ar, ar]
        S2 = S.copy()
        S2[ar, ar] = -np.inf
        return own - S2.max(axis=1) - self.margin

    def picks(self, x_mod: np.ndarray, U: np.ndarray) -> np.ndarray:
        """For each mode s, whether the classifier picks s at x(t) with u(t) = ``U[s]``: (N,) bool."""
        return np.argmax(self.fast.scores(self.full_x(x_mod, U)), axis=1) == self._arange

    def feasible(self, x_mod: np.ndarray, s: int, us: np.ndarray, tol: float) -> bool:
        """Whether ``us`` meets mode ``s``'s constraint of (4.12) up to ``tol``."""
        sc = self.fast.scores1(self.full_x(x_mod, us[None, :])[0])
        if self.n_modes == 1:
            return True
        return bool(float(sc[s] - sc[self.others[s]].max() - self.margin) >= -tol)
