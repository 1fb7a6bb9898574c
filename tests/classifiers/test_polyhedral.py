"""Tests of the LP region estimators ("rlp", "pairwise", "polyhedral"), regions(), sample weights
and the cost helpers of pwaopt.classifiers."""

from __future__ import annotations

import copy
import json
import warnings

import casadi as ca
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pwaopt import classifiers
from pwaopt.classifiers import (
    EMPTY_SCORE,
    clean_labels,
    misclassification_costs,
    misclassification_weights,
)
from pwaopt.exceptions import DataError, ModelFileError, NotFittedError

LP_KINDS = ("rlp", "pairwise", "polyhedral")
POLY_KINDS = ("rlp", "pairwise", "polyhedral", "logistic", "linear-svm")
ALL_KINDS = ("rlp", "pairwise", "polyhedral", "logistic", "linear-svm", "mlp", "svm")
BAND = 0.03  # samples this close to a boundary are left out: the data are separable with a margin


# ------------------------------------------------------------ partitions
def t_junction(X: np.ndarray) -> np.ndarray:
    """Mode 0 a half-space; the rest cut by a second hyperplane ending on the first (a T)."""
    return np.where(X[:, 0] + 0.5 * X[:, 2] > 0.1, 0, np.where(X[:, 1] - 0.3 * X[:, 0] > 0, 1, 2))


def t_junction_margin(X: np.ndarray) -> np.ndarray:
    d0 = np.abs(X[:, 0] + 0.5 * X[:, 2] - 0.1) / np.hypot(1.0, 0.5)
    d1 = np.abs(X[:, 1] - 0.3 * X[:, 0]) / np.hypot(1.0, 0.3)
    return np.where(t_junction(X) == 0, d0, np.minimum(d0, d1))


def dead_zone(X: np.ndarray) -> np.ndarray:
    """Mode 0 on both sides of a dead zone |x0| < 0.5 (non-convex); the zone split by x1."""
    return np.where(np.abs(X[:, 0]) > 0.5, 0, np.where(X[:, 1] > 0, 1, 2))


def dead_zone_margin(X: np.ndarray) -> np.ndarray:
    d0 = np.abs(np.abs(X[:, 0]) - 0.5)
    return np.where(dead_zone(X) == 0, d0, np.minimum(d0, np.abs(X[:, 1])))


W_TRUE = np.array([[2.0, -1.0, 0.5], [-1.0, 2.0, 0.0], [0.0, -1.5, -1.0], [0.5, 0.5, 2.0]])
B_TRUE = np.array([0.0, 0.3, -0.2, 0.1])


def argmax_affine(X: np.ndarray) -> np.ndarray:
    """Four modes, region i where the affine score W_TRUE[i] x + B_TRUE[i] is largest."""
    return np.argmax(X @ W_TRUE.T + B_TRUE, axis=1)


def argmax_affine_margin(X: np.ndarray) -> np.ndarray:
    s = X @ W_TRUE.T + B_TRUE
    i = np.argmax(s, axis=1)
    d = np.full(len(X), np.inf)
    rows = np.arange(len(X))
    for j in range(len(B_TRUE)):
        other = i != j
        gap = (s[rows, i] - s[:, j])[other] / np.linalg.norm(W_TRUE[i[other]] - W_TRUE[j], axis=1)
        d[other] = np.minimum(d[other], gap)
    return d


PARTITIONS = {
    "t_junction": (t_junction, t_junction_margin),
    "dead_zone": (dead_zone, dead_zone_margin),
    "argmax_affine": (argmax_affine, argmax_affine_margin),
}


def sample(name: str, n: int, seed: int, band: float = BAND) -> tuple[np.ndarray, np.ndarray]:
    """Uniform samples in [-1, 1]^3 farther than ``band`` from every boundary, with labels."""
    part, margin = PARTITIONS[name]
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.0, 1.0, size=(int(n * 1.6), 3))
    X = X[margin(X) > band][:n]
    return X, part(X)


