"""Tests of the comparison baselines: hmm-em, clustering, bayesian, mip, k-linreg.

Each baseline must recover a case it is designed for (stated accuracy), return
a valid SwitchedFit, give the same result for the same seed, and reject bad
input clearly.  The MIP optimum is checked against every heuristic's cost.
"""

from __future__ import annotations

import numpy as np
import pytest

import pwaopt as po
from pwaopt.exceptions import DataError
from pwaopt.identification.base import SwitchedFit, get_method
from pwaopt.identification.bayesian import bayesian, data_order
from pwaopt.identification.clustering import clustering, local_features
from pwaopt.identification.hmm_em import (
    _forward_backward_sequential,
    fit_hmm,
    forward_backward,
    hmm_em,
    hmm_viterbi,
)
from pwaopt.identification.assignment import assignment_cost
from pwaopt.identification.klinreg import klinreg
from pwaopt.identification.mip import mip
from pwaopt.regressors import add_constant, arx_regressors

BASELINES = {
    "hmm-em": hmm_em,
    "clustering": clustering,
    "bayesian": bayesian,
    "k-linreg": klinreg,
}
FAST = {"bayesian": {"n_particles": 200, "n_init": 2}, "k-linreg": {"n_init": 20}, "hmm-em": {"n_init": 3}}


def pwa1_data(T: int = 100, noise_std: float = 0.0, seed: int = 0):
    """PWA system 1 (3.18): Phi = [y(t), 1], equation-error noise of std ``noise_std``."""
    plant = po.models.get("pwa1")
    u = po.signals.uniform(T + 1, -10, 10, random_state=seed)
    y = plant.simulate(u, process_noise=noise_std, random_state=seed + 1)
    r = arx_regressors(u, y, 1, 0)
    return add_constant(r.X), r.Y, plant.true_theta


def switched_data(T: int = 300, n_modes: int = 4, noise_std: float = 0.0, seed: int = 0):
    """System (2.54) with its first ``n_modes`` subsystems, equiprobable random modes."""
    plant = po.models.get("switched-linear")
    u = po.signals.uniform(T + 2, 0, 10, random_state=seed)
    modes = np.random.default_rng(seed + 1).integers(0, n_modes, T + 2)
    y = plant.simulate(u, modes=modes, noise=noise_std, random_state=seed + 2)
    r = arx_regressors(u, y, 2, 2)
    return r.X, r.Y, plant.true_theta[:n_modes]


# --------------------------------------------------------------------------- recovery


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_recovers_noiseless_pwa1(name):
    """Every baseline recovers PWA system 1 exactly from 100 noiseless samples."""
    Phi, Y, truth = pwa1_data()
    fit = BASELINES[name](Phi, Y, 2, random_state=0, **FAST.get(name, {}))
    assert po.delta_theta(fit.theta, truth) < 1e-6
    assert po.max_parameter_error(fit.theta, truth) < 1e-5


@pytest.mark.parametrize("name", ["hmm-em", "k-linreg", "clustering", "bayesian"])
def test_noisy_pwa1_like_table_3_3(name):
    """sigma_n^2 = 0.01 (Table 3.3 setting, T = 100): Delta_theta below 0.02 (LHM: 0.0034)."""
    Phi, Y, truth = pwa1_data(noise_std=0.1, seed=3)
    fit = BASELINES[name](Phi, Y, 2, random_state=1, **FAST.get(name, {}))
    assert po.delta_theta(fit.theta, truth) < 0.02


@pytest.mark.parametrize("name", ["hmm-em", "k-linreg"])
def test_switched_254_four_modes(name):
    """The mode-agnostic methods recover the four subsystems of (2.54) (noiseless, T = 300)."""
    Phi, Y, truth = switched_data()
    fit = BASELINES[name](Phi, Y, 4, random_state=0, **FAST.get(name, {}))
    assert po.delta_theta(fit.theta, truth) < 1e-8


def test_clustering_pwa2():
    """Clustering recovers the 9-parameter PWA system 2 (3.22), noiseless, T = 1000."""
    plant = po.models.get("pwa2")
    u = po.signals.uniform(1000, -13, 13, random_state=0)
    y = plant.simulate(u)
    r = arx_regressors(u, y, 4, 4)
    fit = clustering(add_constant(r.X), r.Y, 2, random_state=0)
    assert po.delta_theta(fit.theta, plant.true_theta) < 1e-8


def test_algebraic_joins_the_interface():
    Phi, Y, truth = switched_data(T=200)
    fit = get_method("algebraic")(Phi, Y, 4, random_state=0)
    assert isinstance(fit, SwitchedFit)
    assert po.delta_theta(fit.theta, truth) < 1e-6


# --------------------------------------------------------------------------- result type


