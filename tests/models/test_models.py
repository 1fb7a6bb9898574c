"""Tests of the plant catalogue pwaopt.models and the plant protocol."""

from __future__ import annotations

import time

import numpy as np
import pytest

from pwaopt import models, signals
from pwaopt.exceptions import DataError
from pwaopt.plant import Plant, is_randomly_switched
from pwaopt.regressors import add_constant, arx_regressors

ALL = [
    "switched-linear",
    "switched-nonlinear",
    "pwa1",
    "pwa2",
    "nl1",
    "nl2",
    "nl3",
    "dc-motor",
    "robot-arm",
    "ss-5.20",
    "ss-5.71",
    "ss-nl-5.77",
]
RANDOM = ["switched-linear", "switched-nonlinear", "ss-5.20", "ss-5.71", "ss-nl-5.77"]
PWA = ["pwa1", "pwa2"]


def _input(plant, T, seed=0):
    lo, hi = plant.default_input_range or (-1.0, 1.0)
    if plant.name == "robot-arm":
        lo, hi = np.pi - 1.0, np.pi + 1.0
    return signals.uniform(T, lo, hi, random_state=seed)


def test_names_are_the_catalogue():
    assert models.names() == sorted(ALL)


@pytest.mark.parametrize("name", ALL)
def test_protocol_and_shapes(name):
    plant = models.get(name)
    assert isinstance(plant, Plant)
    assert plant.name == name
    assert "(" in plant.equation and "." in plant.equation
    assert plant.n_u == 1 and plant.n_y == 1
    T = 25
    u = _input(plant, T)
    u_before = u.copy()
    y = plant.simulate(u, random_state=0)
    assert y.shape == (T,)
    np.testing.assert_array_equal(u, u_before)  # not modified in place
    res = plant.simulate(u.reshape(-1, 1), random_state=0, return_state=True)
    assert isinstance(res, models.SimulationResult)
    assert res.y.shape == (T,) and res.x.shape == (T, plant.n_x)
    np.testing.assert_allclose(res.x[0], plant.initial_state())
    np.testing.assert_allclose(res.y, y)
    if plant.n_modes is None:
        assert res.mode is None
    else:
        assert res.mode.shape == (T,) and res.mode.dtype.kind == "i"
        assert res.mode.min() >= 0 and res.mode.max() < plant.n_modes
    assert is_randomly_switched(plant) == (name in RANDOM)
    assert plant.output(plant.initial_state()).shape == (1,)
    mode = 0 if name in RANDOM else None
    assert plant.step(plant.initial_state(), u[0], mode).shape == (plant.n_x,)