def in_regions(regions: list, X: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """Boolean (n, n_modes): whether each point lies in a piece of each mode."""
    out = np.zeros((len(X), len(regions)), dtype=bool)
    for i, pieces in enumerate(regions):
        for H, h in pieces:
            out[:, i] |= np.all(X @ H.T <= h + tol, axis=1)
    return out


def casadi_scores(clf: classifiers.Classifier, X: np.ndarray, symbol: str = "SX") -> np.ndarray:
    f = clf.casadi_function(symbol)
    return np.array(f.map(X.shape[0])(X.T)).T


# --------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def fitted() -> dict[str, classifiers.Classifier]:
    """Every polyhedral kind on the T-junction, with modes 1 and 3 of 5 left empty."""
    X, labels = sample("t_junction", 600, seed=0)
    labels = np.array([0, 2, 4])[labels]  # modes 0, 2, 4 of 5
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # liblinear may not converge; irrelevant here
        return {k: classifiers.get(k, random_state=0).fit(X, labels, 5) for k in POLY_KINDS}


@pytest.fixture(scope="module")
def dead_zone_fit() -> classifiers.Classifier:
    X, labels = sample("dead_zone", 800, seed=1)
    return classifiers.get("polyhedral", random_state=0).fit(X, labels, 3)


# ------------------------------------------------------- exact recovery
@pytest.mark.parametrize(
    ("kind", "partition"),
    [
        ("rlp", "argmax_affine"),
        ("pairwise", "argmax_affine"),
        ("polyhedral", "argmax_affine"),
        ("pairwise", "t_junction"),
        ("polyhedral", "t_junction"),
        ("polyhedral", "dead_zone"),
    ],
)
def test_exact_recovery_on_separable_data(kind: str, partition: str) -> None:
    X, labels = sample(partition, 1500, seed=2)
    n_modes = int(labels.max()) + 1
    clf = classifiers.get(kind, random_state=0).fit(X, labels, n_modes)
    assert np.array_equal(clf.predict(X), labels)  # every training sample
    # fresh points of the box: exact outside a band of 0.1 (the training points leave empty
    # space near the boundaries, where any separating hyperplane may lie), and all but a
    # small fraction (near the boundaries) overall
    Xt, lt = sample(partition, 20_000, seed=3, band=0.1)
    assert np.array_equal(clf.predict(Xt), lt)
    Xa, la = sample(partition, 20_000, seed=3, band=0.0)
    assert np.mean(clf.predict(Xa) == la) > 0.99
    regs = clf.regions()
    assert np.array_equal(np.argmax(in_regions(regs, Xt), axis=1), lt)


def test_dead_zone_needs_two_pieces(dead_zone_fit: classifiers.Classifier) -> None:
    assert dead_zone_fit.piece_modes_.tolist() == [0, 0, 1, 2]
    X, labels = sample("dead_zone", 800, seed=1)
    one_piece = classifiers.get("pairwise").fit(X, labels, 3)
    assert np.mean(one_piece.predict(X) == labels) < 0.8  # a convex region cannot do it
    fixed = classifiers.get("pairwise", pieces=2, random_state=0).fit(X, labels, 3)
    assert fixed.piece_modes_.tolist() == [0, 0, 1, 1, 2, 2]
    assert np.array_equal(fixed.predict(X), labels)


# --------------------------------------------------------- regions vs predict
def _check_regions_match(clf: classifiers.Classifier, regs: list, X: np.ndarray) -> None:
    """Each point lies in a piece of its predicted mode and strictly inside no other mode's."""
    pred = clf.predict(X)
    loose = in_regions(regs, X, tol=1e-7)
    strict = in_regions(regs, X, tol=-1e-7)
    assert np.all(loose[np.arange(len(X)), pred])
    strict[np.arange(len(X)), pred] = False
    assert not np.any(strict)


@pytest.mark.parametrize("kind", POLY_KINDS)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    pts=arrays(
        np.float64,
        st.tuples(st.integers(1, 40), st.just(3)),
        elements=st.floats(-5.0, 5.0, allow_nan=False, width=64),
    )
)
def test_regions_agree_with_predict_property(kind: str, fitted: dict, pts: np.ndarray) -> None:
    clf = fitted[kind]
    _check_regions_match(clf, clf.regions(), pts)


