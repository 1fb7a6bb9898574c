"""Tests of the one-step-ahead laws (4.9), (4.10) and of OneStepAhead (Methods I-V, section 4.3).

Models are built from known parts (a hand-made theta and a classifier fitted
on labelled points), so these tests do not depend on the PWARX fit.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from pwaopt import classifiers
from pwaopt.control import OneStepAhead, laws
from pwaopt.control._scores import FastScores
from pwaopt.exceptions import DataError, NotFittedError

# ------------------------------------------------------------------ helpers


@dataclass
class _Parts:
    """Stand-in for PWARX.from_parts when pwaopt.pwarx is not available."""

    theta_: np.ndarray
    classifier_: Any
    na: int
    nb: int
    regressor: str
    n_u_: int = 1


def make_model(theta, clf, na, nb, regressor, n_u=1):
    try:
        from pwaopt.pwarx import PWARX
    except ImportError:  # pragma: no cover - before PWARX lands
        return _Parts(np.asarray(theta, float), clf, na, nb, regressor, n_u)
    return PWARX.from_parts(theta, clf, na, nb, regressor, n_u=n_u)


# NL2-like orders: x = [y(t), y(t-1), u(t), u(t-1)]
THETA3 = np.array(
    [
        [0.5, -0.2, 1.0, 0.8, 0.0],
        [0.2, 0.1, 2.0, 0.4, 0.5],
        [-0.4, 0.3, 0.7, -0.2, -0.3],
    ]
)


def _label3(X):
    """Partition of [y, y1, u, u1]: three regions, non-convex along u."""
    s = X[:, 0] + 0.5 * np.sin(2.0 * X[:, 2]) + 0.3 * X[:, 2] ** 2 - 0.5
    return np.digitize(s, [-0.6, 0.6])


@pytest.fixture(scope="module")
def data3():
    rng = np.random.default_rng(0)
    X = rng.uniform(-2, 2, size=(1500, 4))
    return X, _label3(X)


@pytest.fixture(scope="module")
def mlp_model(data3):
    X, lab = data3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        clf = classifiers.get("mlp", random_state=0, max_iter=400, hidden_layer_sizes=(12,)).fit(X, lab, 3)
    return make_model(THETA3, clf, 2, 2, "standard")


@pytest.fixture(scope="module")
def svm_model(data3):
    X, lab = data3
    clf = classifiers.get("svm", C=10.0).fit(X[:600], lab[:600], 3)
    return make_model(THETA3, clf, 2, 2, "standard")


@pytest.fixture(scope="module")
def linear_model(data3):
    X, _ = data3
    lab = np.digitize(X[:, 0] + X[:, 2] - 0.3 * X[:, 3], [-0.7, 0.7])
    clf = classifiers.get("logistic", C=100.0).fit(X, lab, 3)
    return make_model(THETA3, clf, 2, 2, "standard")


@pytest.fixture(scope="module")
def modified_model(data3):
    X, lab = data3
    Xm = X[:, [0, 1, 3]]
    lab = np.digitize(Xm[:, 0] - Xm[:, 2], [-0.5, 0.5])
    clf = classifiers.get("logistic", C=100.0).fit(Xm, lab, 3)
    return make_model(THETA3, clf, 2, 2, "modified")


def _states(n, seed):
    rng = np.random.default_rng(seed)
    return [
        (rng.uniform(-1.5, 1.5, 2), rng.uniform(-1.5, 1.5, 1), float(rng.uniform(-2, 2)))
        for _ in range(n)
    ]


def _cost(theta_s, y, u_hist, u, r, lam=0.0):
    x = np.array([y[-1], y[-2], u, u_hist[-1], 1.0])
    return (x @ theta_s - r) ** 2 + lam * u * u


def _brute_force(model, y, u_hist, r, margin, lo, hi, lam=0.0, n=40001):
    """Global minimum of (4.12) over all modes on a dense grid."""
    grid = np.linspace(lo, hi, n)
    X = np.column_stack([np.full(n, y[-1]), np.full(n, y[-2]), grid, np.full(n, u_hist[-1])])
    S = model.classifier_.scores(X)
    best = np.inf
    for s in range(S.shape[1]):
        others = np.delete(np.arange(S.shape[1]), s)
        ok = S[:, s] - S[:, others].max(axis=1) >= margin
        if ok.any():
            th = model.theta_[s]
            J = (X @ th[:-1] + th[-1] - r) ** 2 + lam * grid**2
            best = min(best, J[ok].min())
    return best


# ------------------------------------------------------------------ laws


def test_laws_against_hand_computation():
    theta = np.array([0.5, -0.2, 2.0, 0.8, 0.1])
    y_past, u_past, r = np.array([1.0, 0.5]), np.array([0.3]), 1.5
    # e = r - (0.5*1 - 0.2*0.5 + 0.8*0.3 + 0.1) = 0.76
    u = laws.one_step_ahead(theta, y_past, u_past, r, na=2, nb=2)
    assert u == pytest.approx([0.38])
    assert laws.one_step_cost(theta, y_past, u_past, u, r, na=2, nb=2) == pytest.approx(0.0, abs=1e-15)
    u = laws.weighted_one_step_ahead(theta, y_past, u_past, r, na=2, nb=2, lam=0.5)
    assert u == pytest.approx([2.0 * 0.76 / 4.5])
    # (4.10) minimises (4.11)
    grid = np.linspace(-1, 1, 20001)
    J = [laws.one_step_cost(theta, y_past, u_past, g, r, na=2, nb=2, lam=0.5) for g in grid]
    assert abs(grid[int(np.argmin(J))] - u[0]) < 1e-4


def test_laws_other_orders_and_inputs():
    # na=3, nb=1: x = [y(t), y(t-1), y(t-2), u(t)]
    theta = np.array([0.1, 0.2, 0.3, 4.0, -1.0])
    u = laws.one_step_ahead(theta, [1.0, 2.0, 3.0], [], 2.0, na=3, nb=1)
    assert u == pytest.approx([(2.0 - (0.1 + 0.4 + 0.9 - 1.0)) / 4.0])
    # two inputs: b = [1, 2]; u = b e / (b'b + lam)
    theta = np.array([0.5, 1.0, 2.0, 0.0, 0.0, 0.0])  # [a0, b0_1, b0_2, b1_1, b1_2, c]
    u = laws.weighted_one_step_ahead(theta, [1.0], [0.0, 0.0], 3.0, na=1, nb=2, lam=1.0, n_u=2)
    assert u == pytest.approx(np.array([1.0, 2.0]) * 2.5 / 6.0)
    # zero gain: minimum-norm choice
    assert laws.one_step_ahead(np.array([0.5, 0.0, 0.0]), [1.0], [], 1.0, na=1, nb=1) == pytest.approx([0.0])
    with pytest.raises(ValueError, match="no u"):
        laws.split_theta(np.zeros((1, 3)), 2, 0)
    with pytest.raises(ValueError, match="columns"):
        laws.split_theta(np.zeros((1, 4)), 2, 2)


def test_admissible_box_rate_limit():
    lo, hi = laws.admissible_box(np.array([0.5]), np.array([-1.0]), np.array([1.0]), np.array([0.2]))
    assert lo == pytest.approx([0.3]) and hi == pytest.approx([0.7])
    lo, hi = laws.admissible_box(np.array([2.0]), np.array([-1.0]), np.array([1.0]), np.array([0.2]))
    assert lo == pytest.approx([1.0]) and hi == pytest.approx([1.0])


def test_fast_scores_match_classifier(data3, mlp_model, linear_model):
    X, lab = data3
    svm = classifiers.get("svm").fit(X[:300], lab[:300], 3)
    for clf in (mlp_model.classifier_, linear_model.classifier_, svm):
        fast = FastScores(clf)
        assert fast.kind != "generic"
        np.testing.assert_allclose(fast.scores(X[:50]), clf.scores(X[:50]), rtol=1e-9, atol=1e-9)
        line = fast.line(X[0], 2)
        us = np.linspace(-2, 2, 7)
        Xl = np.repeat(X[:1], 7, axis=0)
        Xl[:, 2] = us
        np.testing.assert_allclose(line.at(us), clf.scores(Xl), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(line.at1(0.3), line.at(np.array([0.3]))[0], rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------ methods


def test_method_v_uses_classifier_ii(modified_model):
    ctrl = OneStepAhead(modified_model, method="V", lam=0.1)
    for y, uh, r in _states(10, 1):
        u = ctrl.step(y[::-1], uh, r)
        xm = np.array([y[0], y[1], uh[0]])
        s = int(modified_model.classifier_.predict(xm[None, :])[0])
        assert ctrl.last_step.mode == s
        want = laws.weighted_one_step_ahead(THETA3[s], y, uh, r, na=2, nb=2, lam=0.1)
        assert u == pytest.approx(want[0], rel=1e-12)


def test_method_i_uses_previous_regressor(linear_model):
    ctrl = OneStepAhead(linear_model, method="I")
    y_hist = np.array([0.3, -0.4, 0.9])  # y(t-2), y(t-1), y(t)
    u_hist = np.array([0.2, -0.5])  # u(t-2), u(t-1)
    ctrl.step(y_hist, u_hist, 1.0)
    x_prev = np.array([[-0.4, 0.3, -0.5, 0.2]])  # x(t-1)
    assert ctrl.last_step.mode == int(linear_model.classifier_.predict(x_prev)[0])
    # with too short a history: the mode used last
    ctrl.step(y_hist[1:], u_hist[1:], 1.0)
    assert ctrl.last_step.mode == int(linear_model.classifier_.predict(x_prev)[0])


def test_method_ii_least_cost(linear_model):
    ctrl = OneStepAhead(linear_model, method="II", lam=0.3, u_bounds=(-0.5, 0.5))
    for y, uh, r in _states(10, 2):
        u = ctrl.step(y[::-1], uh, r)
        costs = []
        for s in range(3):
            us = np.clip(laws.weighted_one_step_ahead(THETA3[s], y, uh, r, na=2, nb=2, lam=0.3)[0], -0.5, 0.5)
            costs.append(_cost(THETA3[s], y[::-1], uh, us, r, 0.3))
        assert ctrl.last_step.mode == int(np.argmin(costs))
        assert ctrl.last_step.cost == pytest.approx(min(costs), rel=1e-10, abs=1e-14)
        assert -0.5 <= u <= 0.5


def test_method_iii_first_consistent(mlp_model):
    ctrl = OneStepAhead(mlp_model, method="III", fallback="least-cost")
    n_ok = 0
    for y, uh, r in _states(30, 3):
        u = ctrl.step(y[::-1], uh, r)
        consistent = []
        for s in range(3):
            us = laws.one_step_ahead(THETA3[s], y, uh, r, na=2, nb=2)[0]
            x = np.array([[y[0], y[1], us, uh[0]]])
            consistent.append(int(mlp_model.classifier_.predict(x)[0]) == s)
        if any(consistent):
            n_ok += 1
            assert ctrl.last_step.feasible
            assert ctrl.last_step.mode == consistent.index(True)
        else:
            assert not ctrl.last_step.feasible
        assert np.isfinite(u)
    assert n_ok > 0


def _law_margins(model, theta, y, uh, r, lam=0.0, bounds=(-np.inf, np.inf)):
    """Every mode's clipped law (4.10) and its classifier margin score_s - max_{j != s} score_j."""
    n = theta.shape[0]
    U = np.array([
        np.clip(laws.weighted_one_step_ahead(theta[s], y, uh, r, na=2, nb=2, lam=lam)[0], *bounds)
        for s in range(n)
    ])
    X = np.column_stack([np.full(n, y[0]), np.full(n, y[1]), U, np.full(n, uh[0])])
    S = np.asarray(model.classifier_.scores(X), dtype=float)
    own = S[np.arange(n), np.arange(n)]
    S[np.arange(n), np.arange(n)] = -np.inf
    return U, own - S.max(axis=1)


