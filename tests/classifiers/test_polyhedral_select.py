"""The "pairwise-select" partition: one piece per mode unless a held-out split shows a non-convex mode,
and the joint refinement applying its rule once per start."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pwaopt import classifiers
from pwaopt.classifiers import selected
from pwaopt.pwarx.joint import joint_fit
from pwaopt.regressors import add_constant


def _dead_zone(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Mode 0 on both sides of |x0| < 0.5 (non-convex), the zone split by x1."""
    X = np.random.default_rng(seed).uniform(-1, 1, size=(n, 3))
    return X, np.where(np.abs(X[:, 0]) > 0.5, 0, np.where(X[:, 1] > 0, 1, 2))


def _half_spaces(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    X = np.random.default_rng(seed).uniform(-1, 1, size=(n, 3))
    return X, (X[:, 0] + 0.3 * X[:, 2] > 0.2).astype(int) + 2 * (X[:, 1] > 0)


def test_non_convex_mode_gets_pieces() -> None:
    X, y = _dead_zone(800, 0)
    clf = classifiers.get("pairwise-select", random_state=0).fit(X, y, 3)
    assert clf.pieces_ == "auto" and clf.selected_params_ == {"pieces": "auto"}
    e_pair, e_poly = clf.held_out_costs_
    assert e_pair - e_poly >= max(selected.MIN_RATIO * e_pair, selected.MIN_GAIN)
    Xt, yt = _dead_zone(4000, 1)
    assert np.mean(clf.predict(Xt) == yt) > 0.97
    assert len(clf.regions()[0]) >= 2


def test_convex_modes_keep_one_piece() -> None:
    X, y = _half_spaces(800, 0)
    clf = classifiers.get("pairwise-select", random_state=0).fit(X, y, 4)
    assert clf.pieces_ == 1
    e_pair, e_poly = clf.held_out_costs_
    assert e_pair < selected.MIN_GAIN and np.isnan(e_poly)  # no candidate could win: the probe is not fitted
    ref = classifiers.get("pairwise", random_state=0).fit(X, y, 4)
    pts = np.random.default_rng(2).uniform(-1.5, 1.5, size=(3000, 3))
    assert np.array_equal(clf.predict(pts), ref.predict(pts))  # the pairwise fit itself


def test_interleaved_convex_labels_keep_one_piece() -> None:
    """Label noise on convex modes (no split helps on held-out samples): pairwise, after a probe."""
    X, y = _half_spaces(1200, 5)
    flip = np.random.default_rng(6).random(y.size) < 0.15
    y[flip] = np.random.default_rng(7).integers(0, 4, int(flip.sum()))
    clf = classifiers.get("pairwise-select", random_state=0).fit(X, y, 4)
    assert clf.pieces_ == 1 and not np.isnan(clf.held_out_costs_[1])


def test_too_few_samples_choose_pairwise() -> None:
    X, y = _dead_zone(40, 0)  # 10 held out, fewer than MIN_HELD_OUT
    clf = classifiers.get("pairwise-select", random_state=0).fit(X, y, 3)
    assert clf.pieces_ == 1 and np.all(np.isnan(clf.held_out_costs_))


def test_fixed_choice_and_json_round_trip() -> None:
    X, y = _dead_zone(600, 3)
    clf = classifiers.get("pairwise-select", random_state=0).fit(X, y, 3)
    fixed = classifiers.get("pairwise-select", random_state=0, **clf.selected_params_).fit(X, y, 3)
    pts = np.random.default_rng(4).uniform(-1.5, 1.5, size=(2000, 3))
    assert np.array_equal(fixed.predict(pts), clf.predict(pts))
    back = classifiers.from_dict(json.loads(json.dumps(clf.to_dict())))
    assert back.kind == "pairwise-select" and np.array_equal(back.scores(pts), clf.scores(pts))


@pytest.mark.parametrize("bad", ["some", 2, True, 0])
def test_bad_pieces_are_rejected(bad: object) -> None:
    X, y = _dead_zone(100, 0)
    with pytest.raises((ValueError, TypeError), match="pieces"):
        classifiers.get("pairwise-select", pieces=bad).fit(X, y, 3)


def test_joint_refinement_applies_the_rule_once(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, size=(600, 2))
    theta = np.array([[0.5, 0.2, 0.0], [-0.3, 0.8, 0.1]])
    modes = (np.abs(X[:, 0]) < 0.4).astype(int)  # mode 0 on both sides of a band
    Phi = add_constant(X)
    Y = np.einsum("ij,ij->i", Phi, theta[modes]) + 0.01 * rng.standard_normal(600)
    calls: list[object] = []
    real = selected.choose_pieces

    def counted(*args: object) -> object:
        out = real(*args)
        calls.append(out[0])
        return out

    monkeypatch.setattr(selected, "choose_pieces", counted)
    made: list[classifiers.Classifier] = []

    def make() -> classifiers.Classifier:
        made.append(classifiers.get("pairwise-select", random_state=0))
        return made[-1]

    res = joint_fit(Phi, Y, X, theta + 0.05, None, make, max_iter=4)
    assert calls == ["auto"]  # the first partition only
    assert all(c.pieces == "auto" for c in made[1:]) and len(made) > 1
    assert np.mean(res.labels == modes) > 0.97
