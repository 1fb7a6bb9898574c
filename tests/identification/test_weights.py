"""The log-domain weights of LGM/LHM/online/MLP (pwaopt.identification.weights)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pwaopt.identification.weights import (
    LOG_E2_FLOOR,
    log_e2,
    log_weights,
    normalized_log_weights,
    normalized_weights,
)


def test_products_of_the_other_squared_errors():
    E = np.array([[0.5, 2.0], [3.0, 0.1], [1.0, 4.0]])  # 3 models, 2 samples
    w2 = np.array([[9.0 * 1.0, 0.01 * 16.0], [0.25 * 1.0, 4.0 * 16.0], [0.25 * 9.0, 4.0 * 0.01]])
    np.testing.assert_allclose(np.exp(log_weights(log_e2(E))), w2, rtol=1e-12)
    np.testing.assert_allclose(normalized_weights(log_e2(E)), w2 / w2.sum(axis=0), rtol=1e-12)
    np.testing.assert_allclose(np.exp(normalized_log_weights(log_e2(E))), w2 / w2.sum(axis=0), rtol=1e-12)


def test_an_exact_fit_takes_the_weight_without_dividing_by_zero():
    e = np.array([0.0, 1.0, 2.0])
    assert abs(log_e2(e)[0] - LOG_E2_FLOOR) < 1e-12
    w = normalized_weights(log_e2(e))
    assert w[0] == 1.0 and np.all(w[1:] < 1e-250) and np.all(np.isfinite(w))


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(1, 12), st.integers(1, 5)),
              elements=st.floats(-1e300, 1e300, allow_nan=False)))
def test_weights_are_finite_and_sum_to_one_for_any_finite_errors(E):
    for w in (normalized_weights(log_e2(E)), np.exp(normalized_log_weights(log_e2(E)))):
        assert np.all(np.isfinite(w)) and np.all(w >= 0)
        np.testing.assert_allclose(w.sum(axis=0), 1.0, rtol=1e-12)
