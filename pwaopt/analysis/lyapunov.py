"""Quadratic and piecewise-quadratic Lyapunov functions of PWA systems, by semidefinite programming.

For a :class:`~pwaopt.analysis.systems.PWASystem` ``z+ = A_i z + a_i`` on the cells
``X_i = {z : G_i z <= g_i}`` (equilibrium at 0) the search is for

.. math::

    V(z) = \\bar z^T \\bar P_i \\bar z, \\quad \\bar z = [z; 1], \\quad z \\in X_i,

with, following Johansson and Rantzer (IEEE TAC 43(4), 1998) in the
discrete-time form of Ferrari-Trecate, Cuzzola, Mignone and Morari
(Automatica 38(12), 2002), and the S-procedure on the cells:

* positivity: ``P_i - eps diag(I, 0) - E_i^T U_i E_i >= 0`` (PSD), where
  ``E_i zbar >= 0`` describes X_i (``E_i = [[-G_i, g_i], [0, 1]]``) and
  ``U_i >= 0`` elementwise, so that ``V(z) >= eps |z|^2`` on X_i;
* decrease, for every pair (i, j) such that a point of X_i can step into
  X_j (an LP decides): ``Abar_i^T P_j Abar_i - P_i + eps diag(I, 0) +
  E_ij^T W_ij E_ij <= 0`` with ``Abar_i = [[A_i, a_i], [0, 1]]`` and ``E_ij``
  describing ``{z in X_i : A_i z + a_i in X_j}``, so that
  ``V(z+) - V(z) <= -eps |z|^2``;
* cells that contain the equilibrium (I_0) have ``P_i = diag(P_i, 0)`` and
  only the homogeneous rows (``g = 0``) of their description in the
  S-procedure, so that ``V(0) = 0``.

``kind="common"``: one ``V(z) = z^T P z`` for all cells (``P >= eps I``,
decrease with the S-procedure); ``kind="piecewise"``: one ``P_i`` per cell.
V may be discontinuous across boundaries: the decrease conditions use the
P of the cell the successor lies in, as in the discrete-time theory.
``eps = 1`` fixes the scale (the conditions are homogeneous in the P's);
the objective is the smallest ``mu`` with every ``P_i <= mu I``.

Solved with cvxpy (Clarabel, else SCS), an optional dependency: install
``pwaopt[analysis]``.  A candidate from the solver is then checked without
trusting it: the multipliers are clipped to be non-negative and every
LMI block is recomputed with half the margin, ``eps / 2``, and its extreme
eigenvalue checked (numpy ``eigvalsh``); and trajectories from sampled
initial states are simulated and V must decrease by at least
``eps / 2 |z|^2`` at every step (within 1e-9 of V, with no absolute floor,
and a step whose required decrease is below that resolution fails), with
initial states also in every bounded cell; a sampled state or successor in
no cell fails the check (the LMIs say nothing outside the cells, which
must cover the state space).  Only a candidate that passes both is a
certificate (``result.certified``); otherwise the result says why it was
not found or not verified.  The transition LPs work on rows of unit norm
and drop a pair only where HiGHS proves it infeasible.  (Each of these was
a false certificate found by an audit on 2026-12-22: cells that do not
cover their successors, a second fixed point 1e-5 from the equilibrium,
rows of 1e15 whose LP failed.)
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pwaopt._validation import as_array, as_generator, check_choice, check_int, check_real
from pwaopt.analysis.systems import PWASystem, model_system
from pwaopt.exceptions import DataError

__all__ = ["KINDS", "LyapunovResult", "lyapunov", "transitions"]

logger = logging.getLogger(__name__)

KINDS: tuple[str, ...] = ("common", "piecewise")
#: Tolerance of the eigenvalue checks, relative to the largest |entry| of the block.
EIG_TOL: float = 1e-9
#: |g| below which a row of a cell description is homogeneous (passes through 0).
ZERO_TOL: float = 1e-9


@dataclass(frozen=True)
class LyapunovResult:
    """Outcome of :func:`lyapunov`.

    Attributes
    ----------
    kind : {"common", "piecewise"}
    found : bool
        The SDP solver returned a candidate.
    verified : bool
        The candidate passed the eigenvalue and trajectory checks.
    status : str
        ``"verified"``, or why no certificate was found / verified.
    P : tuple of ndarray
        ``(n+1, n+1)`` matrix per cell (all equal for ``"common"``); empty if not found.
    min_positivity_eig, max_decrease_eig : float
        Extremes over the recomputed LMI blocks (>= 0 and <= 0 for a certificate).
    sampled_steps, sampled_violations : int
        Steps of the sampled trajectories checked and those where V did not decrease enough.
    transitions : tuple of (int, int)
        The cell pairs (i, j) found possible.
    solver, solve_seconds
        cvxpy solver used and its time.
    system : PWASystem
    """

    kind: str
    found: bool
    verified: bool
    status: str
    P: tuple = field(default_factory=tuple)
    min_positivity_eig: float = float("nan")
    max_decrease_eig: float = float("nan")
    sampled_steps: int = 0
    sampled_violations: int = 0
    transitions: tuple = field(default_factory=tuple)
    solver: str = ""
    solve_seconds: float = 0.0
    system: Any = None
    eps: float = 1.0

    @property
    def certified(self) -> bool:
        """A verified Lyapunov certificate exists."""
        return self.found and self.verified

    def value(self, z: Any, cell: int | None = None) -> float:
        """V(z) for a point in shifted coordinates (its cell found if not given)."""
        if not self.P:
            raise ValueError(f"no Lyapunov function: {self.status}")
        z = np.asarray(z, dtype=float).reshape(-1)
        i = self.system.cell_of(z) if cell is None else cell
        zb = np.append(z, 1.0)
        return float(zb @ self.P[max(i, 0)] @ zb)


def _cell_rows(system: PWASystem, i: int, domain: tuple[np.ndarray, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray]:
    G, g = system.G[i], system.g[i]
    if domain is not None:
        n = system.n_states
        G = np.vstack((G, np.eye(n), -np.eye(n)))
        g = np.concatenate((g, domain[1], -domain[0]))
    return G, g


def _unit_rows(G: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The same set ``G z <= g`` with rows of unit norm (HiGHS fails on rows of 1e15 where 1 would do)."""
    norms = np.linalg.norm(G, axis=1)
    norms = np.where(norms > 0.0, norms, 1.0)
    return G / norms[:, None], g / norms


