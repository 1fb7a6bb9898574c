"""The pwa-random study's generator, plants and verdicts (the quick study runs in test_studies.py)."""

from __future__ import annotations

import numpy as np
import pytest
from pwaopt.studies import pwa_random as prand

import pwaopt as po


@pytest.mark.parametrize("draw", [0, 1, 5])
def test_voronoi_system_is_reproducible_stable_and_every_cell_is_visited(draw):
    theta, centres, na, nb = prand.voronoi_system(draw)
    theta2, centres2, _, _ = prand.voronoi_system(draw)
    assert np.array_equal(theta, theta2) and np.array_equal(centres, centres2)
    assert theta.shape == (centres.shape[0], na + nb + 1) and 2 <= theta.shape[0] <= 4
    for row in theta:  # autoregressive part of spectral radius below 0.85
        assert np.max(np.abs(np.roots(np.r_[1.0, -row[:na]]))) < 0.85
    u = po.signals.uniform(2000, -1.0, 1.0, random_state=0)
    res = prand.voronoi_plant(theta, centres, na, nb).simulate(u, return_state=True)
    assert set(np.asarray(res.mode, dtype=int)) == set(range(theta.shape[0]))


def test_voronoi_plant_mode_is_the_nearest_centre_and_the_output_its_submodel():
    theta, centres, na, nb = prand.voronoi_system(3)
    u = po.signals.uniform(300, -1.0, 1.0, random_state=1)
    res = prand.voronoi_plant(theta, centres, na, nb).simulate(u, return_state=True)
    reg = po.arx_regressors(u, res.y, na, nb)
    nearest = np.argmin(((reg.X[:, None, :] - centres[None]) ** 2).sum(axis=2), axis=1)
    modes = np.asarray(res.mode, dtype=int)[reg.t]
    assert np.array_equal(modes, nearest)
    np.testing.assert_allclose(reg.Y, np.sum(np.column_stack([reg.X, np.ones(reg.t.size)]) * theta[modes], axis=1),
                               atol=1e-12)


def _rows(values):
    """Rows of the study's table from {(draw, seed): (defaults, limit, moved)} worst-class Fits."""
    out = []
    for (draw, seed), vals in values.items():
        for label, v in zip((prand.DEFAULTS, prand.PERFECT, prand.MOVED), vals):
            out.append({"draw": draw, "seed": seed, "row": label, "worst (%)": v})
    return out


def test_verdicts_judge_only_the_fair_cases_and_the_gap_to_the_reference_per_system():
    rows = _rows({(0, 0): (99.0, 100.0, 100.0), (1, 0): (50.0, 60.0, 98.0), (2, 0): (98.5, 97.5, 99.5)})
    fair, gap = prand.verdicts_of(rows)
    assert fair.value == pytest.approx(98.75) and fair.holds is True  # case (1, 0) is not fair (98 < 99)
    assert gap.value == pytest.approx(-10.0 / 3.0)
    rows = _rows({(0, 0): (90.0, 99.0, 100.0), (1, 0): (80.0, 90.0, 99.0)})
    fair, gap = prand.verdicts_of(rows)
    assert fair.holds is False and gap.holds is False  # 85 < 97; the defaults 9.5 points below the reference
    # two seeds of one system count once: the system's mean, not two cases
    rows = _rows({(0, 0): (90.0, 92.0, 100.0), (0, 1): (94.0, 92.0, 100.0), (1, 0): (99.0, 99.0, 99.5)})
    fair, gap = prand.verdicts_of(rows)
    assert fair.value == pytest.approx((92.0 + 99.0) / 2) and fair.seeds == 2
    assert gap.value == pytest.approx(0.0) and gap.spread == pytest.approx(0.0)


def test_without_a_fair_case_only_the_reference_is_judged():
    (gap,) = prand.verdicts_of(_rows({(0, 0): (70.0, 70.5, 90.0)}))
    assert gap.name == "at the perfect-label reference" and gap.holds is True
