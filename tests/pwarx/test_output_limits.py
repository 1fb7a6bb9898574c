"""Output limits (saturation) of PWARX and SmoothPWARX: clipping, censored fit, files, refinement."""

from __future__ import annotations

import json
import warnings

import casadi as ca
import numpy as np
import pytest

import pwaopt as po
from sklearn.base import clone

from pwaopt._validation import check_limits
from pwaopt.exceptions import ConvergenceWarning, DataError, ModelFileError
from pwaopt.pwarx import PWARX, saturate
from pwaopt.pwarx.model_file import checksum
from pwaopt.pwarx.refine import refine, simulation_cost
from pwaopt.pwarx.smooth import SmoothPWARX

# two modes on y(t) >= 0 (Classifier II, na = nb = 1); the affine parts exceed HI for large u
THETA = np.array([[0.5, 1.0, 0.2], [-0.4, 0.8, -0.1]])
W = np.array([[-2.0], [2.0]])
B = np.array([0.0, 0.0])
HI = 0.6


def _limited(limits=(None, HI)) -> PWARX:
    return PWARX.from_parts(THETA, (W, B), 1, 1, "modified", output_limits=limits)


def _record(n: int = 300, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    u = po.signals.uniform(n, -1.0, 1.0, random_state=seed)
    return u, _limited().simulate(u, [0.0])


def test_saturate_numpy_and_casadi_agree():
    v = np.linspace(-3, 3, 13)
    lim = (-1.0, 2.0)
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [saturate(x, lim)])
    assert np.array_equal(saturate(v, lim), np.clip(v, -1.0, 2.0))
    assert np.allclose([float(f(a)) for a in v], np.clip(v, -1.0, 2.0))
    assert np.array_equal(saturate(v, (-np.inf, np.inf)), v)


def test_predictions_and_free_run_are_clipped():
    u, y = _record()
    free = PWARX.from_parts(THETA, (W, B), 1, 1, "modified").simulate(u, [0.0])
    assert free.max() > HI  # the limit is active on this record
    assert y.max() <= HI and np.any(y == HI)
    model = _limited()
    assert np.nanmax(model.predict(u, free)) <= HI
    F = model.to_casadi()
    X = po.arx_regressors(u, y, 1, 1).X
    assert np.allclose([float(F(x)[0]) for x in X], model.predict_from_regressors(X))


def test_targets_beyond_the_limits_are_reported():
    u, y = _record(300)  # saturated at HI: every target at or below it, none beyond
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        PWARX(n_models=2, na=1, nb=1, classifier="logistic", refinement="none", output_limits=(None, HI)).fit(u, y)
    n_beyond = int(np.sum(po.arx_regressors(u, y, 1, 1).Y > 0.5))
    with pytest.warns(UserWarning, match=rf"^{n_beyond} of 299 targets lie beyond output_limits=\(None, 0.5\)"):
        PWARX(n_models=2, na=1, nb=1, classifier="logistic", refinement="none", output_limits=(None, 0.5)).fit(u, y)


def test_fit_leaves_censored_targets_out():
    u, y = _record(2000)
    model = PWARX(n_models=2, na=1, nb=1, classifier="logistic", random_state=0,
                  output_limits=(None, HI)).fit(u, y)
    n_in = int(np.sum(po.arx_regressors(u, y, 1, 1).Y < HI))
    assert model.labels_.shape == (n_in,)
    assert po.max_parameter_error(model.theta_, THETA) < 1e-6  # exact from the uncensored samples
    plain = PWARX(n_models=2, na=1, nb=1, classifier="logistic", random_state=0).fit(u, y)
    assert plain.labels_.shape[0] > n_in


def test_smooth_model_carries_limits_both_ways_and_twins_agree():
    smooth = SmoothPWARX.from_pwarx(_limited((-0.5, HI)), 0.05)
    assert smooth.output_limits == (-0.5, HI)
    assert smooth.to_pwarx().output_limits == (-0.5, HI)
    assert smooth.with_parameters(smooth.parameters()).output_limits == (-0.5, HI)
    u, _ = _record(150)
    a, b = smooth.simulate(u, [0.0]), smooth.simulate_casadi(u, [0.0])
    assert np.allclose(a, b, atol=1e-12) and a.max() <= HI and a.min() >= -0.5


