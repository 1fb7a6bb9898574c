"""SmoothPWARX: hard limit, CasADi twin of the numpy loop, conversions, files, bad input."""

from __future__ import annotations

import json
import warnings

import casadi as ca
import numpy as np
import pytest

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning, DataError, ModelFileError
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.smooth import SmoothPWARX, softmax_weights

# a two-mode PWARX with na = nb = 1, modes split by y(t) >= 0 (Classifier II: x~ = [y(t)])
THETA = np.array([[0.5, 1.0, 0.2], [-0.4, 0.8, -0.1]])
W = np.array([[-2.0], [2.0]])
B = np.array([0.0, 0.0])


def _hard(regressor: str = "modified") -> PWARX:
    if regressor == "modified":
        return PWARX.from_parts(THETA, (W, B), 1, 1, "modified")
    return PWARX.from_parts(THETA, (np.hstack([W, np.zeros((2, 1))]), B), 1, 1, "standard")


def _input(n: int = 200, seed: int = 0) -> np.ndarray:
    return po.signals.uniform(n, -1.0, 1.0, random_state=seed)


@pytest.fixture(scope="module")
def mlp_model() -> PWARX:
    plant = po.models.get("nl2")
    u = po.signals.uniform(600, -2.2, 2.2, random_state=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return PWARX(n_models=3, na=2, nb=2, classifier="mlp", random_state=0,
                     classifier_options={"max_iter": 300}).fit(u, plant.simulate(u))


def test_softmax_weights_rows_sum_to_one():
    w = softmax_weights([[1e6, 0.0, -1e6], [0.0, 0.0, 0.0]], 1e-3)
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    np.testing.assert_allclose(w[0], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(w[1], 1 / 3)


@pytest.mark.parametrize("regressor", ["modified", "standard"])
def test_tends_to_hard_model_away_from_boundaries(regressor):
    hard = _hard(regressor)
    u = _input()
    y = hard.simulate(u, [0.3])
    reg = po.arx_regressors(u, y, 1, 1)
    margin = np.abs(reg.X[:, 0]) > 0.05  # |score difference| = 4 |y| > 0.2
    errs = []
    for tau in (1.0, 0.1, 1e-3):
        s = SmoothPWARX.from_pwarx(hard, tau)
        errs.append(np.max(np.abs(s.predict_from_regressors(reg.X)[margin] - hard.predict_from_regressors(reg.X)[margin])))
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-12
    s = SmoothPWARX.from_pwarx(hard, 1e-3)
    np.testing.assert_allclose(s.predict(u, y)[margin.nonzero()[0] + 1], hard.predict(u, y)[margin.nonzero()[0] + 1])


@pytest.mark.slow
def test_mlp_tends_to_hard(mlp_model):
    u = po.signals.input_3_26(150)
    y = po.models.get("nl2").simulate(u)
    reg = po.arx_regressors(u, y, 2, 2)
    s = mlp_model.classifier_.scores(mlp_model.classifier_input(reg.X))
    top = np.sort(s, axis=1)
    away = top[:, -1] - top[:, -2] > 0.1
    sm = SmoothPWARX.from_pwarx(mlp_model, 1e-4)
    np.testing.assert_allclose(sm.predict_from_regressors(reg.X)[away],
                               mlp_model.predict_from_regressors(reg.X)[away], atol=1e-9)


@pytest.mark.parametrize("tau", [1.0, 0.05])
def test_casadi_simulator_equals_numpy_loop(mlp_model, tau):
    sm = SmoothPWARX.from_pwarx(mlp_model, tau)
    u = po.signals.input_3_26(120)
    y_np = sm.simulate(u, [0.1, -0.2])
    y_ca = sm.simulate_casadi(u, [0.1, -0.2])
    np.testing.assert_allclose(y_ca, y_np, rtol=1e-12, atol=1e-12)
    # the one-step graph agrees with the numpy predictor
    f = sm.to_casadi()
    X = np.random.default_rng(0).normal(size=(20, 4))
    got = np.array([float(f(x)[0]) for x in X])
    np.testing.assert_allclose(got, sm.predict_from_regressors(X), rtol=1e-12, atol=1e-12)


def test_simulator_is_differentiable_in_parameters(mlp_model):
    sm = SmoothPWARX.from_pwarx(mlp_model, 0.5)
    u = po.signals.input_3_26(40)
    F = sm.simulator(38)
    p = ca.MX.sym("p", sm.n_parameters)
    x0 = ca.MX.sym("x0", 2)
    out = F(x0, ca.DM(sm.u_lag_matrix(u)), p)[1]
    J = ca.Function("J", [x0, p], [ca.jacobian(ca.sumsqr(out), ca.vertcat(x0, p))])
    p0 = sm.parameters()
    g = np.asarray(J(sm.initial_state([0.1, -0.2]), p0)).ravel()
    # central finite difference along one random direction
    d = np.random.default_rng(1).normal(size=p0.size)
    def cost(pp):
        return float(np.sum(sm.with_parameters(pp).simulate(u, [0.1, -0.2])[2:] ** 2))
    h = 1e-6
    fd = (cost(p0 + h * d) - cost(p0 - h * d)) / (2 * h)
    # with_parameters re-centres the scores, which changes neither weights nor outputs
    assert fd == pytest.approx(float(g[2:] @ d), rel=1e-4)


def test_parameters_round_trip_and_inputs_unchanged(mlp_model):
    sm = SmoothPWARX.from_pwarx(mlp_model, 0.3)
    p = sm.parameters()
    p_copy = p.copy()
    sm2 = sm.with_parameters(p)
    np.testing.assert_array_equal(p, p_copy)
    u = po.signals.input_3_26(60)
    np.testing.assert_allclose(sm2.simulate(u, [0, 0]), sm.simulate(u, [0, 0]), atol=1e-12)
    back = sm.to_pwarx()
    np.testing.assert_allclose(back.simulate(u, [0, 0]), mlp_model.simulate(u, [0, 0]))


def test_save_load_round_trip(tmp_path, mlp_model):
    sm = SmoothPWARX.from_pwarx(mlp_model, 0.25)
    path = tmp_path / "smooth.json"
    sm.save(path)
    back = SmoothPWARX.load(path)
    assert back.temperature == 0.25 and back.classifier_.kind == "mlp"
    u = po.signals.input_3_26(80)
    np.testing.assert_array_equal(back.simulate(u, [0.2, 0.1]), sm.simulate(u, [0.2, 0.1]))
    # the embedded document is a plain PWARX file
    doc = json.loads(path.read_text())
    hard = PWARX.from_dict(doc["pwarx"])
    np.testing.assert_array_equal(hard.theta_, sm.theta_)
    # a plain PWARX file loads with a temperature
    mlp_model.save(tmp_path / "hard.json")
    with pytest.raises(ModelFileError, match="temperature"):
        SmoothPWARX.load(tmp_path / "hard.json")
    sm3 = SmoothPWARX.load(tmp_path / "hard.json", temperature=0.25)
    np.testing.assert_allclose(sm3.simulate(u, [0.2, 0.1]), sm.simulate(u, [0.2, 0.1]))


def test_tampered_file_is_refused(tmp_path):
    sm = SmoothPWARX.from_pwarx(_hard(), 0.5)
    path = tmp_path / "m.json"
    sm.save(path)
    doc = json.loads(path.read_text())
    doc["temperature"] = 0.6
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelFileError, match="checksum"):
        SmoothPWARX.load(path)
    path.write_text("{not json")
    with pytest.raises(ModelFileError, match="JSON"):
        SmoothPWARX.load(path)


def test_bad_inputs():
    hard = _hard()
    with pytest.raises(ValueError, match="temperature"):
        SmoothPWARX.from_pwarx(hard, 0.0)
    with pytest.raises(ValueError, match="temperature"):
        SmoothPWARX.from_pwarx(hard, -1.0)
    with pytest.raises(TypeError, match="PWARX"):
        SmoothPWARX.from_pwarx("model", 1.0)
    sm = SmoothPWARX.from_pwarx(hard, 1.0)
    with pytest.raises(DataError, match="y_init"):
        sm.simulate(_input(20), [0.0, 1.0])
    with pytest.raises(DataError, match="columns"):
        sm.predict_from_regressors(np.zeros((3, 5)))
    with pytest.raises(DataError, match="NaN"):
        sm.simulate(np.array([0.0, np.nan, 1.0]), [0.0])
    with pytest.raises(DataError, match="entries"):
        sm.with_parameters(np.zeros(3))
    with pytest.raises(DataError, match="theta"):
        SmoothPWARX(np.zeros((2, 4)), hard.classifier_, 1, 1)
    with pytest.raises(TypeError, match="Classifier"):
        SmoothPWARX(THETA, (W, B), 1, 1)
