"""Weighted least squares (2.2)-(2.5) and the constrained QP form."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pwaopt.solvers import (
    InfeasibleProblemError,
    LinearConstraints,
    RankDeficientError,
    SolverError,
    constrained_lstsq,
    weighted_lstsq,
)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(6, 80), d=st.integers(1, 5))
def test_weighted_lstsq_equals_eq_2_3(seed, n, d):
    """alpha* = (Phi_w^T Phi_w)^-1 Phi_w^T Y_w with Phi_w = diag(w) Phi, Y_w = diag(w) y (2.3)-(2.5)."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, d))
    b = rng.normal(size=n)
    w = rng.uniform(0.1, 2.0, size=n)
    expected = np.linalg.lstsq(A * w[:, None], b * w, rcond=None)[0]
    for method in ("normal", "qr"):
        np.testing.assert_allclose(weighted_lstsq(A, b, w**2, method=method).x, expected, rtol=1e-8, atol=1e-10)


def test_weights_scale_invariance_and_default():
    rng = np.random.default_rng(0)
    A, b, w = rng.normal(size=(30, 3)), rng.normal(size=30), rng.uniform(size=30)
    np.testing.assert_allclose(weighted_lstsq(A, b, w).x, weighted_lstsq(A, b, 1e-200 * w).x, rtol=1e-10)
    np.testing.assert_allclose(weighted_lstsq(A, b).x, np.linalg.lstsq(A, b, rcond=None)[0], rtol=1e-10)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), d=st.integers(1, 6))
def test_solve_gram_is_cho_factor_and_cho_solve_bit_for_bit(seed, d):
    """The direct LAPACK calls of ``solve_gram`` give scipy's ``cho_factor``/``cho_solve`` result exactly."""
    import scipy.linalg

    from pwaopt.solvers import solve_gram

    rng = np.random.default_rng(seed)
    A = rng.normal(size=(4 * d + 3, d)) * rng.uniform(0.01, 100.0, size=d)
    G, g = A.T @ A, A.T @ rng.normal(size=A.shape[0])
    s = 1.0 / np.sqrt(np.diag(G))
    c = scipy.linalg.cho_factor(G * s[:, None] * s[None, :], check_finite=False)
    expected = s * scipy.linalg.cho_solve(c, g * s, check_finite=False)
    assert np.array_equal(solve_gram(G, g).x, expected)
    assert solve_gram(-G, g) is None  # a non-positive diagonal: the caller falls back to QR
    assert solve_gram(np.array([[1.0, 2.0], [2.0, 1.0]]), np.ones(2)) is None  # indefinite: POTRF fails


def test_solve_grams_is_solve_gram_per_system():
    """A stack gives each system solve_gram's solution to the bit, and NaN where solve_gram gives None."""
    from pwaopt.solvers import solve_gram, solve_grams

    rng = np.random.default_rng(3)
    A = rng.normal(size=(6, 40, 3))
    G = np.einsum("bti,btj->bij", A, A)
    g = rng.normal(size=(6, 3))
    G[1] = -G[1]  # non-positive diagonal
    G[2] = [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]  # indefinite
    G[3] = np.outer([1.0, 1.0, 1.0], [1.0, 1.0, 1.0]) + 1e-14 * np.eye(3)  # beyond GRAM_COND_LIMIT
    G[4, 2, :] = G[4, :, 2] = 0.0  # a zero diagonal entry: skipped without a warning (tests raise on warnings)
    x, cond = solve_grams(G, g)
    for k in range(6):
        one = solve_gram(G[k], g[k])
        if one is None:
            assert np.all(np.isnan(x[k])) and np.isnan(cond[k])
        else:
            assert np.array_equal(x[k], one.x) and cond[k] == one.cond
    assert np.isnan(cond[[1, 2, 3, 4]]).all() and np.isfinite(cond[[0, 5]]).all()


def test_a_lapack_argument_error_is_raised_not_taken_for_a_singular_matrix():
    from pwaopt.solvers.lstsq import _check_lapack

    _check_lapack(0, "POTRF")
    _check_lapack(2, "POTRF")  # a property of the matrix: the caller decides
    with pytest.raises(ValueError, match="argument 3 of POTRS"):
        _check_lapack(-3, "POTRS")


def test_ill_conditioned_falls_back_to_qr():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(50, 3))
    A[:, 2] = A[:, 1] + 1e-7 * rng.normal(size=50)
    x = np.array([1.0, -2.0, 3.0])
    res = weighted_lstsq(A, A @ x)
    assert res.method == "qr"
    np.testing.assert_allclose(res.x, x, rtol=1e-6)