def test_method_iii_max_margin_fallback(mlp_model):
    # no consistent mode: the mode whose own law fails the classifier check least
    ctrl = OneStepAhead(mlp_model, method="III", lam=0.1, u_bounds=(-2.0, 2.0), fallback="max-margin")
    n_fallback = 0
    for y, uh, r in _states(60, 5):
        u = ctrl.step(y[::-1], uh, r)
        U, margin = _law_margins(mlp_model, THETA3, y, uh, r, lam=0.1, bounds=(-2.0, 2.0))
        info = ctrl.last_step
        assert info.feasible == bool(np.any(margin >= 0))
        if info.feasible:
            assert info.mode == int(np.flatnonzero(margin >= 0)[0])  # first consistent, as the thesis
        else:
            n_fallback += 1
            assert info.mode == int(np.argmax(margin))
            assert np.all(margin < 0)
        assert u == pytest.approx(U[info.mode], abs=1e-12)
    assert n_fallback > 0


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["mlp", "svm"])
@pytest.mark.parametrize("lam", [0.0, 0.2])
def test_method_iv_exact_is_global(request, kind, lam):
    mlp_model = request.getfixturevalue(f"{kind}_model")
    ctrl = OneStepAhead(mlp_model, method="IV", solver="exact", lam=lam, search_range=(-2.5, 2.5))
    every = OneStepAhead(mlp_model, method="IV", solver="exact", lam=lam, search_range=(-2.5, 2.5), prune=False)
    for y, uh, r in _states(25, 4):
        every.step(y[::-1], uh, r)
        u = ctrl.step(y[::-1], uh, r)
        info = ctrl.last_step
        ref = _brute_force(mlp_model, y[::-1], uh, r, ctrl.margin, -2.5, 2.5, lam)
        if not np.isfinite(ref):
            continue
        assert info.feasible
        # the exact solution is admissible: the classifier picks its mode with the margin
        sc = mlp_model.classifier_.scores(np.array([[y[0], y[1], u, uh[0]]]))[0]
        assert sc[info.mode] - np.delete(sc, info.mode).max() >= ctrl.margin - 1e-9
        assert info.cost == pytest.approx(_cost(THETA3[info.mode], y[::-1], uh, u, r, lam), abs=1e-12)
        assert info.cost <= ref + 1e-9
        # branch and bound loses nothing against solving every mode
        assert info.cost <= every.last_step.cost + 1e-9


