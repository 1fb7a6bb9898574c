"""Tests of the algebraic (HDC / GPCA) method of [77], pwaopt.identification.algebraic."""

from __future__ import annotations

from math import comb

import numpy as np
import pytest

from pwaopt.exceptions import DataError
from pwaopt.identification.algebraic import (
    MAX_EMBEDDED_ENTRIES,
    algebraic,
    hdc_coefficients,
    monomial_exponents,
    n_monomials,
    veronese,
    veronese_gradient,
)
from pwaopt.identification.base import SwitchedFit, get_method


# --------------------------------------------------------------------------- embedding


def test_monomial_count_and_table() -> None:
    exps = monomial_exponents(5, 4)
    assert exps.shape == (70, 5) == (comb(8, 4), 5)
    assert n_monomials(5, 4) == 70
    assert np.all(exps.sum(axis=1) == 4)
    assert len({tuple(r) for r in exps}) == 70
    np.testing.assert_array_equal(exps[0], [4, 0, 0, 0, 0])  # y(t+1)^N first


def test_veronese_and_gradient_match_direct_evaluation() -> None:
    rng = np.random.default_rng(3)
    Z = rng.standard_normal((7, 3))
    V = veronese(Z, 3)
    exps = monomial_exponents(3, 3)
    direct = np.array([[np.prod(z**e) for e in exps] for z in Z])
    np.testing.assert_allclose(V, direct, rtol=1e-13)
    c = rng.standard_normal(exps.shape[0])
    G = veronese_gradient(Z, c, 3)
    h = 1e-6
    for k in range(3):
        dz = np.zeros(3)
        dz[k] = h
        fd = (veronese(Z + dz, 3) @ c - veronese(Z - dz, 3) @ c) / (2 * h)
        np.testing.assert_allclose(G[:, k], fd, rtol=1e-6, atol=1e-8)


def test_gradient_of_product_of_linear_forms_is_parallel_to_the_normal() -> None:
    rng = np.random.default_rng(4)
    B = rng.standard_normal((3, 4))
    Z = rng.standard_normal((200, 4))
    # coefficients of prod_m b_m^T z by interpolation
    c, *_ = np.linalg.lstsq(veronese(Z, 3), np.prod(Z @ B.T, axis=1), rcond=None)
    z = rng.standard_normal(4)
    z -= (B[1] @ z) / (B[1] @ B[1]) * B[1]  # a point on hyperplane 1
    g = veronese_gradient(z[None, :], c, 3)[0]
    np.testing.assert_allclose(g / g[0], B[1] / B[1, 0], rtol=1e-8)


# --------------------------------------------------------------------------- the method


def test_registered() -> None:
    assert get_method("algebraic") is algebraic


@pytest.mark.parametrize("seed", range(5))
def test_exact_recovery_noiseless_254(seed: int, simulate_254, matched, theta_254) -> None:
    Phi, Y, _ = simulate_254(100, seed=seed)
    Phi0, Y0 = Phi.copy(), Y.copy()
    fit = algebraic(Phi, Y, 4)
    assert isinstance(fit, SwitchedFit)
    np.testing.assert_allclose(matched(fit.theta), theta_254, atol=1e-8)
    assert fit.method == "algebraic"
    assert fit.n_iter == 0 and fit.converged
    assert fit.cost_history.shape == (1,) and fit.cost_history[0] == fit.cost
    assert fit.cost < 1e-12
    np.testing.assert_allclose(
        fit.cost, np.sum(np.min(fit.errors(Phi, Y) ** 2, axis=1)), rtol=1e-12, atol=1e-20
    )
    # inputs untouched
    np.testing.assert_array_equal(Phi, Phi0)
    np.testing.assert_array_equal(Y, Y0)


def test_exact_recovery_svd_solver_and_affine_models(simulate_254, matched, theta_254) -> None:
    Phi, Y, _ = simulate_254(100, seed=1)
    fit = algebraic(Phi, Y, 4, solver="svd")
    np.testing.assert_allclose(matched(fit.theta), theta_254, atol=1e-8)
    # two affine models y = a x + k, with a constant regressor column
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, 60)
    truth = np.array([[2.0, 0.5], [-1.0, 1.0]])
    modes = rng.integers(0, 2, 60)
    PhiA = np.column_stack([x, np.ones_like(x)])
    YA = np.einsum("ij,ij->i", PhiA, truth[modes])
    fitA = algebraic(PhiA, YA, 2)
    np.testing.assert_allclose(matched(fitA.theta, truth), truth, atol=1e-8)


def test_one_model_is_least_squares() -> None:
    rng = np.random.default_rng(2)
    Phi = rng.standard_normal((50, 3))
    Y = Phi @ [1.0, -2.0, 0.5] + 0.1 * rng.standard_normal(50)
    fit = algebraic(Phi, Y, 1)
    np.testing.assert_allclose(fit.theta[0], np.linalg.lstsq(Phi, Y, rcond=None)[0], atol=1e-10)