@pytest.mark.parametrize(
    ("A", "omega"),
    [
        (np.column_stack([np.ones(10), np.ones(10)]), None),  # collinear columns
        (np.eye(3)[:2], None),  # fewer rows than unknowns
        (np.random.default_rng(0).normal(size=(10, 3)), np.r_[1.0, 1.0, np.zeros(8)]),  # weights kill rows
    ],
)
def test_rank_deficiency_is_reported(A, omega):
    with pytest.raises(RankDeficientError, match="rank|rows"):
        weighted_lstsq(A, np.ones(A.shape[0]), omega)


def test_a_kahan_matrix_falls_back_to_qr_and_is_refused():
    # cond(A) ~ 1e16 while R's diagonal ratio suggests 1e4: the normal equations must not answer
    n, th = 60, 1.0
    s, c = np.sin(th), np.cos(th)
    R = np.diag(s ** np.arange(n)) @ (np.triu(-c * np.ones((n, n)), 1) + np.eye(n))
    Q, _ = np.linalg.qr(np.random.default_rng(0).normal(size=(200, n)))
    A = Q @ R
    with pytest.raises(RankDeficientError, match="rank 59 < 60"):
        weighted_lstsq(A, A @ np.random.default_rng(1).normal(size=n))


def test_bad_arguments():
    with pytest.raises(ValueError, match="non-negative and finite"):
        weighted_lstsq(np.eye(3), np.ones(3), np.r_[np.inf, 1.0, 1.0])
    with pytest.raises(ValueError, match="A must be"):
        weighted_lstsq(np.ones(3), np.ones(3))
    with pytest.raises(ValueError, match="non-negative"):
        weighted_lstsq(np.eye(3), np.ones(3), -np.ones(3))
    with pytest.raises(ValueError, match="finite"):
        weighted_lstsq(np.full((3, 1), np.nan), np.ones(3))
    with pytest.raises(ValueError, match="method"):
        weighted_lstsq(np.eye(3), np.ones(3), method="svd")


def test_constrained_lstsq_bounds_equalities_inequalities():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(100, 4))
    x = np.array([0.5, -0.3, 0.2, 0.1])
    b = A @ x
    free = constrained_lstsq(A, b, None, LinearConstraints(lb=-np.ones(4), ub=np.ones(4)))
    np.testing.assert_allclose(free, x, atol=1e-8)
    pinned = constrained_lstsq(A, b, None, LinearConstraints(A_eq=np.array([[1.0, 0, 0, 0]]), b_eq=np.array([0.0])))
    assert abs(pinned[0]) < 1e-8
    signed = constrained_lstsq(A, b, None, LinearConstraints(G=np.array([[0, 1.0, 0, 0]]), h=np.array([-0.5])))
    assert signed[1] <= -0.5 + 1e-7