def test_exact_never_worse_than_ipopt(mlp_model):
    ex = OneStepAhead(mlp_model, method="IV", solver="exact", search_range=(-2.5, 2.5), lam=0.05)
    ip = OneStepAhead(mlp_model, method="IV", solver="ipopt", search_range=(-2.5, 2.5), lam=0.05)
    worse = []
    for y, uh, r in _states(30, 5):
        ex.step(y[::-1], uh, r)
        ip.step(y[::-1], uh, r)
        if ip.last_step.feasible:
            assert ex.last_step.feasible
            worse.append(ex.last_step.cost - ip.last_step.cost)
    assert worse and max(worse) <= 1e-7


def test_exact_intervals_dense_grid(mlp_model):
    """The exact solver's feasible set along u agrees with a dense grid."""
    from pwaopt.control._scores import margins
    from pwaopt.solvers import exact1d

    fast = FastScores(mlp_model.classifier_)
    for y, uh, _ in _states(5, 6):
        x0 = np.array([y[0], y[1], 0.0, uh[0]])
        line = fast.line(x0, 2)
        grid = np.linspace(-2.5, 2.5, 257)
        M = margins(line.at(grid), 1e-3)
        dense = np.linspace(-2.5, 2.5, 50001)
        Md = margins(line.at(dense), 1e-3)
        for s in range(3):
            others = np.delete(np.arange(3), s)

            def f(u, s=s, others=others):
                sc = line.at1(u)
                return float(sc[s] - sc[others].max() - 1e-3)

            iv = exact1d.feasible_intervals(f, grid, M[:, s])
            inside = np.zeros(dense.size, dtype=bool)
            for a, b in iv:
                inside |= (dense >= a) & (dense <= b)
            bad = inside != (Md[:, s] >= 0)
            assert not bad.any() or np.all(np.abs(Md[bad, s]) < 1e-6)