@pytest.mark.parametrize("name", ALL)
def test_mapaccum_equals_step_loop(name, monkeypatch):
    monkeypatch.setattr(models._base, "CHUNK", 7)  # exercise several chunks
    plant = models.get(name)
    T = 30
    u = _input(plant, T, seed=3)
    res = plant.simulate(u, random_state=5, return_state=True)
    x = plant.initial_state()
    for t in range(T):
        np.testing.assert_allclose(res.x[t], x, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(res.y[t], plant.output(x)[0], rtol=1e-10, atol=1e-10)
        if name in PWA:
            assert res.mode[t] == plant.mode_of(x, u[t])
        mode = int(res.mode[t]) if name in RANDOM else None
        x = plant.step(x, u[t], mode)


def test_switched_linear_is_recursion_254():
    plant = models.get("switched-linear")
    rng = np.random.default_rng(1)
    T = 100
    u = rng.uniform(0, 10, T)
    modes = rng.integers(0, 4, T)
    y = plant.simulate(u, modes=modes)
    a = {0: (-0.5, -0.9, 0.8, 0.3), 1: (-0.7, -0.3, 0.2, 0.4), 2: (-0.3, -0.2, 0.6, 0.2), 3: (-0.6, -0.8, 0.2, 0.1)}
    ref = np.zeros(T)
    y_prev, u_prev = 0.0, 0.0  # y(-1) = u(-1) = 0, y(0) = 0
    for t in range(T - 1):
        c = a[int(modes[t])]
        ref[t + 1] = c[0] * ref[t] + c[1] * y_prev + c[2] * u[t] + c[3] * u_prev
        y_prev, u_prev = ref[t], u[t]
    np.testing.assert_allclose(y, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["switched-linear", "pwa1", "pwa2", "ss-5.20", "ss-5.71"])
def test_true_theta_reproduces_outputs(name):
    plant = models.get(name)
    T = 400
    u = _input(plant, T, seed=2)
    res = plant.simulate(u, random_state=4, return_state=True)
    reg = arx_regressors(u, res.y, plant.na, plant.nb)
    Phi = add_constant(reg.X) if plant.affine else reg.X
    assert plant.true_theta.shape == (plant.n_modes, Phi.shape[1])
    modes = res.mode[reg.t]
    if name.startswith("ss-"):
        # a model of y(t+1) depends on (sigma(t-1), sigma(t)): transition models
        prev = res.mode[reg.t - 1]
        pred = np.array([Phi[i] @ plant.transition_theta[(int(p), int(m))] for i, (p, m) in enumerate(zip(prev, modes))])
        np.testing.assert_allclose(pred, reg.Y, atol=1e-9)
        stay = prev == modes
        pred_stay = np.einsum("ij,ij->i", Phi[stay], plant.true_theta[modes[stay]])
        np.testing.assert_allclose(pred_stay, reg.Y[stay], atol=1e-9)
    else:
        pred = np.einsum("ij,ij->i", Phi, plant.true_theta[modes])
        np.testing.assert_allclose(pred, reg.Y, atol=1e-9)
    assert len(np.unique(modes)) == plant.n_modes


def test_transition_models_571():
    tt = models.get("ss-5.71").transition_theta
    np.testing.assert_allclose(tt[(0, 0)], [-0.5, -0.9, 0.8, 0.3])  # (5.73)
    np.testing.assert_allclose(tt[(1, 1)], [-0.7, -0.3, 0.2, 0.4])  # (5.74)
    np.testing.assert_allclose(tt[(0, 1)], [-0.7, -0.9, 0.2, 0.3])  # (5.75): 1 -> 2
    np.testing.assert_allclose(tt[(1, 0)], [-0.5, -0.3, 0.8, 0.4])  # (5.76): 2 -> 1


def test_ss520_parameters_and_matrices():
    plant = models.get("ss-5.20")
    np.testing.assert_allclose(plant.As[0], [[0.7859, 1.0], [-0.3679, 0.0]])
    np.testing.assert_allclose(plant.Bs[1].ravel(), [1.0186, 0.6456])
    np.testing.assert_allclose(plant.C, [[1.0, 0.0]])
    other = models.get("ss-5.20", a1=(0.1, 0.2))
    np.testing.assert_allclose(other.true_theta[0, :2], [-0.1, -0.2])


def test_ss577_linearisation():
    plant = models.get("ss-nl-5.77")
    np.testing.assert_allclose(plant.As[0], [[0.0, 2.5], [0.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(plant.Bs[0].ravel(), [0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(plant.As[1], [[0.1, 2.0], [0.0, 0.1]], atol=1e-12)
    np.testing.assert_allclose(plant.Bs[1].ravel(), [2.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(plant.C, [[1.0, 1.0]])
    for m in (0, 1):
        np.testing.assert_allclose(plant.step(np.zeros(2), 0.0, m), 0.0)


def test_pwa_mode_of_matches_regions():
    pwa1 = models.get("pwa1")
    for y in (-10.0, -3.0, -1e-9, 0.0, 4.0, 10.0):
        assert pwa1.mode_of([y], 0.0) == (0 if y < 0 else 1)
    pwa2 = models.get("pwa2")
    u = signals.uniform(300, -13, 13, random_state=0)
    res = pwa2.simulate(u, return_state=True)
    reg = arx_regressors(u, res.y, 4, 4)
    expected = (reg.X @ (0.2 * np.ones(8)) >= 0).astype(int)
    np.testing.assert_array_equal(res.mode[reg.t], expected)
    # with zero initial values, the first regressors equal the padded ones
    assert res.mode[0] == (0 if 0.2 * u[0] < 0 else 1)


def test_same_seed_same_result():
    plant = models.get("switched-linear")
    u = signals.uniform(200, 0, 10, random_state=0)
    a = plant.simulate(u, noise=0.1, random_state=7, return_state=True)
    b = plant.simulate(u, noise=0.1, random_state=7, return_state=True)
    c = plant.simulate(u, noise=0.1, random_state=8, return_state=True)
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.mode, b.mode)
    assert not np.array_equal(a.mode, c.mode)
    assert np.bincount(plant.simulate(u, random_state=1, return_state=True).mode, minlength=4).min() > 20


def test_measurement_noise_does_not_enter_dynamics():
    plant = models.get("nl2")
    u = signals.uniform(2000, -2.2, 2.2, random_state=0)
    clean = plant.simulate(u, return_state=True)
    noisy = plant.simulate(u, noise=0.2, random_state=0, return_state=True)
    np.testing.assert_array_equal(noisy.x, clean.x)
    e = noisy.y - clean.y
    assert abs(e.std() - 0.2) < 0.02 and abs(e.mean()) < 0.02


def test_process_noise_is_equation_error():
    plant = models.get("pwa1")
    u = np.zeros(1000)
    res = plant.simulate(u, process_noise=0.1, random_state=0, return_state=True)
    reg = arx_regressors(u, res.y, 1, 0)
    eta = reg.Y - np.einsum("ij,ij->i", add_constant(reg.X), plant.true_theta[res.mode[reg.t]])
    assert abs(eta.std() - 0.1) < 0.01
    assert np.all(np.abs(res.y) < 11)
    with pytest.raises(ValueError, match="process noise"):
        models.get("nl3").simulate(np.zeros(5), process_noise=0.1)


def test_long_simulation_is_fast():
    plant = models.get("nl2")
    u = signals.uniform(100_000, -2.2, 2.2, random_state=0)
    plant.simulate(u[:100])
    t0 = time.perf_counter()
    y = plant.simulate(u)
    assert time.perf_counter() - t0 < 3.0  # about 0.07 s measured
    assert y.shape == (100_000,) and np.all(np.isfinite(y))


def test_motor_linear_region_resembles_343():
    motor = models.get("dc-motor")
    assert motor.ts == 0.02
    u = signals.motor_chirp(amplitude=2.5)  # stays below the amplifier limit
    v = motor.simulate(u)
    reg = arx_regressors(u, v, 1, 1)
    theta = np.linalg.lstsq(add_constant(reg.X), reg.Y, rcond=None)[0]
    np.testing.assert_allclose(theta[:2], [0.948, 0.283], atol=0.01)
    assert abs(theta[2]) < 0.03
    # velocity saturation near 15.7 rad/s; quantisation step of the estimate
    v_sat = motor.simulate(np.full(500, 5.0))
    assert abs(v_sat[-100:].mean() - 15.7) < 0.1
    q = 2 * np.pi / 500 / (0.001 * 113)  # counts differenced over the 1 ms velocity window
    np.testing.assert_allclose(v_sat / q, np.round(v_sat / q), atol=1e-6)
    assert motor.n_modes is None


def test_motor_saturates_from_about_2_9_volts():
    motor = models.get("dc-motor")
    steady = [motor.simulate(np.full(300, level))[-100:].mean() for level in (1.0, 2.0, 2.8, 3.0, 5.0)]
    np.testing.assert_allclose(steady[:2], [5.44, 10.88], rtol=0.02)  # proportional below the limit
    assert steady[2] < 15.4
    np.testing.assert_allclose(steady[3:], motor.max_velocity, atol=0.06)  # flat above it
    # the training chirp reaches the saturation only at its slowest frequencies
    v = motor.simulate(signals.motor_chirp()).reshape(8, -1)
    reached = np.abs(v).max(axis=1) > 0.98 * motor.max_velocity
    assert reached.tolist() == [True, True] + [False] * 6


def test_motor_velocity_window():
    # the window equal to the sampling time differences the 50 Hz samples
    motor = models.get("dc-motor", velocity_window=0.02)
    v = motor.simulate(np.full(300, 5.0))
    q = 2 * np.pi / 500 / (0.02 * 113)
    np.testing.assert_allclose(v / q, np.round(v / q), atol=1e-6)
    assert abs(v[-100:].mean() - motor.max_velocity) < 0.01
    with pytest.raises(ValueError, match="velocity_window"):
        models.get("dc-motor", velocity_window=0.05)


def test_arm_is_stabilised_near_pi():
    arm = models.get("robot-arm")
    assert arm.ts == 0.1
    np.testing.assert_allclose(arm.simulate(np.full(50, np.pi)), np.pi)
    r = signals.reference_3_51(1000)
    alpha = arm.simulate(r)
    assert np.all(np.abs(alpha - np.pi) < 2.5)
    step = arm.simulate(np.full(200, np.pi + 0.1))
    assert abs(step[-1] - np.pi) > 0.1  # gravity adds to the reference offset past pi
    assert abs(step[-1] - step[-2]) < 1e-6
    open_loop = models.get("robot-arm", pd=False)
    drift = open_loop.simulate(np.zeros(100), x0=[np.pi + 0.01, 0.0])
    assert abs(drift[-1] - np.pi) > 1.0  # upright is unstable without the PD loop


def test_bad_inputs_give_clear_errors():
    plant = models.get("nl2")
    with pytest.raises(DataError, match="u holds 1 NaN"):
        plant.simulate([0.0, np.nan, 1.0])
    with pytest.raises(DataError, match=r"u must have shape \(T,\) or \(T, 1\).*\(5, 2\)"):
        plant.simulate(np.zeros((5, 2)))
    with pytest.raises(DataError, match="u"):
        plant.simulate(np.zeros((2, 2, 2)))
    with pytest.raises(DataError, match="at least 1"):
        plant.simulate([])
    with pytest.raises(DataError, match=r"x0 must have shape \(3,\).*\(2,\)"):
        plant.simulate(np.zeros(4), x0=[0.0, 1.0])
    with pytest.raises(DataError, match="x0"):
        plant.simulate(np.zeros(4), x0=[0.0, np.inf, 0.0])
    with pytest.raises(ValueError, match="noise"):
        plant.simulate(np.zeros(4), noise=-1.0)
    with pytest.raises(ValueError, match="modes applies only"):
        plant.simulate(np.zeros(4), modes=[0, 0, 0, 0])
    with pytest.raises(DataError, match=r"x must have shape"):
        plant.step(np.zeros(2), 0.0)


def test_mode_errors():
    sw = models.get("switched-linear")
    with pytest.raises(DataError, match=r"modes must have shape \(4,\)"):
        sw.simulate(np.zeros(4), modes=[0, 1, 2])
    with pytest.raises(ValueError, match="modes must be in 0..3"):
        sw.simulate(np.zeros(4), modes=[0, 1, 2, 4])
    with pytest.raises(ValueError, match="needs mode"):
        sw.step(sw.initial_state(), 1.0)
    with pytest.raises(ValueError, match="mode must be in"):
        sw.step(sw.initial_state(), 1.0, 4)
    pwa = models.get("pwa2")
    with pytest.raises(ValueError, match="must be None"):
        pwa.step(pwa.initial_state(), 1.0, 0)
    with pytest.raises(ValueError, match="modes applies only"):
        pwa.simulate(np.zeros(3), modes=[0, 0, 0])


def test_unknown_name_lists_known_names():
    with pytest.raises(ValueError, match="unknown plant 'nl4'.*nl1, nl2"):
        models.get("nl4")
    with pytest.raises(TypeError):
        models.get("nl1", gain=2.0)
    assert models.get("pwa1", y0=2.0).initial_state()[0] == 2.0


@pytest.mark.parametrize(("name", "params", "message"), [
    ("pwa1", {"y0": np.nan}, "y0 must be finite"),
    ("robot-arm", {"ts": -0.1}, "ts must be > 0"),
    ("robot-arm", {"substeps": 0}, "substeps must be >= 1"),
    ("robot-arm", {"inertia": 0.0}, "inertia must be > 0"),
    ("dc-motor", {"counts_per_turn": 0}, "counts_per_turn must be >= 1"),
    ("dc-motor", {"velocity_window": 0.05}, "velocity_window must be at most ts"),
    ("dc-motor", {"resistance": np.nan}, "resistance must be finite"),
])
def test_plant_parameters_are_checked(name, params, message):
    with pytest.raises(ValueError, match=message):
        models.get(name, **params)
