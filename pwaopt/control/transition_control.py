"""Transition-aware one-step-ahead control (section 5.5.1).

Control (section 5.5.1)
-----------------------
With the switching signal known, the output of the switched linear system
(5.31)-(5.32) one step ahead is given exactly by the input-output model (5.39)
of the switching sequence of the last ``p`` instants,

.. math::

    y(t+1) = \\sum_{i=0}^{p-1} \\alpha_i\\, y(t-p+1+i)
             + \\sum_{i=0}^{p-1} \\beta_i\\, u(t-p+1+i),

with the coefficients of the sequence ``(sigma(t-p+1), ..., sigma(t))`` (the
key of :func:`pwaopt.transition.transition_models` shifted to end at ``t``).
The one-step-ahead law sets the right-hand side to the desired output
``y*(t+1)`` and solves for ``u(t)``; its coefficient is
``beta_{p-1} = C B_{sigma(t)}``:

.. math::

    u(t) = \\beta_{p-1}^{+} \\Big( y^*(t+1) - \\sum_{i=0}^{p-1} \\alpha_i\\, y(t-p+1+i)
           - \\sum_{i=0}^{p-2} \\beta_i\\, u(t-p+1+i) \\Big).

For N = 2 subsystems of order p = 2 in observable canonical form the four
laws are (5.67)-(5.70): the keys ``(0, 0)`` and ``(1, 1)`` give (5.67), (5.68),
the transition keys ``(0, 1)`` (switching from subsystem 1 to 2 at t) and
``(1, 0)`` give (5.69), (5.70). The *naive* controller of the thesis uses
only the N no-switching models ``(m, ..., m)`` with ``m = sigma(t)``.

``beta_{p-1}^+`` is the Moore-Penrose inverse; the law is exact when
``beta_{p-1}`` has full row rank ``r`` (``q >= r`` inputs, relative degree
one), which is checked.

The identification set-up of section 5.5.2 (:func:`np_model_setup`) is in
:mod:`pwaopt.transition.identification`; it is re-exported here, where pwaopt
0.1 had it, for one release.

Conventions: modes are numbered from 0; history before ``t = 0`` is zero
(``y(t) = 0``, ``u(t) = 0`` for ``t < 0``), which is exact for a system that
starts at rest, ``xi(0) = 0``, whatever modes are assumed before ``t = 0``.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pwaopt._validation import as_array, as_generator, check_int, check_real, divergence_bound, first_divergence
from pwaopt.exceptions import DataError, DivergenceWarning
from pwaopt.transition.identification import NpModelMatch, NpModelSetup, np_model_setup
from pwaopt.transition.linear import transition_models
from pwaopt.transition.model import TransitionModel
from pwaopt.transition.simulate import numeric_system

__all__ = [
    "NpModelMatch",
    "NpModelSetup",
    "TransitionControlResult",
    "TransitionController",
    "np_model_setup",
    "simulate_transition_control",
]

#: Relative tolerance of the full-row-rank test of ``beta_{p-1}``.
RANK_TOL = 1e-10


# ---------------------------------------------------------------------------
# Controller
# ---------------------------------------------------------------------------


def _check_models(
    models: Any, use_transitions: bool
) -> tuple[dict[tuple[int, ...], TransitionModel], int, int, int, int]:
    """Check a transition-model dictionary; return it with (N, p, r, q)."""
    if not isinstance(models, Mapping):
        raise TypeError(
            f"models must be a mapping {{switching sequence: TransitionModel}} as returned by "
            f"transition_models, got {type(models).__name__}"
        )
    if not models:
        raise DataError("models must hold at least one TransitionModel, got an empty mapping")
    out: dict[tuple[int, ...], TransitionModel] = {}
    for key, tm in models.items():
        if not isinstance(tm, TransitionModel):
            raise TypeError(f"models[{key!r}] must be a TransitionModel, got {type(tm).__name__}")
        if tm.is_symbolic:
            raise TypeError(
                f"models[{key!r}] is symbolic; substitute values with TransitionModel.numeric first"
            )
        if isinstance(key, (str, bytes)) or not isinstance(key, Sequence):
            raise TypeError(f"models keys must be switching sequences (tuples of modes), got {key!r}")
        out[tuple(int(k) for k in key)] = tm
    first = next(iter(out.values()))
    p, r, q = first.order, first.n_outputs, first.n_inputs
    for key, tm in out.items():
        if len(key) != p:
            raise DataError(
                f"models key {key} must be a switching sequence of p={p} modes; one output "
                f"matrix per subsystem (keys of p+1 modes) is not supported by the controller"
            )
        if tm.sequence != key:
            raise DataError(f"models[{key}] holds the model of sequence {tm.sequence}")
        if (tm.order, tm.n_outputs, tm.n_inputs) != (p, r, q):
            raise DataError(
                f"models[{key}] has order {tm.order}, {tm.n_outputs} output(s), {tm.n_inputs} "
                f"input(s); expected {p}, {r}, {q} like the first model"
            )
    n_modes = 1 + max(max(k) for k in out)
    needed = (
        list(itertools.product(range(n_modes), repeat=p))
        if use_transitions
        else [(m,) * p for m in range(n_modes)]
    )
    missing = [k for k in needed if k not in out]
    if missing:
        what = "all N**p switching sequences" if use_transitions else "the N no-switching sequences"
        raise DataError(
            f"models must hold {what} of N={n_modes} modes and order p={p}; missing "
            f"{missing[:6]}{' ...' if len(missing) > 6 else ''}"
        )
    return out, n_modes, p, r, q


def _gain_inverse(tm: TransitionModel, tol: float) -> np.ndarray:
    """Pseudo-inverse of ``beta_{p-1}`` after checking it has full row rank r."""
    b = np.asarray(tm.beta[-1], dtype=float)
    r = b.shape[0]
    s = np.linalg.svd(b, compute_uv=False)
    if s.size < r or s[0] == 0.0 or s[r - 1] <= tol * s[0]:
        raise DataError(
            f"the transition model of sequence {tm.sequence} has input gain beta_{tm.order - 1} "
            f"= C B_sigma(t) = {np.array2string(b, precision=4)} without full row rank {r}: "
            f"u(t) cannot assign y(t+1), so one-step-ahead control (5.67)-(5.70) is not possible "
            f"(relative degree > 1 or fewer inputs than outputs)"
        )
    return np.linalg.pinv(b)


class TransitionController:
    """One-step-ahead controller of a switched linear system with known switching, (5.67)-(5.70).

    Stepped once per sample by :meth:`control`. At time t it picks the
    input-output model of the switching sequence ``(sigma(t-p+1), ..., sigma(t))``
    (``use_transitions=True``) or the no-switching model of ``sigma(t)``
    (``use_transitions=False``, the thesis's N controllers) and solves it for
    the ``u(t)`` that makes ``y(t+1)`` equal the desired output.

    Parameters
    ----------
    models : mapping
        ``{(sigma(t), ..., sigma(t+p-1)): TransitionModel}`` as returned by
        :func:`pwaopt.transition.transition_models` (exact models) or built
        from identified ones (:meth:`NpModelSetup.match`). With
        ``use_transitions=False`` only the N keys ``(m, ..., m)`` are needed.
    use_transitions : bool, default True
        Use the transition models at switching instants (N**p controllers)
        or only the N no-switching models.
    tol : float, default 1e-10
        Relative singular-value tolerance of the full-row-rank check of the
        input gains ``beta_{p-1}``.

    Attributes
    ----------
    n_modes, order, n_outputs, n_inputs : int
        N, p, r, q.

    Raises
    ------
    TypeError
        If ``models`` is not a mapping of numeric TransitionModels.
    DataError
        If sequences are missing, orders or sizes disagree, or an input gain
        used by the controller lacks full row rank.

    Examples
    --------
    >>> import pwaopt as po
    >>> plant = po.models.get("ss-5.20")
    >>> ctrl = TransitionController.from_system(plant.As, plant.Bs, plant.C)
    >>> u0 = ctrl.control(y=0.0, sigma=1, reference_next=1.0)  # u(0) for y(1) = 1
    """

    def __init__(
        self, models: Mapping[tuple[int, ...], TransitionModel], *, use_transitions: bool = True,
        tol: float = RANK_TOL,
    ) -> None:
        if not isinstance(use_transitions, bool):
            raise TypeError(f"use_transitions must be a bool, got {type(use_transitions).__name__}")
        tol = check_real(tol, "tol", minimum=0.0)
        checked, N, p, r, q = _check_models(models, use_transitions)
        self.use_transitions = use_transitions
        self.n_modes, self.order, self.n_outputs, self.n_inputs = N, p, r, q
        keys = checked if use_transitions else {(m,) * p: None for m in range(N)}
        self._alpha = {k: np.hstack([np.asarray(a, float) for a in checked[k].alpha]) for k in keys}
        self._beta = {
            k: np.hstack([np.asarray(b, float) for b in checked[k].beta[:-1]])
            if p > 1 else np.zeros((r, 0))
            for k in keys
        }
        self._gain_inv = {k: _gain_inverse(checked[k], tol) for k in keys}
        self.reset()

    @classmethod
    def from_system(
        cls, As: Any, Bs: Any, C: Any, *, use_transitions: bool = True, tol: float = RANK_TOL
    ) -> TransitionController:
        """Controller from the exact transition models of ``(As, Bs, C)``, (5.39).

        Parameters
        ----------
        As, Bs, C
            As for :func:`pwaopt.transition.transition_models` (a common C).
        use_transitions, tol
            As for the constructor.
        """
        return cls(transition_models(As, Bs, C), use_transitions=use_transitions, tol=tol)

    def reset(self) -> None:
        """Forget the past: outputs and inputs before the next step are zero."""
        p = self.order
        self._y_hist = np.zeros((p, self.n_outputs))  # y(t-p+1), ..., y(t)
        self._u_hist = np.zeros((max(p - 1, 0), self.n_inputs))  # u(t-p+1), ..., u(t-1)
        self._sigma_hist: list[int] | None = None  # sigma(t-p+1), ..., sigma(t)
        self.last_sequence_: tuple[int, ...] | None = None

    def sequence(self, sigma: int) -> tuple[int, ...]:
        """Key of the model used at a step with current mode ``sigma``.

        ``(sigma(t-p+1), ..., sigma(t))`` with transitions, ``(sigma,) * p``
        without; before ``t = p - 1`` the missing past modes are taken equal
        to ``sigma(0)`` (exact when the system starts at rest).
        """
        sigma = self._check_mode(sigma)
        if not self.use_transitions:
            return (sigma,) * self.order
        past = self._sigma_hist if self._sigma_hist is not None else [sigma] * self.order
        return tuple(past[1:] + [sigma])

    def _check_mode(self, sigma: Any) -> int:
        sigma = check_int(sigma, "sigma", minimum=0)
        if sigma >= self.n_modes:
            raise DataError(f"sigma must be a mode in 0..{self.n_modes - 1}, got {sigma}")
        return sigma

    def _vector(self, value: Any, name: str, width: int) -> np.ndarray:
        arr = as_array(value, name, ndim=(0, 1)).reshape(-1)
        if arr.shape != (width,):
            raise DataError(f"{name} must have shape ({width},) (or be a scalar when 1), got {np.shape(value)}")
        return arr

    def control(self, y: Any, sigma: int, reference_next: Any) -> np.ndarray:
        """Input u(t) of the one-step-ahead law, and advance one step.

        Parameters
        ----------
        y : float or array_like, shape (r,)
            Measured output y(t).
        sigma : int
            Active mode sigma(t) (from 0), known.
        reference_next : float or array_like, shape (r,)
            Desired output ``y*(t+1)``.

        Returns
        -------
        numpy.ndarray, shape (q,)
            ``u(t)``; the model's key is stored in ``last_sequence_``.
        """
        yt = self._vector(y, "y", self.n_outputs)
        rn = self._vector(reference_next, "reference_next", self.n_outputs)
        key = self.sequence(sigma)
        s = key[-1]
        self._y_hist = np.vstack([self._y_hist[1:], yt[None, :]])
        if self._sigma_hist is None:
            self._sigma_hist = [s] * self.order
        self._sigma_hist = self._sigma_hist[1:] + [s]
        free = self._alpha[key] @ self._y_hist.reshape(-1)
        if self.order > 1:
            free = free + self._beta[key] @ self._u_hist.reshape(-1)
        u = self._gain_inv[key] @ (rn - free)
        if self.order > 1:
            self._u_hist = np.vstack([self._u_hist[1:], u[None, :]])
        self.last_sequence_ = key
        return u


# ---------------------------------------------------------------------------
# Closed-loop simulation
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class TransitionControlResult:
    """Closed loop of a switched linear system under one-step-ahead control.

    Attributes
    ----------
    y : ndarray, shape (T,) or (T, r)
        True outputs ``y(t) = C xi(t)``, ``y[0]`` from the initial state.
    y_measured : ndarray, like ``y``
        Outputs seen by the controller (``y`` plus measurement noise).
    u : ndarray, shape (T,) or (T, q)
        Inputs; ``u[t]`` aims at ``y[t+1] = reference[t+1]`` (the last one at
        ``reference[T-1]``, held).
    error : ndarray, like ``y``
        Tracking error ``reference - y``; ``error[0]`` is set by the initial
        state alone.
    reference : ndarray, like ``y``
        Desired outputs, ``reference[t]`` for ``y[t]``.
    sigma : ndarray of int, shape (T,)
        Switching signal.
    sequences : ndarray of int, shape (T, p)
        Key of the model the controller used at each step.
    use_transitions : bool
        Whether the transition models were used.
    diverged_at : int or None
        First sample whose measured output left the divergence bound (the
        rule of :mod:`pwaopt.control.closed_loop`: 1e3 times the largest of
        ``max |reference|`` and ``|y(0)|``), ``None`` if none did; a
        :class:`~pwaopt.exceptions.DivergenceWarning` names it and the run
        stopped there: ``y`` and ``y_measured`` are NaN after it, ``u`` and
        ``error`` from it on (``sequences`` -1), and :meth:`rms` is inf.
    """

    y: np.ndarray
    y_measured: np.ndarray
    u: np.ndarray
    error: np.ndarray
    reference: np.ndarray
    sigma: np.ndarray
    sequences: np.ndarray
    use_transitions: bool
    diverged_at: int | None = None

    def rms(self, start: int = 1) -> float:
        """Root-mean-square tracking error over ``t >= start`` (default 1); inf for a diverged run."""
        start = check_int(start, "start", minimum=0)
        e = np.asarray(self.error)[start:]
        if e.size == 0:
            raise DataError(f"start={start} leaves no sample of the {len(self.error)}")
        if self.diverged_at is not None:
            return float("inf")
        return float(np.sqrt(np.mean(e**2)))


def simulate_transition_control(
    As: Any,
    Bs: Any,
    C: Any,
    reference: Any,
    sigma: Any,
    *,
    use_transitions: bool = True,
    models: Mapping[tuple[int, ...], TransitionModel] | None = None,
    noise: float = 0.0,
    x0: Any = None,
    random_state: Any = None,
) -> TransitionControlResult:
    """Simulate the switched system (5.31)-(5.32) under one-step-ahead control, section 5.5.1.

    At each t, the controller reads ``y(t)`` (plus measurement noise) and the
    known ``sigma(t)``, picks the model of ``(sigma(t-p+1), ..., sigma(t))``
    (or of ``sigma(t)`` alone) and applies the ``u(t)`` that makes the model's
    ``y(t+1)`` equal ``reference[t+1]``; then
    ``xi(t+1) = A_sigma(t) xi(t) + B_sigma(t) u(t)``.

    Parameters
    ----------
    As, Bs, C
        The switched system, as for :func:`pwaopt.transition.transition_models`
        (numeric, one common C).
    reference : array_like, shape (T,) or (T, r)
        Desired outputs, ``reference[t]`` for ``y(t)`` (e.g.
        :func:`pwaopt.signals.square_wave`).
    sigma : array_like of int, shape (T,)
        Switching signal sigma(t), modes from 0, known to the controller.
    use_transitions : bool, default True
        N**p controllers (transition-aware) or the N no-switching ones,
        (5.67)-(5.68) against (5.67)-(5.70).
    models : mapping, optional
        The controller's models (e.g. identified ones); by default the exact
        transition models of ``(As, Bs, C)``.
    noise : float, default 0.0
        Standard deviation of white Gaussian measurement noise added to the
        output the controller sees (the thesis's variance 0.0011 is
        ``noise = sqrt(0.0011)``).
    x0 : array_like, shape (p,), optional
        Initial state, zero by default. A nonzero one makes the first p-1
        steps inexact (the controller assumes zero history).
    random_state : int, Generator or None
        Source of the measurement noise.

    Returns
    -------
    TransitionControlResult

    Raises
    ------
    DataError
        If the shapes disagree, sigma holds modes out of range, or an input
        gain ``C B_i`` lacks full row rank.
    UnobservableError
        If the system is not uniformly observable (Assumption 5.1).

    Warns
    -----
    DivergenceWarning
        When the measured output leaves the divergence bound (the
        controller's models do not fit the switching, or the inverse of the
        switching sequence is unstable and float rounding grows with the
        input); the run stops there and ``diverged_at`` names the sample.
    """
    if models is None:
        models = transition_models(As, Bs, C)
    ctrl = TransitionController(models, use_transitions=use_transitions)
    A, B, Cs, per_mode = numeric_system(As, Bs, C)
    if per_mode:
        raise DataError("C must be one output matrix common to the subsystems, (5.32)")
    n, q, r = A[0].shape[0], B[0].shape[1], Cs[0].shape[0]
    if (len(A), n, q, r) != (ctrl.n_modes, ctrl.order, ctrl.n_inputs, ctrl.n_outputs):
        raise DataError(
            f"models (N={ctrl.n_modes}, p={ctrl.order}, r={ctrl.n_outputs}, q={ctrl.n_inputs}) do "
            f"not fit the system (N={len(A)}, p={n}, r={r}, q={q})"
        )
    ref = as_array(reference, "reference", ndim=(1, 2))
    ref2 = ref.reshape(-1, 1) if ref.ndim == 1 else ref
    if ref2.shape[1] != r:
        raise DataError(f"reference must have shape (T,) or (T, {r}) for r={r} outputs, got {ref.shape}")
    T = ref2.shape[0]
    if T < 1:
        raise DataError("reference must hold at least one sample, got 0")
    sig = as_array(sigma, "sigma", ndim=1)
    if sig.shape != (T,):
        raise DataError(f"sigma must have shape ({T},) like reference, got {sig.shape}")
    if np.any(sig != np.round(sig)) or np.any(sig < 0) or np.any(sig >= ctrl.n_modes):
        raise DataError(f"sigma must hold integer modes in 0..{ctrl.n_modes - 1}")
    sig = sig.astype(int)
    noise = check_real(noise, "noise", minimum=0.0)
    rng = as_generator(random_state)
    x = np.zeros(n) if x0 is None else as_array(x0, "x0", ndim=1)
    if x.shape != (n,):
        raise DataError(f"x0 must have shape ({n},), got {x.shape}")
    ys = np.empty((T, r))
    ym = np.empty((T, r))
    us = np.empty((T, q))
    keys = np.empty((T, ctrl.order), dtype=int)
    e = rng.standard_normal((T, r)) * noise if noise > 0 else np.zeros((T, r))
    ys[:], ym[:], us[:], keys[:] = np.nan, np.nan, np.nan, -1
    bound = divergence_bound(ref2, Cs[0] @ x + e[0])  # from the reference and the first measured output
    diverged_at = None
    for t in range(T):
        s = int(sig[t])
        ys[t] = Cs[0] @ x
        ym[t] = ys[t] + e[t]
        if first_divergence(ym[t], bound) is not None:  # the rule of closed_loop, on the measured output
            diverged_at = t
            warnings.warn(
                f"the closed loop diverged at sample t={t}: |y(t)| = {np.abs(ym[t]).max():.3g} exceeds the bound "
                f"{bound:.3g} (1e3 x max(|reference|, |y(0)|)); largest |u| before it "
                f"{np.abs(us[:t]).max() if t else 0.0:.3g}; the run stops (y after t={t} and u from t={t} on are NaN)",
                DivergenceWarning, stacklevel=2,
            )
            break
        us[t] = ctrl.control(ym[t], s, ref2[min(t + 1, T - 1)])
        keys[t] = ctrl.last_sequence_
        x = A[s] @ x + B[s] @ us[t]

    def shape(a: np.ndarray) -> np.ndarray:
        return a[:, 0].copy() if a.shape[1] == 1 else a

    err = ref2 - ys
    if diverged_at is not None:
        err[diverged_at:] = np.nan
    return TransitionControlResult(
        y=shape(ys), y_measured=shape(ym), u=shape(us), error=shape(err),
        reference=shape(ref2.copy()), sigma=sig, sequences=keys, use_transitions=use_transitions,
        diverged_at=diverged_at,
    )
