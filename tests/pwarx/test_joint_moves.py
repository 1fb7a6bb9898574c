"""The partition moves of the joint refinement (pwaopt.pwarx.joint_moves) and the split-merge escapes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pwaopt as po
from pwaopt import classifiers
from pwaopt.pwarx.joint import joint_fit, loss_values
from pwaopt.pwarx.joint_moves import (
    escape_pairs,
    local_best,
    neighbour_index,
    split_merge_labels,
    standardised,
)
from pwaopt.regressors import add_constant, arx_regressors


def test_neighbour_index_starts_with_the_sample_itself():
    Z = np.arange(10.0)[:, None]
    nb = neighbour_index(Z, k=2)
    assert nb.shape == (10, 3) and np.array_equal(nb[:, 0], np.arange(10))
    assert set(nb[5, 1:]) == {4, 6}
    assert neighbour_index(Z[:2], k=10).shape == (2, 2)  # at most n - 1 neighbours


def test_local_best_only_reaches_the_regions_of_the_neighbours():
    # three regions along a line; submodel 2 fits everything best, but only samples next to region 2 may move
    Z = np.arange(9.0)[:, None]
    modes = np.repeat([0, 1, 2], 3)
    R = np.tile([1.0, 0.5, 0.0], (9, 1))
    nb = neighbour_index(Z, k=2)
    best = local_best(R, modes, nb)
    np.testing.assert_array_equal(best, [0, 0, 1, 1, 1, 2, 2, 2, 2])  # one region further at most
    np.testing.assert_array_equal(local_best(R, modes, None), np.full(9, 2))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 1000), n_models=st.integers(2, 4))
def test_local_best_never_worse_than_staying(seed, n_models):
    rng = np.random.default_rng(seed)
    Z = rng.normal(size=(60, 2))
    R = rng.random((60, n_models))
    modes = rng.integers(0, n_models, 60)
    best = local_best(R, modes, neighbour_index(Z, k=5))
    idx = np.arange(60)
    assert np.all(R[idx, best] <= R[idx, modes])
    assert np.all(R[idx, best] >= R.min(axis=1))


def test_split_merge_labels_frees_a_label_and_splits_the_costliest_region():
    Z = np.column_stack([np.linspace(0.0, 1.0, 12), np.zeros(12)])
    modes = np.repeat([0, 1, 2], 4)
    R = np.ones((12, 3))
    R[:4, 0] = R[:4, 1] = 0.0  # region 0 is as well fitted by submodel 1: merging it costs nothing
    R[4:8, 1] = 0.0
    R[8:, 2] = 0.5  # region 2 carries all the loss
    pairs = escape_pairs(R, modes)
    assert pairs[0] == (0, 2)
    labels = split_merge_labels(R, modes, Z, *pairs[0])
    np.testing.assert_array_equal(labels[:8], [1] * 8)  # region 0 merged into 1
    assert sorted(labels[8:].tolist()) == [0, 0, 2, 2]  # region 2 halved along its principal direction
    assert labels[8] != labels[11]


def test_split_merge_labels_refuses_a_region_too_small_to_split():
    R = np.ones((3, 2))
    assert split_merge_labels(R, np.array([0, 0, 1]), np.zeros((3, 1)), 0, 0) is None  # nothing left of 0 to split


def test_escape_pairs_merge_an_empty_region_first():
    R = np.random.default_rng(0).random((20, 3))
    modes = np.where(np.arange(20) < 10, 0, 2)  # region 1 holds no sample
    R[np.arange(20), modes] = 0.0  # every sample is in the region of its best submodel
    assert escape_pairs(R, modes)[0][0] == 1
    assert escape_pairs(R[:, :1], np.zeros(20, dtype=int)) == []


def test_standardised_keeps_constant_columns_finite():
    Z = standardised(np.column_stack([np.arange(4.0), np.ones(4)]))
    assert np.all(np.isfinite(Z)) and np.allclose(Z.mean(axis=0), 0.0) and np.allclose(Z[:, 1], 0.0)


@pytest.mark.slow
def test_escapes_lower_the_cost_on_a_smooth_system():
    """Nonlinear system 1 with 4 modes: a split-merge trial is kept and J falls below the descent's."""
    plant = po.models.get("nl1")
    u = po.signals.uniform(800, -2.0, 2.0, random_state=0)
    y = plant.simulate(u)
    reg = arx_regressors(u, y, 1, 1)
    Phi = add_constant(reg.X)
    fit = po.lhm(Phi, reg.Y, 4, random_state=0)

    def make():
        return classifiers.get("pairwise", random_state=0)

    # local moves alone, so that the escaped run's record starts with the plain one (no polish after it)
    plain = joint_fit(Phi, reg.Y, reg.X, fit.theta, None, make, escapes=0, moves="local")
    escaped = joint_fit(Phi, reg.Y, reg.X, fit.theta, None, make, escapes=3, moves="local")
    assert escaped.cost <= plain.cost
    np.testing.assert_allclose(escaped.best_history[: plain.best_history.size], plain.best_history)
    assert np.all(np.diff(escaped.best_history) <= 0) and escaped.best_history[-1] == escaped.cost
    modes = escaped.classifier.predict(reg.X)
    e = reg.Y - np.einsum("ij,ij->i", Phi, escaped.theta[modes])
    assert np.mean(loss_values(e, escaped.threshold)) == pytest.approx(escaped.cost, rel=1e-9)
