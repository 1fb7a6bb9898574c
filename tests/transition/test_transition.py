"""Tests of the transition models of switched linear systems (thesis Chapter 5)."""

from __future__ import annotations

import dataclasses
import itertools

import casadi as ca
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pwaopt.exceptions import DataError, RankWarning, UnobservableError
from pwaopt.regressors import arx_regressors
from pwaopt.transition import (
    TransitionModel,
    observability_matrix,
    simulate_switched,
    symbolic_observable_canonical,
    transition_models,
    verify_transition_models,
)

# System (5.71)-(5.72) of section 5.5.2.
A_571 = [np.array([[-0.5, 1.0], [-0.9, 0.0]]), np.array([[-0.7, 1.0], [-0.3, 0.0]])]
B_571 = [np.array([[0.8], [0.3]]), np.array([[0.2], [0.4]])]
C_571 = np.array([[1.0, 0.0]])


def random_system(rng, N, p, q, r, rho=0.9):
    """Random switched system with spectral radii rho and well-conditioned O."""
    As = []
    for _ in range(N):
        A = rng.standard_normal((p, p))
        As.append(rho * A / max(abs(np.linalg.eigvals(A))))
    Bs = [rng.standard_normal((p, q)) for _ in range(N)]
    C = rng.standard_normal((r, p))
    return As, Bs, C


def well_conditioned(rng, p, max_cond=10.0):
    """Random T = Q1 diag(s) Q2 with singular values in [1, max_cond]."""
    Q1, _ = np.linalg.qr(rng.standard_normal((p, p)))
    Q2, _ = np.linalg.qr(rng.standard_normal((p, p)))
    s = np.exp(rng.uniform(0.0, np.log(max_cond), p))
    return Q1 @ np.diag(s) @ Q2


def coeffs(tm):
    return {k: (np.array(m.alpha), np.array(m.beta)) for k, m in tm.items()}


# ---------------------------------------------------------------------------
# Thesis numbers
# ---------------------------------------------------------------------------


def test_section_552_models_573_to_576():
    tm = transition_models(A_571, B_571, C_571)
    assert set(tm) == {(0, 0), (0, 1), (1, 0), (1, 1)}
    # y(t+2) = alpha_1 y(t+1) + alpha_0 y(t) + beta_1 u(t+1) + beta_0 u(t), written
    # in the thesis as y(t+1) = ... y(t) ... y(t-1) ...: [alpha_1, alpha_0, beta_1, beta_0]
    expected = {
        (0, 0): [-0.5, -0.9, 0.8, 0.3],  # (5.73) stays in subsystem 1
        (1, 1): [-0.7, -0.3, 0.2, 0.4],  # (5.74) stays in subsystem 2
        (0, 1): [-0.7, -0.9, 0.2, 0.3],  # (5.75) switches from 1 to 2
        (1, 0): [-0.5, -0.3, 0.8, 0.4],  # (5.76) switches from 2 to 1
    }
    for key, want in expected.items():
        np.testing.assert_allclose(tm[key].arx_coefficients().ravel(), want, atol=1e-13)
        m = tm[key]
        got = [m.alpha[1][0, 0], m.alpha[0][0, 0], m.beta[1][0, 0], m.beta[0][0, 0]]
        np.testing.assert_allclose(got, want, atol=1e-13)


def test_section_552_reproduces_a_random_simulation():
    """The setting of section 5.5.2: zero state, u in [0, 10], random modes."""
    rng = np.random.default_rng(0)
    u = rng.uniform(0, 10, 100)
    sigma = rng.integers(0, 2, 100)
    y = simulate_switched(A_571, B_571, C_571, u, sigma)
    assert y.shape == (100, 1)
    tm = transition_models(A_571, B_571, C_571)
    for t in range(100 - 2):
        y_hat = tm[tuple(sigma[t : t + 2])].predict(y[t : t + 2], u[t : t + 2])
        assert abs(y_hat[0] - y[t + 2, 0]) <= 1e-12 * max(1.0, np.max(np.abs(y)))


def test_arx_coefficients_match_regressor_layout():
    rng = np.random.default_rng(3)
    As, Bs, C = random_system(rng, 1, 3, 1, 1)
    u = rng.standard_normal(50)
    y = simulate_switched(As, Bs, C, u, np.zeros(50, dtype=int), x0=rng.standard_normal(3))
    theta = transition_models(As, Bs, C)[(0, 0, 0)].arx_coefficients().ravel()
    reg = arx_regressors(u, y[:, 0], na=3, nb=3)
    np.testing.assert_allclose(reg.X @ theta, reg.Y, atol=1e-10)


