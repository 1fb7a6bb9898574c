"""Transition-aware one-step-ahead control (5.67)-(5.70) and the N**p identification set-up."""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest

import pwaopt as po
from pwaopt.exceptions import DataError, DivergenceWarning, UnobservableError
from pwaopt.control.transition_control import (
    TransitionController,
    np_model_setup,
    simulate_transition_control,
)


def random_system(rng: np.random.Generator, n_modes: int, p: int, q: int = 1, r: int = 1):
    """Random switched system with C B_i of full row rank and small spectral radii."""
    As, Bs = [], []
    for _ in range(n_modes):
        A = rng.standard_normal((p, p))
        As.append(0.8 * A / max(1.0, np.max(np.abs(np.linalg.eigvals(A)))))
        Bs.append(rng.standard_normal((p, q)))
    C = rng.standard_normal((r, p))
    return As, Bs, C


def test_divergence_is_reported_with_its_sample():
    rng = np.random.default_rng(1)
    As, Bs, C = random_system(rng, 3, 2)
    ref = po.signals.square_wave(120, period=16)
    sigma = rng.integers(0, 3, 120)
    with pytest.warns(DivergenceWarning, match=r"diverged at sample t=\d+") as record:
        naive = simulate_transition_control(As, Bs, C, ref, sigma, use_transitions=False)
    t = naive.diverged_at
    assert t is not None and f"t={t}:" in str(record[0].message)
    assert np.all(np.abs(naive.y[:t]) <= 1e3) and abs(naive.y[t]) > 1e3  # 1e3 x max(|reference|, |y(0)|) = 1e3
    # the run stops there, as closed_loop's does: nothing after it is computed from overflowing values
    assert np.isnan(naive.y[t + 1 :]).all() and np.isnan(naive.u[t:]).all() and np.isnan(naive.error[t:]).all()
    assert (naive.sequences[t:] == -1).all() and naive.rms() == np.inf and np.isfinite(naive.u[:t]).all()
    # a long run of the unstable inverse (seed 4) stops at the bound instead of overflowing
    rng4 = np.random.default_rng(4)
    system4 = random_system(rng4, 2, 4)
    with pytest.warns(DivergenceWarning):
        long = simulate_transition_control(*system4, po.signals.square_wave(3000, period=16),
                                           rng4.integers(0, 2, 3000))
    assert long.diverged_at is not None and long.rms() == np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("error", DivergenceWarning)
        exact = simulate_transition_control(As, Bs, C, ref, sigma, use_transitions=True)
    assert exact.diverged_at is None


#: Largest |u| up to which the float computation is held to exact tracking.
INPUT_BOUND = 1e6


@pytest.mark.parametrize("n_modes,p,seed", [(2, 2, 0), (3, 2, 1), (2, 3, 2), (3, 1, 3), (2, 4, 4)])
def test_transition_aware_control_tracks_exactly(n_modes, p, seed):
    rng = np.random.default_rng(seed)
    As, Bs, C = random_system(rng, n_modes, p)
    T = 120
    ref = po.signals.square_wave(T, period=16)
    sigma = rng.integers(0, n_modes, T)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DivergenceWarning)  # seed 4 diverges in floats (below)
        res = simulate_transition_control(As, Bs, C, ref, sigma, use_transitions=True)
    # exact in exact arithmetic; in floats only while the input stays bounded: where the inverse's zero dynamics
    # are unstable (seed 4: |u| > 1e6 from t = 12 on, 1e55 at the end) rounding errors grow as fast as u does
    big = np.abs(res.u) > INPUT_BOUND
    window = int(np.argmax(big)) if big.any() else T
    assert window >= 10
    assert res.diverged_at is None or res.diverged_at >= window  # a float run that grows with u is reported
    end = T if res.diverged_at is None else res.diverged_at
    scale = max(1.0, np.max(np.abs(res.u[:window])))
    assert np.max(np.abs(res.error[1:window])) <= 1e-9 * scale
    assert res.y.shape == (T,) and res.u.shape == (T,) and res.sequences.shape == (T, p)
    # the key used at t is (sigma(t-p+1), ..., sigma(t)), padded with sigma(0)
    for t in range(p - 1, end):
        assert tuple(res.sequences[t]) == tuple(sigma[t - p + 1 : t + 1])
    assert tuple(res.sequences[0]) == (sigma[0],) * p
    if p > 1:  # with switching, the naive controller (N models only) does not track
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DivergenceWarning)
            naive = simulate_transition_control(As, Bs, C, ref, sigma, use_transitions=False)
        exact = np.sqrt(np.mean(res.error[1:window] ** 2))
        plain = naive.rms() if naive.diverged_at is not None else np.sqrt(np.mean(naive.error[1:window] ** 2))
        assert plain > 1e3 * max(exact, 1e-15)
        assert plain > 1e-3


