"""Joint refinement of partition and submodels (pwaopt.pwarx.joint) and the defaults that use it."""

from __future__ import annotations

import json
import warnings

import casadi as ca
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pwaopt as po
from pwaopt import classifiers
from pwaopt.exceptions import ConvergenceWarning, DataError
from pwaopt.models._arx import ArxPlant, linear_rhs
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.joint import (
    cluster_start,
    huber_threshold,
    joint_fit,
    joint_identify,
    loss_values,
    partition_weights,
)
from pwaopt.pwarx.model_file import checksum
from pwaopt.regressors import add_constant, arx_regressors


def _pwa_record(theta: np.ndarray, w: np.ndarray, n: int, noise: float, seed: int):
    """Regressors x = [y(t), u(t)] of a 2-mode PWARX system switched by the sign of w^T x."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1.0, 1.0, n)
    y = np.zeros(n)
    for t in range(n - 1):
        x = np.array([y[t], u[t], 1.0])
        m = int(w @ x[:2] >= 0)
        y[t + 1] = theta[m] @ x
    y = y + noise * rng.standard_normal(n)
    reg = arx_regressors(u, y, 1, 1)
    return u, y, reg.X, add_constant(reg.X), reg.Y


THETA = np.array([[0.5, 1.0, 0.3], [-0.4, 0.6, -0.2]])
W = np.array([1.0, -0.5])


def _logistic():
    return classifiers.get("logistic", C=1e3, random_state=0)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), noise=st.sampled_from([0.0, 0.01, 0.1]),
       loss=st.sampled_from(["huber", "squared"]), n_models=st.integers(2, 3),
       moves=st.sampled_from(["local", "global", "local-global"]), escapes=st.sampled_from([0, 1, 3]))
def test_the_kept_cost_never_increases(seed, noise, loss, n_models, moves, escapes):
    _, _, X, Phi, Y = _pwa_record(THETA, W, 200, noise, seed)
    rng = np.random.default_rng(seed)
    theta0 = rng.normal(size=(n_models, 3))  # a poor start, so that the iteration has work to do
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        res = joint_fit(Phi, Y, X, theta0, None, _logistic, loss=loss, max_iter=8, moves=moves, escapes=escapes)
    assert res.best_history.shape == res.cost_history.shape and res.escapes <= escapes
    best = res.best_history
    assert best[0] == pytest.approx(res.initial_cost) and res.cost_history[0] == res.initial_cost
    assert np.all(np.diff(best) <= 1e-12 * max(best[0], 1.0))
    assert res.cost == best[-1] <= res.initial_cost
    # the returned model has the cost it reports
    modes = res.classifier.predict(X)
    e = Y - np.einsum("ij,ij->i", Phi, res.theta[modes])
    assert np.mean(loss_values(e, res.threshold)) == pytest.approx(res.cost, rel=1e-9, abs=1e-15)
    np.testing.assert_array_equal(res.labels, modes)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), noise=st.sampled_from([0.0, 0.01, 0.1]), escapes=st.sampled_from([0, 1]))
def test_the_global_polish_never_raises_the_local_cost(seed, noise, escapes):
    """"local-global" is "local" followed by a descent kept only if it lowers J: its cost is at most
    the local one, and its record starts with the local run's."""
    _, _, X, Phi, Y = _pwa_record(THETA, W, 200, noise, seed)
    theta0 = np.random.default_rng(seed).normal(size=(3, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        local, both = (joint_fit(Phi, Y, X, theta0, None, _logistic, max_iter=8, moves=m, escapes=escapes)
                       for m in ("local", "local-global"))
    assert both.cost <= local.cost
    n = local.cost_history.size
    np.testing.assert_array_equal(both.cost_history[:n], local.cost_history)
    assert both.n_iter >= local.n_iter


def _lost_mode_record():
    """A discontinuous 4-region system of x = [y(t), u(t)] (the 2026-12-22 development set's draw 10 of the
    u-dependent shape, docs/investigations.md; mode shares 0.29, 0.10, 0.25, 0.36), 2000 samples with
    measurement noise std 0.01; its true submodels."""
    H = np.array([[0.0, 1.0], [-0.915561, 0.40218], [-0.608649, 0.793439]])
    c = np.array([-0.234724, 0.00893, 0.257245])
    theta = np.array([[0.206239, -0.305873, -0.001962], [-0.040611, -0.639396, -0.260835],
                      [-0.744625, 0.417357, -0.233348], [-0.206931, -0.640466, 0.132482]])

    def region(x):
        v = [H[k, 0] * x[0] + H[k, 1] * x[1] - c[k] for k in range(3)]
        return ca.if_else(v[0] < 0, ca.if_else(v[1] < 0, 0, 1), ca.if_else(v[2] < 0, 2, 3))

    plant = ArxPlant(na=1, nb=1, rhs=linear_rhs(theta, affine=True), switching="state", n_modes=4, region=region)
    u = po.signals.uniform(2000, -1.0, 1.0, random_state=0)
    return u, plant.simulate(u, noise=0.01, random_state=1000), theta


@pytest.mark.slow
def test_the_global_polish_recovers_a_mode_that_local_moves_lose():
    """With local moves alone two submodels end on one mode and mode 1 is lost; the default moves
    (local, then the global polish) recover every submodel to within 0.02."""
    u, y, theta = _lost_mode_record()

    def errors(moves):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            m = PWARX(n_models=4, na=1, nb=1, random_state=0, refinement_options={"moves": moves}).fit(u, y)
        return np.linalg.norm(m.theta_[None, :, :] - theta[:, None, :], axis=2).min(axis=1)  # per true mode

    assert errors("local").max() > 0.1
    assert errors("local-global").max() < 0.02


def test_recovers_a_separable_system_exactly():
    _, _, X, Phi, Y = _pwa_record(THETA, W, 600, 0.0, 1)
    start = THETA + 0.05 * np.random.default_rng(0).standard_normal(THETA.shape)
    res = joint_fit(Phi, Y, X, start, None, _logistic)
    assert po.max_parameter_error(res.theta, THETA) < 1e-9
    truth = (X @ W >= 0).astype(int)
    agree = max(np.mean(res.labels == truth), np.mean(res.labels == 1 - truth))
    assert agree == 1.0 and res.converged


def test_joint_identify_descends_the_start_of_least_first_cost():
    _, _, X, Phi, Y = _pwa_record(THETA, W, 400, 0.01, 2)
    fit = po.lhm(Phi, Y, 2, n_init=3, random_state=0)
    best, runs = joint_identify(Phi, Y, X, fit.theta, _logistic, random_state=0)
    assert [r.start for r in runs] == ["first step", "clusters, gamma=1"]
    assert best.cost == min(r.cost for r in runs)
    assert best.initial_cost == min(r.initial_cost for r in runs)
    others = [r for r in runs if r is not best]
    assert all(r.n_iter == 0 and r.cost == r.initial_cost for r in others)  # returned as they started
    assert len({r.threshold for r in runs}) == 1  # one cost function for every start
    only, runs1 = joint_identify(Phi, Y, X, fit.theta, _logistic, cluster_gammas=())
    assert len(runs1) == 1 and only.start == "first step"


def test_huber_threshold_and_weights():
    E = np.array([[0.0, 1.0], [0.1, 0.3], [2.0, 0.0]])
    Y = np.array([1.0, 2.0, 3.0])
    # best errors 0, 0.1, 0: median 0, so the floor 1e-6 std(y) applies (noiseless data)
    assert huber_threshold(E, Y) == pytest.approx(1e-6 * np.std(Y))
    assert huber_threshold(E + 0.2, Y) == pytest.approx(3 * 1.4826 * 0.2)  # best |e|: 0.2, 0.3, 0.2
    R = loss_values(E, 0.5)
    np.testing.assert_allclose(R[1], [0.005, 0.045])
    np.testing.assert_allclose(R[2, 0], 0.5 * 2.0 - 0.125)
    np.testing.assert_allclose(loss_values(E, np.inf), 0.5 * E**2)
    w = partition_weights(R, cap=0.1)
    assert w.shape == (3,) and np.all((w >= 0) & (w <= 1)) and w[0] == 1.0
    assert partition_weights(R[:, :1], cap=0.1) is None
    assert partition_weights(np.zeros((3, 2)), cap=0.1) is None


def test_cluster_start_shapes_and_range():
    _, _, X, Phi, Y = _pwa_record(THETA, W, 300, 0.01, 3)
    theta, labels = cluster_start(Phi, Y, X, 3, gamma=1.0, random_state=0)
    assert theta.shape == (3, 3) and labels.shape == (Phi.shape[0],)
    assert labels.dtype == np.int64 and set(np.unique(labels)) <= {0, 1, 2}
    again = cluster_start(Phi, Y, X, 3, gamma=1.0, random_state=0)
    np.testing.assert_array_equal(labels, again[1])


def test_bad_input_rejected():
    _, _, X, Phi, Y = _pwa_record(THETA, W, 100, 0.0, 4)
    with pytest.raises(DataError, match="same rows"):
        joint_fit(Phi[:-1], Y, X, THETA, None, _logistic)
    with pytest.raises(DataError, match="theta"):
        joint_fit(Phi, Y, X, THETA[:, :2], None, _logistic)
    with pytest.raises(ValueError, match="loss"):
        joint_fit(Phi, Y, X, THETA, None, _logistic, loss="l1")
    with pytest.raises(ValueError, match="patience"):
        joint_fit(Phi, Y, X, THETA, None, _logistic, patience=0)
    with pytest.raises(ValueError, match="moves"):
        joint_fit(Phi, Y, X, THETA, None, _logistic, moves="nearest")
    with pytest.raises(ValueError, match="escapes"):
        joint_identify(Phi, Y, X, THETA, _logistic, escapes=-1)
    with pytest.raises(TypeError, match="escapes"):
        joint_fit(Phi, Y, X, THETA, None, _logistic, escapes=1.5)
    with pytest.raises(ValueError, match="moves"):  # PWARX checks its refinement_options by the same table
        PWARX(n_models=2, na=1, nb=1, refinement_options={"moves": "nearest"}).fit(*_pwa_record(THETA, W, 100, 0, 4)[:2])
    with pytest.raises(ValueError, match="stable_margin"):
        joint_fit(Phi, Y, X, THETA, None, _logistic, stable_margin=1.5)


# ------------------------------------------------------------------ the defaults
def test_defaults_are_classifier_one_pairwise_select_and_joint():
    u, y, *_ = _pwa_record(THETA, W, 600, 0.01, 5)
    m = PWARX(n_models=2, na=1, nb=1, random_state=0).fit(u, y)
    assert m.regressor == "standard" and m.classifier_.kind == "pairwise-select" and m.refinement == "joint"
    assert m.joint_ is not None and m.joint_.cost <= m.joint_.initial_cost
    np.testing.assert_array_equal(m.labels_, m.joint_.labels)
    assert po.max_parameter_error(m.theta_, THETA) < 0.05
    regions = m.classifier_.regions()  # the partition is polyhedral: exportable for QP/MILP control
    assert len(regions) == 2 and all(len(pieces) >= 1 for pieces in regions)


def test_same_seed_same_default_model():
    u, y, *_ = _pwa_record(THETA, W, 400, 0.05, 6)
    a = PWARX(n_models=2, na=1, nb=1, random_state=3).fit(u, y)
    b = PWARX(n_models=2, na=1, nb=1, random_state=3).fit(u, y)
    np.testing.assert_array_equal(a.theta_, b.theta_)
    np.testing.assert_array_equal(a.labels_, b.labels_)


def test_model_files_keep_the_refinement_and_old_files_read_as_two_step(tmp_path):
    u, y, *_ = _pwa_record(THETA, W, 400, 0.01, 7)
    m = PWARX(n_models=2, na=1, nb=1, random_state=0, refinement_options={"loss": "squared"},
              stable_margin=0.05).fit(u, y)
    path = tmp_path / "m.json"
    m.save(path)
    doc = json.loads(path.read_text())
    assert doc["params"]["refinement"] == "joint" and doc["params"]["stable_margin"] == 0.05
    back = PWARX.load(path)
    assert back.refinement == "joint" and back.refinement_options == {"loss": "squared"}
    assert back.divergence_bound_ == m.divergence_bound_ and back.joint_ is None
    np.testing.assert_array_equal(back.simulate(u, y[:1]), m.simulate(u, y[:1]))
    # a file of pwaopt 0.1 (no refinement, stable_margin, divergence_bound entries) is a two-step model
    for key in ("refinement", "refinement_options", "stable_margin"):
        doc["params"].pop(key)
    doc.pop("divergence_bound")
    doc.pop("sha256")
    doc["sha256"] = checksum(doc)
    old = tmp_path / "old.json"
    old.write_text(json.dumps(doc))
    legacy = PWARX.load(old)
    assert legacy.refinement == "none" and legacy.divergence_bound_ is None


def test_stable_margin_bounds_every_submodel():
    from pwaopt.pwarx.stability import spectral_radius

    # mode 1 is unstable (pole 1.05); with stable_margin its estimate is held within radius 0.9
    theta = np.array([[0.5, 1.0, 0.3], [1.05, 0.2, -0.5]])
    u, y, *_ = _pwa_record(theta, W, 600, 0.01, 8)
    m = PWARX(n_models=2, na=1, nb=1, random_state=0, stable_margin=0.1).fit(u, y)
    assert max(spectral_radius(th[:1]) for th in m.theta_) <= 0.9 + 1e-9
    free = PWARX(n_models=2, na=1, nb=1, random_state=0).fit(u, y)
    assert max(spectral_radius(th[:1]) for th in free.theta_) > 1.0


def test_a_partition_the_classifier_cannot_fit_is_skipped():
    from pwaopt.exceptions import SolverError

    _, _, X, Phi, Y = _pwa_record(THETA, W, 300, 0.01, 9)
    calls = {"n": 0}

    class Flaky:
        """Every second fit fails as an LP solver can."""

        def __call__(self):
            calls["n"] += 1
            if calls["n"] % 2 == 0:
                class Broken:
                    def fit(self, *args, **kwargs):
                        raise SolverError("HiGHS failed")
                return Broken()
            return _logistic()

    best, runs = joint_identify(Phi, Y, X, THETA + 0.05, Flaky(), random_state=0)
    assert runs and best.cost <= min(r.initial_cost for r in runs)

    def always_broken():
        class Broken:
            def fit(self, *args, **kwargs):
                raise SolverError("HiGHS failed")
        return Broken()

    with pytest.raises(SolverError, match="every start"):
        joint_identify(Phi, Y, X, THETA, always_broken, random_state=0)


def test_a_sweep_that_lowers_j_by_its_submodel_step_is_no_stall():
    # seed 27 of the audit: the first sweep's submodel refit cut J by 90 %, counted as a stall before
    rng = np.random.default_rng(27)
    _, _, X, Phi, Y = _pwa_record(THETA, W, 300, 0.05, 27)
    theta0 = rng.normal(size=(3, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        res = joint_fit(Phi, Y, X, theta0, None, _logistic, moves="global", escapes=0)
    best = res.best_history
    # every sweep but the last lowered the best J by more than tol (1e-2) of it: patience 1 stops after one
    # that did not
    drops = best[:-1] - best[1:]
    assert np.all(drops[:-1] > 1e-2 * best[:-2]) and res.n_iter >= 2


def test_split_merge_labels_do_not_depend_on_the_sample_order():
    from pwaopt.pwarx.joint_moves import split_merge_labels

    rng = np.random.default_rng(0)
    Z = rng.normal(size=(200, 2))
    R = rng.random((200, 3))
    modes = np.argmin(R, axis=1)
    base = split_merge_labels(R, modes, Z, 0, 1)
    for k in range(5):
        p = np.random.default_rng(k).permutation(200)
        np.testing.assert_array_equal(split_merge_labels(R[p], modes[p], Z[p], 0, 1)[np.argsort(p)], base)


def test_joint_fit_and_identify_check_their_arrays():
    _, _, X, Phi, Y = _pwa_record(THETA, W, 120, 0.01, 0)
    with pytest.raises(TypeError, match="na"):
        joint_fit(Phi, Y, X, THETA, None, _logistic, na=1.5)
    with pytest.raises(ValueError, match="na"):
        joint_fit(Phi, Y, X, THETA, None, _logistic, na=-1, stable_margin=0.1)
    with pytest.raises(DataError, match="na = 5 autoregressive parameters"):
        joint_fit(Phi, Y, X, THETA, None, _logistic, na=5, stable_margin=0.1)
    three = classifiers.get("logistic").fit(X, np.arange(X.shape[0]) % 3, 3)
    with pytest.raises(DataError, match="the classifier has 3 modes but theta has 2"):
        joint_fit(Phi, Y, X, THETA, three, _logistic)
    for args, message in (((Phi, Y, X, np.zeros((2, 4))), "theta must have shape"),
                          ((Phi, Y[:-1], X, THETA), "same rows"),
                          ((np.where(np.arange(Phi.size).reshape(Phi.shape) == 7, np.nan, Phi), Y, X, THETA),
                           "Phi holds NaN")):
        with pytest.raises(DataError, match=message):
            joint_identify(*args, _logistic)