def _sample_box(system: PWASystem, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """``[-radius, radius]^n`` grown to hold every bounded extent of the cells (one LP per cell and side)."""
    from pwaopt.classifiers._lp import max_linear

    n = system.n_states
    lo, hi = np.full(n, -radius), np.full(n, radius)
    for G, g in (_unit_rows(G, g) for G, g in zip(system.G, system.g)):
        for k, e in enumerate(np.eye(n)):
            top, bottom = max_linear(e, G, g, on_failure=np.inf), -max_linear(-e, G, g, on_failure=np.inf)
            if np.isfinite(top):
                hi[k] = max(hi[k], top)
            if np.isfinite(bottom):
                lo[k] = min(lo[k], bottom)
    return lo, hi


def _cell_starts(system: PWASystem) -> list[np.ndarray]:
    """One initial state in every cell with an interior: its Chebyshev centre (ball radius capped at 1)."""
    from pwaopt.classifiers._lp import chebyshev

    starts = []
    for G, g in (_unit_rows(G, g) for G, g in zip(system.G, system.g)):
        radius, centre = chebyshev(G, g, on_failure=0.0)
        if centre is not None and radius > 0.0:
            starts.append(np.asarray(centre, dtype=float))
    return starts


def _contains_origin(g: np.ndarray) -> bool:
    return bool(np.all(g >= -ZERO_TOL))


def transitions(system: PWASystem, domain: tuple[np.ndarray, np.ndarray] | None = None) -> list[tuple[int, int]]:
    """Pairs (i, j) such that some z in cell i has A_i z + a_i in cell j (one LP each, HiGHS).

    A pair is left out only where HiGHS proves the LP infeasible; an LP it
    cannot solve (a numerical failure) keeps the pair, which adds a decrease
    condition and never a false certificate.
    """
    from scipy.optimize import linprog

    n = system.n_states
    out = []
    for i in range(system.n_cells):
        Gi, gi = _unit_rows(*_cell_rows(system, i, domain))
        for j in range(system.n_cells):
            Gj, gj = _unit_rows(*_cell_rows(system, j, domain))
            A_ub, b_ub = _unit_rows(np.vstack((Gi, Gj @ system.A[i])), np.concatenate((gi, gj - Gj @ system.a[i])))
            b_ub = b_ub + 1e-9 * (1.0 + np.abs(b_ub))
            res = linprog(np.zeros(n), A_ub=A_ub, b_ub=b_ub, bounds=[(None, None)] * n, method="highs")
            if res.status != 2:  # 2: proven infeasible
                out.append((i, j))
    return out


def _description(G: np.ndarray, g: np.ndarray, homogeneous_only: bool) -> np.ndarray:
    """Rows E with E zbar >= 0 on the set G z <= g (plus 1 >= 0 unless homogeneous)."""
    n = G.shape[1]
    if homogeneous_only:
        keep = np.abs(g) <= ZERO_TOL
        return np.hstack((-G[keep], np.zeros((int(keep.sum()), 1))))
    E = np.hstack((-G, g[:, None]))
    return np.vstack((E, np.append(np.zeros(n), 1.0)))


def lyapunov(
    system: Any,
    kind: str = "common",
    *,
    eps: float = 1.0,
    domain: Any = None,
    solver: str | None = None,
    n_trajectories: int = 40,
    n_steps: int = 60,
    sample_radius: float | None = None,
    random_state: Any = 0,
    max_iter: int = 200,
) -> LyapunovResult:
    """Search a common quadratic or piecewise-quadratic Lyapunov function (module docstring).

    Parameters
    ----------
    system : PWASystem or pwaopt.PWARX
        A PWA system (a PWARX model means :func:`model_system` with zero input).
    kind : {"common", "piecewise"}, default "common"
    eps : float, default 1.0
        Margin of the LMIs (scale).
    domain : (lower, upper), optional
        Box of shifted states, around the equilibrium, to which the cells
        are restricted: a local result, V decreases along every step that
        stays in the box (not an invariance of the box: a trajectory that
        leaves it is not covered, and the status says so).
    solver : str, optional
        A cvxpy solver name; default Clarabel, else SCS.
    n_trajectories, n_steps : int, default 40, 60
        Sampled trajectories of the check.
    sample_radius : float, optional
        Initial states uniform in ``[-R, R]^n`` around the equilibrium
        (default: the domain, else ``R = max(1, |z*|_inf)``).
    random_state : None, int or Generator, default 0
    max_iter : int, default 200
        Iteration limit of the SDP solver (Clarabel; 50 times that for SCS).

    Returns
    -------
    LyapunovResult

    Raises
    ------
    ImportError
        If cvxpy is missing (install ``pwaopt[analysis]``).
    TypeError
        If ``system`` is neither a PWASystem nor a PWARX model, or its
        classifier has no polyhedral regions.
    ValueError
        On bad options (a non-positive ``eps`` or ``sample_radius``, a
        ``domain`` that is not a finite box with lower < 0 < upper, a solver that
        cvxpy does not have), and for a PWARX model whose zero-input system
        has no equilibrium (:func:`~pwaopt.analysis.systems.model_system`:
        then there is no point to certify; give a PWASystem of another input).
        An LMI search that fails is not an error: the result's ``found`` is
        False and its ``status`` says why.
    """
    try:
        import cvxpy as cp
    except ImportError:
        raise ImportError(
            "pwaopt.analysis.lyapunov needs cvxpy (and an SDP solver such as Clarabel): "
            "pip install 'pwaopt[analysis]'"
        ) from None
    kind = check_choice(kind, "kind", KINDS)
    eps = check_real(eps, "eps", minimum=0.0, strict=True)
    n_trajectories = check_int(n_trajectories, "n_trajectories", minimum=1)
    n_steps = check_int(n_steps, "n_steps", minimum=1)
    max_iter = check_int(max_iter, "max_iter", minimum=1)
    if not isinstance(system, PWASystem):
        if hasattr(system, "theta_") and hasattr(system, "classifier_"):
            system = model_system(system)
        else:
            raise TypeError(f"system must be a PWASystem or a fitted PWARX model, got {type(system).__name__}")
    n, nc = system.n_states, system.n_cells
    if sample_radius is not None:
        sample_radius = check_real(sample_radius, "sample_radius", minimum=0.0, strict=True)
    dom = None
    if domain is not None:
        if not isinstance(domain, (tuple, list)) or len(domain) != 2:
            raise TypeError(f"domain must be a (lower, upper) pair, got {type(domain).__name__}")
        try:
            dom = tuple(np.broadcast_to(as_array(b, f"domain {side}", ndim=(0, 1)), (n,)).copy()
                        for b, side in zip(domain, ("lower", "upper")))
        except ValueError as exc:  # a DataError, or a bound of the wrong length
            raise DataError(f"domain: {exc} (the box needs {n} finite lower and upper bounds)") from None
        if np.any(dom[0] >= dom[1]):
            raise ValueError(f"domain: lower must be < upper, got {domain!r}")
        if not (np.all(dom[0] < 0.0) and np.all(dom[1] > 0.0)):
            raise ValueError(f"domain: the box of shifted states must hold the equilibrium (0) inside, got {domain!r}")
    pairs = transitions(system, dom)
    cells = [_cell_rows(system, i, dom) for i in range(nc)]
    origin = [_contains_origin(system.g[i]) and float(np.max(np.abs(system.a[i]), initial=0.0)) <= 1e-9 * (
        1.0 + float(np.max(np.abs(system.A[i]), initial=0.0))) for i in range(nc)]
    Abar = [np.block([[system.A[i], system.a[i][:, None]], [np.zeros((1, n)), np.ones((1, 1))]]) for i in range(nc)]
    D = np.zeros((n + 1, n + 1))
    D[:n, :n] = np.eye(n)
    # variables
    if kind == "common":
        Pc = cp.Variable((n, n), symmetric=True)
        Pbar = [cp.bmat([[Pc, np.zeros((n, 1))], [np.zeros((1, n)), np.zeros((1, 1))]])] * nc
    else:
        Pbar = []
        for i in range(nc):
            if origin[i]:
                Pi = cp.Variable((n, n), symmetric=True)
                Pbar.append(cp.bmat([[Pi, np.zeros((n, 1))], [np.zeros((1, n)), np.zeros((1, 1))]]))
            else:
                Pbar.append(cp.Variable((n + 1, n + 1), symmetric=True))
    cons = []
    pos_blocks: list[tuple[Any, np.ndarray | None, Any]] = []
    dec_blocks: list[tuple[int, int, np.ndarray | None, Any]] = []

    def sym(M: Any) -> Any:
        return 0.5 * (M + M.T)

    def extreme(M: np.ndarray, lowest: bool) -> float:
        # the padding row/column of a cell through the origin (all zero) carries no information
        M = 0.5 * (M + M.T)
        if not np.any(M[n]):
            M = M[:n, :n]
        ev = np.linalg.eigvalsh(M)
        return float(ev[0] if lowest else ev[-1])

    if kind == "common":
        cons.append(Pc - eps * np.eye(n) >> 0)
    else:
        for i in range(nc):
            E = _description(*cells[i], homogeneous_only=origin[i])
            U = cp.Variable((E.shape[0], E.shape[0]), symmetric=True) if E.shape[0] else None
            M = Pbar[i] - eps * D
            if U is not None:
                cons.append(U >= 0)
                M = M - E.T @ U @ E
            cons.append(sym(M) >> 0)
            pos_blocks.append((i, E, U))
    for i, j in pairs:
        Ei = _description(*cells[i], homogeneous_only=origin[i])
        Gj, gj = cells[j]
        succ = np.hstack((-Gj @ system.A[i], (gj - Gj @ system.a[i])[:, None]))
        if origin[i]:
            succ = succ[np.abs(succ[:, -1]) <= ZERO_TOL]
        E = np.vstack((Ei, succ))
        W = cp.Variable((E.shape[0], E.shape[0]), symmetric=True) if E.shape[0] else None
        M = Abar[i].T @ Pbar[j] @ Abar[i] - Pbar[i] + eps * D
        if W is not None:
            cons.append(W >= 0)
            M = M + E.T @ W @ E
        cons.append(sym(M) << 0)
        dec_blocks.append((i, j, E, W))
    mu = cp.Variable()
    for Pb in (Pbar[:1] if kind == "common" else Pbar):
        cons.append(sym(Pb) << mu * np.eye(n + 1))
    prob = cp.Problem(cp.Minimize(mu), cons)
    if solver is not None and str(solver).upper() not in cp.installed_solvers():
        raise ValueError(f"solver {solver!r} is not an installed cvxpy solver; installed: "
                         f"{', '.join(cp.installed_solvers())}")
    names = [solver] if solver else [s for s in ("CLARABEL", "SCS") if s in cp.installed_solvers()]
    if not names:
        raise ImportError("no SDP solver for cvxpy is installed: pip install clarabel (or 'pwaopt[analysis]')")
    start = time.perf_counter()
    status, used = "", ""
    for name in names:
        used = name
        opts = {"max_iter": max_iter} if name == "CLARABEL" else ({"max_iters": 50 * max_iter} if name == "SCS" else {})
        try:
            prob.solve(solver=name, **opts)
            status = str(prob.status)
        except cp.error.SolverError as exc:
            status = f"solver error: {exc}"
            continue
        if status in ("optimal", "optimal_inaccurate"):
            break
    seconds = time.perf_counter() - start
    base: dict[str, Any] = {"kind": kind, "transitions": tuple(pairs), "solver": used, "solve_seconds": seconds,
                            "system": system, "eps": eps}
    if status not in ("optimal", "optimal_inaccurate"):
        return LyapunovResult(found=False, verified=False, status=f"not found: the LMIs are {status}", **base)
    P = tuple(np.asarray(Pb.value if hasattr(Pb, "value") else Pb, dtype=float) for Pb in Pbar)
    P = tuple(0.5 * (M + M.T) for M in P)
    # --- independent check 1: eigenvalues of the blocks with eps/2 and clipped multipliers
    half = 0.5 * eps
    pos_eigs = []
    if kind == "common":
        pos_eigs.append(float(np.linalg.eigvalsh(P[0][:n, :n] - half * np.eye(n))[0]))
    else:
        for i, E, U in pos_blocks:
            M = P[i] - half * D
            if U is not None:
                Uv = np.maximum(np.asarray(U.value, dtype=float), 0.0)
                M = M - E.T @ (0.5 * (Uv + Uv.T)) @ E
            pos_eigs.append(extreme(M, True))
    dec_eigs = []
    for i, j, E, W in dec_blocks:
        M = Abar[i].T @ P[j] @ Abar[i] - P[i] + half * D
        if W is not None:
            Wv = np.maximum(np.asarray(W.value, dtype=float), 0.0)
            M = M + E.T @ (0.5 * (Wv + Wv.T)) @ E
        scale = 1.0 + float(np.max(np.abs(M), initial=0.0))
        dec_eigs.append(extreme(M, False) / scale)
    min_pos = min(pos_eigs) if pos_eigs else float("inf")
    max_dec = max(dec_eigs) if dec_eigs else float("-inf")
    eig_ok = min_pos >= -EIG_TOL and max_dec <= EIG_TOL
    # --- independent check 2: sampled trajectories
    rng = as_generator(random_state)
    if dom is not None:
        lo, hi = dom
    else:
        R = float(sample_radius) if sample_radius is not None else max(1.0, float(np.max(np.abs(system.equilibrium))))
        lo, hi = _sample_box(system, R)
    steps = viol = uncovered = 0
    # at the equilibrium up to rounding (of the sampled scale) a trajectory has arrived: no decrease is
    # left to check (a cell's affine term of 1e-16 would otherwise be a second fixed point there)
    arrived = 1e-12 * max(1.0, float(np.max(np.abs(lo))), float(np.max(np.abs(hi))))
    starts = [rng.uniform(lo, hi) for _ in range(n_trajectories)]
    if dom is None:  # with a domain box the cells are the box's parts, and its samples cover it
        starts += _cell_starts(system)
    for z in starts:
        for _ in range(n_steps):
            if float(np.max(np.abs(z))) <= arrived:
                break
            i = system.cell_of(z)
            if i < 0:
                uncovered += 1
                break
            z1, _ = system.step(z)
            if dom is not None and (np.any(z1 < lo) or np.any(z1 > hi)):
                break
            j = system.cell_of(z1)
            if j < 0:
                uncovered += 1
                break
            zb, zb1 = np.append(z, 1.0), np.append(z1, 1.0)
            v, v1 = float(zb @ P[i] @ zb), float(zb1 @ P[j] @ zb1)
            nz = float(z @ z)
            tol = 1e-9 * (abs(v) + abs(v1))  # relative only: the margin eps/2 |z|^2 may be tiny near 0
            steps += 1
            # a required decrease below V's rounding cannot be verified (a cell with an affine V near 0)
            if v1 - v > -half * nz + tol or v < half * nz - tol or half * nz <= tol:
                viol += 1
            z = z1
    verified = eig_ok and viol == 0 and uncovered == 0
    if verified:
        msg = "verified" + ("" if dom is None else " (decrease along the steps that stay in the domain box)")
    elif eig_ok and uncovered:
        msg = (f"found by {used} but not verified: {uncovered} sampled state(s) or successor(s) lie in no cell "
               "(a PWASystem's cells must cover the state space; the LMIs say nothing there)")
    elif not eig_ok:
        msg = (f"found by {used} but not verified: LMI eigenvalue check failed (min positivity {min_pos:.3g}, "
               f"max decrease {max_dec:.3g})")
    else:
        msg = f"found by {used} but not verified: V did not decrease on {viol} of {steps} sampled steps"
    return LyapunovResult(found=True, verified=verified, status=msg, P=P, min_positivity_eig=min_pos,
                          max_decrease_eig=max_dec, sampled_steps=steps, sampled_violations=viol, **base)