@pytest.mark.parametrize("name", sorted(BASELINES) + ["mip"])
def test_registered_and_valid_fit(name):
    Phi, Y, _ = pwa1_data(T=30)
    method = get_method(name)
    opts = dict(FAST.get(name, {}))
    Phi0, Y0 = Phi.copy(), Y.copy()
    fit = method(Phi, Y, 2, random_state=0, **opts)
    assert isinstance(fit, SwitchedFit)
    assert fit.method == name
    assert fit.theta.shape == (2, 2)
    assert np.all(np.isfinite(fit.theta))
    assert np.isfinite(fit.cost)
    assert fit.cost_history.ndim == 1 and fit.cost_history.size >= 1
    assert fit.start_costs.size >= 1
    assert fit.seconds >= 0.0
    assert fit.labels(Phi, Y).shape == Y.shape
    np.testing.assert_array_equal(Phi, Phi0)  # inputs not modified
    np.testing.assert_array_equal(Y, Y0)


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_same_seed_same_result(name):
    Phi, Y, _ = pwa1_data(T=60, noise_std=0.3, seed=5)
    opts = FAST.get(name, {})
    a = BASELINES[name](Phi, Y, 2, random_state=7, **opts)
    b = BASELINES[name](Phi, Y, 2, random_state=7, **opts)
    np.testing.assert_array_equal(a.theta, b.theta)
    assert a.cost == b.cost


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("name", sorted(BASELINES) + ["mip"])
def test_bad_inputs(name):
    method = get_method(name)
    Phi, Y, _ = pwa1_data(T=30)
    bad = Phi.copy()
    bad[3, 0] = np.nan
    with pytest.raises(DataError, match="NaN"):
        method(bad, Y, 2)
    with pytest.raises(DataError, match="same number of rows"):
        method(Phi, Y[:-1], 2)
    with pytest.raises(DataError, match="at least 4 samples"):
        method(Phi[:3], Y[:3], 2)
    with pytest.raises(ValueError, match="n_models must be >= 1"):
        method(Phi, Y, 0)
    with pytest.raises(TypeError, match="n_models must be an integer"):
        method(Phi, Y, 2.0)
    with pytest.raises(DataError, match="2-D"):
        method(Phi[:, 0], Y, 2)


def test_mip_refuses_large_problems():
    Phi, Y, _ = pwa1_data(T=200)
    with pytest.raises(DataError, match=r"400 binary variables, more than max_binaries=100"):
        mip(Phi, Y, 2)


def test_option_errors():
    Phi, Y, _ = pwa1_data(T=30)
    with pytest.raises(ValueError, match="c must be >= 3"):
        clustering(Phi, Y, 2, c=2)
    with pytest.raises(DataError, match="c=40"):
        clustering(Phi, Y, 2, c=40)
    with pytest.raises(ValueError, match="order must be one of"):
        bayesian(Phi, Y, 2, order="sorted")
    with pytest.raises(ValueError, match="norm must be one of"):
        mip(Phi, Y, 2, norm="linf")
    with pytest.raises(ValueError, match="solver must be one of"):
        mip(Phi, Y, 2, norm="l1", solver="bonmin")
    with pytest.raises(ValueError, match="n_init must be >= 1"):
        klinreg(Phi, Y, 2, n_init=0)


# --------------------------------------------------------------------------- MIP vs heuristics


def _heuristic_costs(Phi, Y, n, norm):
    fits = {
        "lgm": po.lgm(Phi, Y, n, random_state=0),
        "lhm": po.lhm(Phi, Y, n, random_state=0),
        "k-linreg": klinreg(Phi, Y, n, random_state=0),
        "clustering": clustering(Phi, Y, n, random_state=0),
    }
    return {k: assignment_cost(Phi, Y, f.theta, norm) for k, f in fits.items()}


@pytest.mark.slow
def test_mip_global_optimum_noiseless_switched():
    """T = 40 noiseless samples of two modes of (2.54): the MILP reaches zero cost."""
    Phi, Y, truth = switched_data(T=40, n_modes=2)
    fit = mip(Phi, Y, 2)
    assert fit.cost == pytest.approx(assignment_cost(Phi, Y, fit.theta, "l1"))
    for name, cost in _heuristic_costs(Phi, Y, 2, "l1").items():
        assert fit.cost <= cost + 1e-8, name
    assert po.delta_theta(fit.theta, truth) < 1e-8


def test_mip_beats_heuristics_noisy_pwa1():
    """T = 40 samples of PWA system 1 with sigma_n^2 = 0.01: the optimum beats every heuristic."""
    Phi, Y, truth = pwa1_data(T=40, noise_std=0.1, seed=0)
    fit = mip(Phi, Y, 2)
    costs = _heuristic_costs(Phi, Y, 2, "l1")
    for name, cost in costs.items():
        assert fit.cost <= cost + 1e-9, name
    assert po.delta_theta(fit.theta, truth) < 0.05