def test_qp_equals_exact_on_linear_classifier(linear_model):
    for lam in (0.0, 0.3):
        kw = dict(method="IV", lam=lam, u_bounds=(-2.0, 2.0))
        ex = OneStepAhead(linear_model, solver="exact", **kw)
        qp = OneStepAhead(linear_model, solver="qp", **kw)
        for y, uh, r in _states(20, 7):
            ue = ex.step(y[::-1], uh, r)
            uq = qp.step(y[::-1], uh, r)
            assert ex.last_step.feasible == qp.last_step.feasible
            if ex.last_step.feasible:
                assert ex.last_step.cost == pytest.approx(qp.last_step.cost, abs=1e-6)
                if lam > 0:
                    assert ue == pytest.approx(uq, abs=1e-5)


def test_infeasible_modes_skipped_and_all_infeasible_flagged(data3):
    X, _ = data3
    # the classifier ignores u(t): for a given y only one mode is reachable
    lab = np.digitize(X[:, 0], [-0.5, 0.5])
    clf = classifiers.get("logistic", C=1000.0).fit(X, lab, 3)
    model = make_model(THETA3, clf, 2, 2, "standard")
    for solver in ("exact", "qp", "ipopt"):
        ctrl = OneStepAhead(model, method="IV", solver=solver, u_bounds=(-3, 3))
        for y0 in (-1.5, 0.0, 1.5):
            ctrl.step([0.2, y0], [0.1], 0.5)
            assert ctrl.last_step.feasible
            assert ctrl.last_step.mode == int(clf.predict(np.array([[y0, 0.2, 0.0, 0.1]]))[0])
    # all infeasible: an unreachable margin -> fallback rule, flagged, finite
    for fallback in ("V-rule", "least-cost", "previous", "max-margin"):
        for solver in ("exact", "qp"):
            ctrl = OneStepAhead(model, method="IV", solver=solver, margin=1e4, u_bounds=(-3, 3), fallback=fallback)
            u = ctrl.step([0.3, 0.2, 1.0], [0.4, 0.1], 0.5)
            info = ctrl.last_step
            assert not info.feasible and np.isfinite(u)
            if fallback == "V-rule":
                assert info.mode == int(clf.predict(np.array([[1.0, 0.2, 0.1, 0.1]]))[0])
            elif fallback == "previous":
                assert info.mode == int(clf.predict(np.array([[0.2, 0.3, 0.1, 0.4]]))[0])
            elif fallback == "max-margin":
                _, margin = _law_margins(model, THETA3, np.array([1.0, 0.2]), np.array([0.1]), 0.5, bounds=(-3, 3))
                assert info.mode == int(np.argmax(margin))
            want = np.clip(laws.one_step_ahead(THETA3[info.mode], [1.0, 0.2], [0.1], 0.5, na=2, nb=2)[0], -3, 3)
            assert u == pytest.approx(want)


