"""Fit (3.27), Delta_theta (3.19), sigma_eps^2 (3.20)-(3.21) and model matching."""

from __future__ import annotations

import numpy as np
import pytest

import pwaopt as po
from pwaopt.exceptions import DataError


def test_fit_percent_eq_3_27():
    y = np.array([1.0, 2.0, 4.0, 3.0])
    y_hat = np.array([1.5, 2.0, 3.0, 3.0])
    expected = 100 * (1 - np.sqrt(np.sum((y - y_hat) ** 2) / np.sum((y - y.mean()) ** 2)))
    assert po.fit_percent(y, y_hat) == pytest.approx(expected)
    assert po.fit_percent(y, y) == 100.0
    assert po.fit_percent(y, np.full(4, y.mean())) == pytest.approx(0.0)


def test_fit_percent_skips_nan_and_handles_columns():
    y = np.array([[1.0, 1.0], [2.0, 3.0], [3.0, 2.0]])
    y_hat = y.copy()
    y_hat[0] = np.nan
    np.testing.assert_allclose(po.fit_percent(y, y_hat), [100.0, 100.0])
    with pytest.raises(DataError, match="constant"):
        po.fit_percent(np.ones(3), np.ones(3))
    with pytest.raises(DataError, match="same shape"):
        po.fit_percent(np.ones(3), np.ones(4))
    with pytest.raises(DataError, match="no sample that is not NaN"):
        po.fit_percent(np.ones(2), np.full(2, np.nan))


def test_a_diverged_prediction_scores_as_the_error_it_is():
    y = np.sin(np.arange(50.0))
    y_hat = y.copy()
    y_hat[10:] = np.inf  # 40 of 50 samples diverged: not "left out" as missing ones are
    assert po.fit_percent(y, y_hat) == -np.inf
    assert po.rmse(y, y_hat) == np.inf
    assert po.sigma_eps2(y, y_hat, np.zeros(50, int)) == np.inf
    y_hat[:10] = np.nan  # NaN marks missing samples, and only those are dropped
    assert po.fit_percent(y, y_hat) == -np.inf
    with pytest.raises(DataError, match="y holds an infinite value"):
        po.fit_percent(np.r_[y[:-1], np.inf], y)


def test_delta_theta_eq_3_19():
    true = np.array([[1.0, 0.0], [0.0, 2.0]])
    est = np.array([[0.0, 2.2], [1.1, 0.0]])
    # max_i min_j ||theta_i - theta*_j|| / ||theta*_j||: 0.2/2 and 0.1/1
    assert po.delta_theta(est, true) == pytest.approx(0.1)
    assert po.delta_theta(true, true) == 0.0
    with pytest.raises(DataError, match="zeros"):
        po.delta_theta(est, np.zeros((2, 2)))


def test_sigma_eps2_eq_3_20():
    y = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    y_hat = np.array([0.0, 2.0, 2.0, 3.0, 6.0])
    labels = np.array([0, 0, 1, 1, 1])
    # model 0: SSR 1 over 2 points; model 1: SSR 4 over 3 points
    assert po.sigma_eps2(y, y_hat, labels) == pytest.approx((1 / 2 + 4 / 3) / 2)
    with pytest.raises(DataError):
        po.sigma_eps2(y, y_hat, labels[:3])
    # predict's leading NaN (no regressor) is left out, as fit_percent leaves it out (it gave NaN)
    assert po.sigma_eps2(np.r_[9.0, y], np.r_[np.nan, y_hat], np.r_[0, labels]) == pytest.approx((1 / 2 + 4 / 3) / 2)
    with pytest.raises(DataError, match="no sample that is not NaN"):
        po.sigma_eps2(y, np.full(5, np.nan), labels)


def test_match_models_and_max_error():
    true = np.array([[1.0, 0.0], [0.0, 1.0], [5.0, 5.0]])
    est = true[[2, 0, 1]] + 0.01
    perm = po.match_models(est, true)
    np.testing.assert_array_equal(perm, [1, 2, 0])
    assert po.max_parameter_error(est, true) == pytest.approx(0.01)
    with pytest.raises(DataError, match="fewer"):
        po.match_models(est[:2], true)