# ---------------------------------------------------------------------------
# Symbolic derivation of section 5.3
# ---------------------------------------------------------------------------


def test_symbolic_520_equals_522_to_525_term_by_term():
    As, Bs, C, s = symbolic_observable_canonical(n_modes=2, order=2)
    tm = transition_models(As, Bs, C, symbolic=True)
    assert all(m.is_symbolic for m in tm.values())
    a = {k: s[k] for k in ("a11", "a12", "a21", "a22")}
    b = {k: s[k] for k in ("b11", "b12", "b21", "b22")}
    # key (sigma(t), sigma(t+1)): [alpha_1 (of y(t+1)), alpha_0, beta_1, beta_0]
    expected = {
        (0, 0): [-a["a11"], -a["a12"], b["b11"], b["b12"]],  # (5.22)
        (1, 1): [-a["a21"], -a["a22"], b["b21"], b["b22"]],  # (5.23)
        (0, 1): [-a["a21"], -a["a12"], b["b21"], b["b12"]],  # (5.24), 1 -> 2
        (1, 0): [-a["a11"], -a["a22"], b["b11"], b["b22"]],  # (5.25), 2 -> 1
    }
    syms = ca.vertcat(*s.values())
    rng = np.random.default_rng(1)
    points = rng.standard_normal((20, len(s)))
    for key, want in expected.items():
        m = tm[key]
        got = [m.alpha[1], m.alpha[0], m.beta[1], m.beta[0]]
        for g, w in zip(got, want):
            assert g.shape == (1, 1)
            diff = ca.Function("d", [syms], [ca.simplify(g - w)])
            err = max(abs(float(diff(pt))) for pt in points)
            assert err < 1e-12, (key, str(g), str(w))
        # The input coefficients come out as the bare symbols.
        assert ca.is_equal(m.beta[1], want[2]) and ca.is_equal(m.beta[0], want[3])


def test_symbolic_and_numeric_paths_agree_order_3():
    As, Bs, C, s = symbolic_observable_canonical(n_modes=2, order=3)
    tm = transition_models(As, Bs, C, symbolic=True)
    rng = np.random.default_rng(2)
    values = {name: float(v) for name, v in zip(s, rng.uniform(-0.9, 0.9, len(s)))}
    syms = ca.vertcat(*s.values())
    pt = np.array([values[k] for k in s])
    num_As = [np.array(ca.Function("A", [syms], [A])(pt)) for A in As]
    num_Bs = [np.array(ca.Function("B", [syms], [B])(pt)) for B in Bs]
    tn = transition_models(num_As, num_Bs, np.array(ca.evalf(C)))
    assert set(tm) == set(tn) and len(tn) == 8
    for key in tn:
        sub = tm[key].numeric(values)
        assert not sub.is_symbolic
        for x, y in zip(sub.alpha + sub.beta, tn[key].alpha + tn[key].beta):
            np.testing.assert_allclose(x, y, atol=1e-12)
    with pytest.raises(DataError, match="misses symbol"):
        tm[(0, 0, 0)].numeric({"a11": 1.0})


def test_symbolic_predict_is_an_expression():
    As, Bs, C, s = symbolic_observable_canonical()
    m = transition_models(As, Bs, C, symbolic=True)[(0, 1)]
    Y, U = ca.SX.sym("Y", 2, 1), ca.SX.sym("U", 2, 1)
    e = m.predict(Y, U)
    assert isinstance(e, ca.SX) and e.shape == (1, 1)
    f = ca.Function("f", [Y, U, ca.vertcat(*s.values())], [e])
    vals = np.arange(1.0, 9.0) / 10  # a11 a11... in the order of s
    got = float(f([1.0, 2.0], [3.0, 4.0], vals))
    v = dict(zip(s, vals))
    want = -v["a12"] * 1.0 - v["a21"] * 2.0 + v["b12"] * 3.0 + v["b21"] * 4.0
    assert abs(got - want) < 1e-14


def test_symbolic_inputs_need_symbolic_flag():
    As, Bs, C, _ = symbolic_observable_canonical()
    with pytest.raises(TypeError, match="symbolic=True"):
        transition_models(As, Bs, C)