def test_constrained_lstsq_errors():
    A, b = np.eye(3), np.ones(3)
    with pytest.raises(InfeasibleProblemError):
        constrained_lstsq(A, b, None, LinearConstraints(A_eq=np.ones((2, 3)), b_eq=np.array([0.0, 1.0])))
    with pytest.raises(InfeasibleProblemError, match="lb exceeds ub"):
        constrained_lstsq(A, b, None, LinearConstraints(lb=np.ones(3), ub=np.zeros(3)))
    with pytest.raises(ValueError, match="lb must have shape"):
        constrained_lstsq(A, b, None, LinearConstraints(lb=np.ones(2)))
    with pytest.raises(ValueError, match="given together"):
        constrained_lstsq(A, b, None, LinearConstraints(G=np.ones((1, 3))))
    with pytest.raises(SolverError, match="not available"):
        constrained_lstsq(A, b, None, LinearConstraints(lb=np.zeros(3)), solver="no-such-solver")
    with pytest.raises(SolverError, match="weights are zero"):
        constrained_lstsq(A, b, np.zeros(3), LinearConstraints(lb=np.zeros(3)))
    with pytest.raises(ValueError, match="non-negative"):  # a negative weight is another problem
        constrained_lstsq(A, b, np.r_[-0.5, 1.0, 1.0], LinearConstraints(lb=np.full(3, -10.0)))
    with pytest.raises(ValueError, match="finite"):
        constrained_lstsq(A, np.r_[np.nan, 1.0, 1.0], None, LinearConstraints(lb=np.zeros(3)))
    with pytest.raises(ValueError, match="lb holds NaN"):
        constrained_lstsq(A, b, None, LinearConstraints(lb=np.r_[np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="h must be finite"):
        constrained_lstsq(A, b, None, LinearConstraints(G=np.ones((1, 3)), h=np.array([np.inf])))
    np.testing.assert_allclose(constrained_lstsq(A, b, None, LinearConstraints(lb=np.full(3, -np.inf))), b,
                               atol=1e-8)  # an open bound is -inf


# ---- the CasADi solver factory (pwaopt.solvers.plugins)


def test_nlp_solver_merges_house_defaults_under_caller_options():
    import casadi as ca

    from pwaopt.solvers import nlp_solver
    from pwaopt.solvers.plugins import HOUSE_OPTIONS, merge_options

    merged = merge_options(HOUSE_OPTIONS["ipopt"], {"ipopt.max_iter": 5, "ipopt": {"print_level": 3}})
    assert merged == {"print_time": False, "ipopt": {"print_level": 3, "sb": "yes", "max_iter": 5}}
    # flat keys of any depth, and nested dictionaries, are merged key by key at every level
    deep = merge_options({"qpsol_options": {"osqp": {"verbose": False}}},
                         {"qpsol_options.osqp.eps_abs": 1e-9, "qpsol_options.osqp.eps_rel": 1e-8})
    assert deep == {"qpsol_options": {"osqp": {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-8}}}
    x = ca.MX.sym("x", 2)
    S = nlp_solver("t", "ipopt", {"x": x, "f": ca.sumsqr(x - ca.DM([1.0, -2.0]))}, {"ipopt.max_iter": 20})
    np.testing.assert_allclose(np.asarray(S(x0=[0.0, 0.0])["x"]).ravel(), [1.0, -2.0], atol=1e-8)
    assert S.stats()["success"]


def test_conic_solver_solves_a_box_qp():
    import casadi as ca

    from pwaopt.solvers import conic_solver

    S = conic_solver("q", "highs", {"h": ca.Sparsity.dense(1, 1), "a": ca.Sparsity.dense(0, 1)},
                     {"error_on_fail": False})
    sol = S(h=2.0, g=-4.0, lbx=-1.0, ubx=1.0)  # min x^2 - 4x on [-1, 1]: x = 1
    assert float(sol["x"]) == pytest.approx(1.0)


@pytest.mark.parametrize("kind", ["nlpsol", "conic"])
def test_unknown_plugin_is_a_clear_solver_error(kind):
    import casadi as ca

    from pwaopt.solvers import check_plugin, conic_solver, has_plugin, nlp_solver

    assert not has_plugin(kind, "no-such-solver")
    with pytest.raises(SolverError, match=f"no {kind} plugin 'no-such-solver'"):
        check_plugin(kind, "no-such-solver")
    x = ca.MX.sym("x")
    with pytest.raises(SolverError, match="no-such-solver"):
        if kind == "nlpsol":
            nlp_solver("t", "no-such-solver", {"x": x, "f": x**2})
        else:
            conic_solver("t", "no-such-solver", {"h": ca.Sparsity.dense(1, 1), "a": ca.Sparsity.dense(0, 1)})


def test_solver_factory_bad_arguments():
    import casadi as ca

    from pwaopt.solvers import has_plugin, nlp_solver

    with pytest.raises(ValueError, match="kind"):
        has_plugin("lp", "highs")
    with pytest.raises(TypeError, match="plugin"):
        has_plugin("nlpsol", 3)
    x = ca.MX.sym("x")
    with pytest.raises(SolverError, match="could not build the solver 'bad'.*Unknown option"):
        nlp_solver("bad", "ipopt", {"x": x, "f": x**2}, {"no_such_option": 1})


def test_import_of_solvers_does_not_load_casadi():
    import subprocess
    import sys

    code = "import sys, pwaopt.solvers; print('casadi' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_solver_stats_is_a_failure_record_when_casadi_cannot_give_them():
    import casadi as ca

    from pwaopt.solvers import solver_stats

    x = ca.SX.sym("x")
    S = ca.nlpsol("s", "sqpmethod", {"x": x, "f": (x - 1) ** 2},
                  {"print_time": False, "print_header": False, "print_iteration": False, "print_status": False})
    S(x0=0.0)
    assert solver_stats(S)["success"] is True

    class Broken:
        def stats(self):
            raise RuntimeError("Error in Function::stats for 'mpc_sqp' [Sqpmethod]:\nbasic_string: construction from null")

    record = solver_stats(Broken())
    assert record["success"] is False and "construction from null" in record["return_status"]