@pytest.mark.parametrize("noise", [0.1, 0.2])
def test_noisy_runs_and_returns_finite(noise: float, simulate_254) -> None:
    Phi, Y, _ = simulate_254(100, noise=noise, seed=0)
    fit = algebraic(Phi, Y, 4, random_state=0)
    assert fit.theta.shape == (4, 4)
    assert np.all(np.isfinite(fit.theta)) and np.isfinite(fit.cost)
    # deterministic
    np.testing.assert_array_equal(fit.theta, algebraic(Phi, Y, 4, random_state=1).theta)


def test_more_data_reduce_the_noise_error(simulate_254, matched, theta_254) -> None:
    Phi, Y, _ = simulate_254(2000, noise=0.05, seed=0)
    fit = algebraic(Phi, Y, 4)
    assert np.max(np.abs(matched(fit.theta) - theta_254)) < 0.1


# --------------------------------------------------------------------------- bad input


def test_nan_rejected(simulate_254) -> None:
    Phi, Y, _ = simulate_254(100)
    Phi[3, 1] = np.nan
    with pytest.raises(DataError, match="Phi holds 1 NaN"):
        algebraic(Phi, Y, 4)


def test_mismatched_lengths(simulate_254) -> None:
    Phi, Y, _ = simulate_254(100)
    with pytest.raises(DataError, match="same number of rows"):
        algebraic(Phi, Y[:-1], 4)


def test_too_few_samples_names_the_count(simulate_254) -> None:
    Phi, Y, _ = simulate_254(50)
    with pytest.raises(DataError, match="at least 69 samples.*70 monomials.*got 50"):
        algebraic(Phi, Y, 4)


@pytest.mark.parametrize("n_models, exc", [(0, ValueError), (-1, ValueError), (2.0, TypeError)])
def test_bad_n_models(n_models: object, exc: type, simulate_254) -> None:
    Phi, Y, _ = simulate_254(100)
    with pytest.raises(exc, match="n_models"):
        algebraic(Phi, Y, n_models)  # type: ignore[arg-type]


def test_embedded_matrix_too_large(simulate_254) -> None:
    Phi, Y, _ = simulate_254(100)
    with pytest.raises(DataError, match=r"100 x 70 = 7000 entries"):
        algebraic(Phi, Y, 4, max_entries=6999)
    rng = np.random.default_rng(0)
    big = rng.standard_normal((2000, 20))
    M = comb(8 + 21 - 1, 8)
    assert 2000 * M > MAX_EMBEDDED_ENTRIES
    with pytest.raises(DataError, match=f"{M} monomials"):
        algebraic(big, big[:, 0], 8)


def test_wrong_shapes_and_options(simulate_254) -> None:
    Phi, Y, _ = simulate_254(100)
    with pytest.raises(DataError, match="Phi must be 2-D"):
        algebraic(Phi[:, 0], Y, 2)
    with pytest.raises(DataError, match="Y must be 1-D"):
        algebraic(Phi, Y[:, None], 2)
    with pytest.raises(TypeError, match="unexpected keyword argument 'n_init'"):
        algebraic(Phi, Y, 2, n_init=3)
    with pytest.raises(ValueError, match="solver"):
        algebraic(Phi, Y, 2, solver="qr")


@pytest.mark.parametrize("solver", ["fixed", "svd"])
def test_fewest_samples_recover_noiseless_modes(solver) -> None:
    # T = M - 1 = 5 samples (M = 6 monomials for N = 2, d = 2): the null vector of L is exact
    rng = np.random.default_rng(3)
    truth = np.array([[0.5, 1.0], [-0.4, 2.0]])
    Phi = rng.uniform(-1, 1, (5, 2))
    Y = np.einsum("ij,ij->i", Phi, truth[[1, 0, 0, 0, 1]])
    fit = algebraic(Phi, Y, 2, solver=solver)
    np.testing.assert_allclose(fit.theta[np.argsort(fit.theta[:, 0])], truth[[1, 0]], atol=1e-9)


def test_hdc_coefficients_refuses_an_unknown_solver() -> None:
    with pytest.raises(ValueError, match="solver"):
        hdc_coefficients(np.eye(3), solver="bogus")


def test_method_object_checks_algebraic_options_when_built() -> None:
    from pwaopt.identification import Method

    with pytest.raises(TypeError, match="unknown option.*'n_init'.*its options: solver, delta, max_entries"):
        Method("algebraic", n_init=3)
    with pytest.raises(TypeError, match="unknown option"):
        Method("k-linreg", n_init=5).set_params(name="algebraic")
