"""Tests of closed_loop / ClosedLoopResult and of the PID baseline."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import pwaopt as po
from pwaopt import classifiers
from pwaopt.control import PID, OneStepAhead, tune_pid
from pwaopt.control.closed_loop import ClosedLoopResult, closed_loop
from pwaopt.exceptions import DataError, SolverError


def make_model(theta, clf, na, nb, regressor):
    from pwaopt.pwarx import PWARX

    return PWARX.from_parts(theta, clf, na, nb, regressor)


class LinearArx:
    """y(t+1) = 0.5 y(t) - 0.1 y(t-1) + 2 u(t) + 0.4 u(t-1) + 0.1, state [y(t), y(t-1), u(t-1)]."""

    name = "linear-arx"
    n_u = 1
    n_y = 1
    n_x = 3
    ts = 1.0
    n_modes = None
    theta = np.array([0.5, -0.1, 2.0, 0.4, 0.1])

    def initial_state(self):
        return np.zeros(3)

    def step(self, x, u, mode=None):
        u = float(np.asarray(u).reshape(-1)[0])
        y1 = self.theta @ np.array([x[0], x[1], u, x[2], 1.0])
        return np.array([y1, x[0], u])

    def output(self, x):
        return np.array([x[0]])

    def mode_of(self, x, u):
        return None


def _exact_model(regressor):
    """N = 1 model equal to LinearArx (classifier: constant)."""
    n = 4 if regressor == "standard" else 3
    X = np.random.default_rng(0).uniform(-1, 1, (20, n))
    clf = classifiers.get("logistic").fit(X, np.zeros(20, dtype=int), 1)
    return make_model(LinearArx.theta[None, :], clf, 2, 2, regressor)


def test_timing_convention_perfect_model():
    plant = LinearArx()
    ref = po.signals.reference_4_21(60)
    for method, reg in (("V", "modified"), ("IV", "standard"), ("I", "standard")):
        ctrl = OneStepAhead(_exact_model(reg), method=method, search_range=(-50, 50))
        res = closed_loop(plant, ctrl, ref)
        # u[t] is chosen at t for reference[t+1]: a perfect model tracks from t = 1
        np.testing.assert_allclose(res.y[1:], ref[1:], atol=1e-10)
        assert res.tracking_error_variance() < 1e-20
        for a in (res.y, res.u, res.mode, res.feasible, res.step_seconds, res.reference):
            assert a.shape[0] == ref.shape[0]
        assert res.plant_mode is None
        assert np.all(res.mode == 0) and res.n_infeasible == 0
        assert res.total_seconds > 0 and res.mean_step_seconds > 0


def test_result_is_frozen_and_checked():
    res = closed_loop(LinearArx(), PID(0.2, 0.05), np.ones(10))
    with pytest.raises(ValueError):
        res.y[0] = 1.0
    with pytest.raises(AttributeError):
        res.y = np.zeros(10)
    with pytest.raises(DataError, match="rows like reference"):
        ClosedLoopResult(np.zeros(3), np.zeros(3), np.zeros(3), None, np.ones(3), np.zeros(3), np.zeros(4))
    assert np.all(res.mode == -1)


def test_inputs_never_modified():
    ref = np.linspace(0, 1, 15)
    ref0 = ref.copy()
    closed_loop(LinearArx(), PID(0.3, 0.1), ref)
    np.testing.assert_array_equal(ref, ref0)


def test_randomly_switched_plant_modes():
    plant = po.models.get("switched-linear")
    ref = np.ones(30)
    pid = PID(0.05, 0.02)
    a = closed_loop(plant, pid, ref, random_state=3)
    b = closed_loop(plant, pid, ref, random_state=3)
    np.testing.assert_array_equal(a.plant_mode, b.plant_mode)
    np.testing.assert_array_equal(a.y, b.y)
    assert set(np.unique(a.plant_mode)) <= set(range(plant.n_modes))
    modes = np.arange(30) % plant.n_modes
    c = closed_loop(plant, pid, ref, modes=modes)
    np.testing.assert_array_equal(c.plant_mode, modes)
    with pytest.raises(ValueError, match="0..3"):
        closed_loop(plant, pid, ref, modes=np.full(30, 7))
    with pytest.raises(DataError, match="shape"):
        closed_loop(plant, pid, ref, modes=np.zeros(5))
    with pytest.raises(ValueError, match="randomly switched"):
        closed_loop(LinearArx(), pid, ref, modes=modes)


def test_noise_reproducible():
    ref = np.ones(20)
    a = closed_loop(LinearArx(), PID(0.2, 0.05), ref, noise=0.1, random_state=1)
    b = closed_loop(LinearArx(), PID(0.2, 0.05), ref, noise=0.1, random_state=1)
    c = closed_loop(LinearArx(), PID(0.2, 0.05), ref, noise=0.1, random_state=2)
    np.testing.assert_array_equal(a.y, b.y)
    assert not np.array_equal(a.y, c.y)


def test_bad_arguments():
    with pytest.raises(DataError, match="reference"):
        closed_loop(LinearArx(), PID(0.1), [0.0, np.nan, 1.0])
    with pytest.raises(DataError, match="reference"):
        closed_loop(LinearArx(), PID(0.1), np.zeros((4, 2)))
    with pytest.raises(TypeError, match="plant"):
        closed_loop(object(), PID(0.1), np.zeros(4))
    with pytest.raises(TypeError, match="controller"):
        closed_loop(LinearArx(), object(), np.zeros(4))

    class Broken:
        def step(self, y, u, r):
            return float("nan")

    with pytest.raises(SolverError, match="finite"):
        closed_loop(LinearArx(), Broken(), np.zeros(4))


def test_u_init_and_x0_on_arm():
    arm = po.models.get("robot-arm")
    ref = po.signals.reference_4_28(30)
    res = closed_loop(arm, PID(0.5, 0.0, u_offset=np.pi), ref, u_init=np.pi)
    assert res.y[0] == pytest.approx(np.pi)
    res2 = closed_loop(arm, PID(0.5, 0.0, u_offset=np.pi), ref, x0=[np.pi + 0.1, 0.0])
    assert res2.y[0] == pytest.approx(np.pi + 0.1)


def test_pid_bounds_and_tuning():
    plant = LinearArx()
    ref = po.signals.reference_4_21(120)
    pid = PID(0.3, 0.2, 0.0, u_bounds=(-0.2, 0.2))
    res = closed_loop(plant, pid, ref)
    assert np.all(np.abs(res.u) <= 0.2 + 1e-12)
    start = (0.05, 0.0, 0.0)
    base = closed_loop(plant, PID(*start), ref).tracking_error_variance()
    tuned = tune_pid(plant, ref, start=start, maxiter=150)
    var = closed_loop(plant, tuned, ref).tracking_error_variance()
    assert var < base
    assert var == pytest.approx(tuned.tuned_variance_, rel=1e-9)
    with pytest.raises(DataError):
        PID(0.1).step([np.nan], [], 1.0)
    with pytest.raises(DataError, match="y_history needs at least 1 output"):
        PID(0.1).step([], [], 1.0)


@pytest.mark.parametrize(("ref", "kw", "message"), [
    (np.r_[np.ones(19), np.nan], {}, "reference"),
    (np.ones((20, 2)), {}, "reference must have shape"),
    (np.ones(20), {"u_init": np.nan}, "u_init"),
])
def test_tune_pid_refuses_bad_inputs_instead_of_returning_its_start(ref, kw, message):
    with pytest.raises(DataError, match=message):
        tune_pid(LinearArx(), ref, maxiter=5, **kw)


# --------------------------------------------------------------------------- tracking measures
def _result(y, u, mode, reference, diverged_at=None):
    T = len(reference)
    return ClosedLoopResult(np.asarray(y, float), np.asarray(u, float), np.asarray(mode), None, np.ones(T, bool),
                            np.full(T, 1e-3), np.asarray(reference, float), diverged_at)


def test_tracking_measures_by_hand():
    res = _result(y=[5.0, 1.0, 0.0, 4.0], u=[1.0, -3.0, 2.0, 0.5], mode=[0, 0, 1, 1], reference=[0.0, 2.0, 2.0, 2.0])
    e = np.array([1.0, 2.0, -2.0])  # reference - y from t = 1 (y(0) is not controlled)
    assert res.tracking_error_variance() == pytest.approx(np.var(e))
    assert res.rms_error() == pytest.approx(np.sqrt(np.mean(e**2)))
    assert res.max_abs_error() == 2.0 and res.max_abs_error(start=0) == 5.0
    assert res.rms_error(start=0) == pytest.approx(np.sqrt((25 + 1 + 4 + 4) / 4))
    assert res.max_abs_input == 3.0 and res.n_mode_switches == 1 and res.n_steps_run == 4


def test_tracking_measures_of_a_diverged_run_count_the_steps_run():
    res = _result(y=[0.0, 1.0, 1e9, np.nan], u=[1.0, -2.0, np.nan, np.nan], mode=[0, 1, 0, -1],
                  reference=[0.0, 0.0, 0.0, 0.0], diverged_at=2)
    assert res.n_steps_run == 2 and res.max_abs_input == 2.0 and res.n_mode_switches == 1
    assert np.isnan(res.rms_error()) and np.isnan(res.tracking_error_variance())
    early = _result(y=[1e9, np.nan], u=[np.nan, np.nan], mode=[-1, -1], reference=[0.0, 0.0], diverged_at=0)
    assert np.isnan(early.max_abs_input) and early.n_mode_switches == 0


@given(st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=40), st.floats(-10, 10))
def test_rms_error_bounds_the_variance_and_the_max_bounds_the_rms(ys, r):
    T = len(ys)
    res = _result(y=ys, u=np.zeros(T), mode=np.zeros(T, int), reference=np.full(T, r))
    assert res.tracking_error_variance() <= res.rms_error() ** 2 * (1 + 1e-9) + 1e-9
    assert res.rms_error() <= res.max_abs_error() * (1 + 1e-9) + 1e-12
