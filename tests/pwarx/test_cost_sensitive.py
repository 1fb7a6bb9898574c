"""The two steps with the cost-sensitive region fit (refinement="cost-sensitive", issue 12 item 2)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sklearn.base import clone

from pwaopt import classifiers
from pwaopt.classifiers import cost_sensitive_labels
from pwaopt.pwarx import PWARX
from pwaopt.regressors import add_constant, arx_regressors


def _record(n: int = 600, noise: float = 0.05, seed: int = 0):
    """A 2-mode PWARX system on x = [y(t), u(t)], continuous across its boundary u(t) = 0.2."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1.0, 1.0, n)
    y = np.zeros(n)
    th = np.array([[0.5, 1.0, 0.0], [0.5, -0.5, 0.3]])  # equal where 1.5 u = 0.3
    for t in range(n - 1):
        x = np.array([y[t], u[t], 1.0])
        y[t + 1] = th[int(u[t] > 0.2)] @ x
    return u, y + noise * rng.standard_normal(n)


@pytest.mark.parametrize("kind", ["pairwise", "logistic"])
def test_the_classifier_is_fitted_to_the_cleaned_labels_with_the_cost_weights(kind):
    u, y = _record()
    two = PWARX(n_models=2, na=1, nb=1, classifier=kind, refinement="none", random_state=0).fit(u, y)
    cs = PWARX(n_models=2, na=1, nb=1, classifier=kind, refinement="cost-sensitive", random_state=0).fit(u, y)
    np.testing.assert_array_equal(cs.theta_, two.theta_)  # the first step is the same
    reg = arx_regressors(u, y, 1, 1)
    Phi = add_constant(reg.X)
    E = reg.Y[:, None] - Phi @ cs.theta_.T
    expected = classifiers.clean_labels(reg.X, classifiers.misclassification_costs(E, per_mode=True))
    np.testing.assert_array_equal(cs.labels_, expected)
    weight = classifiers.misclassification_weights(E)
    # the classifier of the fit is its own hyperparameters (seed included) fitted to these labels and weights
    ref = clone(cs.classifier_).fit(reg.X, expected, 2, sample_weight=weight)
    probe = np.random.default_rng(1).uniform(-1.0, 1.0, size=(500, 2))
    np.testing.assert_array_equal(cs.classifier_.predict(probe), ref.predict(probe))


def test_one_submodel_and_identical_submodels_fall_back_to_the_best_labels_unweighted():
    Phi = np.column_stack([np.ones(50), np.linspace(-1.0, 1.0, 50)])
    Y = Phi @ np.array([0.2, 1.0]) + 0.01 * np.random.default_rng(0).standard_normal(50)
    labels, weight = cost_sensitive_labels(Phi[:, 1:], (Y - Phi @ np.array([0.2, 1.0]))[:, None])  # N = 1
    assert weight is None and np.array_equal(labels, np.zeros(50, dtype=int))
    theta = np.array([[0.2, 1.0], [0.2, 1.0]])  # every cost is zero
    labels, weight = cost_sensitive_labels(Phi[:, 1:], Y[:, None] - Phi @ theta.T)
    assert weight is None and np.array_equal(labels, np.zeros(50, dtype=int))
    u, y = _record(200)  # and a fit with N = 1 runs through the same path
    one = PWARX(n_models=1, na=1, nb=1, refinement="cost-sensitive", classifier="logistic").fit(u, y)
    assert one.score(u, y) > 0.0


def test_joint_only_options_are_refused_and_the_file_keeps_the_setting(tmp_path):
    u, y = _record(300)
    with pytest.raises(ValueError, match="refinement='joint'"):
        PWARX(n_models=2, na=1, nb=1, refinement="cost-sensitive", stable_margin=0.1).fit(u, y)
    with pytest.raises(ValueError, match="refinement='joint'"):
        PWARX(n_models=2, na=1, nb=1, refinement="cost-sensitive", refinement_options={"escapes": 0}).fit(u, y)
    m = PWARX(n_models=2, na=1, nb=1, refinement="cost-sensitive", classifier="logistic", random_state=0).fit(u, y)
    path = tmp_path / "m.json"
    m.save(path)
    assert json.loads(path.read_text())["params"]["refinement"] == "cost-sensitive"
    back = PWARX.load(path)
    assert back.refinement == "cost-sensitive"
    np.testing.assert_array_equal(back.simulate(u, y[:1]), m.simulate(u, y[:1]))


def test_cleaning_moves_only_ambiguous_samples():
    """A sample keeps its best submodel unless another explains it almost as well (clean_labels' threshold)."""
    u, y = _record(800, noise=0.05, seed=3)
    m = PWARX(n_models=2, na=1, nb=1, refinement="cost-sensitive", classifier="pairwise", random_state=0).fit(u, y)
    reg = arx_regressors(u, y, 1, 1)
    E2 = (reg.Y[:, None] - add_constant(reg.X) @ m.theta_.T) ** 2
    best = np.argmin(E2, axis=1)
    moved = m.labels_ != best
    cost = np.abs(E2[:, 0] - E2[:, 1])
    assert np.any(moved)  # the noisy samples near the continuous boundary are ambiguous
    assert np.all(cost[moved] <= 0.05 * np.median(cost) + 1e-12)
