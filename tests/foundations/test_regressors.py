"""The ARX regressors x(t) (3.2) and x~(t) (3.13) of :func:`pwaopt.regressors.arx_regressors`."""

import numpy as np
import pytest

from pwaopt.pwarx import regressor_layout
from pwaopt.regressors import arx_regressors


@pytest.mark.parametrize(("na", "nb", "n_u"), [(1, 0, 1), (2, 0, 1), (2, 0, 2), (1, 1, 1), (2, 2, 1), (1, 3, 2),
                                               (0, 2, 1)])
def test_modified_regressor_is_x_without_u_t(na, nb, n_u):
    T = 12
    u = np.arange(T * n_u, dtype=float).reshape(T, n_u) + 100.0
    y = np.arange(T, dtype=float)
    r = arx_regressors(u, y, na, nb)
    n = r.X.shape[0]
    # x(t) = [y(t)..y(t-na+1), u(t)..u(t-nb+1)]: x~(t) drops u(t), i.e. the n_u columns after the outputs
    drop = list(range(na, na + n_u)) if nb else []
    keep = [j for j in range(r.X.shape[1]) if j not in drop]
    np.testing.assert_array_equal(r.X_mod, r.X[:, keep].reshape(n, len(keep)))
    assert r.X_mod.shape[1] == regressor_layout(na, nb, n_u, "modified").n_classifier