@pytest.mark.parametrize("kind", POLY_KINDS)
def test_regions_partition_the_space(kind: str, fitted: dict) -> None:
    clf = fitted[kind]
    regs = clf.regions()
    assert len(regs) == 5 and regs[1] == [] and regs[3] == []
    for i in (0, 2, 4):
        assert regs[i], f"mode {i} has no piece"
        for H, h in regs[i]:
            assert H.ndim == 2 and H.shape[1] == 3 and h.shape == (H.shape[0],)
            assert np.all(np.isfinite(H)) and np.all(np.isfinite(h))
    X = np.random.default_rng(5).normal(size=(20_000, 3)) * 4
    inside = in_regions(regs, X)
    assert np.all(inside.sum(axis=1) == 1)  # disjoint and covering (no ties at random points)
    assert np.array_equal(np.argmax(inside, axis=1), clf.predict(X))


def test_regions_of_non_convex_mode(dead_zone_fit: classifiers.Classifier) -> None:
    regs = dead_zone_fit.regions()
    assert len(regs[0]) >= 2  # a union of polyhedra
    X = np.random.default_rng(6).uniform(-3, 3, size=(20_000, 3))
    _check_regions_match(dead_zone_fit, regs, X)


@pytest.mark.parametrize("kind", ("rlp", "pairwise", "logistic"))
def test_regions_in_a_box(kind: str, fitted: dict) -> None:
    clf = fitted[kind]
    lo, hi = np.array([-1.0, -1.0, -1.0]), np.array([1.0, 0.5, 1.0])
    regs = clf.regions(bounds=(lo, hi))
    X = np.random.default_rng(7).uniform(lo, hi, size=(5000, 3))
    _check_regions_match(clf, regs, X)
    outside = X + np.array([0.0, 2.0, 0.0])
    assert not np.any(in_regions(regs, outside, tol=-1e-9))
    raw = clf.regions(bounds=(lo, hi), reduce=False)
    _check_regions_match(clf, raw, X)
    with pytest.raises(DataError, match="lo <= hi"):
        clf.regions(bounds=(hi, lo))
    with pytest.raises(TypeError, match="pair"):
        clf.regions(bounds=lo)


def test_regions_refused_before_fit_and_for_nonpolyhedral() -> None:
    with pytest.raises(NotFittedError):
        classifiers.get("pairwise").regions()
    with pytest.raises(TypeError, match="'pairwise'"):
        classifiers.get("mlp").regions()


# ----------------------------------------------------- scores, Method IV
@pytest.mark.parametrize("kind", LP_KINDS)
def test_casadi_scores_equal_numpy(kind: str, fitted: dict) -> None:
    clf = fitted[kind]
    X = np.random.default_rng(8).normal(size=(2000, 3)) * 3
    s = clf.scores(X)
    for sym in ("SX", "MX"):
        cas = casadi_scores(clf, X[:500], sym)
        np.testing.assert_allclose(cas, s[:500], rtol=1e-12, atol=1e-12)
    x = ca.SX.sym("x", 3)
    assert clf.to_casadi(x).shape == (5, 1)
    assert np.array_equal(clf.predict(X), np.argmax(s, axis=1))
    # centred over the trained modes, empty modes constant and never predicted
    np.testing.assert_allclose(s[:, [0, 2, 4]].sum(axis=1), 0.0, atol=1e-9)
    assert np.all(s[:, [1, 3]] == EMPTY_SCORE)
    assert set(np.unique(clf.predict(X))) <= {0, 2, 4}
    # Method IV view: the constraint set of mode s is the region where s is predicted
    pred = clf.predict(X)
    for mode in (0, 2, 4):
        others = [j for j in range(5) if j != mode]
        ok = np.all(s[:, [mode]] - s[:, others] > 0, axis=1)
        assert np.array_equal(ok, pred == mode)


