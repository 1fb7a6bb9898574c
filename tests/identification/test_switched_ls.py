"""LGM and LHM (section 2.4): recovery, the monotone cost (2.36), numerics and bad input."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning, DataError, RankWarning
from pwaopt.identification import switched_ls
from pwaopt.solvers import LinearConstraints

TRUE = po.models.get("switched-linear").true_theta


def data_254(seed: int, noise: float = 0.0, T: int = 100) -> tuple[np.ndarray, np.ndarray]:
    plant = po.models.get("switched-linear")
    rng = np.random.default_rng(seed)
    u = rng.uniform(0, 10, size=T + 2)
    y = plant.simulate(u, process_noise=noise, random_state=rng)  # equation-error noise
    reg = po.arx_regressors(u, y, 2, 2)
    return reg.X[-T:], reg.Y[-T:]


def quiet(func, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", (ConvergenceWarning, RankWarning))
        return func(*args, **kwargs)


@pytest.mark.parametrize("method", [po.lgm, po.lhm])
def test_noiseless_recovery_on_30_seeds(method):
    """Issue #2: with the default n_init, noiseless (2.54) recovered to 1e-6 on 30 of 30 seeds."""
    errors = [po.max_parameter_error(method(*data_254(s), 4, random_state=s).theta, TRUE) for s in range(30)]
    assert max(errors) < 1e-6


@pytest.mark.slow
def test_lhm_noise_02_within_01_on_29_of_30_seeds():
    errors = [po.max_parameter_error(quiet(po.lhm, *data_254(s, 0.2), 4, random_state=s).theta, TRUE) for s in range(30)]
    assert sum(e < 0.1 for e in errors) >= 29


def test_table_2_1_iterations():
    """Table 2.1: every parameter within 1e-6 in at most 10 sweeps (seed 0, default starts)."""
    fit = po.lgm(*data_254(0), 4, record_history=True, random_state=0)
    sweeps = [k for k, th in enumerate(fit.theta_history) if po.max_parameter_error(th, TRUE) < 1e-6]
    assert sweeps and sweeps[0] <= 10
    assert fit.converged and fit.theta_history.shape == (fit.n_iter + 1, 4, 4)
    assert fit.cost_history.shape == (fit.n_iter + 1,)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n_models=st.integers(1, 5),
    T=st.integers(8, 60),
    d=st.integers(1, 4),
    scale=st.floats(0.01, 100.0),
)
def test_lgm_cost_never_increases(seed, n_models, T, d, scale):
    """(2.35)-(2.36): each LGM update minimises the cost over one model, so sweeps never increase it."""
    T = max(T, n_models * d)  # lgm refuses fewer samples than parameters of all models
    rng = np.random.default_rng(seed)
    Phi = scale * rng.normal(size=(T, d))
    Y = scale * rng.normal(size=T)
    fit = quiet(po.lgm, Phi, Y, n_models, n_init=1, max_iter=15, random_state=seed)
    h = fit.cost_history
    assert np.all(np.isfinite(h))
    # Exact in exact arithmetic; once the cost reaches round-off level (1e-20 of
    # the initial cost) it may jitter by round-off.
    assert np.all(h[1:] <= h[:-1] * (1 + 1e-9) + 1e-20 * h[0])


def _naive_sweep(method, Phi, Y, theta):
    """One sweep written straight from (2.34) and (2.53), for comparison."""
    theta = theta.copy()
    for m in range(theta.shape[0]):
        E2 = (Y[:, None] - Phi @ theta.T) ** 2
        if method == "lgm":
            w2 = np.prod(np.delete(E2, m, axis=1), axis=1)
        else:
            w2 = (1 / E2[:, m]) / np.sum(1 / E2, axis=1)
        sw = np.sqrt(w2)
        theta[m] = np.linalg.lstsq(Phi * sw[:, None], Y * sw, rcond=None)[0]
    return theta