@pytest.mark.parametrize("method", ["I", "II", "III", "IV", "V"])
def test_bounds_and_rate_limits(method, mlp_model, modified_model):
    model = modified_model if method == "V" else mlp_model
    ctrl = OneStepAhead(model, method=method, lam=0.0, u_bounds=(-0.8, 0.6), rate_limit=0.25)
    rng = np.random.default_rng(8)
    u_prev = 0.0
    y = [0.0, 0.0]
    for _ in range(40):
        r = float(rng.uniform(-3, 3))
        u = ctrl.step(y, [u_prev], r)
        assert -0.8 - 1e-12 <= u <= 0.6 + 1e-12
        assert abs(u - u_prev) <= 0.25 + 1e-12
        y = [y[1], float(rng.uniform(-1, 1))]
        u_prev = u


def test_multi_input_qp_and_ipopt():
    rng = np.random.default_rng(9)
    X = rng.uniform(-2, 2, size=(800, 3))  # x = [y(t), u1(t), u2(t)], na=1, nb=1, n_u=2
    lab = (X[:, 0] + X[:, 1] - X[:, 2] > 0).astype(int)
    clf = classifiers.get("logistic", C=100.0).fit(X, lab, 2)
    theta = np.array([[0.5, 1.0, 0.5, 0.0], [0.2, -0.5, 2.0, 0.3]])
    model = make_model(theta, clf, 1, 1, "standard", n_u=2)
    qp = OneStepAhead(model, method="IV", solver="qp", lam=0.1, u_bounds=(-1.0, 1.0))
    ip = OneStepAhead(model, method="IV", solver="ipopt", lam=0.1, u_bounds=(-1.0, 1.0))
    for _ in range(10):
        y, r = [float(rng.uniform(-1, 1))], float(rng.uniform(-1, 1))
        uq = qp.step(y, np.empty((0, 2)), r)
        ui = ip.step(y, np.empty((0, 2)), r)
        assert uq.shape == (2,) and np.all(np.abs(uq) <= 1 + 1e-9)
        assert qp.last_step.cost <= ip.last_step.cost + 1e-6
        assert np.all(np.isfinite(ui))
    with pytest.raises(ValueError, match="single input"):
        OneStepAhead(model, method="IV", solver="exact")


