"""The regressor convention of the thesis (3.3), (3.13): x(t), x~(t) and phi(t)."""

from __future__ import annotations

import numpy as np
import pytest

import pwaopt as po
from pwaopt.exceptions import DataError


def test_layout_na2_nb2():
    u = np.arange(10.0)
    y = 100 + np.arange(10.0)
    reg = po.arx_regressors(u, y, 2, 2)
    # first row t = 1: [y(1), y(0), u(1), u(0)] -> y(2)
    np.testing.assert_array_equal(reg.X[0], [101, 100, 1, 0])
    np.testing.assert_array_equal(reg.X_mod[0], [101, 100, 0])
    assert reg.Y[0] == 102 and reg.t[0] == 1 and len(reg.Y) == 8
    np.testing.assert_array_equal(po.add_constant(reg.X)[0], [101, 100, 1, 0, 1])


def test_mimo_and_orders():
    u = np.column_stack([np.arange(6.0), -np.arange(6.0)])
    y = np.arange(6.0) * 10
    reg = po.arx_regressors(u, y, 1, 2)
    np.testing.assert_array_equal(reg.X[0], [10, 1, -1, 0, 0])
    np.testing.assert_array_equal(reg.X_mod[0], [10, 0, 0])
    reg0 = po.arx_regressors(np.arange(4.0), np.arange(4.0), 0, 1)
    assert reg0.X.shape == (3, 1) and reg0.X_mod.shape == (3, 0)


def test_bad_input():
    with pytest.raises(DataError, match="at least 4 samples"):
        po.arx_regressors(np.ones(3), np.ones(3), 3, 1)
    with pytest.raises(DataError, match="same number of rows"):
        po.arx_regressors(np.ones(5), np.ones(4), 1, 1)
    with pytest.raises(DataError, match="NaN"):
        po.arx_regressors(np.r_[np.ones(4), np.nan], np.ones(5), 1, 1)
    with pytest.raises(DataError, match="one output"):
        po.arx_regressors(np.ones(5), np.ones((5, 2)), 1, 1)
    with pytest.raises(ValueError, match="na \\+ nb"):
        po.arx_regressors(np.ones(5), np.ones(5), 0, 0)
    with pytest.raises(TypeError, match="na must be an integer"):
        po.arx_regressors(np.ones(5), np.ones(5), 1.5, 1)
