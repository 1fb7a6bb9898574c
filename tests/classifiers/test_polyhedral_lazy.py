"""The pairwise kinds' predict needs no leaves (no LP): it is the decision DAG walk, equal to the
argmax of the scores (the base class's definition, and the predict of earlier versions), and the
leaves are enumerated only when scores, regions or the JSON form ask for them."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pwaopt import classifiers
from pwaopt.classifiers import _pieces
from pwaopt.exceptions import DataError


def _noisy_modes(seed: int, n: int = 600, k: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Overlapping modes (labels of a smooth function plus 10 % wrong labels): many gaps and leaves."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.0, 1.0, size=(n, 2))
    labels = np.digitize(np.sin(3 * X[:, 0]) + X[:, 1] ** 2, np.linspace(-1, 1, k + 1)[1:-1])
    flip = rng.random(n) < 0.1
    labels[flip] = rng.integers(0, k, size=int(flip.sum()))
    return X, labels


@pytest.mark.parametrize("kind", ["pairwise", "polyhedral"])
def test_fit_and_predict_do_not_enumerate_leaves(kind: str, monkeypatch: pytest.MonkeyPatch) -> None:
    X, labels = _noisy_modes(0)
    calls: list[int] = []
    real = _pieces.dag_leaves

    def counted(*args: object) -> object:
        calls.append(1)
        return real(*args)

    monkeypatch.setattr("pwaopt.classifiers.polyhedral.dag_leaves", counted)
    clf = classifiers.get(kind, random_state=0).fit(X, labels, 4)
    clf.predict(X)
    assert calls == []
    clf.scores(X[:5])
    clf.regions()
    clf.to_dict()
    assert calls == [1]  # once, then cached


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**16), pieces=st.sampled_from([1, 2, "auto"]))
def test_predict_equals_argmax_of_scores(seed: int, pieces: object) -> None:
    X, labels = _noisy_modes(seed, n=300)
    clf = classifiers.get("pairwise", pieces=pieces, random_state=seed).fit(X, labels, 4)
    pts = np.random.default_rng(seed + 1).uniform(-1.5, 1.5, size=(3000, 2))
    assert np.array_equal(clf.predict(pts), np.argmax(clf.scores(pts), axis=1))


def test_loaded_classifier_predicts_the_same() -> None:
    X, labels = _noisy_modes(3)
    clf = classifiers.get("polyhedral", random_state=0).fit(X, labels, 4)
    back = classifiers.Classifier.from_dict(json.loads(json.dumps(clf.to_dict())))
    pts = np.random.default_rng(4).uniform(-1.5, 1.5, size=(2000, 2))
    assert np.array_equal(back.predict(pts), clf.predict(pts))
    assert np.array_equal(back.leaf_modes_, clf.leaf_modes_)


def test_predict_checks_its_input() -> None:
    X, labels = _noisy_modes(5)
    clf = classifiers.get("pairwise", random_state=0).fit(X, labels, 4)
    with pytest.raises(DataError, match="2 columns"):
        clf.predict(np.zeros((3, 3)))