# ------------------------------------------------------------------ bad input


def test_bad_inputs(mlp_model, modified_model):
    with pytest.raises(TypeError, match="fitted pwaopt.PWARX"):
        OneStepAhead(np.zeros((2, 5)))
    with pytest.raises(TypeError, match="fitted pwaopt.PWARX"):
        OneStepAhead({"theta_": THETA3})
    try:
        from pwaopt.pwarx import PWARX
    except ImportError:  # pragma: no cover
        pass
    else:
        with pytest.raises(NotFittedError):
            OneStepAhead(PWARX(n_models=2))
    with pytest.raises(ValueError, match="method must be one of"):
        OneStepAhead(mlp_model, method="VI")
    with pytest.raises(ValueError, match="solver must be one of"):
        OneStepAhead(mlp_model, solver="cplex")
    with pytest.raises(ValueError, match="Method V needs a Classifier II"):
        OneStepAhead(mlp_model, method="V")
    with pytest.raises(ValueError, match="regressor='standard'"):
        OneStepAhead(modified_model, method="IV")
    with pytest.raises(ValueError, match="polyhedral"):
        OneStepAhead(mlp_model, method="IV", solver="qp")
    with pytest.raises(ValueError, match="lam"):
        OneStepAhead(mlp_model, lam=-1.0)
    with pytest.raises(ValueError, match="rate_limit"):
        OneStepAhead(mlp_model, rate_limit=0.0)
    with pytest.raises(ValueError, match="u_bounds"):
        OneStepAhead(mlp_model, u_bounds=(1.0, -1.0))
    ctrl = OneStepAhead(mlp_model, method="IV")
    with pytest.raises(DataError, match="r_next"):
        ctrl.step([0.0, 0.0], [0.0], float("nan"))
    with pytest.raises(DataError, match="finite"):
        ctrl.step([np.nan, 0.0], [0.0], 1.0)
    with pytest.raises(DataError, match="y_history needs at least"):
        ctrl.step([0.0], [0.0], 1.0)
    with pytest.raises(DataError, match="u_history needs at least"):
        ctrl.step([0.0, 0.0], [], 1.0)


def test_step_returns_float_and_reset(mlp_model):
    ctrl = OneStepAhead(mlp_model, method="IV", solver="ipopt", search_range=(-2, 2))
    u = ctrl.step([0.1, 0.2], [0.0], 0.5)
    assert isinstance(u, float)
    assert ctrl.last_step is not None and ctrl.search.warm
    ctrl.reset()
    assert ctrl.last_step is None and not ctrl.search.warm
    assert "IV" in repr(ctrl)


def test_method_iv_on_affine_scores_needs_a_search_range():
    # (W, b) scores carry no training statistics: no default range of u(t) to search
    W = np.array([[1.0, 0.0, 0.5, 0.0], [-1.0, 0.0, -0.5, 0.0], [0.0, 0.0, 0.0, 0.0]])
    model = make_model(THETA3, (W, np.zeros(3)), 2, 2, "standard")
    with pytest.raises(ValueError, match="no training statistics.*give search_range or finite u_bounds"):
        OneStepAhead(model, method="IV")
    for kw in ({"search_range": (-3.0, 3.0)}, {"u_bounds": (-3.0, 3.0)}):
        ctrl = OneStepAhead(model, method="IV", **kw)
        np.testing.assert_array_equal(np.ravel(ctrl.search.search_range), [-3.0, 3.0])
    OneStepAhead(model, method="III")  # the other methods search nothing