def test_rlp_is_affine(fitted: dict) -> None:
    clf = fitted["rlp"]
    assert clf.is_linear and clf.is_polyhedral and clf.estimator_ is None
    W, b = clf.linear_scores()
    X = np.random.default_rng(9).normal(size=(100, 3))
    np.testing.assert_allclose(X @ W.T + b, clf.scores(X), atol=1e-9)
    assert not fitted["pairwise"].is_linear
    with pytest.raises(TypeError, match="not linear"):
        fitted["pairwise"].linear_scores()


# ----------------------------------------------------------- JSON form
@pytest.mark.parametrize("kind", LP_KINDS)
def test_json_round_trip(kind: str, fitted: dict, dead_zone_fit: classifiers.Classifier) -> None:
    for clf in (fitted[kind], dead_zone_fit):
        text = json.dumps(clf.to_dict(), allow_nan=False)
        back = classifiers.from_dict(json.loads(text))
        assert type(back) is type(clf) and back.get_params() == clf.get_params()
        X = np.random.default_rng(10).normal(size=(3000, 3)) * 3
        assert np.array_equal(back.scores(X), clf.scores(X))
        assert json.dumps(back.to_dict()) == text
        for mode_back, mode_clf in zip(back.regions(), clf.regions()):
            assert len(mode_back) == len(mode_clf)
            for (H1, h1), (H2, h2) in zip(mode_back, mode_clf):
                assert np.array_equal(H1, H2) and np.array_equal(h1, h2)


def test_tampered_pairwise_dicts_are_rejected(fitted: dict) -> None:
    good = json.loads(json.dumps(fitted["pairwise"].to_dict()))
    classifiers.from_dict(good)

    def setv(key, value):
        return lambda d: d.__setitem__(key, value)

    def leaf(fn):
        def apply(d):
            fn(d["leaves"][0])
        return apply

    cases = [
        ("missing pieces", lambda d: d.pop("pieces")),
        ("missing leaves", lambda d: d.pop("leaves")),
        ("pieces unsorted", setv("pieces", [4, 2, 0])),
        ("pieces of an absent mode", setv("pieces", [0, 1, 4])),
        ("pieces fractional", setv("pieces", [0, 2.5, 4])),
        ("normals short", lambda d: d.__setitem__("normals", d["normals"][:-1])),
        ("offsets NaN", lambda d: d["offsets"].__setitem__(0, float("nan"))),
        ("no leaves", setv("leaves", [])),
        ("leaf mode unknown", leaf(lambda lf: lf.__setitem__("mode", 3))),
        ("leaf bad sign", leaf(lambda lf: lf["conditions"][0].__setitem__(1, 2))),
        ("leaf bad pair", leaf(lambda lf: lf["conditions"][0].__setitem__(0, 99))),
        ("leaf no conditions", leaf(lambda lf: lf.__setitem__("conditions", []))),
        ("leaf extra key", leaf(lambda lf: lf.__setitem__("colour", 1))),
        ("unknown hyperparameter", lambda d: d["params"].__setitem__("depth", 3)),
    ]
    for label, tamper in cases:
        d = copy.deepcopy(good)
        tamper(d)
        with pytest.raises(ModelFileError):
            classifiers.from_dict(d)
            pytest.fail(f"{label} was accepted")


# ----------------------------------------------------- one mode, two modes
@pytest.mark.parametrize("kind", LP_KINDS)
def test_one_and_two_modes(kind: str) -> None:
    X, _ = sample("t_junction", 80, seed=11)
    one = classifiers.get(kind).fit(X, np.full(len(X), 1), n_classes=3)
    pts = np.random.default_rng(12).normal(size=(50, 3))
    assert np.all(one.predict(pts) == 1)
    regs = one.regions()
    assert regs[0] == [] and regs[2] == [] and len(regs[1]) == 1 and regs[1][0][0].shape == (0, 3)
    back = classifiers.from_dict(json.loads(json.dumps(one.to_dict())))
    assert np.array_equal(back.scores(pts), one.scores(pts))
    np.testing.assert_array_equal(casadi_scores(one, pts), one.scores(pts))
    labels = np.where(X[:, 0] + 0.5 * X[:, 2] > 0.1, 0, 2)
    two = classifiers.get(kind).fit(X, labels, n_classes=3)
    assert np.array_equal(two.predict(X), labels)
    _check_regions_match(two, two.regions(), pts * 3)


