"""The vectorised scores of the polyhedral partitions equal the loops of their definition (classifiers._features)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pwaopt as po


def _loop_scores(clf, Z):
    """``S_i = max(max_p sigma_p, max_l tau_l)`` written as the loops of the polyhedral module docstring."""
    H = Z @ clf.normals_.T + clf.offsets_
    sig = np.full((Z.shape[0], clf.piece_modes_.size), np.inf)
    for k, (p, q) in enumerate(clf.pairs_):
        np.minimum(sig[:, p], H[:, k], out=sig[:, p])
        np.minimum(sig[:, q], -H[:, k], out=sig[:, q])
    modes = np.unique(clf.piece_modes_)
    S = np.column_stack([sig[:, clf.piece_modes_ == m].max(axis=1) for m in modes])
    for c, cond in zip(np.searchsorted(modes, clf.leaf_modes_), clf.leaf_conditions_):
        np.maximum(S[:, c], (H[:, cond[:, 0]] * cond[:, 1]).min(axis=1), out=S[:, c])
    return S


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n_classes=st.integers(2, 5), kind=st.sampled_from(["pairwise", "polyhedral"]))
def test_the_vectorised_scores_are_the_loops_scores_to_the_last_bit(seed, n_classes, kind):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, size=(240, 2))
    centres = rng.uniform(-1, 1, size=(n_classes, 2))
    labels = np.argmin(((X[:, None, :] - centres[None]) ** 2).sum(axis=2), axis=1)
    labels[rng.random(240) < 0.05] = rng.integers(0, n_classes)  # a few wrong labels: non-separable pairs
    clf = po.classifiers.get(kind, random_state=seed).fit(X, labels, n_classes=n_classes)
    Z = (rng.uniform(-2, 2, size=(300, 2)) - clf.mean_) / clf.scale_
    np.testing.assert_array_equal(clf._features(Z), _loop_scores(clf, Z))
    np.testing.assert_array_equal(clf._features(Z[:1]), _loop_scores(clf, Z[:1]))  # one row, as in a free run


def test_a_refit_rebuilds_the_tables():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, size=(200, 2))
    clf = po.classifiers.get("pairwise", random_state=0).fit(X, (X[:, 0] > 0).astype(int), n_classes=2)
    Z = (X - clf.mean_) / clf.scale_
    clf._features(Z)
    clf.fit(X, (X[:, 1] > 0.3).astype(int), n_classes=2)
    np.testing.assert_array_equal(clf._features(Z), _loop_scores(clf, Z))
    assert np.array_equal(clf.predict(X), (X[:, 1] > 0.3).astype(int))


@pytest.mark.parametrize("kind", ["pairwise", "polyhedral"])
def test_a_saved_partition_scores_as_before(tmp_path, kind):
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, size=(300, 2))
    labels = (X[:, 0] > 0).astype(int) + (X[:, 1] > 0).astype(int)
    clf = po.classifiers.get(kind, random_state=0).fit(X, labels, n_classes=3)
    back = type(clf).from_dict(clf.to_dict())
    Z = (X - clf.mean_) / clf.scale_
    np.testing.assert_array_equal(back._features(Z), clf._features(Z))