def test_every_history_entry_a_step_reads_must_be_finite():
    # nb = 1: x(t) holds no input, yet the rate limit reads u(t-1)
    th = np.array([[0.5, -0.2, 1.0, 0.0], [0.2, 0.1, 2.0, 0.5]])
    m1 = make_model(th, (np.array([[0.0, 0, 0], [1.0, 0, 1]]), np.zeros(2)), 2, 1, "standard")
    ctrl = OneStepAhead(m1, "II", u_bounds=(-5, 5), rate_limit=0.5)
    for bad in (np.nan, np.inf):
        with pytest.raises(DataError, match="last 1 inputs of u_history must be finite"):
            ctrl.step([0.3, 0.1], [bad], 1.0)
    # Method I reads x(t-1): y(t-na) and u(t-nb) beyond x(t)
    TH = np.array([[0.5, -0.2, 1.0, 0.8, 0.0], [0.2, 0.1, 2.0, 0.4, 0.5]])
    m = make_model(TH, (np.array([[0.0, 0, 0, 0], [1.0, 0, 1, 0]]), np.zeros(2)), 2, 2, "standard")
    ctrl = OneStepAhead(m, "I")
    ctrl.step([0.0, 0.3, 0.1], [0.0, 0.2], 1.0)
    with pytest.raises(DataError, match="last 3 outputs of y_history"):
        ctrl.step([np.nan, 0.3, 0.1], [0.0, 0.2], 1.0)
    with pytest.raises(DataError, match="last 2 inputs of u_history"):
        ctrl.step([0.0, 0.3, 0.1], [np.nan, 0.2], 1.0)
    ctrl.step([np.nan, 0.0, 0.3, 0.1], [np.nan, 0.0, 0.2], 1.0)  # older entries are not read


def test_rate_limit_of_the_wrong_length_is_named():
    TH = np.array([[0.5, -0.2, 1.0, 0.8, 0.0], [0.2, 0.1, 2.0, 0.4, 0.5]])
    m = make_model(TH, (np.array([[0.0, 0, 0, 0], [1.0, 0, 1, 0]]), np.zeros(2)), 2, 2, "standard")
    with pytest.raises(ValueError, match=r"rate_limit must be a number or one entry per input \(1\)"):
        OneStepAhead(m, "II", rate_limit=[0.1, 0.2])


@pytest.mark.parametrize("solver", ["exact", "qp", "ipopt"])
def test_method_iv_without_output_lags(solver):
    # na = 0, nb = 1: x(t) = [u(t)]; every solver builds and steps
    m0 = make_model(np.array([[1.0, 0.1], [2.0, 0.0]]), (np.array([[0.0], [1.0]]), np.zeros(2)), 0, 1, "standard")
    u = OneStepAhead(m0, "IV", solver, u_bounds=(-5, 5)).step([], [], 1.0)
    assert u == pytest.approx(0.5, abs=1e-6)  # mode 1 (u > 0): 2 u = 1


def test_minor_argument_checks_of_the_laws_and_controllers():
    from pwaopt.control import PID

    theta = np.array([0.5, -0.2, 1.0, 0.8, 0.0])
    for f in (lambda lam: laws.weighted_one_step_ahead(theta, [0.1, 0.2], [0.0], 1.0, na=2, nb=2, lam=lam),
              lambda lam: laws.one_step_cost(theta, [0.1, 0.2], [0.0], [1.0], 1.0, na=2, nb=2, lam=lam)):
        with pytest.raises(ValueError, match="lam"):
            f(-0.5)
        with pytest.raises(ValueError, match="lam"):
            f(float("nan"))
    with pytest.raises(TypeError, match="preview must be True or False"):
        PID(1.0, preview="no")
    TH = np.array([[0.5, -0.2, 1.0, 0.8, 0.0], [0.2, 0.1, 2.0, 0.4, 0.5]])
    m = make_model(TH, (np.array([[0.0, 0, 0, 0], [1.0, 0, 1, 0]]), np.zeros(2)), 2, 2, "standard")
    with pytest.raises(DataError, match="r_next must be a number, got True"):
        OneStepAhead(m, "II").step([0.0, 0.1], [0.0], True)
