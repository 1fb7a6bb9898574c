"""HiGHS failures in the small LPs on polyhedra (support function, Chebyshev ball): the
interior-point retry, and the conservative rule when both methods fail (keep the row, keep the cell)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from pwaopt import classifiers
from pwaopt.classifiers import _lp, _pieces
from pwaopt.classifiers._highs import LPResult
from pwaopt.exceptions import SolverError

# A support-function LP of a leaf of the default NL2 model (N = 8, T = 4000, seed 0) on which HiGHS's
# simplex ends with model status "Unknown" (with and without presolve): 6 unit rows in 4 dimensions,
# one coordinate nearly free.  The last row is the objective's own bound h_k + 1 of the redundancy test.
G = np.array([0.86062655593864, 0.5005574239970061, 0.03506758951138819, -0.086801271076738])
H = np.array([
    [0.7245515965688405, 0.35468778733412165, -0.017724228289249064, -0.5906838487356157],
    [-0.848883406997219, -0.5270456993979413, -0.019705630751084308, -0.03509245200368105],
    [-0.9705176046207308, -0.22327341304828635, 0.014074600622244225, 0.08970210568505255],
    [-0.8845985510403781, -0.45856395652094717, -0.014851700013072035, 0.08356990058531916],
    [0.7685621275116022, 0.639062013948024, -0.017928021932037873, -0.0243019446370014],
    [0.86062655593864, 0.5005574239970061, 0.03506758951138819, -0.086801271076738],
])
h = np.array([0.7061348610809484, 0.6258227749850941, -0.6139595517976172, 0.7368942538833544,
              0.47997515316529876, 0.3626059461460899])


def test_support_function_lp_that_simplex_fails_is_solved() -> None:
    simplex = linprog(-G, A_ub=H, b_ub=h, bounds=[(None, None)] * 4, method="highs")
    if simplex.status == 0:  # pragma: no cover - a HiGHS version without the failure
        pytest.skip("this HiGHS version's simplex solves the LP")
    value = _lp.max_linear(G, H, h)
    # the optimum is the bound of the last row (the objective's own row), checked independently
    ipm = linprog(-G, A_ub=H, b_ub=h, bounds=[(None, None)] * 4, method="highs-ipm")
    assert ipm.status == 0
    assert value == pytest.approx(-ipm.fun, abs=1e-9)
    assert value == pytest.approx(h[-1], abs=1e-9)


def _fail(*args: object, **kwargs: object) -> LPResult:
    return LPResult(4, "HiGHS: Unknown", None, None, None)


@pytest.fixture
def failing_highs(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every HiGHS call ends in its numerical failure (status 4), simplex and interior point."""
    monkeypatch.setattr(_lp, "solve", _fail)


@pytest.mark.usefixtures("failing_highs")
def test_failure_without_a_rule_raises() -> None:
    with pytest.raises(SolverError, match="support-function"):
        _lp.max_linear(G, H, h)
    with pytest.raises(SolverError, match="Chebyshev"):
        _lp.chebyshev(H, h)


@pytest.mark.usefixtures("failing_highs")
def test_failures_keep_rows_and_cells() -> None:
    assert _lp.max_linear(G, H, h, on_failure=np.inf) == np.inf
    assert _lp.interior_radius(H, h, on_failure=np.inf) == np.inf
    Hr, _ = _lp.reduce_rows(H[:5], h[:5])
    assert Hr.shape == (5, 4)  # every row kept
    normals = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    offsets = np.zeros(3)
    cond = [(0, 1), (1, 1), (2, 1)]  # x >= 0, y >= 0 and the redundant x + y >= 0
    assert _pieces.irredundant(cond, normals, offsets, 2).shape == (3, 2)


def test_default_partition_regions_survive_failing_lps(monkeypatch: pytest.MonkeyPatch) -> None:
    """A fitted pairwise partition whose every region LP fails still gives regions that agree with predict."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, size=(400, 2))
    labels = (X[:, 0] > 0).astype(int) + 2 * (X[:, 1] > 0.2)
    clf = classifiers.get("pairwise", random_state=0).fit(X, labels, 4)
    monkeypatch.setattr(_lp, "solve", _fail)
    regs = clf.regions()
    pts = rng.uniform(-2, 2, size=(5000, 2))
    inside = np.zeros((len(pts), 4), dtype=bool)
    for i, pieces in enumerate(regs):
        for Hm, hm in pieces:
            inside[:, i] |= np.all(pts @ Hm.T <= hm, axis=1)
    assert np.all(inside.sum(axis=1) == 1)
    assert np.array_equal(np.argmax(inside, axis=1), clf.predict(pts))
