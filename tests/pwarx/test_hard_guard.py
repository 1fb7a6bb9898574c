"""refine_hard's one-step guard: no accepted step raises held-out free-run cost x held-out one-step cost."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pwaopt as po
from pwaopt.pwarx import PWARX, hard
from pwaopt.pwarx.hard import REJECTIONS, one_step_cost, refine_hard
from pwaopt.pwarx.refine import simulation_cost

THETA = np.array([[0.6, 1.0, 0.3], [0.3, 0.7, -0.3]])
W = np.array([[-3.0], [3.0]])


def _system(n: int, seed: int, noise: float) -> tuple[PWARX, np.ndarray, np.ndarray]:
    true = PWARX.from_parts(THETA, (W, np.zeros(2)), 1, 1, "modified")
    u = po.signals.uniform(n, -1.0, 1.0, random_state=seed)
    y = true.simulate(u, [0.0]) + noise * np.random.default_rng(seed).standard_normal(n)
    return true, u, y


def _start(scale: float, seed: int) -> PWARX:
    theta = THETA + scale * np.random.default_rng(seed).standard_normal(THETA.shape)
    return PWARX.from_parts(theta, (W, np.zeros(2)), 1, 1, "modified")


@pytest.fixture(scope="module")
def record():
    return _system(300, 3, 0.02)


def test_one_step_cost_is_the_mean_squared_prediction_error(record):
    true, u, y = record
    n0 = true.n_start
    expected = np.mean((true.predict(u, y)[n0:] - y[n0:]) ** 2)
    assert one_step_cost(true, u, y) == pytest.approx(expected)
    noiseless = true.simulate(u, y[:1])
    assert one_step_cost(true, u, noiseless) == pytest.approx(0.0, abs=1e-20)


@settings(max_examples=5, deadline=None)
@given(scale=st.floats(0.02, 0.4), seed=st.integers(0, 1000), noise=st.floats(0.0, 0.1))
def test_no_held_out_cost_ends_above_the_starts(scale, seed, noise):
    true, u, y = _system(200, seed % 11, noise)
    uv = po.signals.uniform(150, -1.0, 1.0, random_state=seed + 1)
    yv = true.simulate(uv, [0.0]) + noise * np.random.default_rng(seed + 1).standard_normal(150)
    res = refine_hard(_start(scale, seed), u, y, rounds=2, max_iter=30, validation=(uv, yv))
    assert res.validation_cost <= res.initial_validation_cost
    assert res.validation_cost * res.one_step_cost <= res.initial_validation_cost * res.initial_one_step_cost
    assert res.one_step_cost == pytest.approx(one_step_cost(res.model, uv, yv))
    assert res.initial_one_step_cost == pytest.approx(one_step_cost(res.start, uv, yv))
    assert res.validation_cost == pytest.approx(simulation_cost(res.model, uv, yv))
    assert res.accepted == (res.cost_history.size > 1)
    if not res.accepted:
        assert res.model is res.start


def test_a_step_that_raises_the_one_step_error_is_rejected_and_the_start_returned(record, monkeypatch):
    _, u, y = record
    start = _start(0.2, 1)
    free = refine_hard(start, u, y, holdout=0.25, rounds=2, one_step_guard=False)
    assert free.accepted  # the unguarded refinement moves
    # every candidate's held-out one-step error is made to rise steeply with its distance from the start
    monkeypatch.setattr(hard, "one_step_cost",
                        lambda m, uu, yy: 1.0 + 1e9 * float(np.sum((m.theta_ - start.theta_) ** 2)))
    guarded = refine_hard(start, u, y, holdout=0.25, rounds=2)
    assert not guarded.accepted and guarded.model is guarded.start
    assert guarded.rejections["held-out one-step"] >= 1
    assert guarded.rejections["held-out one-step"] + guarded.rejections["training"] + \
        guarded.rejections["held-out free run"] == hard.HALVINGS + 1  # one round, every halving tried
    assert guarded.validation_cost == guarded.initial_validation_cost
    assert guarded.cost_history.size == 1 and guarded.rounds == 1


def test_the_guard_is_off_without_a_held_out_record(record):
    _, u, y = record
    a = refine_hard(_start(0.2, 1), u, y, rounds=2)
    b = refine_hard(_start(0.2, 1), u, y, rounds=2, one_step_guard=False)
    np.testing.assert_array_equal(a.model.theta_, b.model.theta_)
    assert np.isnan(a.one_step_cost) and np.isnan(a.initial_one_step_cost)
    assert a.rejections["held-out one-step"] == a.rejections["held-out free run"] == 0
    assert set(a.rejections) == set(REJECTIONS)


def test_bad_flags_rejected(record):
    _, u, y = record
    with pytest.raises(TypeError, match="one_step_guard"):
        refine_hard(_start(0.1, 1), u, y, one_step_guard="yes")
    with pytest.raises(TypeError, match="repartition"):
        refine_hard(_start(0.1, 1), u, y, repartition=1)
