"""Shared test fixtures.

pytest runs with ``--import-mode=importlib``, so test modules cannot import
each other or a helper module; what several of them need is offered here as
fixtures.

Under CI (the ``CI`` environment variable set) hypothesis runs derandomized, so a
submission's CI result does not depend on which examples happen to be drawn;
developers' runs keep drawing new examples.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import settings
from scipy.optimize import linear_sum_assignment

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

# system (2.54): rows [a_m1, a_m2, b_m1, b_m2] of y(t+1) = a1 y(t) + a2 y(t-1) + b1 u(t) + b2 u(t-1)
_THETA_254 = np.array(
    [
        [-0.5, -0.9, 0.8, 0.3],
        [-0.7, -0.3, 0.2, 0.4],
        [-0.3, -0.2, 0.6, 0.2],
        [-0.6, -0.8, 0.2, 0.1],
    ]
)


def _simulate_254(T: int = 100, noise: float = 0.0, seed: int = 0):
    """Data of (2.54): u ~ U[0, 10], equiprobable random modes, zero initial conditions.

    ``noise`` is the standard deviation of white noise added to the measured
    outputs y(1..T) (which then also enter the regressors).
    Returns Phi (T, 4), Y (T,) and the modes (T,).
    """
    rng = np.random.default_rng(seed)
    u = rng.uniform(0.0, 10.0, T)
    modes = rng.integers(0, 4, T)
    y = np.zeros(T + 1)  # y[t] = y(t), y(0) = 0, y(-1) = u(-1) = 0
    for t in range(T):
        y_prev = y[t - 1] if t >= 1 else 0.0
        u_prev = u[t - 1] if t >= 1 else 0.0
        y[t + 1] = _THETA_254[modes[t]] @ np.array([y[t], y_prev, u[t], u_prev])
    ym = y.copy()
    ym[1:] += noise * rng.standard_normal(T)
    Phi = np.column_stack([ym[:-1], np.r_[0.0, ym[:-2]], u, np.r_[0.0, u[:-1]]])
    return Phi, ym[1:], modes


def _matched(theta: np.ndarray, truth: np.ndarray = _THETA_254) -> np.ndarray:
    """Rows of ``theta`` permuted to best match ``truth``."""
    cost = ((theta[:, None, :] - truth[None, :, :]) ** 2).sum(axis=-1)
    rows, cols = linear_sum_assignment(cost)
    out = np.empty_like(truth)
    out[cols] = theta[rows]
    return out


@pytest.fixture(scope="session")
def theta_254() -> np.ndarray:
    """The parameters of system (2.54), one mode a row."""
    return _THETA_254


@pytest.fixture(scope="session")
def simulate_254() -> Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``simulate_254(T=100, noise=0.0, seed=0) -> (Phi, Y, modes)``: data of (2.54)."""
    return _simulate_254


@pytest.fixture(scope="session")
def matched() -> Callable[..., np.ndarray]:
    """``matched(theta, truth=theta_254)``: rows of ``theta`` permuted to best match ``truth``."""
    return _matched