@pytest.mark.parametrize("method", ["lgm", "lhm"])
def test_blocked_sweep_equals_the_equations(method):
    """The blocked, log-domain sweep equals (2.31)-(2.34) / (2.50)-(2.53) written naively, across blocks."""
    rng = np.random.default_rng(1)
    T = switched_ls.BLOCK * 2 + 123
    Phi = rng.normal(size=(T, 3))
    truth = rng.normal(size=(3, 3))
    Y = np.einsum("ij,ij->i", Phi, truth[rng.integers(0, 3, T)]) + 0.1 * rng.normal(size=T)
    theta0 = rng.normal(size=(3, 3))
    fit = quiet(po.get_method(method), Phi, Y, 3, theta0=theta0, max_iter=1)
    np.testing.assert_allclose(fit.theta, _naive_sweep(method, Phi, Y, theta0), rtol=1e-8, atol=1e-10)
    expected = switched_ls.switched_cost(method, Phi, Y, fit.theta)
    assert fit.cost == pytest.approx(expected, rel=1e-9)


def _fits(method, Phi, Y, n_models, batch_entries, monkeypatch, **options):
    monkeypatch.setattr(switched_ls, "BATCH_ENTRIES", batch_entries)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fit = po.get_method(method)(Phi, Y, n_models, record_history=True,
                                    **{"n_init": 5, "max_iter": 30, "random_state": 0, **options})
    return fit, sorted(str(w.message) for w in caught)


