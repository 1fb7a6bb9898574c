"""Autonomous piecewise-affine (PWA) systems built from identified PWARX models.

A :class:`PWASystem` is, in coordinates shifted to an equilibrium,

.. math::

    z(t+1) = A_i z(t) + a_i \\qquad \\text{for } z(t) \\in \\mathcal X_i = \\{z : G_i z \\le g_i\\},

one cell ``i`` per polyhedral piece of the model's partition (thesis (4.1),
(4.5): the regions cover the space and meet on boundaries).  Two ways of
closing a PWARX model give one (thesis section 6.2, items 3 and 4):

* :func:`model_system`: the model under a constant input ``u(t) = u0``
  (zero by default); the state is ``z = [y(t), ..., y(t-na+1)]``;
* :func:`closed_loop_system`: a Classifier II model (x~(t), Method V of
  section 4.3.5) under the weighted one-step-ahead law (4.10) of the active
  mode with a constant reference ``r``.  Mode s is picked from
  ``x~(t) = z``, known before u(t), and (4.10) is affine in ``z``::

      u(t) = g_s (r - R_s z - c_s),   g_s = b_s / (b_s^T b_s + lambda)

  so the closed loop on ``z = x~(t) = [y(t..t-na+1), u(t-1..t-nb+1)]`` is PWA
  on the classifier's own regions.  Input bounds and rate limits are not
  part of it (the law is unsaturated).

Both need polyhedral regions (``classifier.regions()``) and are stored
around an equilibrium ``z*`` (``equilibrium``): the first fixed point
``z* = A_i z* + a_i`` of a cell that lies in that cell.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pwaopt._validation import as_array, check_int, check_real
from pwaopt.control.checks import check_model
from pwaopt.exceptions import DataError

__all__ = ["PWASystem", "closed_loop_system", "model_system"]

#: Tolerance of the membership test of a point in a cell.
MEMBER_TOL: float = 1e-9


@dataclass(frozen=True)
class PWASystem:
    """``z(t+1) = A[i] z + a[i]`` on the cells ``G[i] z <= g[i]``, shifted so that the equilibrium is 0.

    Attributes
    ----------
    A : ndarray of shape (n_cells, n, n)
    a : ndarray of shape (n_cells, n)
    G : tuple of ndarray, each of shape (m_i, n)
    g : tuple of ndarray, each of shape (m_i,)
    mode : ndarray of int, shape (n_cells,)
        The PWARX mode (from 0) of each cell.
    equilibrium : ndarray of shape (n,)
        ``z*`` in the original coordinates (the state is ``z* + z``).
    state_names : tuple of str
    description : str
    """

    A: np.ndarray
    a: np.ndarray
    G: tuple
    g: tuple
    mode: np.ndarray
    equilibrium: np.ndarray
    state_names: tuple = field(default_factory=tuple)
    description: str = ""

    def __post_init__(self) -> None:
        A = np.asarray(self.A, dtype=float)
        a = np.asarray(self.a, dtype=float)
        if A.ndim != 3 or A.shape[1] != A.shape[2]:
            raise DataError(f"A must have shape (n_cells, n, n), got {A.shape}")
        n_cells, n = A.shape[0], A.shape[1]
        if a.shape != (n_cells, n):
            raise DataError(f"a must have shape ({n_cells}, {n}), got {a.shape}")
        G = tuple(np.asarray(Gi, dtype=float) for Gi in self.G)
        if any(Gi.ndim != 2 or Gi.shape[1] != n for Gi in G):
            raise DataError(f"every cell's G must be a matrix of {n} columns (rows G_i z <= g_i), got shapes "
                            f"{[Gi.shape for Gi in G]}")
        g = tuple(np.asarray(gi, dtype=float).reshape(-1) for gi in self.g)
        if n_cells < 1:
            raise DataError("a PWA system needs at least one cell")
        if len(G) != n_cells or len(g) != n_cells or any(Gi.shape[0] != gi.size for Gi, gi in zip(G, g)):
            raise DataError("G and g must hold one (m_i, n) matrix and (m_i,) vector per cell")
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(a))):
            raise DataError("A and a must be finite")
        if not all(np.all(np.isfinite(Gi)) and np.all(np.isfinite(gi)) for Gi, gi in zip(G, g)):
            raise DataError("G and g must be finite (a cell's rows G_i z <= g_i)")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "G", G)
        object.__setattr__(self, "g", g)
        mode, eq = np.asarray(self.mode), np.asarray(self.equilibrium, dtype=float)
        if mode.size != n_cells or not np.issubdtype(mode.dtype, np.integer):
            raise DataError(f"mode must hold one integer mode per cell ({n_cells}), got {mode!r}")
        if eq.size != n or not np.all(np.isfinite(eq)):
            raise DataError(f"equilibrium must be a finite vector of {n} entries, got {eq!r}")
        object.__setattr__(self, "mode", mode.astype(int).reshape(n_cells))
        object.__setattr__(self, "equilibrium", eq.reshape(n))

    @property
    def n_states(self) -> int:
        return int(self.A.shape[1])

    @property
    def n_cells(self) -> int:
        return int(self.A.shape[0])

    def cell_of(self, z: np.ndarray) -> int:
        """The first cell containing ``z`` (shifted coordinates), -1 if none."""
        for i in range(self.n_cells):
            if np.all(self.G[i] @ z <= self.g[i] + MEMBER_TOL * (1.0 + np.abs(self.g[i]))):
                return i
        return -1

    def step(self, z: np.ndarray) -> tuple[np.ndarray, int]:
        """``(z(t+1), cell)``; a point in no cell (a gap left by rounding) keeps the nearest cell's law."""
        i = self.cell_of(z)
        if i < 0:
            viol = [float(np.max(self.G[k] @ z - self.g[k], initial=-np.inf)) for k in range(self.n_cells)]
            i = int(np.argmin(viol))
        return self.A[i] @ z + self.a[i], i

    def simulate(self, z0: Any, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
        """Trajectory ``(Z, cells)``: Z of shape (n_steps + 1, n) from ``z0`` (shifted coordinates).

        Raises
        ------
        DataError
            If ``z0`` is not a finite vector of ``n`` entries.
        TypeError, ValueError
            If ``n_steps`` is not an integer >= 0.
        """
        n_steps = check_int(n_steps, "n_steps", minimum=0)
        z = np.asarray(z0, dtype=float)
        if z.size != self.n_states or not np.all(np.isfinite(z)):
            raise DataError(f"z0 must be a finite vector of {self.n_states} entries, got {z0!r}")
        z = z.reshape(self.n_states)
        Z = np.empty((n_steps + 1, self.n_states))
        cells = np.empty(n_steps + 1, dtype=int)
        Z[0] = z
        for t in range(n_steps):
            Z[t + 1], cells[t] = self.step(Z[t])
        cells[n_steps] = self.cell_of(Z[n_steps])
        return Z, cells


def _pieces(classifier: Any) -> list[tuple[int, np.ndarray, np.ndarray]]:
    if not getattr(classifier, "is_polyhedral", False) or not callable(getattr(classifier, "regions", None)):
        kind = getattr(classifier, "kind", type(classifier).__name__)
        raise TypeError(
            f"a PWA system needs polyhedral regions (classifier.regions()); the model's classifier {kind!r} "
            "has none: identify the model with classifier='logistic', 'linear-svm' or another polyhedral kind"
        )
    out = []
    for s, plist in enumerate(classifier.regions()):
        for G, g in plist:
            g = np.asarray(g, dtype=float).reshape(-1)
            out.append((s, np.asarray(G, dtype=float).reshape(g.size, -1), g))
    return out


def _shifted(A: list, a: list, G: list, g: list, modes: list, z_star: np.ndarray, names: tuple,
             description: str) -> PWASystem:
    A = np.array(A)
    a = np.array([ai + Ai @ z_star - z_star for Ai, ai in zip(A, a)])
    gs = [gi - Gi @ z_star for Gi, gi in zip(G, g)]
    return PWASystem(A, a, tuple(G), tuple(gs), np.array(modes), z_star, names, description)


def _equilibrium(A: list, a: list, G: list, g: list) -> np.ndarray:
    """The first fixed point ``z = A_i z + a_i`` of a cell ``i`` that lies in that cell."""
    found = []
    for Ai, ai, Gi, gi in zip(A, a, G, g):
        M = np.eye(Ai.shape[0]) - Ai
        if abs(np.linalg.det(M)) < 1e-12:
            continue
        z = np.linalg.solve(M, ai)
        found.append(np.round(z, 4).tolist())
        if np.all(Gi @ z <= gi + 1e-9 * (1.0 + np.abs(gi))):
            return z
    raise ValueError(
        "the PWA system has no equilibrium: no cell's fixed point lies in that cell "
        f"(fixed points of the cells: {found})"
    )


def _hard_affine(model: Any) -> Any:
    """``model``, refused if the PWA system of its submodels and regions would not be the model itself."""
    from pwaopt.pwarx.smooth import SmoothPWARX

    if isinstance(model, SmoothPWARX):
        raise TypeError("the analysis is of hard PWA systems: a SmoothPWARX mixes its submodels; analyse its "
                        "hard limit (model.to_pwarx()) and say so")
    limits = getattr(model, "output_limits", None)
    if limits is not None and any(v is not None and np.isfinite(v) for v in limits):
        raise ValueError(f"the model saturates its output (output_limits={limits}), which its PWA system of "
                         "affine submodels does not: the analysis would be of another model")
    return model


def model_system(model: Any, u: float | Any = 0.0) -> PWASystem:
    """The PWARX model under a constant input, as a PWA system in ``z = [y(t), ..., y(t-na+1)]``.

    Parameters
    ----------
    model : pwaopt.PWARX
        Fitted, with a polyhedral classifier and ``na >= 1``.
    u : float or array_like of shape (n_u,), default 0.0
        The constant input.

    Raises
    ------
    TypeError
        If the classifier has no polyhedral regions, or the model is a
        SmoothPWARX (its gate mixes the submodels).
    ValueError
        If ``na == 0``, no mode has a fixed point in its own region, or the
        model has ``output_limits`` (its saturation is not in the system).
    """
    theta, classifier, na, nb, regressor, n_u = check_model(_hard_affine(model))
    if na < 1:
        raise ValueError("model_system needs na >= 1 (the outputs are the state)")
    u_arr = as_array(u, "u", ndim=(0, 1))
    if u_arr.size not in (1, n_u):
        raise DataError(f"u must be a number or hold the model's {n_u} input(s), got shape {u_arr.shape}")
    u0 = np.broadcast_to(u_arr.reshape(-1), (n_u,)).copy()
    n_x = na + nb * n_u
    cidx = np.arange(n_x) if regressor == "standard" else np.concatenate((np.arange(na), np.arange(na + n_u, n_x)))
    A_list, a_list, G_list, g_list, modes = [], [], [], [], []
    for s, Gp, gp in _pieces(classifier):
        Gx = np.zeros((Gp.shape[0], n_x))
        Gx[:, cidx] = Gp
        # x = [z, u0 repeated nb times]
        u_part = np.tile(u0, nb)
        G_list.append(Gx[:, :na])
        g_list.append(gp - Gx[:, na:] @ u_part)
        Ai = np.zeros((na, na))
        Ai[0] = theta[s, :na]
        Ai[1:, :-1] = np.eye(na - 1)
        ai = np.zeros(na)
        ai[0] = float(theta[s, na:n_x] @ u_part + theta[s, -1])
        A_list.append(Ai)
        a_list.append(ai)
        modes.append(s)
    z_star = _equilibrium(A_list, a_list, G_list, g_list)
    names = tuple(f"y(t-{k})" if k else "y(t)" for k in range(na))
    return _shifted(A_list, a_list, G_list, g_list, modes, z_star, names,
                    f"PWARX model under constant input u = {u0.tolist()}")


def closed_loop_system(model: Any, reference: float, lam: float = 0.0) -> PWASystem:
    """A Classifier II model under the law (4.10) of its active mode (Method V) with constant r.

    Parameters
    ----------
    model : pwaopt.PWARX
        Fitted with ``regressor="modified"``, a polyhedral classifier and one input.
    reference : float
        The constant reference r.
    lam : float, default 0.0
        lambda of (4.10); 0 gives the one-step-ahead law (4.9).

    Returns
    -------
    PWASystem
        In ``z = x~(t) = [y(t..t-na+1), u(t-1..t-nb+1)]``, around its equilibrium
        (``[r, .., r, u*, .., u*]`` for lambda = 0; with lambda > 0 the law leaves an offset).

    Raises
    ------
    TypeError
        For a SmoothPWARX (as :func:`model_system`).
    ValueError
        For a Classifier I model (the mode then depends on u(t): use
        :func:`model_system` or a Classifier II model), several inputs, no
        equilibrium, or ``output_limits`` (as :func:`model_system`).
    """
    theta, classifier, na, nb, regressor, n_u = check_model(_hard_affine(model))
    if regressor != "modified":
        raise ValueError(
            "closed_loop_system needs a Classifier II model (regressor='modified', Method V): with "
            "Classifier I the mode depends on u(t) itself and the closed loop is not a PWA system on the "
            "classifier's regions"
        )
    if n_u != 1:
        raise ValueError(f"closed_loop_system handles one input, the model has n_u={n_u}")
    r = check_real(reference, "reference")
    lam = check_real(lam, "lam", minimum=0.0)
    n = na + nb - 1  # z = x~(t)
    A_list, a_list, G_list, g_list, modes = [], [], [], [], []
    for s, Gp, gp in _pieces(classifier):
        a_y = theta[s, :na]
        b0 = float(theta[s, na])
        b_past = theta[s, na + 1: na + nb]
        c = float(theta[s, -1])
        den = b0 * b0 + lam
        gain = b0 / den if den > 0 else 0.0
        # u(t) = gain (r - a_y.y - b_past.u_past - c) = K z + k
        K = -gain * np.concatenate((a_y, b_past))
        k = gain * (r - c)
        Ai = np.zeros((n, n))
        ai = np.zeros(n)
        # y(t+1) = a_y.y + b0 u + b_past.u_past + c
        Ai[0] = np.concatenate((a_y, b_past)) + b0 * K
        ai[0] = b0 * k + c
        for j in range(1, na):
            Ai[j, j - 1] = 1.0
        if nb > 1:
            Ai[na] = K  # new u(t-1) := u(t)
            ai[na] = k
            for j in range(na + 1, n):
                Ai[j, j - 1] = 1.0
        A_list.append(Ai)
        a_list.append(ai)
        G_list.append(Gp)
        g_list.append(gp)
        modes.append(s)
    z_star = _equilibrium(A_list, a_list, G_list, g_list)
    names = tuple([f"y(t-{k})" if k else "y(t)" for k in range(na)] + [f"u(t-{k})" for k in range(1, nb)])
    return _shifted(A_list, a_list, G_list, g_list, modes, z_star, names,
                    f"Method V closed loop, law (4.10) with lambda = {lam:g}, reference r = {r:g}")
