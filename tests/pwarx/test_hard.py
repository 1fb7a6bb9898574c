"""Simulation-error refinement of the hard model (refine_hard) and temperature continuation (anneal)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning, DataError
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.hard import anneal, free_run_modes, refine_hard
from pwaopt.pwarx.refine import simulation_cost
from pwaopt.pwarx.stability import spectral_radius, within_radius

THETA = np.array([[0.6, 1.0, 0.3], [0.3, 0.7, -0.3]])
W = np.array([[-3.0], [3.0]])


@pytest.fixture(scope="module")
def record():
    true = PWARX.from_parts(THETA, (W, np.zeros(2)), 1, 1, "modified")
    u = po.signals.uniform(400, -1.0, 1.0, random_state=3)
    y = true.simulate(u, [0.0]) + 0.02 * np.random.default_rng(0).standard_normal(400)
    start = PWARX.from_parts(THETA + 0.1 * np.random.default_rng(1).standard_normal(THETA.shape), true.classifier_,
                             1, 1, "modified")
    return true, start, u, y


def test_free_run_modes_follow_the_partition(record):
    true, _, u, y = record
    sim, sigma = free_run_modes(true, u, y[:1])
    np.testing.assert_array_equal(sim, true.simulate(u, y[:1]))
    # the mode of step t is the partition's at the simulated regressor [y_sim(t)] (x~ drops u(t))
    np.testing.assert_array_equal(sigma, (sim[:-1] >= 0).astype(int))


def test_refine_hard_lowers_the_hard_cost_and_keeps_the_partition(record):
    _, start, u, y = record
    res = refine_hard(start, u[:300], y[:300], validation=(u[300:], y[300:]))
    assert res.final_cost <= res.initial_cost
    assert np.all(np.diff(res.cost_history) < 0)
    assert res.validation_cost <= res.initial_validation_cost
    assert res.model.classifier_ is start.classifier_  # the partition is fixed
    assert res.final_cost == pytest.approx(simulation_cost(res.model, u[:300], y[:300]))
    assert po.max_parameter_error(res.model.theta_, THETA) < po.max_parameter_error(start.theta_, THETA)


def test_refine_hard_with_stable_margin(record):
    _, start, u, y = record
    unstable = PWARX.from_parts(np.array([[1.1, 1.0, 0.3], [0.3, 0.7, -0.3]]), start.classifier_, 1, 1, "modified")
    res = refine_hard(unstable, u, y, rounds=2, stable_margin=0.1)
    for m in (res.start, res.model):
        assert max(spectral_radius(th[:1]) for th in m.theta_) <= 0.9 + 1e-9
    # the given (unprojected) model's training cost is reported beside the projected start's
    assert res.given_cost == pytest.approx(simulation_cost(unstable, u, y))
    assert res.initial_cost == pytest.approx(simulation_cost(res.start, u, y)) != res.given_cost


def test_a_rejected_round_is_solved_again_with_its_full_steps_modes(record, monkeypatch):
    import pwaopt.pwarx.hard as hard

    _, start, u, y = record
    real_round, calls = hard._round, []

    def first_solve_useless(model, U, Y, sigma, theta_start, *args):
        calls.append(sigma.copy())
        if len(calls) == 1:  # a step every halving of which raises the training cost
            return theta_start + np.array([0.0, 0.0, 5.0, 0.0, 0.0, -5.0])
        return real_round(model, U, Y, calls[0], theta_start, *args)  # a useful step, whatever modes it is given

    monkeypatch.setattr(hard, "_round", first_solve_useless)
    plain = refine_hard(start, u, y, rounds=1)
    assert not plain.accepted and plain.rejections["training"] == hard.HALVINGS + 1
    calls.clear()
    retry = refine_hard(start, u, y, rounds=1, mode_retries=1)
    assert retry.accepted and retry.final_cost < retry.initial_cost and len(calls) == 2
    # the retry's modes are those of the rejected full step's own free run
    _, expected = free_run_modes(PWARX.from_parts(start.theta_ + np.array([[0.0, 0.0, 5.0], [0.0, 0.0, -5.0]]),
                                                  start.classifier_, 1, 1, "modified"), u, y[:1])
    np.testing.assert_array_equal(calls[1], expected)
    assert not np.array_equal(calls[0], calls[1])
    with pytest.raises(ValueError, match="mode_retries"):
        refine_hard(start, u, y, mode_retries=-1)


def test_without_a_margin_the_given_model_is_the_start(record):
    _, start, u, y = record
    res = refine_hard(start, u[:300], y[:300], rounds=1, validation=(u[300:], y[300:]))
    assert res.given_cost == res.initial_cost and res.given_validation_cost == res.initial_validation_cost


def test_anneal_stages_and_choice(record):
    _, start, u, y = record
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        res = anneal(start, u[:300], y[:300], temperatures=(0.3, 0.1), validation=(u[300:], y[300:]), max_iter=30)
    assert [s["temperature"] for s in res.stages] == [0.3, 0.1]
    assert res.chosen == int(np.argmin([s["hard_validation"] for s in res.stages]))
    assert isinstance(res.model, PWARX)
    assert res.stages[res.chosen]["hard_validation"] == pytest.approx(simulation_cost(res.model, u[300:], y[300:]))


def test_bad_input_rejected(record):
    _, start, u, y = record
    with pytest.raises(TypeError, match="PWARX"):
        refine_hard("model", u, y)
    with pytest.raises(DataError):
        refine_hard(start, u[:-1], y)
    with pytest.raises(ValueError, match="rounds"):
        refine_hard(start, u, y, rounds=0)
    with pytest.raises(ValueError, match="decreasing"):
        anneal(start, u, y, temperatures=(0.1, 0.3))
    with pytest.raises(TypeError, match="temperatures"):
        anneal(start, u, y, temperature=0.1)


def test_step_halving_keeps_the_stability_margin():
    """The halved steps are taken in the reflection coefficients: the stable set is not convex in theta."""
    rng = np.random.default_rng(0)
    T = 300
    u, y = rng.uniform(-1, 1, T), np.zeros(T)
    for t in range(4, T - 1):
        y[t + 1] = (1.6 * y[t] - 0.9 * y[t - 1] + 0.2 * y[t - 2] + 0.3 * u[t] if y[t] > 0
                    else -0.6 * y[t] - 0.5 * y[t - 1] - 0.2 * y[t - 2] + 0.5 * u[t] - 0.1)
    y += 0.02 * rng.standard_normal(T)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m0 = po.PWARX(n_models=2, na=4, nb=1, classifier="logistic", random_state=0).fit(u, y)
        # at margin 0.6 this record's steps are all taken whole since the AR parts are certified inside the
        # disc (within_radius, 2026-12-22: other starts); at 0.65 some are halved, which is what is tested
        res = refine_hard(m0, u, y, stable_margin=0.65, max_iter=30, rounds=4)
    assert res.rejections["training"] > 0  # steps were halved (a radius of 0.4221 > 0.4 ended the run before)
    assert max(spectral_radius(th[:4]) for th in res.model.theta_) <= 0.35 + 1e-6
    assert all(within_radius(th[:4], 0.65) for th in res.model.theta_)  # the float coefficients, exactly


def test_the_module_the_messages_name_is_reachable_from_the_package():
    assert po.pwarx.hard.refine_hard is refine_hard  # an AttributeError after 'import pwaopt' before


def test_the_refined_model_keeps_the_given_models_settings():
    rng = np.random.default_rng(0)
    T = 400
    u, y = rng.uniform(-1, 1, T), np.zeros(T)
    for t in range(T - 1):
        y[t + 1] = (0.5 * y[t] + u[t] if y[t] > 0 else -0.4 * y[t] + 0.6 * u[t] - 0.2)
    y += 0.01 * rng.standard_normal(T)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = po.PWARX(n_models=2, na=1, nb=1, method_options={"n_init": 3}, refinement_options={"loss": "squared"},
                     stable_margin=0.1, random_state=0).fit(u, y)
        res = refine_hard(m, u[:300], y[:300], validation=(u[300:], y[300:]), rounds=1)
    given, refined = m.get_params(deep=False), res.model.get_params(deep=False)
    for key in ("method_options", "refinement", "refinement_options", "stable_margin", "random_state",
                "output_limits", "n_models", "na", "nb", "regressor"):
        assert refined[key] == given[key], key
