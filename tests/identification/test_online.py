"""Tests of the online weighted projection algorithm (2.55)-(2.61), pwaopt.identification.online."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pwaopt.exceptions import DataError, NotFittedError
from pwaopt.identification.online import OnlineSwitchedLS, projection_update


@pytest.mark.parametrize("seed", range(5))
def test_noiseless_254_converges(seed: int, simulate_254, matched, theta_254) -> None:
    # measured: 3 passes over 1000 samples recover (2.54) to ~1e-13 for seeds 0-9
    Phi, Y, _ = simulate_254(1000, seed=seed)
    Phi0, Y0 = Phi.copy(), Y.copy()
    est = OnlineSwitchedLS(4, random_state=seed).fit(Phi, Y, n_passes=3)
    np.testing.assert_allclose(matched(est.theta_), theta_254, atol=1e-8)
    assert est.n_seen_ == 3000
    assert est.history_.shape == (3001, 4, 4)
    np.testing.assert_array_equal(est.history_[-1], est.theta_)
    assert np.all((est.history_[0] >= 0) & (est.history_[0] < 1))
    np.testing.assert_array_equal(Phi, Phi0)
    np.testing.assert_array_equal(Y, Y0)


def test_noisy_254_close(simulate_254, matched, theta_254) -> None:
    Phi, Y, _ = simulate_254(1000, noise=0.1, seed=0)
    est = OnlineSwitchedLS(4, random_state=0).fit(Phi, Y, n_passes=3)
    assert np.max(np.abs(matched(est.theta_) - theta_254)) < 0.1


def test_one_model_is_the_classical_projection_algorithm() -> None:
    rng = np.random.default_rng(1)
    Phi = rng.standard_normal((50, 3))
    Y = Phi @ [0.5, -1.0, 2.0]
    theta0 = rng.standard_normal((1, 3))
    c, a = 0.7, 1.5
    est = OnlineSwitchedLS(1, c=c, a=a, theta0=theta0).fit(Phi, Y)
    th = theta0[0].copy()
    for phi, y in zip(Phi, Y):
        th = th + a / (c + phi @ phi) * (y - phi @ th) * phi  # (2.61)
    np.testing.assert_allclose(est.theta_[0], th, rtol=1e-12, atol=1e-14)


def test_weighted_learning_rate_2_60() -> None:
    rng = np.random.default_rng(2)
    theta = rng.standard_normal((3, 4))
    phi = rng.standard_normal(4)
    y = 0.3
    e = y - theta @ phi
    w2 = np.array([np.prod(np.delete(e, m) ** 2) for m in range(3)])
    expected = theta + (1 / (1 + phi @ phi)) * (w2 / w2.sum() * e)[:, None] * phi
    np.testing.assert_allclose(projection_update(theta, phi, y), expected, rtol=1e-12)


def test_exact_fit_takes_all_weight_without_nan() -> None:
    theta = np.array([[1.0, 0.0], [0.0, 1.0], [2.0, 2.0]])
    phi = np.array([1.0, 0.0])
    new = projection_update(theta, phi, 1.0)  # model 0 fits exactly: e_0 = 0
    assert np.all(np.isfinite(new))
    np.testing.assert_allclose(new[0], theta[0])
    # all the weight on model 0 (whose error is zero): the others barely move
    np.testing.assert_allclose(new[1:], theta[1:], atol=1e-200)
    # many models with tiny errors: no underflow to 0/0
    theta = np.full((12, 2), 1e-80) * np.arange(1, 13)[:, None]
    assert np.all(np.isfinite(projection_update(theta, phi, 0.0)))


@settings(max_examples=200, deadline=None)
@given(
    theta=arrays(np.float64, 3, elements=st.floats(-1e3, 1e3)),
    phi=arrays(np.float64, 3, elements=st.floats(-1e3, 1e3)),
    y=st.floats(-1e3, 1e3),
    c=st.floats(1e-3, 1e3),
)
def test_a_posteriori_error_never_larger(theta, phi, y, c) -> None:
    est = OnlineSwitchedLS(1, c=c, a=1.0, theta0=theta[None, :]).partial_fit(phi, y)
    prior = y - phi @ theta
    post = y - phi @ est.theta_[0]
    assert abs(post) <= abs(prior) * (1 + 1e-9) + 1e-9


def test_partial_fit_equals_fit_and_batches(simulate_254) -> None:
    Phi, Y, _ = simulate_254(200, seed=3)
    full = OnlineSwitchedLS(4, random_state=5).fit(Phi, Y, n_passes=2)
    inc = OnlineSwitchedLS(4, random_state=5)
    for phi, y in zip(Phi, Y):
        inc.partial_fit(phi, y)
    inc.partial_fit(Phi[:77], Y[:77]).partial_fit(Phi[77:], Y[77:])
    np.testing.assert_array_equal(inc.theta_, full.theta_)
    np.testing.assert_array_equal(inc.history_, full.history_)
    assert inc.n_seen_ == full.n_seen_ == 400


def test_same_seed_same_result_and_refit_restarts(simulate_254) -> None:
    Phi, Y, _ = simulate_254(300, seed=4)
    a = OnlineSwitchedLS(4, random_state=11).fit(Phi, Y)
    b = OnlineSwitchedLS(4, random_state=11).fit(Phi, Y)
    np.testing.assert_array_equal(a.theta_, b.theta_)
    np.testing.assert_array_equal(a.history_, b.history_)
    c = OnlineSwitchedLS(4, random_state=12).fit(Phi, Y)
    assert not np.array_equal(a.history_[0], c.history_[0])
    first = a.theta_.copy()
    a.fit(Phi, Y)  # starts afresh
    np.testing.assert_array_equal(a.theta_, first)
    assert a.n_seen_ == 300


def test_theta0_and_no_history(simulate_254) -> None:
    Phi, Y, _ = simulate_254(50, seed=0)
    theta0 = np.zeros((4, 4))
    est = OnlineSwitchedLS(4, theta0=theta0, record_history=False).fit(Phi, Y)
    assert not hasattr(est, "history_")
    np.testing.assert_array_equal(theta0, 0.0)  # not modified
    assert est.get_params()["n_models"] == 4


def test_history_follows_record_history_changes(simulate_254) -> None:
    Phi, Y, _ = simulate_254(20, seed=0)
    est = OnlineSwitchedLS(2, random_state=0).fit(Phi[:10], Y[:10])
    est.set_params(record_history=False).partial_fit(Phi[10:15], Y[10:15])
    assert not hasattr(est, "history_")  # it would have stopped at sample 10 of 15
    with pytest.raises(DataError, match="record_history was off for the first 15 samples.*call fit"):
        est.set_params(record_history=True).partial_fit(Phi[15:], Y[15:])
    assert est.n_seen_ == 15  # nothing processed by the refused call
    est.fit(Phi, Y)
    assert est.history_.shape == (21, 2, Phi.shape[1])


def test_not_fitted() -> None:
    est = OnlineSwitchedLS(2)
    with pytest.raises(NotFittedError):
        est.predict(np.ones((3, 2)))
    assert not hasattr(est, "theta_")


def test_bad_input() -> None:
    est = OnlineSwitchedLS(2, random_state=0)
    with pytest.raises(DataError, match="NaN"):
        est.partial_fit(np.array([1.0, np.nan]), 1.0)
    with pytest.raises(DataError, match="same number of rows"):
        est.partial_fit(np.ones((3, 2)), np.ones(2))
    with pytest.raises(DataError, match="y must be 0-D"):
        est.partial_fit(np.ones(2), np.ones(2))
    with pytest.raises(DataError, match="phi must be 1-D or 2-D"):
        est.partial_fit(np.ones((2, 2, 2)), 1.0)
    est.partial_fit(np.ones(2), 1.0)
    with pytest.raises(DataError, match="phi has 3 entries but earlier samples had 2"):
        est.partial_fit(np.ones(3), 1.0)
    with pytest.raises(DataError, match="theta0 must have shape"):
        OnlineSwitchedLS(2, theta0=np.zeros((3, 2))).fit(np.ones((4, 2)), np.ones(4))
    with pytest.raises(ValueError, match="n_models"):
        OnlineSwitchedLS(0).fit(np.ones((4, 2)), np.ones(4))
    with pytest.raises(ValueError, match="a must be < 2"):
        OnlineSwitchedLS(1, a=2.0).fit(np.ones((4, 2)), np.ones(4))
    with pytest.raises(ValueError, match="c must be > 0"):
        OnlineSwitchedLS(1, c=0.0).fit(np.ones((4, 2)), np.ones(4))
    with pytest.raises(ValueError, match="n_passes"):
        OnlineSwitchedLS(1).fit(np.ones((4, 2)), np.ones(4), n_passes=0)
    with pytest.raises(TypeError, match="random_state"):
        OnlineSwitchedLS(1, random_state="x").fit(np.ones((4, 2)), np.ones(4))
    with pytest.raises(TypeError, match="random_state.*got bool"):
        OnlineSwitchedLS(1, random_state=True).fit(np.ones((4, 2)), np.ones(4))
