"""Schur-stable autoregressive parts (pwaopt.pwarx.stability) and refine(stable_margin=...)."""

from __future__ import annotations

import warnings

import casadi as ca
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.refine import refine
from pwaopt.pwarx.stability import (
    StableParameters,
    ar_from_reflection,
    check_margin,
    project_stable,
    reflection_from_ar,
    spectral_radius,
    stable_weighted_lstsq,
)

reflections = st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=1, max_size=6)
margins = st.sampled_from([0.0, 0.02, 0.1, 0.5])


@settings(max_examples=200, deadline=None)
@given(k=reflections, margin=margins)
@example(k=[0.0, -1.0, -1.0, -1.0, -1.0], margin=0.0)
def test_every_box_point_is_stable_with_the_margin(k, margin):
    # Schur-Cohn: |k_m| <= 1 for all m <=> every root in the closed disc of radius 1 - margin
    a = ar_from_reflection(np.array(k), margin)
    # numpy's roots of a root of multiplicity n on the circle (k = +-1 repeatedly) err by about eps^(1/n)
    # (hypothesis found 1.7e-4 at k = [0, -1, -1, -1, -1], margin 0, beyond a fixed 1e-4)
    assert spectral_radius(a) <= (1.0 - margin) * (1 + 4 * np.finfo(float).eps ** (1 / len(k)))


@settings(max_examples=100, deadline=None)
@given(k=st.lists(st.floats(-0.95, 0.95, allow_nan=False), min_size=1, max_size=5), margin=margins)
def test_step_down_inverts_step_up(k, margin):
    k = np.array(k)
    np.testing.assert_allclose(reflection_from_ar(ar_from_reflection(k, margin), margin), k, atol=1e-8)


@settings(max_examples=100, deadline=None)
@given(a=st.lists(st.floats(-3.0, 3.0, allow_nan=False), min_size=1, max_size=5), margin=margins)
def test_projection_is_stable_and_keeps_stable_parts(a, margin):
    a = np.array(a)
    p = project_stable(a, margin)
    assert spectral_radius(p) <= 1.0 - margin + 1e-9
    if spectral_radius(a) < (1.0 - margin) * (1 - 1e-5):
        np.testing.assert_array_equal(p, a)


def test_first_and_second_order_by_hand():
    # na = 1: a = -r k; na = 2: c = [k1 (1 + k2), k2], a_i = -r^i c_i
    np.testing.assert_allclose(ar_from_reflection(np.array([-0.5]), 0.1), [0.45])
    np.testing.assert_allclose(ar_from_reflection(np.array([0.5, -0.4]), 0.0), [-0.3, 0.4])
    assert spectral_radius(np.array([1.5])) == pytest.approx(1.5)
    assert spectral_radius(np.zeros(0)) == 0.0


def test_casadi_and_numpy_agree():
    k = ca.SX.sym("k", 4)
    f = ca.Function("f", [k], [ar_from_reflection(k, 0.05)])
    kv = np.array([0.3, -0.7, 0.2, 0.9])
    np.testing.assert_allclose(np.asarray(f(kv)).ravel(), ar_from_reflection(kv, 0.05), atol=1e-14)
    sp = StableParameters(2, 4, 2, 10, 0.1)
    q = np.arange(10) / 20.0
    qs = ca.SX.sym("q", 10)
    g = ca.Function("g", [qs], [sp.to_p(qs)])
    np.testing.assert_allclose(np.asarray(g(q)).ravel(), sp.to_p(q), atol=1e-14)
    lo, hi = sp.bounds()
    assert list(np.flatnonzero(np.isfinite(lo))) == [0, 1, 4, 5] and np.all(hi[[0, 1, 4, 5]] == 1.0)
    np.testing.assert_allclose(sp.to_p(sp.to_q(sp.to_p(q))), sp.to_p(q), atol=1e-12)


