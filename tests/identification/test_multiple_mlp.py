"""Tests of MultipleMLP: weighted back-propagation (section 2.6, Appendix A)."""

from __future__ import annotations

import warnings

import casadi as ca
import numpy as np
import pytest
from sklearn.base import clone

from pwaopt.identification import _mlp_kernels as mk
from pwaopt.exceptions import ConvergenceWarning, DataError, NotFittedError
from pwaopt.identification.multiple_mlp import MultipleMLP

# ---------------------------------------------------------------- system (2.68)


def _subsystem(k: int, y: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The three subsystems of (2.68), numbered from 0."""
    if k == 0:
        return (3.0 + np.sin(2.0 * y)) * u
    if k == 1:
        return 0.1 * y + u * (2.0 + u**2) / (1.0 + 2.0 * u**2)
    return y - 0.1 * y**3 - u


def switched_data(T: int, rng: np.random.Generator):
    """T samples of (2.68): u uniform in [0, 1], equiprobable switching, y(0) = 0."""
    u = rng.uniform(0.0, 1.0, T)
    modes = rng.integers(3, size=T)
    y = np.zeros(T + 1)
    for t in range(T):
        y[t + 1] = _subsystem(modes[t], y[t], u[t])
    return np.column_stack([y[:-1], u]), y[1:], modes


def single_data(k: int, T: int, rng: np.random.Generator):
    """Fresh test data of subsystem k alone, u(0..T-1) uniform in [0, 1], y(0) = 0."""
    u = rng.uniform(0.0, 1.0, T)
    y = np.zeros(T + 1)
    for t in range(T):
        y[t + 1] = _subsystem(k, y[t], u[t])
    return np.column_stack([y[:-1], u]), y[1:]


def specialisation(model: MultipleMLP, seed: int):
    """Fit on 1000 samples; return (match, purity, rms) per true subsystem.

    ``match[k]`` is the network to which most training samples of subsystem k
    are assigned, ``purity[k]`` the fraction of them, ``rms[k]`` that network's
    RMS error on 40 fresh samples of subsystem k alone (as in section 2.6.2).
    """
    rng = np.random.default_rng(seed)
    X, y, modes = switched_data(1000, rng)
    tests = [single_data(k, 40, rng) for k in range(3)]
    model.fit(X, y)
    counts = np.zeros((3, model.n_networks), dtype=int)
    np.add.at(counts, (modes, model.labels_), 1)
    match = counts.argmax(axis=1)
    purity = counts.max(axis=1) / counts.sum(axis=1)
    rms = np.array(
        [
            np.sqrt(np.mean((model.predict_network(Xt, int(match[k])) - yt) ** 2))
            for k, (Xt, yt) in enumerate(tests)
        ]
    )
    return match, purity, rms


# ---------------------------------------------------------- gradient checks


def _random_params(rng, sizes, n_networks):
    weights = [rng.normal(size=(n_networks, a, b)) for a, b in zip(sizes[:-1], sizes[1:])]
    biases = [rng.normal(size=(n_networks, b)) for b in sizes[1:]]
    return weights, biases


@pytest.mark.parametrize("weighting", ["normalized", "product"])
@pytest.mark.parametrize("hidden", [(4,), (3, 2)])
def test_weighted_backprop_matches_finite_differences(weighting, hidden):
    rng = np.random.default_rng(1)
    sizes = (2, *hidden, 1)
    weights, biases = _random_params(rng, sizes, 3)
    X = rng.normal(size=(15, 2))
    y = rng.normal(size=15)
    _, gw, gb, log_p2 = mk.weighted_loss_grad(weights, biases, X, y, weighting)
    theta = mk.pack(weights, biases)
    grad = mk.pack(gw, gb)

    def loss(th):  # the weighted cost (2.64) with the weights p_m^2 held fixed
        w, b = mk.unpack(th, sizes, 3)
        return mk.weighted_loss_grad(w, b, X, y, weighting, log_p2=log_p2)[0]

    h = 1e-6
    fd = np.array(
        [(loss(theta + h * e) - loss(theta - h * e)) / (2 * h) for e in np.eye(theta.size)]
    )
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8)


def test_product_weighting_is_exact_gradient_of_geometric_cost():
    # With (2.66), p_m^2 e_m^2 = prod_j e_j^2, so the weighted gradient is the
    # gradient of the mean of the cost (2.55) itself.
    rng = np.random.default_rng(2)
    sizes = (2, 5, 1)
    weights, biases = _random_params(rng, sizes, 3)
    X = rng.normal(size=(12, 2))
    y = rng.normal(size=12)
    _, gw, gb, _ = mk.weighted_loss_grad(weights, biases, X, y, "product")
    theta = mk.pack(weights, biases)
    grad = mk.pack(gw, gb)

    def cost(th):
        w, b = mk.unpack(th, sizes, 3)
        E = y[None, :] - mk.forward(w, b, X)[0]
        return np.mean(0.5 * np.prod(E**2, axis=0))

    h = 1e-6
    fd = np.array(
        [(cost(theta + h * e) - cost(theta - h * e)) / (2 * h) for e in np.eye(theta.size)]
    )
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("weighting", ["normalized", "product"])
@pytest.mark.parametrize("hidden", [(4,), (3, 2)])
def test_sequential_casadi_step_equals_numpy_per_sample_update(weighting, hidden):
    rng = np.random.default_rng(3)
    sizes = (2, *hidden, 1)
    weights, biases = _random_params(rng, sizes, 3)
    X = rng.normal(size=(6, 2))
    y = rng.normal(size=6)
    eta = 0.05 if weighting == "normalized" else 1e-3  # (2.66) steps scale with prod e^2
    theta = mk.pack(weights, biases)
    for i in range(6):  # sample by sample in numpy: theta -= eta * grad of sample i
        w, b = mk.unpack(theta, sizes, 3)
        _, gw, gb, _ = mk.weighted_loss_grad(w, b, X[i : i + 1], y[i : i + 1], weighting)
        theta = theta - eta * mk.pack(gw, gb)
    step = mk.casadi_step(sizes, 3, weighting)
    folded = step.fold(6)
    out = np.asarray(
        folded(mk.pack(weights, biases), X.T, y[None, :], np.full((1, 6), eta))
    ).ravel()
    np.testing.assert_allclose(out, theta, rtol=1e-10, atol=1e-12)


def test_log_domain_weights_never_under_or_overflow():
    errors = np.array([0.0, 1e-200, 1e-20, 1.0, 1e20, 1e200])
    E = np.tile(errors, 10)[:, None] * np.ones((1, 4))  # 60 networks, 4 samples
    E[7] = 3.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lw = mk.log_weights(E, "normalized")
        lp = mk.log_weights(E, "product")
    assert np.all(np.isfinite(lw)) and np.all(np.isfinite(lp))
    np.testing.assert_allclose(np.exp(lw).sum(axis=0), 1.0)
    assert np.all(lp <= np.log(1e300) + 1e-9)
    # errors with e^2 below the floor 1e-300 (0 and 1e-200) dominate equally
    p = np.exp(lw[:, 0])
    zeros = np.flatnonzero(np.abs(E[:, 0]) <= 1e-150)
    np.testing.assert_allclose(p[zeros], 1.0 / zeros.size)


def test_normalized_weights_match_direct_formula_for_moderate_errors():
    rng = np.random.default_rng(4)
    E = rng.normal(size=(3, 50))
    w2 = np.stack([np.prod(np.delete(E, m, axis=0) ** 2, axis=0) for m in range(3)])
    np.testing.assert_allclose(np.exp(mk.log_weights(E, "product")), w2, rtol=1e-12)
    np.testing.assert_allclose(
        np.exp(mk.log_weights(E, "normalized")), w2 / w2.sum(axis=0), rtol=1e-12
    )


# ------------------------------------------------------------ system (2.68)


@pytest.mark.slow
def test_each_subsystem_of_268_is_matched_by_one_mlp():
    """Three MLPs of 9 hidden nodes identify the three subsystems of (2.68).

    300 sequential epochs (the thesis runs 20,000) take about a second.  Over
    20 seeds (measured), every subsystem was matched one-to-one with training
    purity >= 0.64, and the fresh-data RMS errors were: subsystem 1 median
    0.10 (3 of 20 above 0.3, when its 40-sample test trajectory reaches the
    region y in [2, 4] that the switched training data cover sparsely),
    subsystem 2 median 0.022 (max 0.19), subsystem 3 median 0.07 (max 0.20).
    A single MLP fitted to all the data gives 0.6-1.3, 0.2-0.4 and 1.4-2.9.
    The test therefore requires, over three seeds, a one-to-one match with
    purity > 0.6 for every seed and per-subsystem median RMS below
    0.2 / 0.06 / 0.2 (about 20 % of the outputs' standard deviation for
    subsystems 1 and 2, and ten times below the single-MLP error for 3).
    """
    rms_all = []
    for seed in (0, 1, 2):
        model = MultipleMLP(
            n_networks=3, hidden=(9,), mode="sequential", epochs=300,
            learning_rate=0.1, random_state=seed,
        )
        with warnings.catch_warnings():
            warnings.simplefilter("error", ConvergenceWarning)
            match, purity, rms = specialisation(model, seed)
        assert sorted(match) == [0, 1, 2], f"seed {seed}: match {match}"
        assert np.all(purity > 0.6), f"seed {seed}: purity {purity}"
        assert np.all(rms < 1.0), f"seed {seed}: rms {rms}"
        rms_all.append(rms)
    median = np.median(rms_all, axis=0)
    assert np.all(median < [0.2, 0.06, 0.2]), f"median RMS {median}"


def test_product_weighting_also_identifies_268():
    """(2.66) needs a small learning rate (a step scales with prod e_j^2).

    With eta = 0.001, 300 sequential epochs (measured over seeds 0-3): one-to-
    one match, purity >= 0.64, RMS 0.25-0.69 / 0.06-0.42 / 0.07-0.21, slower
    than (2.67) as the thesis says; unspecialised networks give 0.8-1.7 on
    subsystem 1 and 0.85-2.6 on subsystem 3.
    """
    model = MultipleMLP(
        weighting="product", mode="sequential", epochs=300, learning_rate=0.001,
        random_state=0,
    )
    match, purity, rms = specialisation(model, 0)
    assert sorted(match) == [0, 1, 2]
    assert np.all(purity > 0.6)
    assert np.all(rms < [0.8, 0.3, 0.3]), rms


def test_batch_mode_learns_and_decreases_loss():
    rng = np.random.default_rng(0)
    X, y, _ = switched_data(1000, rng)
    model = MultipleMLP(mode="batch", epochs=1500, learning_rate=1.0, random_state=0).fit(X, y)
    assert model.n_iter_ == 1500 and model.loss_curve_.shape == (1500,)
    assert model.loss_curve_[-1] < 0.2 * model.loss_curve_[0]
    single = MultipleMLP(n_networks=1, mode="batch", epochs=1500, learning_rate=1.0,
                         random_state=0).fit(X, y)
    # three networks, each sample explained by its best one, fit far better than one
    rms3 = np.sqrt(np.mean(np.min(np.abs(y[:, None] - model.predict(X)), axis=1) ** 2))
    rms1 = np.sqrt(np.mean((y - single.predict(X)[:, 0]) ** 2))
    assert rms3 < 0.3 * rms1, (rms3, rms1)


# ------------------------------------------------------------ API behaviour

_IGNORE_UNUSED_NETWORKS = pytest.mark.filterwarnings(
    "ignore:network.*match no training sample:pwaopt.exceptions.ConvergenceWarning"
)


@pytest.fixture(scope="module")
def small_data():
    rng = np.random.default_rng(5)
    X, y, _ = switched_data(200, rng)
    return X, y


@pytest.mark.parametrize("mode", ["batch", "sequential"])
def test_same_seed_same_result(small_data, mode):
    X, y = small_data
    a = MultipleMLP(mode=mode, epochs=30, random_state=7).fit(X, y)
    b = MultipleMLP(mode=mode, epochs=30, random_state=7).fit(X, y)
    c = MultipleMLP(mode=mode, epochs=30, random_state=8).fit(X, y)
    np.testing.assert_array_equal(a.predict(X), b.predict(X))
    np.testing.assert_array_equal(a.loss_curve_, b.loss_curve_)
    assert not np.allclose(a.predict(X), c.predict(X))


def test_fit_returns_self_and_learned_attributes(small_data):
    X, y = small_data
    model = MultipleMLP(n_networks=2, hidden=(4, 3), epochs=20, random_state=0)
    assert model.fit(X, y) is model
    assert [W.shape for W in model.weights_] == [(2, 2, 4), (2, 4, 3), (2, 3, 1)]
    assert [b.shape for b in model.biases_] == [(2, 4), (2, 3), (2, 1)]
    assert model.n_iter_ == 20 and model.n_features_in_ == 2
    assert model.predict(X).shape == (200, 2)
    assert model.assign(X, y).shape == (200,)
    assert set(np.unique(model.labels_)) <= {0, 1}
    np.testing.assert_array_equal(model.predict_network(X, 1), model.predict(X)[:, 1])
    assert clone(model).get_params() == model.get_params()
    assert not hasattr(clone(model), "weights_")


def test_init_only_stores_parameters():
    model = MultipleMLP(n_networks=0, hidden="bad", weighting="nope")
    assert model.n_networks == 0 and model.hidden == "bad"


def test_assign_picks_smallest_absolute_error(small_data):
    X, y = small_data
    model = MultipleMLP(epochs=20, random_state=0).fit(X, y)
    errors = np.abs(y[:, None] - model.predict(X))
    np.testing.assert_array_equal(model.assign(X, y), errors.argmin(axis=1))


@_IGNORE_UNUSED_NETWORKS
def test_cost_is_geometric_mean_cost_and_safe(small_data):
    X, y = small_data
    model = MultipleMLP(epochs=20, random_state=0).fit(X, y)
    E = y[:, None] - model.predict(X)
    direct = np.sum(0.5 * np.prod(E**2, axis=1))
    assert model.cost(X, y) == pytest.approx(direct, rel=1e-10)
    assert model.cost(X, y, log=True) == pytest.approx(np.log(direct), rel=1e-10)
    # 40 networks and errors of 1e10: the product would overflow, the log does not
    many = MultipleMLP(n_networks=40, hidden=(2,), epochs=2, random_state=0).fit(X, y)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        log_cost = many.cost(X, y + 1e10, log=True)
        assert np.isfinite(log_cost) and log_cost > 700
        assert many.cost(X, y + 1e10) == np.inf


def test_to_casadi_matches_predict_and_is_differentiable(small_data):
    X, y = small_data
    model = MultipleMLP(hidden=(5, 3), epochs=20, random_state=0).fit(X, y)
    f = model.to_casadi()
    assert isinstance(f, ca.Function)
    assert f.size_in(0) == (2, 1) and f.size_out(0) == (3, 1)
    out = np.asarray(f(X.T)).T  # casadi maps over columns
    np.testing.assert_allclose(out, model.predict(X), rtol=1e-12, atol=1e-12)
    x = ca.MX.sym("x", 2)
    jac = ca.Function("J", [x], [ca.jacobian(f(x), x)])
    x0 = X[3]
    J = np.asarray(jac(x0))
    h = 1e-6
    fd = np.column_stack(
        [(model.predict((x0 + h * e)[None]) - model.predict((x0 - h * e)[None]))[0] / (2 * h)
         for e in np.eye(2)]
    )
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-8)


def test_standardize_false_and_inverse_schedule(small_data):
    X, y = small_data
    model = MultipleMLP(epochs=50, standardize=False, learning_rate_schedule="inverse",
                        decay=0.1, random_state=0).fit(X, y)
    np.testing.assert_array_equal(model.x_mean_, 0.0)
    assert model.y_scale_ == 1.0
    assert np.all(np.isfinite(model.predict(X)))


@_IGNORE_UNUSED_NETWORKS
def test_divergence_warns_and_keeps_finite_weights(small_data):
    X, y = small_data
    with pytest.warns(ConvergenceWarning, match="learning_rate"):
        model = MultipleMLP(weighting="product", mode="batch", epochs=200,
                            learning_rate=50.0, random_state=0).fit(X, y * 100)
    assert model.n_iter_ < 200
    assert all(np.all(np.isfinite(W)) for W in model.weights_)


def test_single_network_is_plain_backprop(small_data):
    X, y = small_data
    model = MultipleMLP(n_networks=1, epochs=5, random_state=0).fit(X, y)
    assert model.predict(X).shape == (200, 1)


@pytest.mark.parametrize(
    "X, y, match",
    [
        (np.full((10, 2), np.nan), np.zeros(10), "NaN"),
        (np.zeros((10, 2)), np.r_[np.zeros(9), np.inf], "NaN or infinite"),
        (np.zeros(10), np.zeros(10), "2-D"),
        (np.zeros((10, 2)), np.zeros(9), r"shape \(10,\)"),
        (np.zeros((10, 2)), np.zeros((10, 2)), r"shape \(10,\)"),
        (np.zeros((2, 2)), np.zeros(2), "at least 3 samples"),
        ("abc", np.zeros(3), "numeric"),
    ],
)
def test_bad_data_raise_data_error(X, y, match):
    with pytest.raises(DataError, match=match):
        MultipleMLP(n_networks=3, epochs=1).fit(X, y)


@pytest.mark.parametrize(
    "params, exc, match",
    [
        ({"n_networks": 0}, DataError, "n_networks must be >= 1"),
        ({"n_networks": 2.5}, TypeError, "n_networks"),
        ({"hidden": (9, 9, 9)}, ValueError, "1 or 2"),
        ({"hidden": ()}, ValueError, "1 or 2"),
        ({"hidden": (0,)}, ValueError, "hidden layer size"),
        ({"hidden": 9}, TypeError, "hidden"),
        ({"weighting": "sum"}, ValueError, "weighting"),
        ({"mode": "online"}, ValueError, "mode"),
        ({"epochs": 0}, ValueError, "epochs"),
        ({"learning_rate": 0.0}, ValueError, "learning_rate"),
        ({"learning_rate_schedule": "cosine"}, ValueError, "learning_rate_schedule"),
    ],
)
def test_bad_parameters_raise_at_fit(small_data, params, exc, match):
    X, y = small_data
    with pytest.raises(exc, match=match):
        MultipleMLP(**{"epochs": 1, **params}).fit(X, y)


def test_bad_inputs_after_fit(small_data):
    X, y = small_data
    model = MultipleMLP(epochs=2, random_state=0).fit(X, y)
    with pytest.raises(DataError, match="2 columns"):
        model.predict(np.zeros((4, 3)))
    with pytest.raises(DataError, match="NaN"):
        model.predict(np.full((4, 2), np.nan))
    with pytest.raises(DataError, match="shape"):
        model.assign(X, y[:-1])
    with pytest.raises(ValueError, match="m must be < n_networks"):
        model.predict_network(X, 3)
    with pytest.raises(ValueError, match="m must be >= 0"):
        model.predict_network(X, -1)


@pytest.mark.parametrize(
    "call",
    [
        lambda m, X, y: m.predict(X),
        lambda m, X, y: m.predict_network(X, 0),
        lambda m, X, y: m.assign(X, y),
        lambda m, X, y: m.cost(X, y),
        lambda m, X, y: m.to_casadi(),
    ],
)
def test_not_fitted_error(small_data, call):
    X, y = small_data
    with pytest.raises(NotFittedError, match="fit"):
        call(MultipleMLP(), X, y)


# ------------------------------------------------- early stopping and restarts


def test_early_stopping_keeps_best_held_out_epoch(small_data):
    X, y = small_data
    model = MultipleMLP(
        epochs=400, learning_rate_schedule="inverse", decay=0.01, early_stopping=True,
        validation_fraction=0.2, n_iter_no_change=20, tol=1e-3, random_state=0,
    ).fit(X, y)
    assert model.n_iter_ < 400  # stopped before the cap
    assert model.validation_curve_.shape == (model.n_iter_,)
    assert model.best_epoch_ == int(np.argmin(model.validation_curve_)) + 1
    # stopped only after the patience ran out since the best epoch
    assert model.n_iter_ - model.best_epoch_ >= 20 - 1


def test_n_init_keeps_start_of_least_score(small_data):
    X, y = small_data
    model = MultipleMLP(epochs=40, n_init=3, random_state=1).fit(X, y)
    assert model.init_scores_.shape == (3,)
    assert model.loss_curve_[-1] == pytest.approx(model.init_scores_.min())
    assert clone(model).fit(X, y).init_scores_.tolist() == model.init_scores_.tolist()


@pytest.mark.parametrize(
    "params, exc",
    [({"validation_fraction": 1.0}, ValueError), ({"n_init": 0}, ValueError),
     ({"early_stopping": 1}, TypeError), ({"n_iter_no_change": 0}, ValueError)],
)
def test_bad_early_stopping_parameters(small_data, params, exc):
    X, y = small_data
    with pytest.raises(exc):
        MultipleMLP(epochs=2, early_stopping=True, **params).fit(X, y)


def test_jit_leaves_no_temporary_files_and_matches_the_virtual_machine(tmp_path, monkeypatch):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (100, 2))
    y = np.where(X[:, 0] > 0, X[:, 1], -X[:, 1])
    jit = MultipleMLP(n_networks=2, epochs=3, jit=True, random_state=0).fit(X, y)
    vm = MultipleMLP(n_networks=2, epochs=3, jit=False, random_state=0).fit(X, y)
    np.testing.assert_allclose(jit.predict(X), vm.predict(X), rtol=1e-10, atol=1e-12)
    assert list(tmp_path.iterdir()) == []


def test_magnitudes_beyond_the_limit_and_a_bad_random_state_are_named(small_data):
    X, y = small_data
    with pytest.raises(DataError, match="X holds values beyond 1e\\+100"):  # every input standardised to 0 before
        MultipleMLP(epochs=2).fit(X * 1e200, y)
    with pytest.raises(DataError, match="y holds values beyond 1e\\+100"):  # inf predictions before
        MultipleMLP(epochs=2).fit(X, y * 1e200)
    with pytest.raises(TypeError, match="random_state must be None, an int or a numpy Generator, got str"):
        MultipleMLP(epochs=2, random_state="a").fit(X, y)
