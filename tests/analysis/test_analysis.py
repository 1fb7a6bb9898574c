"""pwaopt.analysis: PWA systems from PWARX models, Lyapunov certificates checked independently, clear failures."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import pwaopt as po
from pwaopt.exceptions import DataError
from pwaopt.analysis import (
    PWASystem,
    closed_loop_system,
    lyapunov,
    model_system,
    transitions,
)

pytest.importorskip("cvxpy")


def _two_cell(A0: np.ndarray, A1: np.ndarray) -> PWASystem:
    """z+ = A_i z on the half-planes z_1 <= 0 (cell 0) and z_1 >= 0 (cell 1)."""
    G = (np.array([[1.0, 0.0]]), np.array([[-1.0, 0.0]]))
    g = (np.zeros(1), np.zeros(1))
    return PWASystem(np.stack((A0, A1)), np.zeros((2, 2)), G, g, np.array([0, 1]), np.zeros(2))


def test_stable_switched_system_has_a_verified_common_certificate():
    sys_ = _two_cell(np.array([[0.5, 0.2], [0.0, 0.4]]), np.array([[0.3, -0.2], [0.1, 0.6]]))
    res = lyapunov(sys_, "common")
    assert res.certified and res.status == "verified"
    assert res.min_positivity_eig >= 0 and res.max_decrease_eig <= 1e-9 and res.sampled_steps > 100
    z = np.array([0.3, -0.7])
    z1, _ = sys_.step(z)
    assert res.value(z1) < res.value(z)


def test_unstable_system_is_not_found():
    sys_ = _two_cell(np.array([[1.2, 0.0], [0.0, 0.5]]), np.array([[1.1, 0.0], [0.0, 0.5]]))
    for kind in ("common", "piecewise"):
        res = lyapunov(sys_, kind)
        assert not res.certified and res.status.startswith("not found")
        with pytest.raises(ValueError, match="no Lyapunov function"):
            res.value(np.zeros(2))


def test_piecewise_certificate_on_cells_with_affine_terms():
    # y+ = 0.5 y - 0.2 for y < 0 and y+ = 0.3 y - 0.2 for y >= 0 (in the state [y(t)]): one equilibrium, -0.4;
    # around it the second cell has an affine term, so its P has a constant part
    A = np.array([[[0.5]], [[0.3]]])
    a = np.array([[0.0], [0.3 * -0.4 - 0.2 + 0.4]])  # shifted: z+ = A z + (A z* + c - z*), z* = -0.4
    G = (np.array([[1.0]]), np.array([[-1.0]]))
    g = (np.array([0.4]), np.array([-0.4]))
    sys_ = PWASystem(A, a, G, g, np.array([0, 1]), np.array([-0.4]))
    for kind in ("common", "piecewise"):
        res = lyapunov(sys_, kind, sample_radius=3.0)
        assert res.certified, res.status
    assert res.P[0][1, 1] == 0.0  # the cell through the equilibrium has no constant term: V(0) = 0


def test_transitions_are_decided_by_lps():
    sys_ = _two_cell(np.array([[0.5, 0.0], [0.0, 0.5]]), np.array([[0.5, 0.0], [0.0, 0.5]]))
    # a scaling keeps the sign of z_1: no switch between the half-planes except on the boundary z_1 = 0
    assert set(transitions(sys_)) == {(0, 0), (0, 1), (1, 0), (1, 1)}
    shifted = PWASystem(sys_.A, np.array([[0.0, 0.0], [0.0, 0.0]]), (np.array([[1.0, 0.0]]), np.array([[-1.0, 0.0]])),
                        (np.array([-1.0]), np.array([-1.0])), np.array([0, 1]), np.zeros(2))
    assert (0, 1) not in transitions(shifted)  # z_1 <= -1 maps to z_1 <= -0.5: never into z_1 >= 1


def _modified_model(theta: np.ndarray, W: np.ndarray, b: np.ndarray) -> po.PWARX:
    return po.PWARX.from_parts(theta, (W, b), 2, 2, "modified")


def test_method_v_closed_loop_of_a_known_model_is_certified():
    # two modes split by y(t) >= 0, stable zero dynamics (|b1 / b0| < 1): the deadbeat law (4.9) converges
    theta = np.array([[0.5, 0.1, 1.0, 0.4, 0.1], [0.8, -0.2, 1.2, 0.3, -0.1]])
    W = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    model = _modified_model(theta, W, np.zeros(2))
    system = closed_loop_system(model, reference=0.5)
    assert system.n_states == 3 and system.equilibrium[0] == pytest.approx(0.5)
    assert system.equilibrium[2] == pytest.approx((0.5 * (1 - 0.8 + 0.2) + 0.1) / 1.5)
    res = lyapunov(system, "piecewise")
    assert res.certified
    Z, _ = system.simulate(np.array([0.3, -0.2, 0.4]), 40)
    assert np.abs(Z[-1]).max() < 1e-6  # the closed loop of the model converges to its equilibrium


def test_model_system_and_equilibria():
    theta = np.array([[0.5, 0.0, 1.0, 0.0, -0.2], [0.3, 0.0, 1.0, 0.0, -0.2]])  # mode 0 on y < 0, 1 on y > 0
    W = np.array([[-1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]])
    model = po.PWARX.from_parts(theta, (W, np.zeros(2)), 2, 2, "standard")
    system = model_system(model, u=0.0)
    assert system.n_states == 2
    assert system.equilibrium == pytest.approx([-0.4, -0.4])  # the first cell's fixed point in its own cell
    assert lyapunov(model, "common").certified  # a PWARX model means model_system(model)


def test_bad_systems():
    theta = np.array([[0.5, 0.1, 1.0, 0.4, 0.1], [0.8, -0.2, 1.2, 0.3, -0.1]])
    std = po.PWARX.from_parts(theta, (np.array([[-1.0, 0, 0, 0], [1.0, 0, 0, 0]]), np.zeros(2)), 2, 2, "standard")
    with pytest.raises(ValueError, match="Classifier II"):
        closed_loop_system(std, 0.5)
    # no fixed point in its own region: y+ = y + 1 on y >= 0 and y+ = y + 1 on y <= 0
    drift = po.PWARX.from_parts(np.array([[1.0, 0.0, 1.0, 0.0, 1.0], [1.0, 0.0, 1.0, 0.0, 1.0]]),
                                (np.array([[-1.0, 0, 0, 0], [1.0, 0, 0, 0]]), np.zeros(2)), 2, 2, "standard")
    with pytest.raises(ValueError, match="no equilibrium"):
        model_system(drift)
    with pytest.raises(TypeError, match="PWASystem"):
        lyapunov(np.eye(2))
    with pytest.raises(ValueError, match="kind"):
        lyapunov(_two_cell(np.eye(2) * 0.5, np.eye(2) * 0.5), "quartic")


@pytest.mark.slow
def test_mlp_model_has_no_polyhedral_system():
    plant = po.models.get("nl2")
    u = po.signals.uniform(301, -1.5, 1.5, random_state=0)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", po.exceptions.ConvergenceWarning)
        m = po.PWARX(n_models=2, na=2, nb=2, classifier="mlp", regressor="modified",
                     classifier_options={"hidden_layer_sizes": (4,), "max_iter": 30}, random_state=0).fit(
            u, plant.simulate(u))
    with pytest.raises(TypeError, match="polyhedral"):
        closed_loop_system(m, 0.0)


def test_missing_cvxpy_is_a_clear_import_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "cvxpy", None)
    with pytest.raises(ImportError, match=r"pwaopt\[analysis\]"):
        lyapunov(_two_cell(np.eye(2) * 0.5, np.eye(2) * 0.5))


def test_pwa_system_checks_shapes():
    with pytest.raises(po.exceptions.DataError, match="A must have shape"):
        PWASystem(np.zeros((2, 2)), np.zeros((2, 2)), (), (), np.zeros(2), np.zeros(2))
    with pytest.raises(po.exceptions.DataError, match="one"):
        PWASystem(np.zeros((1, 2, 2)), np.zeros((1, 2)), (np.zeros((1, 2)),), (np.zeros(2),), np.zeros(1),
                  np.zeros(2))


def test_pwa_system_refuses_non_finite_cells():
    with pytest.raises(po.exceptions.DataError, match="G and g must be finite"):
        PWASystem(np.zeros((1, 2, 2)), np.zeros((1, 2)), (np.array([[np.nan, 0.0]]),), (np.zeros(1),), np.zeros(1),
                  np.zeros(2))


@pytest.mark.parametrize(
    ("options", "error", "message"),
    [
        ({"domain": (np.nan, 1.0)}, po.exceptions.DataError, "domain: domain lower holds 1 NaN"),
        ({"domain": ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])}, po.exceptions.DataError, "the box needs 2 finite"),
        ({"domain": 1.0}, TypeError, "domain must be a"),
        ({"sample_radius": -1.0}, ValueError, "sample_radius must be > 0"),
        ({"sample_radius": np.nan}, ValueError, "sample_radius must be finite"),
        ({"solver": "bogus"}, ValueError, "solver 'bogus' is not an installed cvxpy solver"),
    ],
)
def test_lyapunov_refuses_bad_options_naming_them(options, error, message):
    with pytest.raises(error, match=message):
        lyapunov(_two_cell(np.eye(2) * 0.5, np.eye(2) * 0.5), **options)


def test_model_system_refuses_a_non_finite_input():
    model = po.PWARX.from_parts(np.array([[0.5, 0.1, 0.0], [0.4, 0.2, 0.1]]), (np.array([[-1.0], [1.0]]),
                                np.zeros(2)), 1, 1, "modified")
    with pytest.raises(po.exceptions.DataError, match="u holds 1 NaN"):
        model_system(model, u=np.nan)
    with pytest.raises(po.exceptions.DataError, match="u must be a number or hold the model's 1 input"):
        model_system(model, u=[0.0, 1.0])  # numpy's broadcast error before
    assert model_system(model, u=np.array([0.0])).A.shape == model_system(model, u=0.0).A.shape


def test_a_zero_dimensional_array_is_a_number():
    model = po.PWARX.from_parts(np.array([[0.5, 0.1, 0.0], [0.4, 0.2, 0.1]]), (np.array([[-1.0], [1.0]]),
                                np.zeros(2)), 1, 1, "modified")
    a = closed_loop_system(model, reference=np.array(0.5))  # a TypeError before
    b = closed_loop_system(model, reference=0.5)
    np.testing.assert_array_equal(a.a, b.a)


def test_pwa_system_refuses_bad_modes_equilibria_and_runs():
    A, a = np.stack((np.eye(2) * 0.5, np.eye(2) * 0.4)), np.zeros((2, 2))
    G, g = (np.array([[1.0, 0.0]]), np.array([[-1.0, 0.0]])), (np.zeros(1), np.zeros(1))
    with pytest.raises(DataError, match=r"mode must hold one integer mode per cell \(2\)"):
        PWASystem(A, a, G, g, [0, 1, 2], np.zeros(2))
    with pytest.raises(DataError, match="mode must hold one integer"):
        PWASystem(A, a, G, g, [0.5, 1.0], np.zeros(2))
    with pytest.raises(DataError, match="equilibrium must be a finite vector of 2"):
        PWASystem(A, a, G, g, [0, 1], [np.nan, 0.0])
    with pytest.raises(DataError, match="equilibrium must be a finite vector of 2"):
        PWASystem(A, a, G, g, [0, 1], np.zeros(3))
    sys_ = PWASystem(A, a, G, g, [0, 1], np.zeros(2))
    with pytest.raises(ValueError, match="n_steps"):
        sys_.simulate(np.zeros(2), -1)
    with pytest.raises(DataError, match="z0 must be a finite vector of 2"):
        sys_.simulate([np.nan, 0.0], 3)
    Z, cells = sys_.simulate([1.0, 0.0], 0)
    assert Z.shape == (1, 2) and cells.tolist() == [1]  # z_1 >= 0: cell 1


# ------------------------------------------------------------------ false certificates (stability audit, 2026-12-22)
def _one_d(A, a, G, g):
    from pwaopt.analysis.systems import PWASystem

    return PWASystem(np.array(A, float).reshape(-1, 1, 1), np.array(a, float).reshape(-1, 1),
                     tuple(np.array(Gi, float).reshape(-1, 1) for Gi in G), tuple(np.array(gi, float) for gi in g),
                     np.arange(len(A)), np.zeros(1))


@pytest.mark.parametrize("kind", ["common", "piecewise"])
def test_cells_that_do_not_cover_the_successors_are_not_certified(kind):
    """|z| <= 1 with z+ = z/2, and 2 <= z <= 3 with z+ = z + 10, which leaves every cell: no certificate."""
    pytest.importorskip("cvxpy")
    from pwaopt.analysis import lyapunov

    s = _one_d([0.5, 1.0], [0.0, 10.0], ([1.0, -1.0], [1.0, -1.0]), ([1.0, 1.0], [3.0, -2.0]))
    r = lyapunov(s, kind)
    assert not r.certified and "lie in no cell" in r.status


@pytest.mark.parametrize("kind", ["common", "piecewise"])
def test_a_second_fixed_point_at_a_tiny_distance_is_not_certified(kind):
    """z+ = z/2 + delta/2 for z >= delta/2: a fixed point at delta = 1e-5, where V cannot decrease."""
    pytest.importorskip("cvxpy")
    from pwaopt.analysis import lyapunov

    d = 1e-5
    s = _one_d([0.5, 0.5], [0.0, 0.5 * d], ([1.0], [-1.0]), ([d / 2], [-d / 2]))
    assert s.simulate([1.0], 80)[0][-1, 0] == pytest.approx(d)
    assert not lyapunov(s, kind).certified


def test_a_badly_scaled_cell_keeps_its_transitions():
    """Rows of 1e15 (HiGHS's 'model error' was read as no transition, and z >= 10, z+ = 2 z was certified)."""
    pytest.importorskip("cvxpy")
    from pwaopt.analysis import lyapunov, transitions

    k = 1e15
    s = _one_d([0.5, 2.0], [0.0, 0.0], ([k], [-k]), ([10 * k], [-10 * k]))
    assert (1, 1) in transitions(s)
    assert not lyapunov(s, "piecewise").certified


def test_a_domain_must_hold_the_equilibrium_and_the_result_says_it_is_local():
    pytest.importorskip("cvxpy")
    from pwaopt.analysis import lyapunov

    s = _one_d([0.5, 3.0], [0.0, 0.0], ([1.0], [-1.0]), ([1.0], [-1.0]))  # z+ = z/2 for z <= 1, else 3 z
    with pytest.raises(ValueError, match="must hold the equilibrium"):
        lyapunov(s, "piecewise", domain=([1.0], [1.9]))
    r = lyapunov(s, "piecewise", domain=([-0.9], [0.9]))
    assert r.certified and "steps that stay in the domain box" in r.status


def test_cells_of_the_wrong_shape_are_refused():
    from pwaopt.analysis.systems import PWASystem
    from pwaopt.exceptions import DataError

    with pytest.raises(DataError, match="a matrix of 2 columns"):
        PWASystem(np.stack([0.5 * np.eye(2)]), np.zeros((1, 2)), (np.ones((1, 4)),), (np.ones(2),), np.array([0]),
                  np.zeros(2))


def test_smooth_and_saturated_models_are_not_analysed_as_their_affine_pwa_system():
    from pwaopt.analysis.systems import model_system
    from pwaopt.pwarx import PWARX, SmoothPWARX

    theta = np.array([[0.5, 1.0, 0.0], [0.5, 1.0, 0.2]])
    W, b = np.array([[0.0, -1.0], [0.0, 1.0]]), np.zeros(2)
    hard = PWARX.from_parts(theta, (W, b), 1, 1, "standard")
    with pytest.raises(TypeError, match="SmoothPWARX mixes its submodels"):
        model_system(SmoothPWARX.from_pwarx(hard, 1.0))
    with pytest.raises(ValueError, match="saturates its output"):
        model_system(PWARX.from_parts(theta, (W, b), 1, 1, "standard", output_limits=(None, 2.0)))


def test_the_sampled_check_starts_in_a_small_cell_far_from_the_equilibrium():
    """z <= 50: z+ = z/2; 100 <= z <= 100.01: z+ = z + 1000, into no cell. Uniform starts would miss that cell."""
    pytest.importorskip("cvxpy")
    from pwaopt.analysis import lyapunov

    s = _one_d([0.5, 1.0], [0.0, 1000.0], ([1.0], [1.0, -1.0]), ([50.0], [100.01, -100.0]))
    r = lyapunov(s, "piecewise")
    assert not r.certified and "lie in no cell" in r.status
