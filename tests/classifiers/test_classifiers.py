"""Tests of pwaopt.classifiers: CasADi export, scikit-learn agreement, JSON form, checks."""

from __future__ import annotations

import copy
import json

import casadi as ca
import numpy as np
import pytest

from pwaopt import classifiers
from pwaopt.classifiers import EMPTY_SCORE
from pwaopt.exceptions import DataError, ModelFileError, NotFittedError

KINDS = ("linear-svm", "logistic", "mlp", "svm")
LINEAR = ("linear-svm", "logistic")
# score factor of the single decision function with two trained modes
BINARY_FACTOR = {"mlp": 0.5, "logistic": 0.5, "svm": 1.0, "linear-svm": 1.0}
N_CLASSES = 5  # modes 2 and 4 get no samples
SCALE = np.array([1.0, 5.0, 0.1])
SHIFT = np.array([0.0, 10.0, 1.0])


def make_data(n: int = 400, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Regressors with unequal scales and offsets; three regions labelled 0, 1, 3."""
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, 3)) * SCALE + SHIFT
    z = (X - SHIFT) / SCALE
    inner = np.where(z[:, 1] - z[:, 0] ** 2 > -0.5, 1, 3)
    labels = np.where(z[:, 0] + 0.3 * z[:, 2] > 0.3, 0, inner)
    return X, labels


def random_points(n: int = 10_000, seed: int = 1) -> np.ndarray:
    """Test points covering the data and beyond (twice the spread)."""
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 3)) * 2 * SCALE + SHIFT


def sklearn_reference(clf: classifiers.Classifier, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Scores and predictions computed by the wrapped scikit-learn estimator."""
    Z = (X - clf.mean_) / clf.scale_
    est = clf.estimator_
    if clf.kind == "mlp":
        logits = copy.deepcopy(est)
        logits.out_activation_ = "identity"  # scikit-learn's own forward pass, before softmax
        raw = logits._forward_pass_fast(Z)
    else:
        raw = est.decision_function(Z)
    raw = np.asarray(raw).reshape(len(Z), -1)
    if raw.shape[1] == 1:
        f = BINARY_FACTOR[clf.kind]
        raw = np.hstack([-f * raw, f * raw])
    else:
        raw = raw - raw.mean(axis=1, keepdims=True)
    full = np.full((len(Z), clf.n_classes_), EMPTY_SCORE)
    full[:, clf.present_classes_] = raw
    return full, est.predict(Z)


def casadi_scores(clf: classifiers.Classifier, X: np.ndarray, symbol: str = "SX") -> np.ndarray:
    f = clf.casadi_function(symbol)
    return np.array(f.map(X.shape[0])(X.T)).T


def rel_err(a: np.ndarray, b: np.ndarray, present: np.ndarray) -> float:
    """Largest score difference relative to the largest trained-mode score."""
    return float(np.abs(a - b).max() / np.abs(b[:, present]).max())


@pytest.fixture(scope="module")
def fitted() -> dict[str, classifiers.Classifier]:
    X, labels = make_data()
    return {k: classifiers.get(k, random_state=0).fit(X, labels, N_CLASSES) for k in KINDS}


@pytest.fixture(scope="module")
def points() -> np.ndarray:
    return random_points()


# --------------------------------------------------------------- registry
def test_registry_names_and_get() -> None:
    lp_kinds = ("pairwise", "pairwise-select", "polyhedral", "rlp")  # tested in test_polyhedral*.py
    assert classifiers.names() == tuple(sorted(KINDS + lp_kinds))
    assert classifiers.polyhedral_names() == tuple(sorted(LINEAR + lp_kinds))
    clf = classifiers.get("mlp", n_classes=3, hidden_layer_sizes=(5,))
    assert isinstance(clf, classifiers.MLPClassifier)
    assert clf.get_params()["hidden_layer_sizes"] == (5,)
    with pytest.raises(ValueError, match="classifier must be one of"):
        classifiers.get("tree")
    with pytest.raises(TypeError):
        classifiers.get("svm", hidden_layer_sizes=(3,))
    with pytest.raises(NotFittedError):
        classifiers.get("logistic").scores(np.zeros((1, 3)))
    assert classifiers.LogisticClassifier.is_linear and not classifiers.SVMClassifier.is_linear


# ------------------------------------------------- agreement, 10^4 points
@pytest.mark.parametrize("kind", KINDS)
def test_casadi_agrees_with_sklearn(kind: str, fitted: dict, points: np.ndarray) -> None:
    clf = fitted[kind]
    ref_scores, ref_pred = sklearn_reference(clf, points)
    ours = clf.scores(points)
    cas = casadi_scores(clf, points)
    present = clf.present_classes_
    assert rel_err(ours, ref_scores, present) < 1e-9
    assert rel_err(cas, ref_scores, present) < 1e-9
    assert rel_err(cas, ours, present) < 1e-9
    pred = clf.predict(points)
    assert np.array_equal(pred, np.argmax(ours, axis=1))
    assert np.array_equal(pred, ref_pred)
    assert np.array_equal(pred, np.argmax(cas, axis=1))
    # every trained mode is predicted somewhere; empty modes never
    assert set(np.unique(pred)) == {0, 1, 3}
    # MX graph gives the same numbers
    cas_mx = casadi_scores(clf, points[:200], "MX")
    assert rel_err(cas_mx, ours[:200], present) < 1e-12


@pytest.mark.parametrize("kind", KINDS)
def test_to_casadi_on_symbols_and_numbers(kind: str, fitted: dict, points: np.ndarray) -> None:
    clf = fitted[kind]
    for sym in (ca.SX, ca.MX):
        x = sym.sym("x", 3)
        s = clf.to_casadi(x)
        assert isinstance(s, sym) and s.shape == (N_CLASSES, 1)
        s_row = clf.to_casadi(x.T)  # a row is accepted
        assert s_row.shape == (N_CLASSES, 1)
    s_num = np.array(clf.to_casadi(ca.DM(points[0]))).ravel()
    np.testing.assert_allclose(s_num, clf.scores(points[:1])[0], rtol=1e-12, atol=1e-12)
    with pytest.raises(DataError):
        clf.to_casadi(ca.SX.sym("x", 4))
    with pytest.raises(TypeError):
        clf.to_casadi(np.zeros(3))


@pytest.mark.parametrize("kind", KINDS)
def test_scores_are_centred_and_empty_modes_constant(
    kind: str, fitted: dict, points: np.ndarray
) -> None:
    clf = fitted[kind]
    s = clf.scores(points)
    present = clf.present_classes_
    total = s[:, present].sum(axis=1)
    np.testing.assert_allclose(total, 0.0, atol=1e-9 * np.abs(s[:, present]).max())
    assert np.all(s[:, present].max(axis=1) >= 0)
    assert np.all(s[:, [2, 4]] == EMPTY_SCORE)
    # Method IV view: the constraint set of mode s equals the region where s is predicted
    pred = clf.predict(points)
    for mode in present:
        others = [j for j in range(N_CLASSES) if j != mode]
        ok = np.all(s[:, [mode]] - s[:, others] > 0, axis=1)
        assert np.array_equal(ok, pred == mode)


# ------------------------------------------------------------ JSON round trip
@pytest.mark.parametrize("kind", KINDS)
def test_json_round_trip_is_exact(kind: str, fitted: dict, points: np.ndarray) -> None:
    clf = fitted[kind]
    d = clf.to_dict()
    assert d["kind"] == kind and d["format_version"] == classifiers.FORMAT_VERSION
    text = json.dumps(d, allow_nan=False)
    back = classifiers.from_dict(json.loads(text))
    assert type(back) is type(clf) and back.estimator_ is None
    assert back.get_params() == clf.get_params()
    assert np.array_equal(back.scores(points), clf.scores(points))
    assert np.array_equal(back.predict(points), clf.predict(points))
    some = points[:500]
    np.testing.assert_array_equal(casadi_scores(back, some), casadi_scores(clf, some))
    # class-specific entry point works too, and the dict survives a second trip
    again = type(clf).from_dict(json.loads(json.dumps(back.to_dict())))
    assert json.dumps(again.to_dict()) == text


# ----------------------------------------------------------- linear scores
@pytest.mark.parametrize("kind", LINEAR)
def test_linear_scores_reproduce_scores(kind: str, fitted: dict, points: np.ndarray) -> None:
    clf = fitted[kind]
    W, b = clf.linear_scores()
    assert W.shape == (N_CLASSES, 3) and b.shape == (N_CLASSES,)
    s = clf.scores(points)
    assert rel_err(points @ W.T + b, s, clf.present_classes_) < 1e-9
    assert np.all(W[[2, 4]] == 0) and np.all(b[[2, 4]] == EMPTY_SCORE)


@pytest.mark.parametrize("kind", ("mlp", "svm"))
def test_linear_scores_refused_for_nonlinear(kind: str, fitted: dict) -> None:
    with pytest.raises(TypeError, match="not linear"):
        fitted[kind].linear_scores()


# ------------------------------------------------ two modes and one mode
@pytest.mark.parametrize("kind", KINDS)
def test_two_trained_modes(kind: str, points: np.ndarray) -> None:
    X, labels = make_data(300, seed=3)
    labels = np.where(labels == 0, 2, 0)  # modes 0 and 2 of 3
    clf = classifiers.get(kind, n_classes=3, random_state=0).fit(X, labels)
    ref_scores, ref_pred = sklearn_reference(clf, points)
    assert rel_err(clf.scores(points), ref_scores, clf.present_classes_) < 1e-9
    assert rel_err(casadi_scores(clf, points), ref_scores, clf.present_classes_) < 1e-9
    assert np.array_equal(clf.predict(points), ref_pred)
    assert set(np.unique(clf.predict(points))) == {0, 2}


@pytest.mark.parametrize("kind", KINDS)
def test_one_trained_mode_is_constant(kind: str, points: np.ndarray) -> None:
    X, _ = make_data(50)
    clf = classifiers.get(kind, random_state=0).fit(X, np.full(50, 1), n_classes=3)
    assert clf.estimator_ is None
    assert np.all(clf.predict(points) == 1)
    expected = np.tile([EMPTY_SCORE, 0.0, EMPTY_SCORE], (len(points), 1))
    assert np.array_equal(clf.scores(points), expected)
    np.testing.assert_array_equal(casadi_scores(clf, points[:100]), expected[:100])
    back = classifiers.from_dict(json.loads(json.dumps(clf.to_dict())))
    assert np.array_equal(back.scores(points), expected)
    if clf.is_linear:
        W, b = clf.linear_scores()
        assert np.all(W == 0) and np.array_equal(b, expected[0])
    # a single sample is enough
    one = classifiers.get(kind).fit(X[:1], [0], n_classes=1)
    assert np.array_equal(one.predict(points[:5]), np.zeros(5, dtype=np.int64))


# ------------------------------------------------------------- tampering
def _tamperings(kind: str) -> list[tuple[str, object]]:
    def drop(key):
        return lambda d: d.pop(key)

    def setv(key, value):
        return lambda d: d.__setitem__(key, value)

    def nan_weight(d):
        d["score_weights"][0][0] = float("nan")

    def inf_mean(d):
        d["mean"][1] = float("inf")

    def short_rows(d):
        d["score_weights"] = d["score_weights"][:-1]

    def ragged(d):
        d["score_weights"][1] = d["score_weights"][1][:-1]

    def string_entry(d):
        d["scale"][0] = "1.0"

    def empty_mode_weight(d):
        d["score_weights"][0][2] = 0.5

    def unknown_param(d):
        d["params"]["colour"] = "red"

    cases = [
        ("missing mean", drop("mean")),
        ("missing kind", drop("kind")),
        ("missing params", drop("params")),
        ("unknown kind", setv("kind", "tree")),
        ("future version", setv("format_version", 2)),
        ("string version", setv("format_version", "1")),
        ("NaN weight", nan_weight),
        ("inf mean", inf_mean),
        ("short weights", short_rows),
        ("ragged weights", ragged),
        ("string in array", string_entry),
        ("negative scale", setv("scale", [-1.0, 1.0, 1.0])),
        ("short mean", setv("mean", [0.0, 1.0])),
        ("n_classes bool", setv("n_classes", True)),
        ("n_classes changed", setv("n_classes", 6)),
        ("n_features zero", setv("n_features", 0)),
        ("present out of range", setv("present_classes", [0, 1, 7])),
        ("present unsorted", setv("present_classes", [1, 0, 3])),
        ("present empty", setv("present_classes", [])),
        ("bias wrong length", setv("score_bias", [0.0, 1.0])),
        ("bias not a list", setv("score_bias", 3.0)),
        ("weight in empty mode", empty_mode_weight),
        ("unknown hyperparameter", unknown_param),
        ("params not a dict", setv("params", [1, 2])),
    ]
    if kind == "mlp":

        def layer_mismatch(d):
            d["hidden_biases"][0] = d["hidden_biases"][0][:-1]

        def wrong_input_dim(d):
            d["hidden_weights"][0] = d["hidden_weights"][0][:-1]

        cases += [
            ("bad activation", setv("activation", "softsign")),
            ("missing layers", drop("hidden_weights")),
            ("layer mismatch", layer_mismatch),
            ("wrong input dim", wrong_input_dim),
            ("bad layer sizes", lambda d: d["params"].__setitem__("hidden_layer_sizes", [-3])),
        ]
    if kind == "svm":

        def sv_dim(d):
            d["support_vectors"] = [row[:-1] for row in d["support_vectors"]]

        cases += [
            ("negative gamma", setv("gamma", -0.5)),
            ("NaN gamma", setv("gamma", float("nan"))),
            ("missing support vectors", drop("support_vectors")),
            ("support vector dim", sv_dim),
        ]
    return cases


@pytest.mark.parametrize("kind", KINDS)
def test_tampered_dicts_are_rejected(kind: str, fitted: dict) -> None:
    good = json.loads(json.dumps(fitted[kind].to_dict()))
    classifiers.from_dict(good)  # the untouched dict loads
    for label, tamper in _tamperings(kind):
        d = copy.deepcopy(good)
        tamper(d)
        with pytest.raises(ModelFileError):
            classifiers.from_dict(d)
            pytest.fail(f"{kind}: {label} was accepted")
    with pytest.raises(ModelFileError, match="mapping"):
        classifiers.from_dict([good])
    other = "svm" if kind != "svm" else "mlp"
    with pytest.raises(ModelFileError, match="kind"):
        classifiers.get(other).from_dict(good)


def test_nan_in_json_text_is_rejected(fitted: dict) -> None:
    text = json.dumps(fitted["logistic"].to_dict()).replace("-1000.0", "NaN", 1)
    with pytest.raises(ModelFileError, match="NaN"):
        classifiers.from_dict(json.loads(text))


# ------------------------------------------------------------- bad inputs
@pytest.mark.parametrize("kind", KINDS)
def test_bad_inputs_are_rejected(kind: str, fitted: dict) -> None:
    X, labels = make_data(60)
    clf = classifiers.get(kind)
    X_nan = X.copy()
    X_nan[3, 1] = np.nan
    with pytest.raises(DataError, match="NaN"):
        clf.fit(X_nan, labels, 5)
    with pytest.raises(DataError, match="2-D"):
        clf.fit(X[:, 0], labels, 5)
    with pytest.raises(DataError, match="1-D"):
        clf.fit(X, labels[:, None], 5)
    with pytest.raises(DataError, match="same number of rows"):
        clf.fit(X, labels[:-1], 5)
    with pytest.raises(DataError, match="0..3"):
        clf.fit(X, labels, 3)  # label 3 present
    with pytest.raises(DataError, match="0..4"):
        clf.fit(X, np.where(labels == 1, -1, labels), 5)
    with pytest.raises(DataError, match="integers"):
        clf.fit(X, labels + 0.5, 5)
    with pytest.raises(DataError, match="at least 1 rows"):
        clf.fit(np.zeros((0, 3)), np.zeros(0), 5)
    with pytest.raises(DataError, match="at least one column"):
        clf.fit(np.zeros((5, 0)), np.zeros(5), 5)
    with pytest.raises(DataError, match="numeric"):
        clf.fit("abc", labels, 5)
    with pytest.raises(ValueError, match="n_classes"):
        clf.fit(X, labels)
    with pytest.raises(ValueError, match="built with"):
        classifiers.get(kind, n_classes=4).fit(X, labels, 5)
    with pytest.raises(TypeError, match="n_classes"):
        clf.fit(X, labels, 4.0)
    with pytest.raises(ValueError, match="n_classes"):
        clf.fit(X, labels, 0)
    fitted_clf = fitted[kind]
    with pytest.raises(DataError, match="3 columns"):
        fitted_clf.predict(np.zeros((4, 2)))
    with pytest.raises(DataError, match="NaN"):
        fitted_clf.scores(np.full((1, 3), np.nan))
    with pytest.raises(DataError, match="2-D"):
        fitted_clf.scores(np.zeros(3))
    assert fitted_clf.scores(np.zeros((0, 3))).shape == (0, N_CLASSES)
    with pytest.raises(ValueError, match="symbol"):
        fitted_clf.casadi_function("DM")


def test_bad_hyperparameters_are_rejected() -> None:
    X, labels = make_data(60)
    with pytest.raises(ValueError, match="activation"):
        classifiers.get("mlp", activation="softsign").fit(X, labels, 5)
    with pytest.raises(ValueError, match="gamma"):
        classifiers.get("svm", gamma=-1.0).fit(X, labels, 5)
    with pytest.raises(ValueError, match="gamma"):
        classifiers.get("svm", gamma="wide").fit(X, labels, 5)


# ------------------------------------------------------------ determinism
@pytest.mark.parametrize("kind", KINDS)
def test_same_seed_same_result(kind: str, fitted: dict) -> None:
    X, labels = make_data()
    again = classifiers.get(kind, random_state=0).fit(X, labels, N_CLASSES)
    assert json.dumps(again.to_dict()) == json.dumps(fitted[kind].to_dict())
    gen = classifiers.get(kind, random_state=np.random.default_rng(5)).fit(X, labels, N_CLASSES)
    gen2 = classifiers.get(kind, random_state=np.random.default_rng(5)).fit(X, labels, N_CLASSES)
    assert np.array_equal(gen.score_weights_, gen2.score_weights_)
    assert gen.to_dict()["params"]["random_state"] is None


def test_different_seed_changes_mlp(fitted: dict) -> None:
    X, labels = make_data()
    other = classifiers.get("mlp", random_state=1).fit(X, labels, N_CLASSES)
    assert not np.array_equal(other.score_weights_, fitted["mlp"].score_weights_)


def test_inputs_not_modified() -> None:
    X, labels = make_data(80)
    X0, l0 = X.copy(), labels.copy()
    classifiers.get("logistic").fit(X, labels, 5)
    assert np.array_equal(X, X0) and np.array_equal(labels, l0)


def test_constant_feature_is_handled() -> None:
    X, labels = make_data(120)
    X[:, 2] = 4.0
    for kind in KINDS:
        clf = classifiers.get(kind, random_state=0).fit(X, labels, 5)
        assert clf.scale_[2] == 1.0
        pts = random_points(500)
        assert rel_err(casadi_scores(clf, pts), clf.scores(pts), clf.present_classes_) < 1e-9


# ---------------------------------------------------------------- regions
def in_regions(regions: list, X: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """Boolean (n, n_modes): whether each point lies in a piece of each mode."""
    out = np.zeros((len(X), len(regions)), dtype=bool)
    for i, pieces in enumerate(regions):
        for H, h in pieces:
            out[:, i] |= np.all(X @ H.T <= h + tol, axis=1)
    return out


@pytest.mark.parametrize("kind", LINEAR)
def test_regions_agree_with_predict(kind: str, fitted: dict, points: np.ndarray) -> None:
    clf = fitted[kind]
    assert clf.is_polyhedral
    regs = clf.regions()
    assert len(regs) == N_CLASSES and regs[2] == [] and regs[4] == []
    for i in (0, 1, 3):
        assert len(regs[i]) == 1
        H, h = regs[i][0]
        assert H.shape == (2, 3) and h.shape == (2,)
    inside = in_regions(regs, points)
    pred = clf.predict(points)
    assert np.array_equal(inside.sum(axis=1), np.ones(len(points)))  # no ties at random points
    assert np.array_equal(np.argmax(inside, axis=1), pred)


@pytest.mark.parametrize("kind", LINEAR)
def test_regions_of_one_mode_is_whole_space(kind: str) -> None:
    X, _ = make_data(50)
    clf = classifiers.get(kind).fit(X, np.full(50, 1), n_classes=3)
    regs = clf.regions()
    assert regs[0] == [] and regs[2] == [] and len(regs[1]) == 1
    H, h = regs[1][0]
    assert H.shape == (0, 3) and h.shape == (0,)


@pytest.mark.parametrize("kind", ("mlp", "svm"))
def test_regions_refused_for_nonpolyhedral(kind: str, fitted: dict) -> None:
    assert not fitted[kind].is_polyhedral
    with pytest.raises(TypeError, match="not polyhedra.*'logistic'"):
        fitted[kind].regions()
    with pytest.raises(TypeError, match="polyhedral"):
        classifiers.get(kind).regions()
    with pytest.raises(NotFittedError):
        classifiers.get("logistic").regions()


@pytest.mark.parametrize("kind", classifiers.names())
def test_sklearn_kinds_train_on_one_blas_thread(kind, monkeypatch):
    """The MLP and logistic kinds train with one BLAS thread, the others as the caller has it (base, "Threads")."""
    from threadpoolctl import threadpool_info, threadpool_limits

    seen = []
    clf = classifiers.get(kind, random_state=0)
    real = clf._fit_estimator

    def spy(*args, **kwargs):
        seen.append([p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"])
        return real(*args, **kwargs)

    monkeypatch.setattr(clf, "_fit_estimator", spy)
    X, labels = make_data()
    with threadpool_limits(limits=2, user_api="blas"):  # what the caller had is not what the fit gets
        before = [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]
        clf.fit(X, labels, n_classes=N_CLASSES)
        after = [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]
    assert len(seen) == 1
    if not seen[0] or max(before) < 2:
        pytest.skip("needs a BLAS library that can run 2 threads")
    assert all(n == 1 for n in seen[0]) == (kind in {"mlp", "logistic"})
    assert after == before  # the caller's limits are restored


def test_audit_edge_cases_of_fitting_and_regions():
    import json

    from pwaopt.classifiers.costs import cost_sensitive_labels, misclassification_weights

    rng = np.random.default_rng(0)
    X = np.column_stack([rng.normal(size=60), np.full(60, 2.0)])
    y = (X[:, 0] > 0).astype(int)
    box = (X.min(0), X.max(0))  # flat in the constant regressor
    for kind in ("logistic", "pairwise", "rlp"):
        c = classifiers.get(kind).fit(X, y, 2)
        R = c.regions(bounds=box)
        assert [len(r) for r in R] == [1, 1]
        for x, m in zip(X, c.predict(X)):  # every point lies in a piece of its mode
            assert any(np.all(H @ x <= h + 1e-9) for H, h in R[m])
        with pytest.raises(DataError, match=r"bounds\[0\] must be a number or have 2 entries"):
            c.regions(bounds=([0, 0, 0], [1, 1, 1]))
    # a feature in tiny units is a feature, not a constant
    x1 = rng.normal(size=(100, 1))
    lab = (x1[:, 0] > 0).astype(int)
    c = classifiers.get("logistic").fit(x1 * 1e-16, lab, 2)
    assert np.mean(c.predict(x1 * 1e-16) == lab) > 0.9
    # weights near the float limit keep their ratios
    w = np.where(lab == 1, 20.0, 1.0)
    P = rng.normal(size=(400, 1))
    share = [classifiers.get("logistic").fit(x1, lab, 2, sample_weight=w * s).predict(P).mean() for s in (1.0, 1e306)]
    assert share[0] == pytest.approx(share[1])
    # magnitudes beyond MAX_ABS_VALUE are refused, numpy scalars are saved as numbers
    with pytest.raises(DataError, match="X"):
        classifiers.get("logistic").fit(np.array([[1e160], [2e160], [3e160], [4e160]]), [0, 0, 1, 1], 2)
    json.dumps(classifiers.get("logistic", n_classes=np.int64(2), C=np.float32(2.0)).fit(x1, lab).to_dict())
    with pytest.raises(TypeError, match="hidden_layer_sizes must be a tuple of positive ints"):
        classifiers.get("mlp", hidden_layer_sizes=5).fit(x1, lab, 2)
    # cost-sensitive labels check X even when there is nothing to weigh
    with pytest.raises(DataError, match="same number of rows"):
        cost_sensitive_labels(np.zeros((3, 2)), np.ones((5, 1)))
    with pytest.raises(DataError, match="X holds"):
        cost_sensitive_labels([[np.nan, 1.0]] * 5, np.ones((5, 1)))
    with pytest.raises(DataError, match="E"):
        misclassification_weights(np.zeros((0, 2)))
