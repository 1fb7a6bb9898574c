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

import pwaopt.models as models

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

_PLANT_254 = models.get("switched-linear")
# rows [a_m1, a_m2, b_m1, b_m2] of y(t+1) = a1 y(t) + a2 y(t-1) + b1 u(t) + b2 u(t-1)
_THETA_254 = _PLANT_254.true_theta


def _simulate_254(T: int = 100, noise: float = 0.0, seed: int = 0):
    """Data of (2.54) from the plant catalogue's ``switched-linear``: u ~ U[0, 10], equiprobable random modes,
    zero initial conditions.

    ``noise`` is the standard deviation of white noise added to the measured
    outputs y(1..T) (which then also enter the regressors).
    Returns Phi (T, 4), Y (T,) and the modes (T,).
    """
    rng = np.random.default_rng(seed)
    u = rng.uniform(0.0, 10.0, T)
    modes = rng.integers(0, 4, T)
    # y(0..T): mode sigma(t) and u(t) make y(t+1); the last input and mode act after the record
    ym = np.asarray(_PLANT_254.simulate(np.r_[u, 0.0], modes=np.r_[modes, 0]), dtype=float)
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