def test_thesis_system_5_20_and_laws_5_67_to_5_70():
    plant = po.models.get("ss-5.20")
    a11, a12, b11, b12 = 0.7859 * -1, 0.3679, 0.3403, 0.2417
    a21, a22, b21, b22 = 0.3630, 0.3012, 1.0186, 0.6456
    ctrl = TransitionController.from_system(plant.As, plant.Bs, plant.C)
    # step 0 in mode 0, step 1 switching to mode 1: (5.69)
    y0, r1, r2, y1 = 0.0, 1.0, -1.0, 0.7
    u0 = ctrl.control(y0, 0, r1)[0]
    assert u0 == pytest.approx((r1 + a11 * y0) / b11)
    u1 = ctrl.control(y1, 1, r2)[0]
    assert ctrl.last_sequence_ == (0, 1)
    assert u1 == pytest.approx((r2 + a21 * y1 + a12 * y0 - b12 * u0) / b21)
    y2 = 0.3
    u2 = ctrl.control(y2, 0, r1)[0]  # switching 2 -> 1: (5.70)
    assert ctrl.last_sequence_ == (1, 0)
    assert u2 == pytest.approx((r1 + a11 * y2 + a22 * y1 - b22 * u1) / b11)
    naive = TransitionController.from_system(plant.As, plant.Bs, plant.C, use_transitions=False)
    naive.control(y0, 0, r1)
    v1 = naive.control(y1, 1, r2)[0]  # (5.68) although the system just switched
    assert naive.last_sequence_ == (1, 1)
    assert v1 == pytest.approx((r2 + a21 * y1 + a22 * y0 - b22 * u0) / b21)


def test_mimo_and_noise_and_identified_models():
    rng = np.random.default_rng(7)
    As, Bs, C = random_system(rng, 2, 4, q=2, r=2)
    T = 80
    ref = np.column_stack([po.signals.square_wave(T), np.sin(np.arange(T) / 5)])
    sigma = rng.integers(0, 2, T)
    res = simulate_transition_control(As, Bs, C, ref, sigma)
    assert res.y.shape == (T, 2) and res.u.shape == (T, 2)
    assert np.max(np.abs(res.error[1:])) < 1e-8 * max(1, np.abs(res.u).max())
    a = simulate_transition_control(As, Bs, C, ref, sigma, noise=0.05, random_state=3)
    b = simulate_transition_control(As, Bs, C, ref, sigma, noise=0.05, random_state=3)
    np.testing.assert_array_equal(a.y, b.y)
    assert np.std(a.y_measured - a.y) == pytest.approx(0.05, rel=0.3)
    # models passed explicitly (here the exact ones) give the same loop
    tm = po.transition_models(As, Bs, C)
    c = simulate_transition_control(As, Bs, C, ref, sigma, models=tm)
    np.testing.assert_allclose(c.y, res.y)


def test_np_model_setup_counts_and_keys():
    s = np_model_setup(2, 2)
    assert s.n_models == 4 and s.na == s.nb == 2
    assert s.keys == ((0, 0), (1, 1), (0, 1), (1, 0))
    for N, p in [(1, 3), (3, 2), (2, 3), (4, 1)]:
        s = np_model_setup(N, p)
        assert s.n_models == N**p == len(s.keys) == len(set(s.keys))
        assert set(s.keys) == set(itertools.product(range(N), repeat=p))
        assert s.keys[:N] == tuple((m,) * p for m in range(N))


