"""Tests of the transition models of switched nonlinear systems (thesis 5.4.2, 5.5.3)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from pwaopt.exceptions import DataError, SolverError, UnobservableError
from pwaopt.transition import transition_models
from pwaopt.transition.nonlinear import (
    NonlinearTransitionModel,
    linearize_switched,
    local_transition_models,
    nonlinear_transition_models,
    simulate_switched_nonlinear,
)

# ---------------------------------------------------------------------------
# The switched nonlinear system (5.77), written from the thesis (modes from 0).
# ---------------------------------------------------------------------------


def f_577_mode0(xi, u):
    """Subsystem 1 of (5.77)."""
    x1, x2 = xi[0], xi[1]
    return ca.vertcat(
        5 * (1 - ca.exp(-x2)) / (1 + ca.exp(-x2)),
        0.1 * x1 * x2 + (6 + x1) * u / 6,
    )


def f_577_mode1(xi, u):
    """Subsystem 2 of (5.77)."""
    x1, x2 = xi[0], xi[1]
    return ca.vertcat(
        0.1 * x1 + 2 * (u + x2) / (1 + (u + x2) ** 2),
        0.1 * x2 + u * (2 + u**2) / (1 + x1**2 + x2**2),
    )


def h_577(xi):
    """Output of (5.77)."""
    return xi[0] + xi[1]


FS = [f_577_mode0, f_577_mode1]


def windows_error(models, y, u, sigma):
    """Largest relative error of the one-window predictions along a record."""
    p = 2
    worst, seen = 0.0, set()
    for t in range(len(u) - p):
        key = tuple(int(s) for s in sigma[t : t + p])
        seen.add(key)
        y_hat = models[key].predict(y[t : t + p], u[t : t + p])
        scale = np.max(np.abs(y[t : t + p + 1]))
        worst = max(worst, float(np.max(np.abs(y_hat - y[t + p]))) / scale)
    return worst, seen


def record(amplitude, seed, T=120, h=h_577):
    rng = np.random.default_rng(seed)
    u = rng.uniform(0.0, amplitude, T)  # the thesis draws u in [0, 1]; here near the origin
    sigma = rng.integers(0, 2, T)
    y = simulate_switched_nonlinear(FS, h, 2, u, sigma)
    return u, sigma, y


# ---------------------------------------------------------------------------
# (a) linearisation and local linear models
# ---------------------------------------------------------------------------


def test_linearisation_of_577():
    As, Bs, C = linearize_switched(FS, h_577, 2)
    np.testing.assert_allclose(As[0], [[0.0, 2.5], [0.0, 0.0]], atol=1e-15)  # (5.55)
    np.testing.assert_allclose(As[1], [[0.1, 2.0], [0.0, 0.1]], atol=1e-15)
    np.testing.assert_allclose(Bs[0], [[0.0], [1.0]], atol=1e-15)  # (5.56)
    np.testing.assert_allclose(Bs[1], [[2.0], [2.0]], atol=1e-15)
    np.testing.assert_allclose(C, [[1.0, 1.0]], atol=1e-15)  # (5.57)


def test_local_models_are_the_linear_transition_models():
    lm = local_transition_models(FS, h_577, 2)
    ref = transition_models(*linearize_switched(FS, h_577, 2))
    assert set(lm) == {(0, 0), (0, 1), (1, 0), (1, 1)}  # N**p = 4 by Theorem 5.2
    for key in ref:
        np.testing.assert_allclose(lm[key].alpha, ref[key].alpha, atol=1e-14)
        np.testing.assert_allclose(lm[key].beta, ref[key].beta, atol=1e-14)


def test_jacobian_of_exact_map_at_origin_is_local_linear_model():
    nm = nonlinear_transition_models(FS, h_577, 2)
    Y, U = ca.MX.sym("Y", 2, 1), ca.MX.sym("U", 2, 1)
    for key, m in nm.items():
        jac = ca.Function("jf", [Y, U], [ca.jacobian(m.function(Y, U), ca.vertcat(Y, U))])
        got = np.array(jac(np.zeros((2, 1)), np.zeros((2, 1)))).ravel()
        lin = m.linear
        want = [lin.alpha[0][0, 0], lin.alpha[1][0, 0], lin.beta[0][0, 0], lin.beta[1][0, 0]]
        np.testing.assert_allclose(got, want, atol=1e-10)


# ---------------------------------------------------------------------------
# (b) exact maps against simulation of (5.77)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "solver, init", [("newton", "linear"), ("newton", "zero"), ("kinsol", "linear")]
)
def test_exact_maps_reproduce_simulation_near_origin(solver, init):
    nm = nonlinear_transition_models(FS, h_577, 2, solver=solver, init=init)
    assert all(isinstance(m, NonlinearTransitionModel) for m in nm.values())
    u, sigma, y = record(amplitude=0.3, seed=0)
    err, seen = windows_error(nm, y, u, sigma)
    assert seen == set(nm)
    assert err < 1e-9


def test_exact_maps_beat_local_linear_models_which_are_first_order():
    nm = nonlinear_transition_models(FS, h_577, 2)
    lm = local_transition_models(FS, h_577, 2)
    lin_err = {}
    for amp in (0.01, 0.1):
        u, sigma, y = record(amplitude=amp, seed=1)
        exact, _ = windows_error(nm, y, u, sigma)
        lin_err[amp], _ = windows_error(lm, y, u, sigma)
        assert exact < 1e-9
        assert lin_err[amp] > 1e3 * exact
    # The relative error of the linearisation shrinks with the amplitude.
    assert lin_err[0.01] < 0.02
    assert lin_err[0.1] > 5 * lin_err[0.01]


def test_state_is_recovered():
    nm = nonlinear_transition_models(FS, h_577, 2)
    rng = np.random.default_rng(4)
    u = rng.uniform(0, 0.3, 30)
    sigma = rng.integers(0, 2, 30)
    y, x = simulate_switched_nonlinear(FS, h_577, 2, u, sigma, x0=[0.05, -0.02], return_state=True)
    assert y.shape == (30, 1) and x.shape == (31, 2)
    for t in range(28):
        key = tuple(int(s) for s in sigma[t : t + 2])
        np.testing.assert_allclose(nm[key].state(y[t : t + 2], u[t : t + 2]), x[t], atol=1e-10)


def test_exact_map_is_a_casadi_function_usable_symbolically():
    m = nonlinear_transition_models(FS, h_577, 2)[(0, 1)]
    Y, U = ca.MX.sym("Y", 2, 1), ca.MX.sym("U", 2, 1)
    g = ca.Function("g", [Y, U], [2 * m.function(Y, U)])
    Yn, Un = np.array([[0.1], [0.2]]), np.array([[0.05], [0.02]])
    assert abs(float(g(Yn, Un)) - 2 * m.predict(Yn, Un)[0]) < 1e-12


def test_casadi_function_maps_and_mimo_output():
    xi, u = ca.SX.sym("xi", 2), ca.SX.sym("u")
    fs = [ca.Function(f"f{i}", [xi, u], [f(xi, u)]) for i, f in enumerate(FS)]

    def h2(x):
        return ca.vertcat(x[0] + x[1], x[0] * x[1] + ca.sin(x[0]))

    nm = nonlinear_transition_models(fs, h2, 2)
    m = nm[(1, 0)]
    assert m.n_outputs == 2 and m.linear.alpha[0].shape == (2, 2)
    u_, sigma, y = record(amplitude=0.3, seed=2, h=h2)
    assert y.shape == (120, 2)
    err, _ = windows_error(nm, y, u_, sigma)
    assert err < 1e-9


# ---------------------------------------------------------------------------
# Rejections
# ---------------------------------------------------------------------------


def test_origin_must_be_an_equilibrium():
    with pytest.raises(DataError, match=r"fs\[1\]\(0, 0\).*equilibrium"):
        linearize_switched([f_577_mode0, lambda x, u: f_577_mode1(x, u) + 1], h_577, 2)
    with pytest.raises(DataError, match=r"h\(0\)"):
        linearize_switched(FS, lambda x: x[0] + 1, 2)


def test_unobservable_linearisation_is_rejected():
    def f_diag(xi, u):
        return ca.vertcat(0.5 * xi[0] + u, 0.7 * xi[1] + xi[1] ** 2)

    with pytest.raises(UnobservableError, match=r"\(1, 0\)"):
        nonlinear_transition_models([f_577_mode0, f_diag], lambda x: x[0], 2)


def test_wrong_sizes_and_kinds():
    with pytest.raises(DataError, match=r"fs\[0\] must return 2 value"):
        linearize_switched([lambda x, u: x[0] + u], h_577, 2)
    with pytest.raises(TypeError, match="sequence of N state maps"):
        linearize_switched(f_577_mode0, h_577, 2)
    with pytest.raises(ValueError, match="solver must be one of"):
        nonlinear_transition_models(FS, h_577, 2, solver="ipopt")
    m = nonlinear_transition_models(FS, h_577, 2)[(0, 0)]
    with pytest.raises(DataError, match=r"Y must have shape \(2, 1\)"):
        m.predict(np.zeros(3), np.zeros(2))
    with pytest.raises(DataError, match="NaN"):
        m.predict([np.nan, 0.0], [0.0, 0.0])
    with pytest.raises(DataError, match=r"sigma must have shape"):
        simulate_switched_nonlinear(FS, h_577, 2, np.zeros(4), [0, 1])


def test_rootfinder_failure_raises_solver_error():
    m = nonlinear_transition_models(
        FS, h_577, 2, init="zero", solver_options={"max_iter": 1}
    )[(0, 1)]
    with pytest.raises(SolverError, match=r"sequence \(0, 1\).*max_iteration"):
        m.predict([1.0, 2.0], [0.5, 0.5])