def test_stable_weighted_lstsq():
    rng = np.random.default_rng(0)
    Phi = rng.normal(size=(300, 3))
    Y = Phi @ np.array([1.2, 0.5, 1.0]) + 0.01 * rng.normal(size=300)
    w = np.ones(300)
    th = stable_weighted_lstsq(Phi, Y, w, 1, 0.1, np.zeros(3))
    assert spectral_radius(th[:1]) <= 0.9 + 1e-9 and th[0] == pytest.approx(0.9, abs=1e-6)
    # a stable least-squares solution is returned unchanged
    Y2 = Phi @ np.array([0.5, 0.5, 1.0])
    np.testing.assert_allclose(stable_weighted_lstsq(Phi, Y2, w, 1, 0.1, np.zeros(3)), [0.5, 0.5, 1.0], atol=1e-10)


def test_bad_margins_rejected():
    for bad, exc in ((1.0, ValueError), (-0.1, ValueError), ("0.1", TypeError), (np.nan, ValueError)):
        with pytest.raises(exc):
            check_margin(bad)


def test_refine_keeps_every_submodel_stable():
    # an unstable start (pole 1.2) of a stable record: the refined submodels stay within radius 0.95
    true = PWARX.from_parts(np.array([[0.8, 1.0, 0.0], [0.3, -0.5, 0.2]]),
                            (np.array([[1.0], [-1.0]]), np.zeros(2)), 1, 1, "modified")
    u = po.signals.uniform(200, -1.0, 1.0, random_state=0)
    y = true.simulate(u, [0.0])
    start = PWARX.from_parts(np.array([[1.2, 1.0, 0.0], [0.3, -0.5, 0.2]]), true.classifier_, 1, 1, "modified")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        res = refine(start, u, y, temperature=0.1, stable_margin=0.05, max_iter=50, segments=3)
    for m in (res.start, res.model):
        assert max(spectral_radius(th[:1]) for th in m.theta_) <= 0.95 + 1e-9
    assert res.final_cost <= res.initial_cost


@pytest.mark.parametrize("n", [3, 6, 8, 10])
@pytest.mark.parametrize("margin", [0.0, 0.2, 0.5])
def test_coefficients_on_the_circle_are_rounded_inside(n, margin):
    # |k| = 1 puts a multiple root on the circle; rounding put it outside by r eps^(1/n) (0.8026 > 0.8)
    from pwaopt.pwarx.stability import _inside_exactly

    r = 1.0 - margin
    for k in (np.ones(n), -np.ones(n), np.r_[1.0, -np.ones(n - 1)]):
        assert _inside_exactly(ar_from_reflection(k, margin), r)
    assert _inside_exactly(project_stable(-np.poly([1.1] * n)[1:], margin), r)  # 8 roots projected together


def test_within_radius_decides_near_the_circle_exactly():
    from pwaopt.pwarx.stability import within_radius

    a_in = -np.poly([0.8 * (1 - 1e-9)] * 6)[1:]
    assert within_radius(np.array([0.5]), 0.2) and not within_radius(np.array([0.9]), 0.2)
    assert within_radius(np.zeros(0), 0.5)
    assert within_radius(-np.poly([0.5, 0.3])[1:], 0.4) and not within_radius(-np.poly([0.7, 0.3])[1:], 0.4)
    # the exact test is what decides; np.roots on a 6-fold root errs by about 1e-3
    assert within_radius(a_in, 0.2) == _exact_inside(a_in, 0.8)


def _exact_inside(a, r):
    from pwaopt.pwarx.stability import _inside_exactly

    return _inside_exactly(np.asarray(a, float), r)


def test_interior_reflection_coefficients_map_as_before():
    k = np.array([0.3, -0.5, 0.2])
    r = 0.9
    c = []
    for m in range(3):  # the step-up recursion written out: the certified map changes nothing inside
        c = [c[i] + k[m] * c[m - 1 - i] for i in range(m)] + [k[m]]
    np.testing.assert_array_equal(ar_from_reflection(k, 0.1), np.array([-(r ** (i + 1)) * c[i] for i in range(3)]))