def _assert_batch_is_alone(method, Phi, Y, n_models, block, **options):
    """The fit with its starts in one batch equals the fit with one start at a time, to the bit."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(switched_ls, "BLOCK", block)
        alone = _fits(method, Phi, Y, n_models, 1, mp, **options)
        batch = _fits(method, Phi, Y, n_models, 1 << 30, mp, **options)
    for a, b in ((alone[0].theta, batch[0].theta), (alone[0].cost_history, batch[0].cost_history),
                 (alone[0].theta_history, batch[0].theta_history), (alone[0].start_costs, batch[0].start_costs)):
        np.testing.assert_array_equal(a, b)
    assert (alone[0].n_iter, alone[0].converged, alone[1]) == (batch[0].n_iter, batch[0].converged, batch[1])


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), method=st.sampled_from(["lgm", "lhm"]), n_models=st.integers(1, 4),
       T=st.integers(12, 80), weighted=st.sampled_from([None, "random", "two"]), block=st.sampled_from([5, 16, 32768]))
def test_starts_swept_side_by_side_equal_starts_alone(seed, method, n_models, T, weighted, block):
    """A batch of starts gives each start the result it gets alone, to the bit: parameters, cost
    and parameter histories, sweeps, convergence, warnings (with several blocks per pass, whose
    LGM weights are rescaled from block to block; a weight on two samples only makes some starts
    skip rank-deficient updates and others not)."""
    T = max(T, 2 * n_models)
    rng = np.random.default_rng(seed)
    Phi = rng.normal(size=(T, 2))
    truth = rng.normal(size=(n_models, 2))
    Y = np.einsum("ij,ij->i", Phi, truth[rng.integers(0, n_models, T)]) + 0.01 * rng.normal(size=T)
    sw = {None: None, "random": rng.random(T), "two": np.r_[1.0, 1.0, np.zeros(T - 2)]}[weighted]
    _assert_batch_is_alone(method, Phi, Y, n_models, block, sample_weight=sw)


def test_a_batch_whose_starts_skip_different_updates_equals_starts_alone(monkeypatch):
    """Weights on two samples: some starts of the batch skip a rank-deficient update and others do not,
    so a pass refreshes a subset of the starts (checked), and each still gets its result alone."""
    rng = np.random.default_rng(0)
    Phi = rng.normal(size=(200, 2))
    Y = np.where(rng.integers(0, 2, 200) == 0, Phi @ [1.0, -0.5], Phi @ [-0.3, 2.0])
    subsets = []
    rows = switched_ls._rows
    monkeypatch.setattr(switched_ls, "_rows", lambda mask: subsets.append(0 < mask.sum() < mask.size) or rows(mask))
    _assert_batch_is_alone("lhm", Phi, Y, 2, switched_ls.BLOCK, sample_weight=np.r_[1.0, 1.0, np.zeros(198)],
                           random_state=1)
    assert any(subsets)


@pytest.mark.parametrize("reverse", [False, True])
def test_lgm_blocks_whose_weights_differ_beyond_float_range_equal_starts_alone(reverse):
    """LGM with N = 10 on two blocks whose log weights differ by far more than 709 (the second half of
    the targets 1e20 times the first): the block-to-block rescaling takes no exponential that overflows
    (the tests turn RuntimeWarnings into errors), and the batch equals the starts alone."""
    rng = np.random.default_rng(0)
    Phi = rng.normal(size=(400, 2))
    Y = rng.normal(size=400)
    Y[200:] *= 1e20
    if reverse:  # the large block first
        Phi, Y = Phi[::-1].copy(), Y[::-1].copy()
    _assert_batch_is_alone("lgm", Phi, Y, 10, 100, n_init=3, max_iter=5)


def test_constrained_starts_side_by_side_equal_starts_alone():
    """QP updates (bounds on every parameter): the batch equals the starts alone."""
    Phi, Y = data_254(2, 0.1)
    bounds = LinearConstraints(lb=-2 * np.ones(4), ub=2 * np.ones(4))
    _assert_batch_is_alone("lhm", Phi, Y, 4, switched_ls.BLOCK, constraints=bounds, n_init=3, max_iter=5)


def test_batch_size_bounds_the_error_terms_held():
    """Starts run side by side only while their error terms fit in BATCH_ENTRIES; always at least one."""
    assert switched_ls.batch_size(4000, 8, 10) == 10
    assert switched_ls.batch_size(10**6, 8, 10) == 1
    assert switched_ls.batch_size(10**5, 8, 10) == switched_ls.BATCH_ENTRIES // (8 * 10**5)
    assert switched_ls.memory_estimate(4000, 8, 3, n_init=10) > switched_ls.memory_estimate(4000, 8, 3, n_init=1)


def test_many_models_log_domain():
    """N = 64 models: product weights span far beyond float range, yet the fit stays finite."""
    rng = np.random.default_rng(0)
    Phi = rng.uniform(-5, 5, size=(2000, 3))
    truth = rng.normal(size=(4, 3))
    Y = np.einsum("ij,ij->i", Phi, truth[rng.integers(0, 4, 2000)])
    for method in (po.lgm, po.lhm):
        fit = quiet(method, Phi, Y, 64, n_init=1, max_iter=5, init_range=(-3, 3), random_state=0)
        assert np.all(np.isfinite(fit.theta)) and np.isfinite(fit.cost)


@pytest.mark.parametrize("method", [po.lgm, po.lhm])
def test_exact_fit_of_some_points(method):
    """A model that fits points exactly (zero errors) gives a correct result, not NaN."""
    Phi, Y = data_254(3)
    theta0 = TRUE.copy()
    theta0[2] += 0.5
    fit = quiet(method, Phi, Y, 4, theta0=theta0)
    assert np.all(np.isfinite(fit.theta))
    assert po.max_parameter_error(fit.theta, TRUE) < 1e-6
    single = method(Phi[:5], Phi[:5] @ TRUE[0], 1, n_init=1)  # N = 1 on exact data
    np.testing.assert_allclose(single.theta[0], TRUE[0], atol=1e-10)


def test_same_seed_same_result():
    Phi, Y = data_254(5, 0.1)
    a = quiet(po.lhm, Phi, Y, 4, random_state=7)
    b = quiet(po.lhm, Phi, Y, 4, random_state=7)
    np.testing.assert_array_equal(a.theta, b.theta)
    assert a.cost == b.cost


def test_equality_and_bound_constraints_through_the_qp():
    """Known-zero coefficient (equality) and a sign bound, solved by OSQP."""
    Phi, Y = data_254(2)
    cons = LinearConstraints(lb=np.array([-1.0, -1.0, 0.0, 0.0]), ub=np.array([1.0, 1.0, 1.0, 1.0]))
    fit = quiet(po.lhm, Phi, Y, 4, constraints=cons, random_state=2)
    assert po.max_parameter_error(fit.theta, TRUE) < 1e-5
    zero = LinearConstraints(A_eq=np.array([[0.0, 0.0, 0.0, 1.0]]), b_eq=np.array([0.0]))
    fit = quiet(po.lgm, Phi, Y, 2, constraints=zero, n_init=2, max_iter=5, random_state=0)
    np.testing.assert_allclose(fit.theta[:, 3], 0.0, atol=1e-6)


def test_sample_weight_removes_outliers():
    Phi, Y = data_254(4)
    Y = Y.copy()
    Y[:10] += 100.0
    w = np.ones_like(Y)
    w[:10] = 0.0
    fit = po.lhm(Phi, Y, 4, sample_weight=w, random_state=4)
    assert po.max_parameter_error(fit.theta, TRUE) < 1e-6


def test_warnings_for_max_iter_and_rank_deficiency():
    Phi, Y = data_254(0)
    with pytest.warns(ConvergenceWarning, match="max_iter"):
        po.lgm(Phi, Y, 4, n_init=1, max_iter=1, random_state=0)
    dup = np.column_stack([Phi, Phi[:, :1]])
    with pytest.warns(RankWarning, match="rank deficient"):
        fit = quiet_convergence(po.lgm, dup, Y, 2, n_init=1, max_iter=2, random_state=0)
    assert np.all(np.isfinite(fit.theta))


def quiet_convergence(func, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return func(*args, **kwargs)


@pytest.mark.parametrize(
    ("Phi", "Y", "n_models", "error", "match"),
    [
        (np.full((10, 2), np.nan), np.ones(10), 2, DataError, "NaN"),
        (np.ones((10, 2)), np.r_[np.ones(9), np.inf], 2, DataError, "infinite"),
        (np.ones((10, 2)), np.ones(9), 2, DataError, "same number of rows"),
        (np.ones((3, 4)), np.ones(3), 2, DataError, "at least 4 samples"),
        (np.ones(10), np.ones(10), 2, DataError, "2-D"),
        (np.ones((10, 2)), np.ones(10), 0, ValueError, "n_models"),
        (np.ones((10, 2)), np.ones(10), 2.5, TypeError, "n_models"),
        ([["a", "b"]], [1.0], 1, DataError, "numeric"),
    ],
)
def test_bad_input(Phi, Y, n_models, error, match):
    for method in (po.lgm, po.lhm):
        with pytest.raises(error, match=match):
            method(Phi, Y, n_models)


def test_bad_options():
    Phi, Y = data_254(0)
    with pytest.raises(DataError, match="theta0 must have shape"):
        po.lgm(Phi, Y, 4, theta0=np.zeros((3, 4)))
    with pytest.raises(DataError, match="sample_weight"):
        po.lgm(Phi, Y, 4, sample_weight=-np.ones(len(Y)))
    with pytest.raises(TypeError, match="constraints"):
        po.lgm(Phi, Y, 4, constraints="nonneg")
    with pytest.raises(TypeError, match="random_state"):
        po.lgm(Phi, Y, 4, random_state="seed")
    with pytest.raises(ValueError, match=r"init_range must have low <= high, got \(1, 0\)"):
        po.lhm(Phi, Y, 4, init_range=(1, 0))
    with pytest.raises(ValueError, match="init_range\\[1\\] must be finite"):
        po.lgm(Phi, Y, 4, init_range=(0, np.inf))
    with pytest.raises(TypeError, match="init_range must be a pair"):
        po.lgm(Phi, Y, 4, init_range=1.0)
    with pytest.raises(TypeError, match="init_range must be a pair"):
        po.lgm(Phi, Y, 4, init_range=np.array([[0.0, 1.0]]))
    with pytest.raises(DataError, match="theta0 holds values beyond 1e\\+100"):  # 'omega must be ...' from the solver
        po.lhm(Phi, Y, 4, theta0=np.full((4, Phi.shape[1]), 1e200))
    a = po.lhm(Phi, Y, 4, init_range=np.array([-1.0, 1.0]), random_state=0)  # an array pair, as rng.uniform took it
    np.testing.assert_array_equal(a.theta, po.lhm(Phi, Y, 4, init_range=(-1.0, 1.0), random_state=0).theta)
    with pytest.raises(ValueError, match="unknown identification method"):
        po.get_method("lms")


def test_subset_starts_reach_offsets_far_from_unit_range():
    """init="subsets" starts on the data's scale: two affine models with offsets of +-50."""
    rng = np.random.default_rng(3)
    x = rng.uniform(-1, 1, 200)
    Phi = np.column_stack([x, np.ones(200)])
    truth = np.array([[2.0, 50.0], [-1.5, -50.0]])
    Y = np.einsum("ij,ij->i", Phi, truth[rng.integers(0, 2, 200)])
    fit = po.lhm(Phi, Y, 2, init="subsets", random_state=0)
    assert po.max_parameter_error(fit.theta, truth) < 1e-6
    with pytest.raises(ValueError, match="init"):
        po.lhm(Phi, Y, 2, init="zeros")
