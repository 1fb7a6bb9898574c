"""refine: the simulation cost never increases, a perturbed PWA model is recovered, files, bad input."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning, DataError
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.refine import RefineResult, refine, simulation_cost
from pwaopt.pwarx.smooth import SmoothPWARX

# true system: two affine ARX modes (na = nb = 1) switched by the sign of y(t)
THETA = np.array([[0.6, 1.0, 0.3], [0.3, 0.7, -0.3]])
W = np.array([[-3.0], [3.0]])
B = np.array([0.0, 0.0])
TAU = 0.05


@pytest.fixture(scope="module")
def record():
    true = SmoothPWARX.from_pwarx(PWARX.from_parts(THETA, (W, B), 1, 1, "modified"), TAU)
    u = po.signals.uniform(300, -1.0, 1.0, random_state=3)
    y = true.simulate(u, [0.0])
    return true, u, y


def _perturbed(true: SmoothPWARX) -> SmoothPWARX:
    rng = np.random.default_rng(7)
    p = true.parameters()
    return true.with_parameters(p + 0.1 * rng.standard_normal(p.size))


def test_refinement_lowers_cost_and_recovers_true_model(record):
    true, u, y = record
    start = _perturbed(true)
    res = refine(start, u, y, temperature=TAU, segments=5, reg=0.0, max_iter=200, hessian="exact")
    assert isinstance(res, RefineResult)
    assert res.success and res.accepted
    assert res.final_cost <= res.initial_cost
    assert res.initial_cost == pytest.approx(simulation_cost(start, u, y))
    assert res.final_rmse < 1e-4 < res.initial_rmse
    np.testing.assert_allclose(res.model.theta_, THETA, atol=1e-3)
    assert res.iterations > 0 and res.seconds > 0 and res.cost_history.size > 0
    # the refined model also works as a hard PWARX, close to the data (they come from the smooth model)
    hard = res.pwarx
    assert isinstance(hard, PWARX)
    assert po.fit_percent(y[1:], hard.simulate(u, y[:1])[1:]) > 80


@pytest.mark.parametrize("segments", [1, 3])
def test_cost_never_increases(record, segments):
    true, u, y = record
    start = _perturbed(true)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        for max_iter in (1, 5):
            res = refine(start, u, y, temperature=TAU, segments=segments, max_iter=max_iter, reg=1e-3)
            assert res.final_cost <= res.initial_cost


def test_iteration_limit_warns(record):
    true, u, y = record
    with pytest.warns(ConvergenceWarning):
        refine(_perturbed(true), u, y, temperature=TAU, segments=1, max_iter=2)


def test_output_bounds_are_respected(record):
    true, u, y = record
    hi = float(np.quantile(y, 0.9))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        res = refine(true, u, y, temperature=TAU, segments=3, output_bounds=(None, hi), max_iter=200)
    if res.accepted:
        sim = res.model.simulate(u, res.y_init)
        assert np.max(sim) <= hi + 1e-5


def test_fixed_gate_and_initial_conditions(record):
    true, u, y = record
    start = _perturbed(true)
    res = refine(start, u, y, temperature=TAU, segments=3, refine_gate=False, refine_initial=False,
                 max_iter=200)
    np.testing.assert_array_equal(res.y_init, y[:1])
    np.testing.assert_allclose(res.model.classifier_.linear_scores()[0] - res.model.classifier_.linear_scores()[0].mean(0),
                               start.classifier_.linear_scores()[0] - start.classifier_.linear_scores()[0].mean(0),
                               atol=1e-9)
    assert res.final_cost <= res.initial_cost


def test_refined_model_round_trips(tmp_path, record):
    true, u, y = record
    res = refine(_perturbed(true), u, y, temperature=TAU, segments=3, max_iter=100)
    res.model.save(tmp_path / "smooth.json")
    res.pwarx.save(tmp_path / "hard.json")
    np.testing.assert_array_equal(SmoothPWARX.load(tmp_path / "smooth.json").simulate(u, y[:1]),
                                  res.model.simulate(u, y[:1]))
    np.testing.assert_array_equal(PWARX.load(tmp_path / "hard.json").simulate(u, y[:1]),
                                  res.pwarx.simulate(u, y[:1]))


def test_inputs_not_modified_and_deterministic(record):
    true, u, y = record
    u0, y0 = u.copy(), y.copy()
    p0 = true.parameters()
    a = refine(true, u, y, temperature=TAU, segments=2, max_iter=20, random_state=0)
    b = refine(true, u, y, temperature=TAU, segments=2, max_iter=20, random_state=0)
    np.testing.assert_array_equal(u, u0)
    np.testing.assert_array_equal(y, y0)
    np.testing.assert_array_equal(true.parameters(), p0)
    np.testing.assert_array_equal(a.model.parameters(), b.model.parameters())


def test_bad_inputs(record):
    true, u, y = record
    with pytest.raises(TypeError, match="PWARX"):
        refine("model", u, y)
    with pytest.raises(DataError, match="same number of rows"):
        refine(true, u[:-1], y)
    with pytest.raises(DataError, match="NaN"):
        refine(true, np.where(np.arange(u.size) == 5, np.nan, u), y)
    with pytest.raises(DataError, match="at least"):
        refine(true, u[:2], y[:2])
    # the rule of PWARX.fit: 2 submodels of 3 parameters need 6 regressor rows (7 samples, na = nb = 1)
    with pytest.raises(DataError, match="regressor rows per model, fewer than its 3 parameters"):
        refine(true, u[:6], y[:6])
    with pytest.raises(ValueError, match="temperature"):
        refine(true, u, y, temperature=0.0)
    with pytest.raises(ValueError, match="segments"):
        refine(true, u, y, segments=0)
    with pytest.raises(ValueError, match="segments"):
        refine(true, u, y, segments=10_000)
    with pytest.raises(ValueError, match="lo < hi"):
        refine(true, u, y, output_bounds=(1.0, 0.0))
    with pytest.raises(ValueError, match="hessian"):
        refine(true, u, y, hessian="bfgs")
    with pytest.raises(ValueError, match="reg"):
        refine(true, u, y, reg=-1.0)
    with pytest.raises(TypeError, match="refine_gate"):
        refine(true, u, y, refine_gate=1)


@pytest.fixture(scope="module")
def noisy_split(record):
    true, u, y = record
    y_noisy = y + 0.05 * np.random.default_rng(0).standard_normal(y.size)
    return true, u, y_noisy


def test_validation_never_worse_than_start_and_early_stops(noisy_split):
    true, u, y = noisy_split
    start = _perturbed(true)
    val = (u[200:], y[200:])
    res = refine(start, u[:200], y[:200], temperature=TAU, segments=3, validation=val, patience=5,
                 max_iter=100)
    assert res.stopped_early and res.status == "User_Requested_Stop"
    assert res.accepted and res.best_iteration > 0
    assert res.validation_history.size == res.iterations + 1
    assert res.validation_cost == pytest.approx(float(np.min(res.validation_history)))
    assert res.validation_cost < res.initial_validation_cost
    # the held-out cost is the mean squared free-run error over t >= n0, run from the measured start
    sim = res.model.simulate(val[0], val[1][:1])
    assert res.validation_cost == pytest.approx(float(np.mean((sim[1:] - val[1][1:]) ** 2)), rel=1e-8)
    assert res.final_cost <= res.initial_cost


def test_validation_keeps_start_when_nothing_improves(record):
    true, u, y = record
    # the true model already has zero held-out error: no iterate can improve it
    with pytest.warns(ConvergenceWarning, match="held-out"):
        res = refine(true, u[:200], y[:200], temperature=TAU, segments=2, validation=(u[200:], y[200:]),
                     max_iter=5)
    assert not res.accepted and res.best_iteration == -1
    assert res.validation_cost == res.initial_validation_cost
    np.testing.assert_array_equal(res.model.parameters(), true.parameters())


def test_validation_bad_inputs(record):
    true, u, y = record
    with pytest.raises(ValueError, match="patience"):
        refine(true, u, y, patience=3)
    with pytest.raises(TypeError, match="validation"):
        refine(true, u, y, validation=u)
    with pytest.raises(DataError, match="same number of rows"):
        refine(true, u, y, validation=(u, y[:-1]))
    with pytest.raises(DataError, match="^validation u holds 1 NaN"):  # the held-out record is named
        refine(true, u, y, validation=(np.where(np.arange(u.size) == 5, np.nan, u), y))
    with pytest.raises(DataError, match="^validation y must have one output column"):
        refine(true, u, y, validation=(u, np.column_stack([y, y])))
    with pytest.raises(ValueError, match="patience"):
        refine(true, u, y, validation=(u, y), patience=0)


def test_refine_refuses_a_gate_too_slow_to_simulate(record, monkeypatch):
    import importlib

    from pwaopt.exceptions import SizeLimitError

    refine_module = importlib.import_module("pwaopt.pwarx.refine")

    true, u, y = record
    monkeypatch.setattr(refine_module, "MAX_REFINE_WORK", 100.0)
    with pytest.raises(SizeLimitError, match="refine_hard"):
        refine(true, u, y, max_iter=1)
    with warnings.catch_warnings():  # one iteration does not converge: only the refusal is tested here
        warnings.simplefilter("ignore")
        refine(true, u, y, max_iter=1, max_work=1e12)  # the caller's own limit instead of the default
    with pytest.raises(SizeLimitError, match=r"limit of 1,000; raise it with refine\(\.\.\., max_work=W\)"):
        refine(true, u, y, max_iter=1, max_work=1e3)
    with pytest.raises(ValueError, match="max_work"):
        refine(true, u, y, max_iter=1, max_work=0.0)