def test_files_keep_limits_and_old_files_load(tmp_path):
    model = _limited((None, HI))
    path = tmp_path / "m.json"
    model.save(path)
    assert json.loads(path.read_text())["params"]["output_limits"] == [None, HI]
    back = PWARX.load(path)
    assert back.limits == (-np.inf, HI)
    u, _ = _record(100)
    assert np.array_equal(back.simulate(u, [0.0]), model.simulate(u, [0.0]))
    smooth = SmoothPWARX.from_pwarx(model, 0.1)
    smooth.save(tmp_path / "s.json")
    assert SmoothPWARX.load(tmp_path / "s.json").output_limits == (-np.inf, HI)
    # without limits the entry is not written, so the file is what earlier versions wrote and read
    doc = PWARX.from_parts(THETA, (W, B), 1, 1, "modified").to_dict()
    assert "output_limits" not in doc["params"]
    assert PWARX.from_dict(doc).output_limits is None
    # an explicit null reads as no limits too
    doc["params"]["output_limits"] = None
    del doc["sha256"]
    doc["sha256"] = checksum(doc)
    assert PWARX.from_dict(doc).output_limits is None
    # a SmoothPWARX file around such a document
    env = SmoothPWARX.from_pwarx(PWARX.from_dict(doc), 0.2).to_dict()
    assert SmoothPWARX.from_dict(env).output_limits is None


def test_bad_limits_are_refused():
    for bad, err in (((1.0, 0.0), ValueError), ((np.nan, 1.0), ValueError), (1.0, TypeError),
                     ((0.0,), TypeError), (("a", 1.0), TypeError)):
        with pytest.raises(err):
            _limited(bad)
        with pytest.raises(err):
            PWARX(output_limits=bad).fit(*_record(50))
    for bad in ((True, 1.0), (np.bool_(False), 1.0), (np.inf, 1.0), (0.0, -np.inf), (1.0, 1.0)):
        with pytest.raises((TypeError, ValueError)):
            check_limits(bad, "limits")
        with pytest.raises((TypeError, ValueError)):
            SmoothPWARX(THETA, _limited().classifier_, 1, 1, "modified", output_limits=bad)
    assert check_limits([np.float32(-1), np.int64(2)], "limits") == (-1.0, 2.0)
    assert check_limits((-np.inf, np.inf), "limits") == (-np.inf, np.inf)
    doc = _limited().to_dict()
    for bad in ([2.0, 1.0], "high", [1.0], [True, 10.0], ["a", 1.0]):
        d = json.loads(json.dumps(doc))
        d["params"]["output_limits"] = bad
        del d["sha256"]
        d["sha256"] = checksum(d)
        with pytest.raises(ModelFileError):
            PWARX.from_dict(d)


def test_refinement_of_a_limited_model_recovers_it():
    u, y = _record(300)
    true = SmoothPWARX.from_pwarx(_limited(), 0.05)
    rng = np.random.default_rng(3)
    p = true.parameters()
    start = true.with_parameters(p + 0.05 * rng.standard_normal(p.size) * (np.abs(p) + 0.1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        res = refine(start, u, y, segments=4, reg=0.0, hessian="exact", max_iter=200)
    assert res.model.output_limits == (-np.inf, HI)
    assert res.final_cost <= res.initial_cost
    assert simulation_cost(res.model, u, y) < 1e-3 * simulation_cost(start, u, y)


def test_censored_fit_with_too_few_targets_inside_says_so():
    u, y = _record(100)
    with pytest.raises(DataError, match="strictly inside output_limits"):
        PWARX(n_models=1, na=1, nb=1, output_limits=(None, float(np.min(y[1:])) + 1e-9)).fit(u, y)


def test_limits_survive_clone_and_set_params_and_lower_limit_in_mx_graph():
    est = PWARX(n_models=2, na=1, nb=1, output_limits=(None, HI))
    assert clone(est).output_limits == (None, HI)
    assert est.set_params(output_limits=(-0.2, None)).output_limits == (-0.2, None)
    model = _limited((-0.2, None))
    F = model.to_casadi("MX")
    X = po.arx_regressors(*_record(80), 1, 1).X
    assert np.allclose([float(F(x)[0]) for x in X], model.predict_from_regressors(X))
    assert model.predict_from_regressors(X).min() >= -0.2