# --------------------------------------------------------------------------- internals


def test_forward_backward_scan_matches_sequential():
    rng = np.random.default_rng(0)
    T, N = 300, 3
    log_b = rng.standard_normal((T, N)) * 20 - 50
    A = rng.random((N, N)) + 0.01
    A /= A.sum(axis=1, keepdims=True)
    p0 = np.full(N, 1.0 / N)
    g1, x1, l1 = forward_backward(log_b, A, p0)
    g2, x2, l2 = _forward_backward_sequential(log_b, A, p0)
    assert l1 == pytest.approx(l2, rel=1e-12)
    np.testing.assert_allclose(g1, g2, atol=1e-9)
    np.testing.assert_allclose(x1, x2, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(g1.sum(axis=1), 1.0)
    assert x1.sum() == pytest.approx(T - 1)


def test_hmm_viterbi_and_transitions():
    """On PWA system 1 the Viterbi path equals the true region sequence and A is learned.

    From y in [0, 10] the map -1.5 y + 10 lands in [-5, 10], from y in [-10, 0)
    the map 2 y + 10 lands in [-10, 10): the learned transition matrix must be
    row-stochastic and the labels must match the regions up to renaming.
    """
    Phi, Y, truth = pwa1_data(T=200)
    fit = fit_hmm(Phi, Y, 2, random_state=0, n_init=2)
    assert po.delta_theta(fit.theta, truth) < 1e-6
    np.testing.assert_allclose(fit.transition.sum(axis=1), 1.0)
    regions = (Phi[:, 0] >= 0).astype(int)
    perm = po.match_models(fit.theta, truth)  # perm[true] = estimated
    labels_true = perm[regions]
    assert np.mean(fit.labels == labels_true) > 0.99
    again = hmm_viterbi(Phi, Y, fit.theta, fit.sigma2, fit.transition, fit.initial)
    np.testing.assert_array_equal(again, fit.labels)
    assert np.all(np.diff(fit.log_likelihood_history) > -1e-6 * abs(fit.log_likelihood))


def test_hmm_viterbi_refuses_what_is_no_probability():
    Phi, Y, truth = pwa1_data(T=20)
    A, p0 = np.full((2, 2), 0.5), np.full(2, 0.5)
    for A_bad, p0_bad, name in ((A, [-1.0, 2.0], "initial"), (A, [0.7, 0.7], "initial"),
                                ([[-0.5, 1.5], [0.5, 0.5]], p0, "transition"), ([[0.5, 0.4], [0.5, 0.5]], p0, "transition")):
        with pytest.raises(DataError, match=f"^{name} must hold probabilities"):
            hmm_viterbi(Phi, Y, truth, [0.01, 0.01], A_bad, p0_bad)
    hmm_viterbi(Phi, Y, truth, [0.01, 0.01], [[1.0, 0.0], [0.0, 1.0]], [1.0, 0.0])  # zeros are probabilities


def test_hmm_em_on_tiny_data_keeps_a_positive_variance():
    Phi, Y, truth = pwa1_data(T=100)
    s = 1e-160  # var(Y) is subnormal: the relative floor underflowed to a zero variance (LinAlgError)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = fit_hmm(Phi * s, Y * s, 2, random_state=0, n_init=1)
    assert np.all(fit.sigma2 > 0) and np.all(np.isfinite(fit.theta))


def test_clustering_features_pure_sets():
    """Pure local data sets of noiseless data have zero local SSR and the true local parameters."""
    Phi, Y, truth = pwa1_data()
    f = local_features(Phi, Y, 5)
    pure = f.ssr < 1e-18
    assert pure.mean() > 0.5
    d = np.min(np.linalg.norm(f.xi[pure, None, :2] - truth[None], axis=2), axis=1)
    assert np.max(d) < 1e-8
    assert np.all(f.log_weight[pure][:, None] > f.log_weight[~pure][None, :].max() - 1e-9)


def test_data_order_is_permutation():
    Phi, _, _ = pwa1_data(T=50)
    rng = np.random.default_rng(0)
    for order in ("time", "random", "nearest"):
        p = data_order(Phi, order, rng)
        np.testing.assert_array_equal(np.sort(p), np.arange(50))


def test_zero_models_are_refused():
    Phi, Y = np.ones((5, 2)), np.ones(5)
    with pytest.raises(DataError, match="at least one model"):
        assignment_cost(Phi, Y, np.zeros((0, 2)))
    with pytest.raises(DataError, match="at least one model"):
        SwitchedFit(np.zeros((0, 2)), 0.0, [0.0], 0, True, "x")
    with pytest.raises(DataError, match=r"and 2 columns, got shape \(1, 3\)"):
        assignment_cost(Phi, Y, np.zeros((1, 3)))