# ------------------------------------------------------------- bad inputs
@pytest.mark.parametrize("kind", ALL_KINDS)
def test_bad_sample_weights_are_rejected(kind: str) -> None:
    X, labels = sample("t_junction", 60, seed=13)
    clf = classifiers.get(kind)
    w = np.ones(len(X))
    with pytest.raises(DataError, match="non-negative"):
        clf.fit(X, labels, 3, sample_weight=np.where(np.arange(len(X)) == 3, -1.0, 1.0))
    with pytest.raises(DataError, match="one entry per sample"):
        clf.fit(X, labels, 3, sample_weight=w[:-1])
    with pytest.raises(DataError, match="1-D"):
        clf.fit(X, labels, 3, sample_weight=w[:, None])
    with pytest.raises(DataError, match="NaN"):
        clf.fit(X, labels, 3, sample_weight=np.where(np.arange(len(X)) == 0, np.nan, 1.0))
    with pytest.raises(DataError, match="positive"):
        clf.fit(X, labels, 3, sample_weight=np.zeros(len(X)))
    with pytest.raises(DataError, match="numeric"):
        clf.fit(X, labels, 3, sample_weight="heavy")


@pytest.mark.parametrize("kind", LP_KINDS)
def test_bad_data_are_rejected(kind: str) -> None:
    X, labels = sample("t_junction", 60, seed=14)
    clf = classifiers.get(kind)
    X_nan = X.copy()
    X_nan[2, 0] = np.nan
    with pytest.raises(DataError, match="NaN"):
        clf.fit(X_nan, labels, 3)
    with pytest.raises(DataError, match="2-D"):
        clf.fit(X[:, 0], labels, 3)
    with pytest.raises(DataError, match="same number of rows"):
        clf.fit(X, labels[:-1], 3)
    with pytest.raises(DataError, match="0..1"):
        clf.fit(X, labels, 2)
    with pytest.raises(ValueError, match="n_classes"):
        clf.fit(X, labels)
    fitted_clf = clf.fit(X, labels, 3)
    with pytest.raises(DataError, match="3 columns"):
        fitted_clf.predict(np.zeros((2, 4)))
    with pytest.raises(DataError, match="NaN"):
        fitted_clf.scores(np.full((1, 3), np.inf))
    with pytest.raises(NotFittedError):
        classifiers.get(kind).predict(X)


def test_bad_hyperparameters_are_rejected() -> None:
    X, labels = sample("t_junction", 60, seed=15)
    for kind in LP_KINDS:
        with pytest.raises(ValueError, match="alpha"):
            classifiers.get(kind, alpha=-1.0).fit(X, labels, 3)
        with pytest.raises(ValueError, match="class_weight"):
            classifiers.get(kind, class_weight="equal").fit(X, labels, 3)
    with pytest.raises(ValueError, match="pieces"):
        classifiers.get("pairwise", pieces="many").fit(X, labels, 3)
    with pytest.raises(ValueError, match="pieces"):
        classifiers.get("pairwise", pieces=0).fit(X, labels, 3)
    with pytest.raises(TypeError, match="pieces"):
        classifiers.get("pairwise", pieces=2.0).fit(X, labels, 3)
    with pytest.raises(ValueError, match="max_pieces"):
        classifiers.get("polyhedral", max_pieces=0).fit(X, labels, 3)
    with pytest.raises(TypeError):
        classifiers.get("rlp", pieces=2)


