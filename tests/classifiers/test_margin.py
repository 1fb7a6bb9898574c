"""Boundary placement of the pairwise hyperplanes (pwaopt.classifiers._margin): the middle of the gap,
no training sample the soft LP classified correctly lost, every sample of separable data classified."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from pwaopt import classifiers
from pwaopt.classifiers import _lp, _margin
from pwaopt.exceptions import SolverError

LP_TOL = 1e-7


def gap_data(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """1-D: a dense side (400 points in [-1, 0]) and a sparse one (8 points from 0.002 beyond it), light
    weights near the narrow gap, where the soft LP misclassifies the sparse side's nearest sample;
    returns ``(z, sign, cost, midpoint of the gap)``."""
    rng = np.random.default_rng(seed)
    dense = rng.uniform(-1.0, 0.0, 400)
    edge = dense.max() + 0.002
    sparse = np.concatenate([[edge], rng.uniform(edge + 0.05, 1.0, 7)])
    z = np.concatenate([dense, sparse])[:, None]
    sign = np.concatenate([np.ones(400), -np.ones(8)])
    cost = np.where(np.abs(z[:, 0] - edge) < 0.05, 0.01, 1.0)
    return z, sign, cost / cost.mean(), 0.5 * (dense.max() + edge)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_placed_boundary_is_the_middle_of_the_gap(seed: int) -> None:
    z, sign, cost, mid = gap_data(seed)
    a, beta = _lp.binary_rlp(z, sign, cost, 1e-3)
    assert np.any(sign * (z @ a + beta) <= 0)  # the case the placement is for
    w, b = _margin.place_boundary(z, sign, cost, a, beta)
    assert w.shape == (1,) and w[0] != 0
    assert -b / w[0] == pytest.approx(mid, abs=LP_TOL)
    assert np.all(sign * (z @ w + b) > 0)


def test_pairwise_classifier_boundary_is_the_middle_of_the_gap() -> None:
    z, sign, cost, mid = gap_data(3)
    x = 2.0 * z + 0.5  # original coordinates, standardised by the classifier
    labels = (sign < 0).astype(int)
    clf = classifiers.get("pairwise", random_state=0).fit(x, labels, 2, sample_weight=cost)
    nx = clf.normals_[0] / clf.scale_
    ox = clf.offsets_[0] - nx @ clf.mean_
    assert -ox / nx[0] == pytest.approx(2.0 * mid + 0.5, abs=1e-6)
    assert np.array_equal(clf.predict(x), labels)


def test_offset_keeps_every_lp_correct_sample_and_corrects_the_others() -> None:
    # sample t correct iff sign_t (p_t + beta) > 0; the LP's offset 0 misclassifies the + sample at -0.05
    p = np.array([0.5, 0.8, -0.05, -0.5, -0.9])
    sign = np.array([1.0, 1.0, 1.0, -1.0, -1.0])
    # offsets keeping the LP-correct samples: (-0.5, 0.5); those also correcting the error: (0.05, 0.5)
    assert _margin.centred_offset(p, sign, np.ones(5), 0.0) == pytest.approx(0.275)
    # a heavier error that no offset in (-0.5, 0.5) corrects changes nothing but the centring
    p2, sign2 = np.append(p, -0.7), np.append(sign, 1.0)
    assert _margin.centred_offset(p2, sign2, np.array([1, 1, 1, 1, 1, 5.0]), 0.0) == pytest.approx(0.275)


def test_one_sided_pair_is_returned_unchanged() -> None:
    z = np.linspace(-1.0, 1.0, 20)[:, None]
    sign = np.ones(20)
    a, beta = np.array([0.5]), 2.0
    w, b = _margin.place_boundary(z, sign, np.ones(20), a, beta)
    assert np.array_equal(w, a) and b == beta


def test_hard_margin_refuses_inseparable_sets() -> None:
    z = np.array([[0.0], [1.0], [2.0]])
    with pytest.raises(SolverError, match="hard-margin"):
        _lp.hard_margin(z, np.array([1.0, -1.0, 1.0]))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), d=st.integers(1, 3), flip=st.floats(0.0, 0.3))
def test_never_loses_a_sample_the_soft_lp_classified_correctly(seed: int, d: int, flip: float) -> None:
    rng = np.random.default_rng(seed)
    Z = rng.normal(size=(120, d))
    normal = rng.normal(size=d)
    sign = np.where(Z @ normal + 0.3 * rng.normal() > 0, 1.0, -1.0)
    wrong = rng.random(120) < flip
    sign[wrong] *= -1.0
    if np.unique(sign).size < 2:
        return
    cost = rng.uniform(0.01, 1.0, 120)
    cost /= cost.mean()
    a, beta = _lp.binary_rlp(Z, sign, cost, 1e-3)
    if not np.any(a):
        return
    w, b = _margin.place_boundary(Z, sign, cost, a, beta)
    lp_ok = sign * (Z @ a + beta) > 0
    assert np.all(sign[lp_ok] * (Z[lp_ok] @ w + b) > 0)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), k=st.integers(2, 4), light=st.floats(1e-3, 1.0))
@example(seed=950, k=2, light=0.001953125)  # the LP's normal needs a turn that no offset gives
@example(seed=244, k=4, light=0.0078125)  # a one-sample mode that the LP puts on the other side (normal 0)
def test_pairwise_partition_classifies_separable_training_data(seed: int, k: int, light: float) -> None:
    """Labels of an argmax of random affine scores (pairwise separable), sample weights down to ``light``
    near the boundaries (as the joint refinement's costs): every training sample classified right."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.0, 1.0, size=(300, 2))
    W, c = rng.normal(size=(k, 2)), rng.normal(scale=0.3, size=k)
    s = X @ W.T + c
    labels = np.argmax(s, axis=1)
    top = np.sort(s, axis=1)
    gap = top[:, -1] - top[:, -2]
    keep = gap > 1e-3
    X, labels, gap = X[keep], labels[keep], gap[keep]
    if np.unique(labels).size < 2:
        return
    weight = np.where(gap < 0.1, light, 1.0)
    clf = classifiers.get("pairwise", random_state=0).fit(X, labels, k, sample_weight=weight)
    assert np.array_equal(clf.predict(X), labels)
