"""The pwa-shapes study's generator, plants and fair cases (the quick study runs in test_studies.py)."""

from __future__ import annotations

import numpy as np
import pytest
from pwaopt.studies import pwa_shapes as ps

import pwaopt as po


def _modes_by_definition(shape, H, c, X):
    v = X @ H.T - c  # v_k < 0: below threshold k
    if shape == "A":
        return np.where(v[:, 0] < 0, 0, np.where(v[:, 1] < 0, 1, 2))
    return np.where(v[:, 0] < 0, np.where(v[:, 1] < 0, 0, 1), np.where(v[:, 2] < 0, 2, 3))


@pytest.mark.parametrize("shape", ps.SHAPES)
@pytest.mark.parametrize("chained", [False, True])
def test_shaped_system_is_reproducible_stable_and_simulates_its_definition(shape, chained):
    theta, H, c, na, nb = ps.shaped_system(shape, 2, chained)
    theta2, H2, c2, _, _ = ps.shaped_system(shape, 2, chained)
    assert np.array_equal(theta, theta2) and np.array_equal(H, H2) and np.array_equal(c, c2)
    assert (na, nb, theta.shape[0]) == ((2, 1, 3) if shape == "A" else (1, 1, 4))
    np.testing.assert_allclose(np.linalg.norm(H, axis=1), 1.0)
    if shape == "B":
        assert np.array_equal(H[0], [0.0, 1.0])  # a threshold on u(t) first
    if not chained:  # the chained variant's later submodels are moved away from the drawn ranges
        for row in theta:
            assert np.max(np.abs(np.roots(np.r_[1.0, -row[:na]]))) < 0.85
    u = po.signals.uniform(400, -1.0, 1.0, random_state=1)
    res = ps.shaped_plant(shape, theta, H, c, na, nb).simulate(u, return_state=True)
    reg = po.arx_regressors(u, res.y, na, nb)
    modes = np.asarray(res.mode, dtype=int)[reg.t]
    assert np.array_equal(modes, _modes_by_definition(shape, H, c, reg.X))
    np.testing.assert_allclose(reg.Y, np.sum(np.column_stack([reg.X, np.ones(reg.t.size)]) * theta[modes], axis=1),
                               atol=1e-12)


def _on_boundary(rng, H, c, k, n):
    """``n`` random points on hyperplane ``h_k^T x = c_k`` (unit normal)."""
    X = rng.normal(scale=2.0, size=(n, H.shape[1]))
    return X - (X @ H[k] - c[k])[:, None] * H[k]


@pytest.mark.parametrize("shape, joins", [("A", [(0, 1, 0), (1, 2, 1)]), ("B", [(2, 3, 2)])])
def test_the_chained_variant_is_continuous_across_the_boundaries_its_docstring_lists(shape, joins):
    theta, H, c, na, nb = ps.shaped_system(shape, 4, True)
    rng = np.random.default_rng(0)
    for a, b, k in joins:  # regions a and b meet on hyperplane k: points there with a on one side, b on the other
        X = _on_boundary(rng, H, c, k, 4000)
        eps = 1e-7 * H[k]
        below, above = _modes_by_definition(shape, H, c, X - eps), _modes_by_definition(shape, H, c, X + eps)
        sel = (below == a) & (above == b)
        assert np.count_nonzero(sel) > 10
        phi = np.column_stack([X[sel], np.ones(np.count_nonzero(sel))])
        np.testing.assert_allclose(phi @ theta[a], phi @ theta[b], atol=1e-12)


def test_the_chained_variant_of_shape_b_jumps_across_its_other_boundaries():
    theta, H, c, na, nb = ps.shaped_system("B", 4, True)
    rng = np.random.default_rng(1)
    for k in (0, 1):  # h_0 (u(t) = c_0) and h_1 (regions 0|1): the chain does not make these continuous
        X = _on_boundary(rng, H, c, k, 4000)
        eps = 1e-7 * H[k]
        below, above = _modes_by_definition("B", H, c, X - eps), _modes_by_definition("B", H, c, X + eps)
        sel = below != above
        phi = np.column_stack([X[sel], np.ones(np.count_nonzero(sel))])
        jump = np.abs(np.sum(phi * (theta[below[sel]] - theta[above[sel]]), axis=1))
        assert np.count_nonzero(sel) > 10 and np.max(jump) > 1e-3


def test_a_shifted_plant_moves_every_threshold():
    theta, H, c, na, nb = ps.shaped_system("B", 1, False)
    u = po.signals.uniform(400, -1.0, 1.0, random_state=2)
    res = ps.shaped_plant("B", theta, H, c, na, nb, 0.05).simulate(u, return_state=True)
    reg = po.arx_regressors(u, res.y, na, nb)
    assert np.array_equal(np.asarray(res.mode, dtype=int)[reg.t], _modes_by_definition("B", H, c + 0.05, reg.X))


def test_fair_cases_need_the_reference_and_the_smallest_mode_share():
    def rows(system, moved, share):
        return [{"system": system, "seed": 0, "row": ps.DEFAULTS, "worst (%)": 90.0, "smallest mode share": share},
                {"system": system, "seed": 0, "row": ps.MOVED, "worst (%)": moved, "smallest mode share": np.nan}]

    table = rows("A0d", 99.5, 0.1) + rows("A1d", 98.0, 0.1) + rows("B0c", 100.0, 0.01)
    assert ps.fair_cases(table) == {("A0d", 0)}


def test_an_unknown_shape_is_refused():
    with pytest.raises(ValueError, match="shape must be one of"):
        ps.shaped_system("C", 0, False)


def test_fair_classes_judge_each_test_class_on_its_own():
    table = [{"system": "A0d", "seed": 0, "row": ps.DEFAULTS, "sines (%)": 96.0, "steps (%)": 99.0,
              "smallest mode share": 0.1},
             {"system": "A0d", "seed": 0, "row": ps.MOVED, "sines (%)": 98.0, "steps (%)": 100.0,
              "smallest mode share": np.nan},
             {"system": "B0d", "seed": 0, "row": ps.DEFAULTS, "sines (%)": 99.0, "steps (%)": 99.0,
              "smallest mode share": 0.01},
             {"system": "B0d", "seed": 0, "row": ps.MOVED, "sines (%)": 100.0, "steps (%)": 100.0,
              "smallest mode share": np.nan}]
    assert ps._fair_classes(table) == {("A0d", 0, "steps (%)"): 99.0}  # A0d's sines reference 98 < 99; B0d 1 % share
