"""Simulation of a switched linear system (5.31)-(5.32) and the check of its transition models against it."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pwaopt._validation import as_array, as_signal, check_int
from pwaopt.exceptions import DataError
from pwaopt.transition.linear import parse_system
from pwaopt.transition.model import TransitionModel

__all__ = ["numeric_system", "simulate_switched", "verify_transition_models"]


def numeric_system(As: Any, Bs: Any, C: Any) -> tuple[list, list, list, bool]:
    sys = parse_system(As, Bs, C, False)
    A = [np.array(m, dtype=float) for m in sys.As]
    B = [np.array(m, dtype=float) for m in sys.Bs]
    Cs = [np.array(m, dtype=float) for m in sys.Cs]
    return A, B, Cs, sys.per_mode_output


def _simulate(A: list, B: list, Cs: list, per_mode: bool, u: np.ndarray, sigma: np.ndarray,
              x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    T = u.shape[0]
    x = np.empty((T + 1, A[0].shape[0]))
    y = np.empty((T, Cs[0].shape[0]))
    x[0] = x0
    for t in range(T):
        s = int(sigma[t])
        y[t] = (Cs[s] if per_mode else Cs[0]) @ x[t]
        x[t + 1] = A[s] @ x[t] + B[s] @ u[t]
    return y, x


def simulate_switched(
    As: Any,
    Bs: Any,
    C: Any,
    u: Any,
    sigma: Any,
    x0: Any = None,
    *,
    return_state: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Simulate the switched linear system (5.31)-(5.32).

    ``y(t) = C xi(t)`` (or ``C_{sigma(t)} xi(t)``) and
    ``xi(t+1) = A_{sigma(t)} xi(t) + B_{sigma(t)} u(t)`` for t = 0..T-1.

    Parameters
    ----------
    As, Bs, C
        As for :func:`transition_models` (numeric).
    u : array_like, shape (T,) or (T, q)
        Inputs.
    sigma : array_like of int, shape (T,)
        Active mode at each time, numbered from 0.
    x0 : array_like, shape (p,), optional
        Initial state; zero by default.
    return_state : bool, default False
        Also return the states.

    Returns
    -------
    y : numpy.ndarray, shape (T, r)
        Outputs on the time axis of ``u`` (``y[0]`` from ``x0``).
    x : numpy.ndarray, shape (T + 1, p)
        States ``xi(0), ..., xi(T)``, only if ``return_state``.
    """
    A, B, Cs, per_mode = numeric_system(As, Bs, C)
    n, q = A[0].shape[0], B[0].shape[1]
    uu = as_signal(u, "u")
    if uu.shape[1] != q:
        raise DataError(f"u must have shape (T, {q}) to match Bs, got {np.shape(u)}")
    sig = as_array(sigma, "sigma", ndim=1)
    if sig.shape[0] != uu.shape[0]:
        raise DataError(f"sigma must have shape ({uu.shape[0]},) like u, got {sig.shape}")
    if np.any(sig != np.round(sig)) or np.any(sig < 0) or np.any(sig >= len(A)):
        raise DataError(f"sigma must hold integer modes in 0..{len(A) - 1}")
    x_init = np.zeros(n) if x0 is None else as_array(x0, "x0", ndim=1)
    if x_init.shape != (n,):
        raise DataError(f"x0 must have shape ({n},), got {x_init.shape}")
    y, x = _simulate(A, B, Cs, per_mode, uu, sig.astype(int), x_init)
    return (y, x) if return_state else y


def verify_transition_models(
    models: Mapping[tuple[int, ...], TransitionModel],
    As: Any,
    Bs: Any,
    C: Any,
    *,
    n_trials: int = 10,
    random_state: Any = None,
) -> float:
    """Largest relative prediction error of transition models on simulated data.

    For every model and each of ``n_trials`` trials, a random initial state and
    random inputs (standard normal) are simulated with the model's switching
    sequence, and (5.39) predicts ``y(t+p)`` from the window ``y(t..t+p-1)``,
    ``u(t..t+p-1)``.

    Parameters
    ----------
    models : mapping
        Output of :func:`transition_models` (numeric).
    As, Bs, C
        The switched system, as for :func:`transition_models`.
    n_trials : int, default 10
        Random windows per switching sequence.
    random_state : None, int or numpy.random.Generator
        Seed of the random windows.

    Returns
    -------
    float
        ``max |y_hat(t+p) - y(t+p)|_inf / max(|y(t..t+p)|_inf)`` over all
        sequences and trials.
    """
    n_trials = check_int(n_trials, "n_trials", minimum=1)
    A, B, Cs, per_mode = numeric_system(As, Bs, C)
    N, n, q = len(A), A[0].shape[0], B[0].shape[1]
    rng = np.random.default_rng(random_state)
    if not models:
        raise DataError("models is empty")
    worst = 0.0
    for key, model in models.items():
        if not isinstance(model, TransitionModel):
            raise TypeError(f"models[{key}] must be a TransitionModel, got {type(model).__name__}")
        if model.is_symbolic:
            raise TypeError(f"models[{key}] is symbolic; substitute values with numeric() first")
        seq = tuple(model.sequence)
        if model.order != n or any(s >= N for s in seq):
            raise DataError(
                f"models[{key}] (order {model.order}, sequence {seq}) does not fit a system "
                f"of order {n} with {N} modes"
            )
        sigma = np.array(seq + (seq[-1],) * (n + 1 - len(seq)), dtype=int)
        for _ in range(n_trials):
            x0 = rng.standard_normal(n)
            u = rng.standard_normal((n + 1, q))
            y, _x = _simulate(A, B, Cs, per_mode, u, sigma, x0)
            y_hat = model.predict(y[:n], u[:n])
            scale = max(float(np.max(np.abs(y))), np.finfo(float).tiny)
            worst = max(worst, float(np.max(np.abs(y_hat - y[n]))) / scale)
    return worst
