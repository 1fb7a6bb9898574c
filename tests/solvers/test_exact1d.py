"""Tests of the exact 1-D machinery (solvers/exact1d.py) against dense grids."""

from __future__ import annotations

import numpy as np
import pytest

from pwaopt.solvers import exact1d


def _dense_min(q2, q1, q0, f, lo, hi, n=200_001):
    u = np.linspace(lo, hi, n)
    fv = np.array([f(x) for x in u]) if not hasattr(f, "vector") else f.vector(u)
    feas = fv >= 0
    if not feas.any():
        return None
    val = (q2 * u + q1) * u + q0
    k = np.argmin(np.where(feas, val, np.inf))
    return u[k], val[k]


class _Wavy:
    """f(u) = sin(3u) + 0.3 cos(7u) - c: several feasible intervals on [-3, 3]."""

    def __init__(self, c):
        self.c = c

    def __call__(self, u):
        return float(np.sin(3 * u) + 0.3 * np.cos(7 * u) - self.c)

    def vector(self, u):
        return np.sin(3 * u) + 0.3 * np.cos(7 * u) - self.c


def test_convex_quadratic_argmin_cases():
    assert exact1d.convex_quadratic_argmin(1.0, -4.0, -1.0, 1.0) == 1.0
    assert exact1d.convex_quadratic_argmin(1.0, -1.0, -1.0, 1.0) == 0.5
    assert exact1d.convex_quadratic_argmin(0.0, 2.0, -1.0, 1.0) == -1.0
    assert exact1d.convex_quadratic_argmin(0.0, 0.0, 0.5, 1.0) == 0.5


def test_linear_feasible_intervals_closed_form():
    # row 0: u >= 1 and u <= 3 ; row 1: u >= 2 and u <= 1 (empty); row 2: 0 u - 1 >= 0 (empty)
    a = np.array([[1.0, -1.0], [1.0, -1.0], [0.0, 1.0]])
    c = np.array([[-1.0, 3.0], [-2.0, 1.0], [-1.0, 0.0]])
    lo, hi, ok = exact1d.linear_feasible_intervals(a, c, -10.0, 10.0)
    assert ok.tolist() == [True, False, False]
    assert lo[0] == 1.0 and hi[0] == 3.0
    mask = np.array([[True, True], [True, True], [False, True]])
    lo, hi, ok = exact1d.linear_feasible_intervals(a, c, -10.0, 10.0, mask)
    assert ok[2] and lo[2] == 0.0 and hi[2] == 10.0


@pytest.mark.parametrize("c", [-0.5, 0.2, 0.8, 1.1])
def test_feasible_intervals_against_dense_grid(c):
    f = _Wavy(c)
    grid = np.linspace(-3, 3, 301)
    iv = exact1d.feasible_intervals(f, grid)
    u = np.linspace(-3, 3, 100_001)
    inside = np.zeros(u.size, dtype=bool)
    for left, right in iv:
        assert f(left) >= 0 and f(right) >= 0
        inside |= (u >= left) & (u <= right)
    truth = f.vector(u) >= 0
    # disagreement only within 1e-9 of a boundary
    bad = inside != truth
    assert not bad.any() or np.all(np.abs(f.vector(u[bad])) < 1e-8)
    if c > 1.3:
        assert iv.shape == (0, 2)


@pytest.mark.parametrize("seed", range(8))
def test_minimize_superlevel_is_global(seed):
    rng = np.random.default_rng(seed)
    f = _Wavy(rng.uniform(-0.5, 1.0))
    q2 = rng.uniform(0.1, 3.0)
    q1 = rng.uniform(-6, 6)
    q0 = rng.uniform(-1, 1)
    grid = np.linspace(-3, 3, 241)
    res = exact1d.minimize_quadratic_superlevel(q2, q1, q0, f, grid, f.vector(grid))
    ref = _dense_min(q2, q1, q0, f, -3, 3)
    if ref is None:
        assert res is None
        return
    assert res is not None
    u, val = res
    assert f(u) >= 0
    assert val <= ref[1] + 1e-9
    # pruning: a bound below the optimum gives None
    assert exact1d.minimize_quadratic_superlevel(q2, q1, q0, f, grid, f.vector(grid), upper=val - 1e-6) is None


def test_minimize_on_intervals():
    iv = np.array([[-3.0, -2.0], [1.0, 2.0]])
    u, val = exact1d.minimize_quadratic_on_intervals(1.0, 0.0, 0.0, iv)
    assert u == 1.0 and val == 1.0
    assert exact1d.minimize_quadratic_on_intervals(1.0, 0.0, 0.0, np.empty((0, 2))) is None


def test_refine_boundary_feasible_side():
    def f(u):
        return 0.3 - u

    r = exact1d.refine_boundary(f, 0.0, 1.0)
    assert f(r) >= 0 and abs(r - 0.3) < 1e-11
    r = exact1d.refine_boundary(lambda u: u - 0.3, 1.0, 0.0)
    assert r >= 0.3 and abs(r - 0.3) < 1e-11