# ---------------------------------------------------------------------------
# Exactness on random systems
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "N, p, q, r, seed",
    [(2, 2, 1, 1, 0), (3, 2, 1, 1, 1), (2, 3, 1, 1, 2), (2, 4, 2, 1, 3), (2, 2, 2, 3, 4), (4, 2, 1, 2, 5)],
)
def test_random_systems_reproduce_simulation(N, p, q, r, seed):
    rng = np.random.default_rng(seed)
    As, Bs, C = random_system(rng, N, p, q, r)
    tm = transition_models(As, Bs, C)
    assert len(tm) == N**p
    assert set(tm) == set(itertools.product(range(N), repeat=p))
    err = verify_transition_models(tm, As, Bs, C, n_trials=5, random_state=seed)
    assert err < 1e-9
    # A long run with random switching uses the model of each window's sequence.
    T = 80
    u = rng.standard_normal((T, q))
    sigma = rng.integers(0, N, T)
    y = simulate_switched(As, Bs, C, u, sigma, x0=rng.standard_normal(p))
    scale = np.max(np.abs(y))
    for t in range(T - p):
        y_hat = tm[tuple(int(s) for s in sigma[t : t + p])].predict(y[t : t + p], u[t : t + p])
        assert y_hat.shape == (r,)
        assert np.max(np.abs(y_hat - y[t + p])) <= 1e-9 * scale


def test_mimo_three_modes_order_three():
    rng = np.random.default_rng(7)
    As, Bs, C = random_system(rng, N=3, p=3, q=2, r=2)
    tm = transition_models(As, Bs, C)
    assert len(tm) == 27
    assert list(tm) == list(itertools.product(range(3), repeat=3))
    m = tm[(2, 0, 1)]
    assert m.order == 3 and m.n_outputs == 2 and m.n_inputs == 2
    assert all(a.shape == (2, 2) for a in m.alpha) and all(b.shape == (2, 2) for b in m.beta)
    # The observability matrix is 6 x 3: the Moore-Penrose left inverse is used.
    O = observability_matrix(As, C, (2, 0))
    assert O.shape == (6, 3)
    K = np.hstack(m.alpha)
    np.testing.assert_allclose(
        K, C @ As[1] @ As[0] @ As[2] @ np.linalg.pinv(O), atol=1e-12
    )
    assert verify_transition_models(tm, As, Bs, C, n_trials=5, random_state=0) < 1e-9


def test_one_output_matrix_per_subsystem():
    rng = np.random.default_rng(8)
    As, Bs, _ = random_system(rng, N=2, p=2, q=1, r=1)
    Cs = [rng.standard_normal((1, 2)) for _ in range(2)]
    tm = transition_models(As, Bs, Cs)
    assert len(tm) == 2**3 and all(len(k) == 3 for k in tm)
    assert verify_transition_models(tm, As, Bs, Cs, random_state=0) < 1e-9
    # With equal output matrices the last mode does not matter.
    tm_eq = transition_models(As, Bs, [Cs[0], Cs[0]])
    tm_shared = transition_models(As, Bs, Cs[0])
    for key in tm_eq:
        np.testing.assert_allclose(tm_eq[key].alpha, tm_shared[key[:2]].alpha, atol=1e-13)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    N=st.integers(1, 3),
    p=st.integers(1, 3),
    q=st.integers(1, 2),
    r=st.integers(1, 2),
)
def test_theorem_51_invariance_under_state_transformation(seed, N, p, q, r):
    rng = np.random.default_rng(seed)
    As, Bs, C = random_system(rng, N, p, q, r)
    T = well_conditioned(rng, p)
    Ti = np.linalg.inv(T)
    As_bar = [T @ A @ Ti for A in As]  # (5.44)
    Bs_bar = [T @ B for B in Bs]  # (5.45)
    C_bar = C @ Ti  # (5.46)
    tm = transition_models(As, Bs, C)
    tm_bar = transition_models(As_bar, Bs_bar, C_bar)
    assert set(tm) == set(tm_bar)
    for key in tm:
        for x, y in zip(tm[key].alpha + tm[key].beta, tm_bar[key].alpha + tm_bar[key].beta):
            scale = max(1.0, np.max(np.abs(x)))
            assert np.max(np.abs(x - y)) <= 1e-9 * scale


# ---------------------------------------------------------------------------
# Inputs: kinds, unobservable systems, wrong shapes
# ---------------------------------------------------------------------------


def test_statespace_objects_and_array_forms_agree():
    control = pytest.importorskip("control")
    systems = [control.ss(A, B, C_571, 0, dt=1) for A, B in zip(A_571, B_571)]
    ref = coeffs(transition_models(A_571, B_571, C_571))
    for tm in (
        transition_models(systems),
        transition_models(np.stack(A_571), [[0.8, 0.3], [0.2, 0.4]], [1.0, 0.0]),
        transition_models([ca.DM(A) for A in A_571], [ca.DM(B) for B in B_571], ca.DM(C_571)),
    ):
        got = coeffs(tm)
        for key in ref:
            np.testing.assert_allclose(got[key][0], ref[key][0], atol=1e-13)
            np.testing.assert_allclose(got[key][1], ref[key][1], atol=1e-13)
    other = control.ss(A_571[1], B_571[1], [[0.0, 1.0]], 0, dt=1)
    with pytest.raises(DataError, match="different C"):
        transition_models([systems[0], other])
    with pytest.raises(DataError, match="continuous-time"):
        transition_models([control.ss(A_571[0], B_571[0], C_571, 0)])


