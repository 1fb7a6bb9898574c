"""RefineProblem: built once, solved many times; refine() is build + solve + post-process."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning, DataError
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.refine import refine
from pwaopt.pwarx.refine_problem import RefineProblem, RefineRun, segment_bounds
from pwaopt.pwarx.smooth import SmoothPWARX

THETA = np.array([[0.6, 1.0, 0.3], [0.3, 0.7, -0.3]])
W = np.array([[-3.0], [3.0]])
TAU = 0.05


@pytest.fixture(scope="module")
def record():
    true = SmoothPWARX.from_pwarx(PWARX.from_parts(THETA, (W, np.zeros(2)), 1, 1, "modified"), TAU)
    u = po.signals.uniform(240, -1.0, 1.0, random_state=3)
    y = true.simulate(u, [0.0])
    rng = np.random.default_rng(7)
    start = true.with_parameters(true.parameters() + 0.1 * rng.standard_normal(true.n_parameters))
    return start, u, y


def _same_run(a: RefineRun, b: RefineRun) -> None:
    np.testing.assert_array_equal(a.parameters, b.parameters)
    np.testing.assert_array_equal(a.y_init, b.y_init)
    np.testing.assert_array_equal(a.cost_history, b.cost_history)
    np.testing.assert_array_equal(a.validation_history, b.validation_history)
    assert (a.cost, a.key, a.status, a.iterations, a.best_iteration, a.max_gap) == (
        b.cost, b.key, b.status, b.iterations, b.best_iteration, b.max_gap)


def test_solve_twice_gives_the_same_answer_and_equals_refine(record):
    start, u, y = record
    options = dict(segments=3, reg=1e-4, max_iter=40, hessian="exact")
    problem = RefineProblem(start, u, y, **options)
    first, second = problem.solve(), problem.solve(problem.p_start)
    _same_run(first, second)
    assert first.cost <= problem.initial_cost
    with pytest.warns(ConvergenceWarning, match="Maximum_Iterations_Exceeded"):
        res = refine(start, u, y, **options)  # at the start's own temperature, as the problem
    np.testing.assert_array_equal(res.model.parameters(), start.with_parameters(first.parameters).parameters())
    np.testing.assert_array_equal(res.y_init, first.y_init)
    assert (res.final_cost, res.iterations, res.status, res.max_gap) == (
        first.cost, first.iterations, first.status, first.max_gap)
    assert res.initial_cost == problem.initial_cost


def test_restarts_reuse_the_problem_and_match_refine(record):
    start, u, y = record
    options = dict(segments=2, max_iter=15, validation=(u[160:], y[160:]), patience=4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        problem = RefineProblem(start, u[:160], y[:160], **options)
        rng = np.random.default_rng(0)
        runs = [problem.solve(problem.p_start if k == 0 else problem.perturbed_start(rng, 0.02)) for k in range(3)]
        again = problem.solve(problem.p_start)
        res = refine(start, u[:160], y[:160], n_starts=3, random_state=0, **options)
    _same_run(runs[0], again)  # a restart in between leaves no trace
    best = min(runs, key=lambda r: r.key)
    assert res.validation_cost == pytest.approx(best.key) or not res.accepted
    np.testing.assert_array_equal(res.validation_history, best.validation_history)
    assert problem.has_validation and np.isfinite(problem.initial_validation_cost)


def test_stable_margin_projects_the_start(record):
    start, u, y = record
    problem = RefineProblem(start, u, y, segments=2, max_iter=5, stable_margin=0.5)
    radius = np.max(np.abs(problem.start.theta_[:, 0]))  # na = 1: the AR coefficient is the pole
    assert radius <= 0.5 + 1e-12
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        run = problem.solve()
    assert np.all(np.abs(run.parameters.reshape(-1)[: THETA.size].reshape(THETA.shape)[:, 0]) <= 0.5 + 1e-9)


def test_bad_inputs(record):
    start, u, y = record
    with pytest.raises(TypeError, match="SmoothPWARX"):
        RefineProblem(start.to_pwarx(), u, y)
    problem = RefineProblem(start, u, y, segments=2, max_iter=1)
    with pytest.raises(DataError, match="start must have shape"):
        problem.solve(np.zeros(3))
    with pytest.raises(DataError, match="NaN"):
        problem.solve(np.full(problem.n_p, np.nan))
    with pytest.raises(ValueError, match="validation record"):
        problem.heldout_cost(problem.p_start)
    assert not problem.has_validation and np.isnan(problem.initial_validation_cost)


def test_segment_bounds_cover_the_record():
    bounds = segment_bounds(101, 4)
    assert bounds[0][0] == 0 and bounds[-1][1] == 101
    assert all(b == c for (_, b), (c, _) in zip(bounds[:-1], bounds[1:]))
    assert max(b - a for a, b in bounds) - min(b - a for a, b in bounds) <= 1