# ------------------------------------------------------ cost-sensitive fit
def conflict_data(seed: int = 16) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mode 0 for x0 < 0, mode 1 for x0 > 0; the samples at 0.3 < x0 < 0.6 appear twice,
    labelled 1 and 0 (two submodels fit them: the labels conflict).

    Returns X, labels and a mask of the conflicting copies (labelled 0).
    """
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, size=(600, 2))
    labels = (X[:, 0] > 0).astype(np.int64)
    block = (X[:, 0] > 0.3) & (X[:, 0] < 0.6)
    X = np.vstack([X, X[block]])
    labels = np.concatenate([labels, np.zeros(int(block.sum()), dtype=np.int64)])
    copies = np.concatenate([np.zeros(600, dtype=bool), np.ones(int(block.sum()), dtype=bool)])
    return X, labels, copies


@pytest.mark.parametrize("kind", ALL_KINDS)
def test_weights_change_the_fit(kind: str) -> None:
    X, labels, copies = conflict_data()
    probe = np.array([[0.45, -0.5], [0.45, 0.0], [0.45, 0.5]])
    cheap = np.where(copies, 1e-3, 1.0)  # the conflicting labels cost nothing: keep mode 1
    dear = np.where(copies, 50.0, 1.0)  # they cost a lot: the block goes to mode 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = classifiers.get(kind, random_state=0).fit(X, labels, 2, sample_weight=cheap)
        b = classifiers.get(kind, random_state=0).fit(X, labels, 2, sample_weight=dear)
    assert np.all(a.predict(probe) == 1), kind
    assert np.all(b.predict(probe) == 0), kind


@pytest.mark.parametrize("kind", ("rlp", "pairwise", "logistic", "linear-svm"))
def test_zero_weight_samples_are_left_out(kind: str) -> None:
    X, labels, copies = conflict_data()
    w = np.where(copies, 0.0, 1.0)
    a = classifiers.get(kind, random_state=0).fit(X, labels, 2, sample_weight=w)
    b = classifiers.get(kind, random_state=0).fit(X, labels, 2, sample_weight=2.5 * w)
    pts = np.random.default_rng(17).normal(size=(200, 2))
    np.testing.assert_allclose(a.scores(pts), b.scores(pts), rtol=1e-6, atol=1e-6)  # scale-free
    assert np.mean(a.predict(pts) == (pts[:, 0] > 0)) > 0.97  # the copies play no part
    # a mode whose samples all weigh zero is an empty mode
    only0 = classifiers.get(kind).fit(X, labels, 2, sample_weight=(labels == 0).astype(float))
    assert only0.present_classes_.tolist() == [0] and np.all(only0.predict(pts) == 0)


def test_uniform_weights_change_nothing() -> None:
    X, labels, _ = conflict_data()
    for kind in ("rlp", "pairwise", "logistic", "mlp"):
        a = classifiers.get(kind, random_state=0).fit(X, labels, 2)
        b = classifiers.get(kind, random_state=0).fit(X, labels, 2, sample_weight=np.full(len(X), 7.0))
        np.testing.assert_allclose(a.scores(X), b.scores(X), rtol=1e-6, atol=1e-6)


def test_mlp_weighted_resample_fallback() -> None:
    from pwaopt.classifiers.mlp import weighted_resample

    Z = np.arange(20.0).reshape(10, 2)
    y = np.array([0] * 9 + [1])
    w = np.array([1.0] * 9 + [1e-9])
    Zr, yr = weighted_resample(Z, y, w, 0)
    assert 1 in yr  # a mode is never lost
    Zr2, yr2 = weighted_resample(Z, y, w, 0)
    assert np.array_equal(Zr, Zr2) and np.array_equal(yr, yr2)


# --------------------------------------------------------- cost helpers
def test_misclassification_costs() -> None:
    E = np.array([[0.1, -0.5, 2.0], [1.0, 1.0, 0.0], [-3.0, 0.2, 0.3]])
    c = misclassification_costs(E)
    np.testing.assert_allclose(c, [0.25 - 0.01, 1.0, 0.09 - 0.04])
    np.testing.assert_allclose(misclassification_costs(E**2, squared=True), c)
    C = misclassification_costs(E, per_mode=True)
    assert C.shape == (3, 3) and np.all(C >= 0)
    np.testing.assert_allclose(C.min(axis=1), 0.0)
    np.testing.assert_allclose(np.sort(C, axis=1)[:, 1], c)
    with pytest.raises(DataError, match="at least 2"):
        misclassification_costs(E[:, :1])
    with pytest.raises(DataError, match="NaN"):
        misclassification_costs(np.array([[np.nan, 1.0]]))
    with pytest.raises(DataError, match="negative"):
        misclassification_costs(E, squared=True)
    with pytest.raises(DataError, match="2-D"):
        misclassification_costs(E[0])


def test_misclassification_weights_saturate() -> None:
    rng = np.random.default_rng(19)
    E = rng.normal(size=(1000, 3)) * np.array([1.0, 2.0, 5.0])
    c = misclassification_costs(E)
    w = misclassification_weights(E)
    q = np.quantile(c, 0.25)
    np.testing.assert_allclose(w, np.minimum(c / q, 1.0))
    assert 0.24 < np.mean(w < 1.0) < 0.26 and w.max() == 1.0
    np.testing.assert_allclose(misclassification_weights(E**2, squared=True, quantile=0.5),
                               np.minimum(c / np.quantile(c, 0.5), 1.0))
    same = np.zeros((10, 2))
    assert np.all(misclassification_weights(same) == 0.0)  # submodels agree everywhere
    for bad in (0.0, 1.5, -0.1):
        with pytest.raises(ValueError, match="quantile"):
            misclassification_weights(E, quantile=bad)


def test_clean_labels_relabels_only_ambiguous_points() -> None:
    rng = np.random.default_rng(18)
    X = rng.uniform(-1, 1, size=(400, 2))
    truth = (X[:, 0] > 0).astype(np.int64)
    # squared errors of three submodels: the true one fits, model 2 is far off everywhere
    gap = np.abs(X[:, 0]) + 0.1  # confident away from the boundary
    E2 = np.column_stack([np.where(truth == 0, 0.0, gap), np.where(truth == 1, 0.0, gap), np.full(400, 5.0)])
    noisy = rng.choice(np.flatnonzero(np.abs(X[:, 0]) > 0.3), 20, replace=False)
    E2[noisy, 1 - truth[noisy]] = 0.0  # both submodels fit these: their labels are a toss-up
    E2[noisy, truth[noisy]] = 1e-4
    C = misclassification_costs(E2, squared=True, per_mode=True)
    labels = np.argmin(C, axis=1)
    assert np.sum(labels != truth) == 20
    C0 = C.copy()
    out = clean_labels(X, C, n_neighbors=8)
    assert np.array_equal(out, truth)
    assert np.array_equal(C, C0)  # input not modified
    assert np.array_equal(clean_labels(X, E2, n_neighbors=8), truth)  # squared errors work too
    # nothing ambiguous at threshold 0: unchanged
    assert np.array_equal(clean_labels(X, C, threshold=0.0), labels)
    # a submodel inconsistent with a sample is never chosen, however its neighbours vote
    C_bad = C.copy()
    C_bad[noisy, truth[noisy]] = 1.0  # the true submodel no longer explains them
    assert np.array_equal(clean_labels(X, C_bad, threshold=1e-3)[noisy], labels[noisy])
    with pytest.raises(DataError, match="same number of rows"):
        clean_labels(X[:-1], C)
    with pytest.raises(DataError, match="non-negative"):
        clean_labels(X, -C - 1.0)
    with pytest.raises(DataError, match="N >= 2"):
        clean_labels(X, C[:, :1])
    with pytest.raises(ValueError, match="n_neighbors"):
        clean_labels(X, C, n_neighbors=0)
    with pytest.raises(ValueError, match="threshold"):
        clean_labels(X, C, threshold=-1.0)


# ----------------------------------------------------------- determinism
def test_same_seed_same_polyhedral_fit(dead_zone_fit: classifiers.Classifier) -> None:
    X, labels = sample("dead_zone", 800, seed=1)
    again = classifiers.get("polyhedral", random_state=0).fit(X, labels, 3)
    assert json.dumps(again.to_dict()) == json.dumps(dead_zone_fit.to_dict())
