"""Lyapunov exponent and predictability horizon of hard PWARX models (pwaopt.pwarx.predictability)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pwaopt.exceptions import DataError, NotFittedError
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.predictability import MACHINE_EPSILON, lyapunov_exponent, predictability_horizon


def _model(theta, classifier=None, na=1, nb=0):
    return PWARX.from_parts(np.asarray(theta, dtype=float), classifier, na, nb, "standard")


def test_a_linear_model_s_exponent_is_the_log_of_its_slope():
    model = _model([[-2.0, 1.0]])
    y = np.linspace(-1.0, 1.0, 50)
    assert lyapunov_exponent(model, np.zeros(50), y) == pytest.approx(math.log(2.0), abs=1e-12)
    assert predictability_horizon(model, np.zeros(50), y) == math.floor(math.log(1e-3 / MACHINE_EPSILON) / math.log(2))


def test_pwa_system_1_mixes_its_two_slopes_by_the_modes_of_the_record():
    # (3.18): slope 2 for y < 0, -1.5 for y >= 0; affine scores s = W y + b pick the mode by sign
    model = _model([[2.0, 10.0], [-1.5, 10.0]], (np.array([[-1.0], [1.0]]), np.zeros(2)))
    y = np.array([-3.0, 1.0, 2.0, -4.0, -1.0, 0.5, 7.0])
    modes = (y[:-1] >= 0).astype(int)  # the regressor of y[t+1] is y[t]
    expected = np.mean(np.where(modes == 0, math.log(2.0), math.log(1.5)))
    assert lyapunov_exponent(model, np.zeros(7), y) == pytest.approx(expected, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.floats(-1.9, 1.9), st.floats(-0.95, 0.95))
def test_an_lti_ar2_model_s_exponent_tends_to_the_log_of_its_spectral_radius(a1, a2):
    model = _model([[a1, a2, 0.0]], na=2)
    rho = max(abs(np.roots([1.0, -a1, -a2])))
    assume(rho > 0.05)  # near-nilpotent matrices: log(rho) -> -inf, reached only as n -> inf
    n = 4000
    lam = lyapunov_exponent(model, np.zeros(n), np.zeros(n))
    # the finite-time estimate from v = (1, 1)/sqrt(2): error O(log(condition) / n), and at worst
    # O(1/n) log n for a defective (repeated-root) matrix
    assert lam == pytest.approx(math.log(rho), abs=5e-3)


def test_errors_that_do_not_grow_give_an_infinite_horizon():
    model = _model([[0.5, 1.0]])
    assert predictability_horizon(model, np.zeros(20), np.ones(20)) == math.inf
    assert lyapunov_exponent(_model([[0.0, 1.0]]), np.zeros(5), np.ones(5)) == -math.inf
    static = PWARX.from_parts(np.array([[0.7, 0.1]]), None, 0, 1, "standard")
    assert lyapunov_exponent(static, np.ones(5), np.ones(5)) == -math.inf


def test_bad_inputs_are_refused():
    model = _model([[2.0, 1.0]])
    with pytest.raises(NotFittedError):
        lyapunov_exponent(PWARX(n_models=1, na=1, nb=0), np.zeros(5), np.zeros(5))
    with pytest.raises(DataError):
        lyapunov_exponent(model, np.zeros(5), np.array([0.0, np.nan, 1.0, 2.0, 3.0]))
    with pytest.raises(DataError):
        lyapunov_exponent(model, np.zeros(1), np.zeros(1))
    for tol, eps in ((1e-3, 0.0), (1e-3, 1e-2), (math.inf, 1e-16)):
        with pytest.raises(ValueError, match="start_error < tolerance"):
            predictability_horizon(model, np.zeros(5), np.ones(5), tolerance=tol, start_error=eps)