def test_np_model_setup_match_thesis_5_73_to_5_76():
    plant = po.models.get("ss-5.71")
    tm = po.transition_models(plant.As, plant.Bs, plant.C)
    s = np_model_setup(2, 2)
    true = s.true_theta(tm)
    np.testing.assert_allclose(
        true,
        [[-0.5, -0.9, 0.8, 0.3], [-0.7, -0.3, 0.2, 0.4], [-0.7, -0.9, 0.2, 0.3], [-0.5, -0.3, 0.8, 0.4]],
        atol=1e-12,
    )
    shuffled = true[[2, 0, 3, 1]] + 1e-4
    m = s.match(shuffled, tm)
    assert m.index == {(0, 0): 1, (1, 1): 3, (0, 1): 0, (1, 0): 2}
    assert m.max_error == pytest.approx(1e-4)
    np.testing.assert_allclose(m.models[(0, 1)].arx_coefficients().ravel(), true[2] + 1e-4)
    m_aff = s.match(np.column_stack([shuffled, np.zeros(4)]), tm, affine=True)
    assert m_aff.index == m.index
    # identified models drive the controller
    ctrl = TransitionController(m.models)
    assert ctrl.n_modes == 2 and ctrl.order == 2


def test_bad_inputs_give_clear_errors():
    plant = po.models.get("ss-5.20")
    ref = np.zeros(10)
    with pytest.raises(DataError, match="sigma must have shape"):
        simulate_transition_control(plant.As, plant.Bs, plant.C, ref, np.zeros(9))
    with pytest.raises(DataError, match="integer modes in 0..1"):
        simulate_transition_control(plant.As, plant.Bs, plant.C, ref, np.full(10, 2))
    with pytest.raises(DataError, match="reference must have shape"):
        simulate_transition_control(plant.As, plant.Bs, plant.C, np.zeros((10, 2)), np.zeros(10))
    with pytest.raises(ValueError, match="noise must be >= 0"):
        simulate_transition_control(plant.As, plant.Bs, plant.C, ref, np.zeros(10), noise=-1.0)
    # relative degree 2: C B = 0, the one-step-ahead law does not exist
    A = [np.array([[0.0, 1.0], [-0.2, 0.1]])] * 2
    B = [np.array([[0.0], [1.0]])] * 2
    with pytest.raises(DataError, match="full row rank"):
        TransitionController.from_system(A, B, [[1.0, 0.0]])
    with pytest.raises(UnobservableError):
        TransitionController.from_system([np.eye(2)] * 2, [np.ones((2, 1))] * 2, [[1.0, 0.0]])
    tm = po.transition_models(plant.As, plant.Bs, plant.C)
    with pytest.raises(DataError, match="missing"):
        TransitionController({k: v for k, v in tm.items() if k != (0, 1)})
    TransitionController({k: tm[k] for k in [(0, 0), (1, 1)]}, use_transitions=False)  # enough
    with pytest.raises(TypeError, match="mapping"):
        TransitionController([tm[(0, 0)]])
    with pytest.raises(TypeError, match="keys must be switching sequences"):
        TransitionController({0: tm[(0, 0)]})
    with pytest.raises(TypeError, match="use_transitions"):
        TransitionController(tm, use_transitions=1)
    ctrl = TransitionController(tm)
    with pytest.raises(DataError, match="mode in 0..1"):
        ctrl.control(0.0, 5, 1.0)
    with pytest.raises(DataError, match="y must have shape"):
        ctrl.control([0.0, 1.0], 0, 1.0)
    with pytest.raises(TypeError, match="n_modes"):
        np_model_setup(2.0, 2)
    with pytest.raises(ValueError, match="order must be >= 1"):
        np_model_setup(2, 0)
    s = np_model_setup(2, 2)
    with pytest.raises(DataError, match=r"theta_hat must have shape \(4, 4\)"):
        s.match(np.zeros((2, 4)), tm)
    with pytest.raises(DataError, match="lacks the sequence"):
        s.true_theta({(0, 0): tm[(0, 0)]})