def test_inputs_not_modified():
    As = [a.copy() for a in A_571]
    Bs = [b.copy() for b in B_571]
    C = C_571.copy()
    tm = transition_models(As, Bs, C)
    for x, y in zip(As + Bs + [C], A_571 + B_571 + [C_571]):
        np.testing.assert_array_equal(x, y)
    with pytest.raises(ValueError):
        tm[(0, 0)].alpha[0][0, 0] = 1.0  # read-only coefficients


def test_unobservable_mode_is_rejected_naming_the_sequence():
    As = [A_571[0], np.diag([0.5, 0.7])]  # C = [1 0] cannot see x2 in mode 1
    with pytest.raises(UnobservableError, match=r"\(1, 0\).*Assumption 5.1"):
        transition_models(As, B_571, C_571)


def test_sequence_that_loses_observability_only_when_switching():
    # Each mode alone is observable, but the sequence (0, 1, .) is not.
    A0 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    A1 = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    C = np.array([[1.0, 0.0, 0.0]])
    Bs = [np.ones((3, 1))] * 2
    for A in (A0, A1):
        assert np.linalg.matrix_rank(observability_matrix([A], C, (0, 0))) == 3
    assert np.linalg.matrix_rank(observability_matrix([A0, A1], C, (0, 1))) == 2
    with pytest.raises(UnobservableError, match=r"\(0, 1, 0\)"):
        transition_models([A0, A1], Bs, C)


def test_a_late_unobservable_sequence_is_refused_before_any_model_is_derived(monkeypatch):
    from pwaopt.transition import linear

    def derive(*args):  # before: every sequence before the violating one was derived first
        raise AssertionError("a model was derived before the observability check of every sequence")

    monkeypatch.setattr(linear, "_derive", derive)
    As = [np.diag([0.9, 0.5, 0.3]), np.diag([0.8, 0.4, 0.4])]  # mode 1 repeats an eigenvalue: unobservable
    with pytest.raises(UnobservableError, match=r"\(1, 1, 0\)"):
        transition_models(As, [np.ones((3, 1))] * 2, np.ones((1, 3)))


def test_an_ill_conditioned_sequence_warns():
    A0, A1 = np.diag([0.9, 0.5]), np.array([[0.8, 0.1], [0.0, 0.4]])
    with pytest.warns(RankWarning, match="ill-conditioned"):
        tm = transition_models([A0, A1], [np.ones((2, 1))] * 2, np.array([[1.0, 1e-9]]))
    assert len(tm) == 4
    with pytest.raises(UnobservableError, match="rank deficient or too ill-conditioned"):
        transition_models([A0, A1], [np.ones((2, 1))] * 2, np.array([[1.0, 1e-11]]))


def test_observability_matrix_with_one_c_per_mode_needs_p_modes():
    A = [np.diag([0.5, 0.2]), np.diag([0.3, 0.1])]
    Cs = [np.array([[1.0, 1.0]]), np.array([[1.0, -1.0]])]
    with pytest.raises(DataError, match="at least p=2 modes"):  # the last block row's C was mode 0's
        observability_matrix(A, Cs, (1,))
    np.testing.assert_allclose(observability_matrix(A, Cs, (1, 0)), np.vstack([Cs[1], Cs[0] @ A[1]]))


def test_symbolic_unobservable_is_rejected():
    a = ca.SX.sym("a")
    A = ca.SX.zeros(2, 2)
    A[0, 0] = a
    A[1, 1] = 2 * a
    with pytest.raises(UnobservableError, match=r"\(0, 0\).*random values"):
        transition_models([A], [ca.SX.ones(2, 1)], [1, 0], symbolic=True)


