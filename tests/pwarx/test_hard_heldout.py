"""refine_hard with a held-out record (monotone early stopping) and with the partition re-assigned."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pwaopt as po
from pwaopt.exceptions import DataError
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.hard import refine_hard
from pwaopt.pwarx.refine import simulation_cost

THETA = np.array([[0.6, 1.0, 0.3], [0.3, 0.7, -0.3]])
W = np.array([[-3.0], [3.0]])


def _record(n: int = 300, noise: float = 0.02, seed: int = 3) -> tuple[PWARX, np.ndarray, np.ndarray]:
    true = PWARX.from_parts(THETA, (W, np.zeros(2)), 1, 1, "modified")
    u = po.signals.uniform(n, -1.0, 1.0, random_state=seed)
    y = true.simulate(u, [0.0]) + noise * np.random.default_rng(seed).standard_normal(n)
    return true, u, y


@pytest.fixture(scope="module")
def record():
    return _record()


def _start(true: PWARX, scale: float, seed: int, offset: float = 0.0) -> PWARX:
    theta = THETA + scale * np.random.default_rng(seed).standard_normal(THETA.shape)
    return PWARX.from_parts(theta, (W, np.array([offset, -offset])), 1, 1, "modified")


def test_holdout_splits_the_tail_and_never_raises_the_held_out_cost(record):
    true, u, y = record
    start = _start(true, 0.1, 1)
    res = refine_hard(start, u, y, holdout=0.25, rounds=3)
    k = 225  # 300 * (1 - 0.25): trained on 0..224, held out 225..299 run from y[224]
    assert res.initial_cost == pytest.approx(simulation_cost(res.start, u[:k], y[:k]))
    assert res.initial_validation_cost == pytest.approx(simulation_cost(res.start, u[k - 1 :], y[k - 1 :]))
    assert res.validation_cost == pytest.approx(simulation_cost(res.model, u[k - 1 :], y[k - 1 :]))
    assert np.all(np.diff(res.cost_history) < 0)
    assert np.all(np.diff(res.validation_history) <= 0)
    assert res.validation_history.size == res.cost_history.size
    assert res.validation_cost <= res.initial_validation_cost


@settings(max_examples=4, deadline=None)
@given(scale=st.floats(0.02, 0.3), seed=st.integers(0, 1000))
def test_a_held_out_record_is_never_simulated_worse_than_by_the_start(scale, seed):
    true, u, y = _record(200, noise=0.05, seed=seed % 7)
    uv = po.signals.uniform(120, -1.0, 1.0, random_state=seed + 1)
    yv = true.simulate(uv, [0.0])
    start = _start(true, scale, seed)
    res = refine_hard(start, u, y, rounds=2, max_iter=30, validation=(uv, yv))
    assert res.validation_cost <= res.initial_validation_cost
    assert res.final_cost <= res.initial_cost
    assert np.all(np.diff(res.validation_history) <= 0)


def test_without_a_held_out_record_there_is_no_validation_history(record):
    true, u, y = record
    res = refine_hard(_start(true, 0.1, 1), u, y, rounds=1)
    assert res.validation_history.size == 0 and np.isnan(res.validation_cost)


def test_repartition_moves_a_misplaced_boundary(record):
    true, u, y = record
    # right submodels, boundary moved from y = 0 to y = 0.3: the fixed partition cannot fix it
    start = PWARX.from_parts(THETA, (W, np.array([0.9, -0.9])), 1, 1, "modified")
    fixed = refine_hard(start, u, y, rounds=2)
    moved = refine_hard(start, u, y, rounds=2, repartition=True)
    assert moved.repartitions >= 1
    assert moved.final_cost < fixed.final_cost
    assert np.all(np.diff(moved.cost_history) < 0)
    assert type(moved.model.classifier_) is type(start.classifier_)
    assert moved.final_cost == pytest.approx(simulation_cost(moved.model, u, y))
    # the re-fitted boundary is near the true one (y = 0): the modes of the true model's run agree
    sim = true.simulate(u, y[:1])
    agree = np.mean(moved.model.mode(sim[:-1, None]) == true.mode(sim[:-1, None]))
    assert agree > 0.97


def test_bad_held_out_options_rejected(record):
    true, u, y = record
    start = _start(true, 0.1, 1)
    with pytest.raises(ValueError, match="not both"):
        refine_hard(start, u, y, validation=(u, y), holdout=0.2)
    with pytest.raises(ValueError, match="holdout"):
        refine_hard(start, u, y, holdout=0.6)
    with pytest.raises(ValueError, match="holdout"):
        refine_hard(start, u, y, holdout=0.0)
    with pytest.raises(TypeError, match="holdout"):
        refine_hard(start, u, y, holdout="0.2")
    with pytest.raises(DataError, match="holdout=0.05 of 10 samples leaves too few"):
        refine_hard(start, u[:10], y[:10], holdout=0.05)
    # the training part must give each submodel its parameters' worth of rows (the rule of PWARX.fit)
    with pytest.raises(DataError, match="the training part of holdout=0.5 give 4 regressor rows"):
        refine_hard(start, u[:10], y[:10], holdout=0.5)
    with pytest.raises(TypeError, match="pair"):
        refine_hard(start, u, y, validation=u)
