"""The pwa-regions study's systems, region accuracy and verdicts (the quick study runs in test_studies.py)."""

from __future__ import annotations

import numpy as np
import pytest
from pwaopt.studies import pwa_regions as pr

import pwaopt as po
from pwaopt.pwarx import PWARX


def test_t_junction_is_continuous_across_mode_one_only():
    plant = pr.t_junction()
    th = plant.true_theta
    rng = np.random.default_rng(0)
    # on h1 x = c1 modes 0 and 1 agree; on h2 x = c2 modes 1 and 2 agree; modes 0 and 2 differ there
    for _ in range(20):
        x = rng.normal(size=3)
        x = x + (0.2 - np.array([1.0, 0.0, 0.5]) @ x) / 1.25 * np.array([1.0, 0.0, 0.5])
        phi = np.r_[x, 1.0]
        assert phi @ th[0] == pytest.approx(phi @ th[1])
        assert abs(phi @ th[0] - phi @ th[2]) > 0 or np.isclose(np.array([0.3, -1.0, 0.6]) @ x, 0.0)


def test_region_accuracy_of_the_true_model_is_100():
    plant = pr.u_dependent()
    system = pr.System("u-dependent", plant, 4, 1, 1, True)
    u = pr.steps(300, 0)
    res = plant.simulate(u, return_state=True)
    # a model whose submodels are the true ones and whose partition reproduces the modes on these samples
    reg = po.arx_regressors(u, res.y, 1, 1)
    modes = np.asarray(res.mode, dtype=int)[reg.t]
    clf = po.classifiers.get("pairwise").fit(reg.X, modes, 4)
    m = PWARX.from_parts(plant.true_theta, clf, 1, 1, "standard")
    assert pr.region_accuracy(m, system, u, res) == pytest.approx(100.0 * np.mean(clf.predict(reg.X) == modes))
    # permuting the submodels does not change the accuracy (modes are matched by parameters)
    perm = np.array([2, 0, 3, 1])
    clf_p = po.classifiers.get("pairwise").fit(reg.X, np.argsort(perm)[modes], 4)
    mp = PWARX.from_parts(plant.true_theta[perm], clf_p, 1, 1, "standard")
    assert pr.region_accuracy(mp, system, u, res) == pytest.approx(pr.region_accuracy(m, system, u, res))


def test_verdicts_follow_the_rows():
    rows = []
    for seed, (fit_s, fit_t) in enumerate(((98.0, 91.0), (99.0, 90.0))):
        for test, fit in (("sines", fit_s), ("steps", fit_t)):
            rows.append({"system": "t-junction", "estimator": pr.DEFAULTS, "seed": seed, "test": test,
                         "free-run Fit (%)": fit, "region acc (%)": 99.0, "one-step Fit (%)": 99.0})
    rows.append({"system": "pwa2", "estimator": pr.DEFAULTS, "seed": 0, "test": "(3.23)", "free-run Fit (%)": 99.9,
                 "region acc (%)": 98.0, "one-step Fit (%)": 100.0})
    v = {x.name: x for x in pr.verdicts_of(rows, 2)}
    assert v["t-junction-free-run"].value == pytest.approx(np.mean([91.0, 90.0]))  # worst class, then the mean
    assert v["t-junction-free-run"].holds is False
    assert v["pwa2-free-run"].holds is True and v["pwa2-regions"].holds is False


@pytest.mark.parametrize("make", [pr.t_junction, pr.u_dependent, pr.dead_zone])
def test_the_reference_without_a_shift_reproduces_the_test_record_and_a_large_shift_changes_it(make):
    system = next(s for s in pr.systems(False) if s.shifted is make)
    _, _, tests = pr.records(system, 0, True)
    for _, ut, res in tests:
        assert res.y.shape == ut.shape and res.y[0] != 0.0  # the burn-in: not started from rest
        np.testing.assert_array_equal(make(0.0).simulate(ut, x0=res.x[0]), res.y)
        assert not np.array_equal(make(0.1).simulate(ut, x0=res.x[0]), res.y)  # the shift reaches the thresholds
    rows = pr._reference_case((system.name, 0, False))
    assert {r["estimator"] for r in rows} == {pr.SHIFTED} and len(rows) == 2
    assert all(r["free-run Fit (%)"] <= 100.0 for r in rows)


def test_pwa1_is_scored_over_its_predictability_horizon_and_its_reference_is_the_rounded_truth():
    rows = pr._case(("pwa1", 0, pr.DEFAULTS, False))
    by_test = {r["test"]: r for r in rows}
    assert set(by_test) == set(pr.PWA1_TESTS)
    assert by_test[pr.PWA1_TESTS[1]]["free-run Fit (%)"] > 99.5 > by_test[pr.PWA1_TESTS[0]]["free-run Fit (%)"]
    (ref,) = pr._reference_case(("pwa1", 0, False))
    assert ref["estimator"] == pr.ROUNDED and ref["free-run Fit (%)"] < 99.5  # the truth itself loses the plant
    v = {x.name: x for x in pr.verdicts_of(rows, 1)}
    assert v["pwa1-free-run"].value == pytest.approx(by_test[pr.PWA1_TESTS[1]]["free-run Fit (%)"])
    assert v["pwa1-regions"].value == pytest.approx(by_test[pr.PWA1_TESTS[0]]["region acc (%)"])