@pytest.mark.parametrize(
    "As, Bs, C, match",
    [
        ([np.eye(2), np.eye(3)], [np.ones((2, 1))] * 2, [[1, 0]], r"As\[1\] has shape \(3, 3\)"),
        ([np.ones((2, 3))], [np.ones((2, 1))], [[1, 0]], r"As.*square.*\(2, 3\)"),
        ([np.eye(2)] * 2, [np.ones((2, 1)), np.ones((3, 1))], [[1, 0]], r"Bs\[1\] must have p=2 rows.*\(3, 1\)"),
        ([np.eye(2)] * 2, [np.ones((2, 1)), np.ones((2, 2))], [[1, 0]], r"Bs\[1\] has shape \(2, 2\)"),
        ([np.eye(2)] * 2, [np.ones((2, 1))], [[1, 0]], r"Bs must hold N=2 matrices.*got 1"),
        ([np.eye(2)] * 2, [np.ones((2, 1))] * 2, [[1, 0, 0]], r"C must have shape \(1, 2\).*\(1, 3\)"),
        ([np.eye(2)] * 2, [np.ones((2, 1))] * 2, [np.ones((1, 2))] * 3, r"C must hold N=2"),
        (np.eye(2), [np.ones((2, 1))], [[1, 0]], r"As must be a sequence of N"),
        ([np.eye(2)], [np.ones((2, 1))], [[1, np.nan]], r"C holds 1 NaN"),
    ],
)
def test_wrong_shapes_raise_data_error(As, Bs, C, match):
    with pytest.raises(DataError, match=match):
        transition_models(As, Bs, C)


def test_wrong_kinds_raise_type_error():
    with pytest.raises(TypeError, match="MX"):
        transition_models([ca.MX.eye(2)], [np.ones((2, 1))], [[1, 0]])
    with pytest.raises(TypeError, match="symbolic must be a bool"):
        transition_models(A_571, B_571, C_571, symbolic=1)
    with pytest.raises(TypeError, match="Bs and C are required"):
        transition_models(A_571)


def test_transition_model_dataclass_checks():
    m = transition_models(A_571, B_571, C_571)[(0, 1)]
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.sequence = (1, 1)
    with pytest.raises(DataError, match=r"beta\[1\] must have shape \(1, 1\)"):
        TransitionModel((0, 1), [np.eye(1), np.eye(1)], [np.eye(1), np.ones((1, 2))])
    with pytest.raises(DataError, match="same number"):
        TransitionModel((0, 1), [np.eye(1)] * 2, [np.eye(1)])
    with pytest.raises(DataError, match="sequence must have p=2"):
        TransitionModel((0,), [np.eye(1)] * 2, [np.eye(1)] * 2)
    with pytest.raises(ValueError, match=">= 0"):
        TransitionModel((0, -1), [np.eye(1)] * 2, [np.eye(1)] * 2)
    with pytest.raises(DataError, match=r"Y must have shape \(2, 1\)"):
        m.predict(np.zeros(3), np.zeros(2))
    with pytest.raises(DataError, match=r"U must have shape \(2, 1\)"):
        m.predict(np.zeros(2), np.zeros((2, 2)))
    np.testing.assert_allclose(m.predict([1.0, 2.0], [3.0, 4.0]), [-0.9 - 1.4 + 0.9 + 0.8])


def test_simulate_switched_checks_and_state():
    u = np.ones(5)
    y, x = simulate_switched(A_571, B_571, C_571, u, [0, 1, 0, 1, 0], x0=[1.0, 0.0], return_state=True)
    assert y.shape == (5, 1) and x.shape == (6, 2)
    np.testing.assert_allclose(x[1], A_571[0] @ [1.0, 0.0] + B_571[0][:, 0])
    np.testing.assert_allclose(y[:, 0], x[:5, 0])
    with pytest.raises(DataError, match=r"sigma must have shape \(5,\)"):
        simulate_switched(A_571, B_571, C_571, u, [0, 1])
    with pytest.raises(DataError, match="integer modes in 0..1"):
        simulate_switched(A_571, B_571, C_571, u, [0, 1, 2, 0, 0])
    with pytest.raises(DataError, match=r"u must have shape \(T, 1\)"):
        simulate_switched(A_571, B_571, C_571, np.ones((5, 2)), [0] * 5)
    with pytest.raises(DataError, match=r"x0 must have shape \(2,\)"):
        simulate_switched(A_571, B_571, C_571, u, [0] * 5, x0=[1.0])


def test_verify_detects_wrong_models_and_is_seeded():
    tm = transition_models(A_571, B_571, C_571)
    swapped = {(0, 1): tm[(1, 0)], (1, 0): tm[(0, 1)]}
    bad = {k: dataclasses.replace(v, sequence=k) for k, v in swapped.items()}
    assert verify_transition_models(bad, A_571, B_571, C_571, random_state=0) > 1e-2
    e1 = verify_transition_models(tm, A_571, B_571, C_571, random_state=5)
    e2 = verify_transition_models(tm, A_571, B_571, C_571, random_state=5)
    assert e1 == e2 and e1 < 1e-12
