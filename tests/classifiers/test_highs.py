"""The direct HiGHS call of ``pwaopt.classifiers._highs`` returns what ``linprog`` returns, to the last bit."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from pwaopt.classifiers import _highs
from pwaopt.classifiers._lp import (
    binary_rlp,
    chebyshev,
    hard_margin,
    max_linear,
    multicategory_rlp,
)

pytestmark = pytest.mark.skipif(_highs._hc is None, reason="SciPy without its HiGHS binding module")


def _same(a: _highs.LPResult, b: _highs.LPResult) -> None:
    assert a.status == b.status
    for f in ("x", "ineq_marginals", "eq_marginals"):
        u, v = getattr(a, f), getattr(b, f)
        assert (u is None) == (v is None)
        if u is not None:
            assert np.array_equal(u, v), f


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), m=st.integers(1, 30), n=st.integers(1, 6), eq=st.booleans(),
       sparse=st.booleans(), presolve=st.booleans(), ipm=st.booleans())
def test_solve_matches_linprog(seed: int, m: int, n: int, eq: bool, sparse: bool, presolve: bool, ipm: bool) -> None:
    """Random LPs, feasible, infeasible or unbounded, dense or sparse, with and without equality rows."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(m, n)) * (rng.random((m, n)) < 0.7)
    b = rng.normal(size=m)
    c = rng.normal(size=n)
    lo = np.where(rng.random(n) < 0.5, -np.inf, rng.normal(size=n) - 1.0)
    hi = np.where(rng.random(n) < 0.5, np.inf, lo + rng.random(n) * 3.0)
    hi = np.where(np.isinf(lo) & np.isfinite(hi), rng.normal(size=n), hi)
    bounds = np.column_stack([lo, hi])
    A_eq = rng.normal(size=(1, n)) if eq else None
    b_eq = rng.normal(size=1) if eq else None
    if sparse:
        A = sp.csr_matrix(A)
        A_eq = None if A_eq is None else sp.csr_matrix(A_eq)
    kw = {"A_eq": A_eq, "b_eq": b_eq}
    _same(_highs.solve(c, A, b, bounds, presolve=presolve, ipm=ipm, **kw),
          _highs._by_linprog(c, A, b, bounds, presolve, ipm, A_eq, b_eq))


def test_package_lps_match_linprog(monkeypatch: pytest.MonkeyPatch) -> None:
    """The LPs of ``_lp`` give the same floats through either path (pairwise, multicategory, hard margin, polyhedra)."""
    rng = np.random.default_rng(3)
    Z = rng.normal(size=(200, 3))
    sign = np.where(Z @ np.array([1.0, -0.5, 0.2]) + 0.1 * rng.normal(size=200) > 0, 1.0, -1.0)
    cost = rng.random(200) + 0.1
    y = np.digitize(Z[:, 0], [-0.5, 0.5])
    sep = np.abs(Z[:, 0]) > 0.1
    H, h = rng.normal(size=(8, 3)), rng.random(8) + 0.5

    def run() -> list[np.ndarray]:
        out = [*binary_rlp(Z, sign, cost, 1e-3), *multicategory_rlp(Z, y, 3, cost, 1e-3)]
        out += [*hard_margin(Z[sep], np.where(Z[sep, 0] > 0, 1.0, -1.0))]
        r, centre = chebyshev(H, h)
        return [np.atleast_1d(v) for v in out] + [np.array([r]), centre, np.array([max_linear(H[0], H, h)])]

    direct = run()
    monkeypatch.setattr(_highs, "_hc", None)
    reference = run()
    for a, b in zip(direct, reference):
        assert np.array_equal(a, b)
