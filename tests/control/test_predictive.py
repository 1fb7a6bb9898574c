"""PredictiveControl and OracleNMPC: H = 1 is Method IV, exact solvers agree, NLPs, fallbacks and bad input."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import pwaopt as po
from pwaopt.control import OneStepAhead, closed_loop
from pwaopt.control.predictive import PredictiveControl
from pwaopt.control.shooting import OracleNMPC
from pwaopt.exceptions import DataError

UB = (-1.5, 1.5)
DU = 0.5


def _fit(classifier: str, regressor: str = "standard", n_models: int = 3) -> po.PWARX:
    plant = po.models.get("nl2")
    u = po.signals.uniform(801, -1.5, 1.5, random_state=1)
    opts = {"C": 100.0} if classifier == "logistic" else {"hidden_layer_sizes": (6,), "max_iter": 60}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", po.exceptions.ConvergenceWarning)
        return po.PWARX(n_models=n_models, na=2, nb=2, classifier=classifier, regressor=regressor,
                        classifier_options=opts, method_options={"n_init": 2}, random_state=0).fit(u, plant.simulate(u))


@pytest.fixture(scope="module")
def model() -> po.PWARX:
    return _fit("logistic")


@pytest.fixture(scope="module")
def mlp_model() -> po.PWARX:
    return _fit("mlp")


class _Shadow:
    """Applies the lead's input; the others solve the same problems."""

    def __init__(self, lead, others):
        self.lead, self.others = lead, others
        self.history_length = max(c.history_length for c in [lead, *others])
        self.rows: list[list] = []
        self.inputs: list[tuple] = []

    def reset(self):
        self.lead.reset()
        for c in self.others:
            c.reset()

    @property
    def last_step(self):
        return self.lead.last_step

    def step(self, y, u, r):
        out = self.lead.step(y, u, r)
        row = [self.lead.last_step]
        for c in self.others:
            c.step(y, u, r)
            row.append(c.last_step)
        self.rows.append(row)
        self.inputs.append((np.array(y), np.array(u), r))
        return out


def test_horizon_one_is_method_iv(model):
    """H = 1 with the quadratic cost is Method IV's (4.11)-(4.12): same cost at every step of a closed loop."""
    ref = po.signals.reference_4_21(60)
    lead = OneStepAhead(model, method="IV", solver="exact", u_bounds=UB, rate_limit=DU)
    qp = OneStepAhead(model, method="IV", solver="qp", u_bounds=UB, rate_limit=DU)
    enum = PredictiveControl(model, horizon=1, solver="enumerate", u_bounds=UB, rate_limit=DU)
    miqp = PredictiveControl(model, horizon=1, solver="miqp", u_bounds=UB, rate_limit=DU)
    milp = PredictiveControl(model, horizon=1, solver="milp", u_bounds=UB, rate_limit=DU)
    sh = _Shadow(lead, [qp, enum, miqp, milp])
    closed_loop(po.models.get("nl2"), sh, ref)
    iv = np.array([r[0].cost for r in sh.rows])
    for k, name in ((1, "qp"), (2, "enumerate"), (3, "miqp")):
        other = np.array([r[k].cost for r in sh.rows])
        assert np.max(np.abs(other - iv)) < 1e-6, name
        assert all(r[k].feasible for r in sh.rows)
    # lambda = 0: the 1-norm minimiser is the quadratic one, so the MILP's cost is sqrt of Method IV's
    l1 = np.array([r[4].cost for r in sh.rows])
    assert np.max(np.abs(l1 ** 2 - iv)) < 1e-6
    assert all(r[2].optimal and r[2].gap == 0.0 for r in sh.rows)


def test_exact_solvers_agree_over_a_horizon(model):
    ref = po.signals.reference_4_21(25)
    kw = {"u_bounds": UB, "rate_limit": DU, "preview": ref, "rho": 0.1}
    lead = PredictiveControl(model, horizon=3, solver="enumerate", **kw)
    miqp = PredictiveControl(model, horizon=3, solver="miqp", **kw)
    milp = PredictiveControl(model, horizon=3, solver="milp", **kw)
    sh = _Shadow(lead, [miqp, milp])
    res = closed_loop(po.models.get("nl2"), sh, ref)
    assert res.n_infeasible == 0
    for t, ((a, b, c), (y, u, _)) in enumerate(zip(sh.rows, sh.inputs)):
        preview = ref[np.minimum(t + 1 + np.arange(3), ref.size - 1)]
        assert a.optimal and c.optimal and c.gap <= 1e-6
        assert a.cost == pytest.approx(lead.plan_cost(y, u, a.plan_u, preview), abs=1e-8)
        if b.feasible:  # Bonmin may fail on a step (then its fallback is flagged)
            assert abs(lead.plan_cost(y, u, b.plan_u, preview) - a.cost) < 1e-6
        assert np.all(np.abs(np.diff(np.vstack((u[-1:].reshape(1, 1), a.plan_u)), axis=0)) <= DU + 1e-9)
        assert np.all(a.plan_u >= UB[0] - 1e-9) and np.all(a.plan_u <= UB[1] + 1e-9)


def test_enumerate_cost_is_the_plan_cost(model):
    ctrl = PredictiveControl(model, horizon=4, solver="enumerate", u_bounds=UB, rate_limit=DU, lam=0.01, rho=0.2)
    y, u, r = np.array([0.2, -0.1]), np.array([0.3]), np.array([0.5, 0.8, 1.0, 0.7])
    ctrl.step(y, u, r)
    info = ctrl.last_step
    assert info.feasible and info.optimal and info.plan_u.shape == (4, 1)
    assert info.cost == pytest.approx(ctrl.plan_cost(y, u, info.plan_u, r), abs=1e-8)
    # predictions follow the hard model with the modes the classifier picks
    assert np.all(info.plan_modes >= 0)


@pytest.mark.parametrize("solver", ["fatrop", "sqp", "ipopt"])
def test_nlp_solvers_track_and_agree(model, solver):
    ref = po.signals.reference_4_21(30)
    ctrl = PredictiveControl(model, horizon=5, solver=solver, u_bounds=UB, rate_limit=DU, preview=ref)
    res = closed_loop(po.models.get("nl2"), ctrl, ref)
    assert np.all(np.isfinite(res.u)) and res.n_infeasible <= 3
    assert np.all(np.abs(np.diff(res.u)) <= DU + 1e-6)
    iv = closed_loop(po.models.get("nl2"), OneStepAhead(model, method="IV", u_bounds=UB, rate_limit=DU), ref)
    assert res.tracking_error_variance() < iv.tracking_error_variance()


def test_nlp_same_problem_same_answer(model):
    """FATROP, sqpmethod and IPOPT solve the same smooth-model NLP: same plan from the same start."""
    y, u, r = np.array([0.2, -0.1]), np.array([0.3]), np.array([0.5, 0.8, 1.0, 0.7, 0.2])
    costs = []
    for solver in ("fatrop", "sqp", "ipopt"):
        c = PredictiveControl(model, horizon=5, solver=solver, u_bounds=UB, rate_limit=DU)
        c.step(y, u, r)
        assert c.last_step.success
        costs.append(c.last_step.cost)
    assert max(costs) - min(costs) < 1e-5


@pytest.mark.slow
def test_hard_gating_with_an_mlp_classifier(mlp_model):
    ctrl = PredictiveControl(mlp_model, horizon=3, solver="ipopt", gating="hard", u_bounds=UB, rate_limit=DU)
    out = ctrl.step(np.array([0.1, 0.0]), np.array([0.0]), 0.4)
    assert np.isfinite(out)
    info = ctrl.last_step
    if info.feasible:  # the classifier constraint holds along the plan
        from pwaopt.control._horizon import StepData
        data = StepData(np.array([0.0, 0.1]), np.array([[0.0]]), np.array([0.0]), np.full(3, 0.4))
        assert np.all(ctrl.hm.margins(data, info.plan_u, ctrl.margin) >= -1e-6)


def test_miqp_prints_nothing(model, capfd):
    """Bonmin's NLP log (NLP0012I / NLP0014I lines) goes to file descriptor 1 whatever its log options say."""
    ctrl = PredictiveControl(model, horizon=3, solver="miqp", u_bounds=UB, rate_limit=DU)
    capfd.readouterr()
    ctrl.step(np.array([0.2, -0.1]), np.array([0.3]), np.array([0.5, 0.8, 1.0]))
    assert ctrl.last_step.success
    out, err = capfd.readouterr()
    assert out == "" and "NLP00" not in err


@pytest.mark.parametrize("horizon", [2, 3])
def test_hard_gating_is_feasible_from_its_own_warm_start(model, horizon):
    """The fixed-mode NLP of every stage gets that stage's mode: one-hot and disturbance per stage, stage-major
    (they were passed parameter-major, which made 37 of 40 steps infeasible at H = 2)."""
    ref = po.signals.reference_4_21(40)
    ctrl = PredictiveControl(model, horizon=horizon, solver="ipopt", gating="hard", u_bounds=UB, rate_limit=DU)
    res = closed_loop(po.models.get("nl2"), ctrl, ref)
    assert res.n_infeasible == 0


def test_oracle_beats_model_based_control_on_nl2(model):
    ref = po.signals.reference_4_21(40)
    oracle = OracleNMPC(po.models.get("nl2"), horizon=5, u_bounds=UB, rate_limit=DU, preview=ref)
    res = closed_loop(po.models.get("nl2"), oracle, ref)
    iv = closed_loop(po.models.get("nl2"), OneStepAhead(model, method="IV", u_bounds=UB, rate_limit=DU), ref)
    assert res.n_infeasible == 0 and res.tracking_error_variance() < iv.tracking_error_variance()


def test_oracle_tracks_a_plants_smooth_output_by_default():
    """The motor's encoder output is quantised (zero gradient): the oracle tracks its smooth surrogate."""
    motor = po.models.get("dc-motor")
    x = np.array([0.1, 30.0, 5.0, 4.99])
    p = motor.params
    assert float(motor.smooth_output(x)) == pytest.approx((x[2] - x[3]) / (p.velocity_window * p.gear_ratio))
    assert float(OracleNMPC(motor, horizon=2, u_bounds=(0.0, 5.0))._Y(x)) == float(motor.smooth_output(x))
    nl3 = po.models.get("nl3")
    assert nl3.smooth_output is None
    z = np.array([0.3, -0.2])
    assert float(OracleNMPC(nl3, horizon=2)._Y(z)) == float(nl3.h(z)[0])


def test_oracle_replays_a_state_space_plant():
    plant = po.models.get("nl3")
    ref = 0.5 * np.ones(15)
    oracle = OracleNMPC(plant, horizon=4, solver="sqp", u_bounds=(-2, 2), preview=ref)
    res = closed_loop(plant, oracle, ref)
    assert np.all(np.isfinite(res.u)) and abs(res.y[-1] - 0.5) < 0.1


# ------------------------------------------------------------------ bad input, failures, fallbacks
def test_milp_with_a_non_polyhedral_classifier_names_what_to_use(mlp_model):
    with pytest.raises(TypeError, match="polyhedral") as exc:
        PredictiveControl(mlp_model, horizon=3, solver="milp", u_bounds=UB)
    assert "ipopt" in str(exc.value) and "logistic" in str(exc.value)
    with pytest.raises(TypeError, match="polyhedral"):
        PredictiveControl(mlp_model, horizon=3, solver="enumerate", u_bounds=UB)


def test_bad_settings(model):
    with pytest.raises(ValueError, match="lower must be <= upper"):
        PredictiveControl(model, u_bounds=(1.0, -1.0))
    with pytest.raises(ValueError, match="a lower bound of \\+inf or an upper bound of -inf admits no input"):
        OneStepAhead(model, u_bounds=(np.inf, np.inf))
    with pytest.raises(ValueError, match=r"the lower bound must be a number or one entry per input \(1\), got shape \(3,\)"):
        OneStepAhead(model, u_bounds=([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="rate_limit must be positive"):
        PredictiveControl(model, u_bounds=UB, rate_limit=0.0)
    with pytest.raises(ValueError, match="y_bounds"):
        PredictiveControl(model, u_bounds=UB, y_bounds=(2.0, 1.0))
    with pytest.raises(ValueError, match="finite u_bounds"):
        PredictiveControl(model, solver="milp")
    with pytest.raises(ValueError, match="1-norm"):
        PredictiveControl(model, solver="milp", cost="quadratic", u_bounds=UB)
    with pytest.raises(ValueError, match="solver must be one of"):
        PredictiveControl(model, solver="gurobi", u_bounds=UB)
    from pwaopt.exceptions import SizeLimitError
    with pytest.raises(SizeLimitError, match="horizon=1001.*max_horizon="):
        PredictiveControl(model, horizon=1001, solver="ipopt", u_bounds=UB)
    with pytest.raises(SizeLimitError, match="horizon=50.*max_horizon="):
        OracleNMPC(po.models.get("nl2"), horizon=50, max_horizon=10)
    with pytest.raises(ValueError, match="mi_solver is for solver='milp' or 'miqp', not solver='enumerate'"):
        PredictiveControl(model, solver="enumerate", mi_solver="cbc", u_bounds=UB)
    with pytest.raises(ValueError, match="horizon"):
        PredictiveControl(model, horizon=0, u_bounds=UB)
    with pytest.raises(TypeError, match="fitted pwaopt.PWARX"):
        PredictiveControl(np.zeros((3, 5)), u_bounds=UB)


@pytest.mark.parametrize("solver", ["enumerate", "milp", "sqp"])
def test_infeasible_output_bounds_fall_back(model, solver):
    ctrl = PredictiveControl(model, horizon=3, solver=solver, u_bounds=UB, rate_limit=DU, y_bounds=(20.0, 21.0))
    out = ctrl.step(np.array([0.0, 0.0]), np.array([0.0]), 0.5)
    info = ctrl.last_step
    assert np.isfinite(out) and not info.feasible and info.fallback == "method-iv"
    assert np.all(np.isfinite(info.plan_u)) and np.isfinite(info.cost)


@pytest.mark.parametrize("solver", ["enumerate", "milp", "miqp"])
def test_time_out_is_flagged(model, solver):
    ctrl = PredictiveControl(model, horizon=6, solver=solver, u_bounds=UB, rate_limit=DU, time_limit=1e-7,
                             fallback="hold")
    out = ctrl.step(np.array([0.3, 0.1]), np.array([0.2]), 1.0)
    info = ctrl.last_step
    assert np.isfinite(out)
    assert not info.optimal
    if not info.feasible:
        assert info.fallback == "hold" and out == pytest.approx(0.2 + 0.0, abs=DU)


def test_iteration_limit_of_an_nlp_falls_back(model):
    ctrl = PredictiveControl(model, horizon=5, solver="ipopt", u_bounds=UB, rate_limit=DU, max_iter=1)
    out = ctrl.step(np.array([0.3, 0.1]), np.array([0.2]), 1.0)
    assert np.isfinite(out) and not ctrl.last_step.feasible and ctrl.last_step.fallback == "method-iv"


def test_step_input_checks(model):
    ref = np.zeros(10)
    ctrl = PredictiveControl(model, horizon=2, u_bounds=UB, preview=ref)
    with pytest.raises(DataError, match="does not match"):
        ctrl.step(np.zeros(2), np.zeros(1), 0.7)
    with pytest.raises(DataError, match="finite"):
        ctrl.step(np.array([np.nan, 0.0]), np.zeros(1), 0.0)
    with pytest.raises(DataError, match="u_history"):
        ctrl.step(np.zeros(2), np.zeros((1, 2)), 0.0)
    # a preview shorter than the run is named as such, not as a run out of step
    ref = po.signals.reference_4_21(40)
    short = PredictiveControl(model, horizon=3, solver="enumerate", u_bounds=UB, preview=ref[:5])
    with pytest.raises(DataError, match="the preview holds 5 samples but the run needs r\\(5\\)"):
        closed_loop(po.models.get("nl2"), short, ref)



def test_oracle_checks_its_preview_as_the_model_based_controller_does():
    plant = po.models.get("nl3")
    ref = np.linspace(0.1, 0.5, 15)
    oracle = OracleNMPC(plant, horizon=2, solver="sqp", u_bounds=(-2, 2), preview=ref)
    with pytest.raises(DataError, match="does not match"):  # it held the preview silently before
        oracle.step(np.zeros(2), np.zeros(1), 0.7)
    short = OracleNMPC(plant, horizon=2, solver="sqp", u_bounds=(-2, 2), preview=ref[:5])
    with pytest.raises(DataError, match="the preview holds 5 samples but the run needs r\\(5\\)"):
        closed_loop(plant, short, ref)


def test_disturbance_estimate_is_the_last_one_step_error(model):
    ctrl = PredictiveControl(model, horizon=2, u_bounds=UB, disturbance="constant")
    y, u = np.array([0.1, 0.4, 0.3]), np.array([0.2, -0.1])
    ctrl.step(y, u, 0.5)
    x = np.array([0.4, 0.1, -0.1, 0.2])  # x(t-1) = [y(t-1), y(t-2), u(t-1), u(t-2)]
    pred = float(model.predict_from_regressors(x[None, :])[0])
    assert ctrl._d == pytest.approx(0.3 - pred)


def test_multi_piece_regions_margin_zero_is_method_iv():
    """A pairwise partition (a mode is a union of pieces): at margin 0, H = 1 is Method IV; H = 2 solvers agree."""
    plant = po.models.get("nl2")
    u = po.signals.uniform(601, -1.5, 1.5, random_state=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", po.exceptions.ConvergenceWarning)
        m = po.PWARX(n_models=3, na=2, nb=2, classifier="pairwise", regressor="standard", refinement="none",
                     method_options={"n_init": 2}, random_state=0).fit(u, plant.simulate(u))
    assert max(len(p) for p in m.classifier_.regions()) >= 1
    ref = po.signals.reference_4_21(30)
    kw = {"u_bounds": UB, "rate_limit": DU, "margin": 0.0}
    lead = OneStepAhead(m, method="IV", solver="exact", **kw)
    sh = _Shadow(lead, [PredictiveControl(m, horizon=1, solver="enumerate", **kw)])
    closed_loop(plant, sh, ref)
    assert max(abs(a.cost - b.cost) for a, b in sh.rows) < 1e-6
    e2 = PredictiveControl(m, horizon=2, solver="enumerate", **kw)
    q2 = PredictiveControl(m, horizon=2, solver="miqp", **kw)
    sh2 = _Shadow(e2, [q2])
    closed_loop(plant, sh2, ref[:15])
    for t, ((a, b), (y, uu, _)) in enumerate(zip(sh2.rows, sh2.inputs)):
        if b.feasible and b.optimal:
            r = np.full(2, ref[min(t + 1, 14)])  # no preview: r(t+1) held over the horizon
            assert e2.plan_cost(y, uu, b.plan_u, r) == pytest.approx(e2.plan_cost(y, uu, a.plan_u, r), abs=1e-6)


def test_time_out_lower_bound_never_exceeds_the_optimum(monkeypatch):
    import pwaopt.control.enumeration as en

    # three modes chosen by u(t) alone; the optimum lies under a child the deadline can leave unvisited
    theta = np.array([[2.0, 0.1, 1.0], [2.0, 0.1, 0.5], [2.0, 0.1, 0.268]])
    W, b = np.array([[0.0, -1.0], [0.0, 0.0], [0.0, 1.0]]), np.array([-1 / 3, 0.0, -1 / 3])
    mod = po.PWARX.from_parts(theta, (W, b), 1, 1, "standard")
    y, u, r = [0.0], [], [1.0, 1.3]
    exact = PredictiveControl(mod, horizon=2, solver="enumerate", u_bounds=(-1, 1))
    exact.step(y, u, r)
    optimum = exact.last_step.cost

    class Clock:  # every reading advances one tick: the deadline falls after a fixed number of readings
        ticks = 0.0

        def perf_counter(self):
            self.ticks += 1.0
            return self.ticks

    timed_out = 0
    for limit in np.arange(1.5, 40.0, 1.0):
        ctrl = PredictiveControl(mod, horizon=2, solver="enumerate", u_bounds=(-1, 1), time_limit=float(limit))
        monkeypatch.setattr(en, "time", Clock())
        ctrl.step(y, u, r)
        monkeypatch.undo()
        s = ctrl.last_step
        if s.feasible and not s.optimal and np.isfinite(s.gap):
            timed_out += 1
            assert s.cost * (1.0 - s.gap) <= optimum * (1.0 + 1e-9), limit
    assert timed_out > 0


def _two_mode_model():
    theta = np.array([[0.5, 0.1, 1.0, 0.4, 0.1], [0.8, -0.2, 1.2, 0.3, -0.1]])
    return po.PWARX.from_parts(theta, (np.array([[-1.0, 0, 0, 0], [1.0, 0, 0, 0]]), np.zeros(2)), 2, 2, "standard")


def test_shifted_fallback_of_a_one_step_plan_repeats_it():
    c = PredictiveControl(_two_mode_model(), horizon=1, solver="enumerate", u_bounds=(-1, 1), rate_limit=0.1,
                          fallback="shifted")
    first = c.step([0.0, 0.1], [0.0], 0.5)
    assert c.last_step.feasible
    c.step([0.0, 0.1, 0.2], [0.0, 5.0], 0.5)  # u(t-1) out of reach of the bounds: fallback
    assert not c.last_step.feasible and c.last_step.fallback == "shifted"
    assert np.isfinite(first) and -1.0 <= c.last_step.u[0] <= 1.0  # the bounds win over the unreachable rate box


def test_oracle_shifted_fallback_of_a_one_step_plan():
    c = OracleNMPC(po.models.get("nl2"), horizon=1, u_bounds=(-1, 1), rate_limit=0.1, fallback="shifted", n_starts=1)
    c.step([0.0, 0.1], [0.0], 0.5)
    out = c.step([0.0, 0.1, 0.2], [0.0, 5.0], 0.5)
    assert np.isfinite(out) and not c.last_step.feasible


def test_smooth_model_with_hard_gating_predicts_on_the_hard_model():
    from pwaopt.pwarx import SmoothPWARX

    m = _two_mode_model()
    c = PredictiveControl(SmoothPWARX.from_pwarx(m, temperature=1.0), horizon=3, solver="ipopt", gating="hard",
                          u_bounds=(-1, 1))
    out = c.step([0.0, 0.1], [0.0], 0.5)
    s = c.last_step
    assert np.isfinite(out) and s.feasible
    hard = PredictiveControl(m, horizon=3, solver="enumerate", u_bounds=(-1, 1))
    assert s.cost == pytest.approx(hard.plan_cost([0.0, 0.1], [0.0], s.plan_u, 0.5), rel=1e-9)


def test_disturbance_estimate_refuses_a_nan_it_would_keep():
    c = PredictiveControl(_two_mode_model(), horizon=2, u_bounds=(-1, 1), disturbance="constant",
                          disturbance_gain=0.5)
    with pytest.raises(DataError, match="disturbance estimate reads"):
        c.step([np.nan, 0.0, 0.1], [0.0, 0.2], 0.5)
    c.step([0.0, 0.1, 0.2], [0.2, 0.3], 0.5)
    assert np.isfinite(c._d) and c.last_step.feasible


def test_plan_cost_and_oracle_input_checks():
    c = PredictiveControl(_two_mode_model(), horizon=2, u_bounds=(-1, 1))
    with pytest.raises(DataError, match="reference needs at least 1"):
        c.plan_cost([0, 0.1], [0.0], [[0.1], [0.2]], [])
    with pytest.raises(DataError, match="reference"):
        c.plan_cost([0, 0.1], [0.0], [[0.1], [0.2]], np.nan)
    with pytest.raises(DataError, match="plan"):
        c.plan_cost([0, 0.1], [0.0], [[np.nan], [0.2]], 0.5)
    with pytest.raises(DataError, match=r"plan must hold H x n_u = 2 x 1"):
        c.plan_cost([0, 0.1], [0.0], [0.1, 0.2, 0.3], 0.5)
    with pytest.raises(ValueError, match=r"rate_limit must be a number or one entry per input \(1\)"):
        PredictiveControl(_two_mode_model(), horizon=2, u_bounds=(-1, 1), rate_limit=[0.1, 0.2])
    plant = po.models.get("nl2")
    with pytest.raises(DataError, match="u_history must have shape"):
        OracleNMPC(plant, horizon=2, n_starts=1).step([0.0, 0.1], np.array([[0.0, 1.0, 2.0]]), 0.5)
    with pytest.raises(DataError, match="u_init"):
        OracleNMPC(plant, horizon=2, n_starts=1, u_init=np.nan)
    with pytest.raises(DataError, match=r"x0 must have one entry per state \(3\)"):
        OracleNMPC(plant, horizon=2, n_starts=1, x0=np.zeros(4))


# ------------------------------------------------------------------ the predictive-control audit (2026-12-22)
def _audit_model() -> tuple[po.PWARX, np.ndarray, np.ndarray, np.ndarray]:
    """A two-mode model and a step where DAQP's answers of feasible nodes miss FEAS_TOL (default weights)."""
    theta = np.array([[0.2189769952721798, 0.1408562476864118, 0.8719018080885874, 1.2800354743479372,
                       0.04463477611557087],
                      [-0.03755054122895346, -0.29492933725251386, -1.1141684483636585, -1.243576300483575,
                       0.462109328514403]])
    W = np.array([[0.12055844108065161, -0.9238759714091122, 0.01023034178744886, 0.49015712595508387],
                  [-0.1205584410806515, 0.9238759714091123, -0.01023034178744886, -0.4901571259550838]])
    b = np.array([-0.10998297558693604, 0.10998297558693604])
    m = po.PWARX.from_parts(theta, (W, b), 2, 2, "standard")
    return (m, np.array([0.3489579951695582, 0.06673370269082152]), np.array([0.0860165762814676]),
            np.array([-0.18661098343326896, -0.4308741796590595, -0.6277041146797173]))


def test_enumerate_does_not_prune_a_feasible_node_on_daqps_near_miss():
    m, y, u, r = _audit_model()
    costs = {}
    for solver in ("enumerate", "miqp"):
        c = PredictiveControl(m, horizon=3, solver=solver, u_bounds=(-1, 1), rate_limit=0.3)
        c.step(y, u, r)
        assert c.last_step.feasible and c.last_step.optimal
        costs[solver] = c.last_step.cost
    assert costs["enumerate"] == pytest.approx(costs["miqp"], abs=1e-6)  # 4.245 against 0.1172 before


def test_enumerate_agrees_with_milp_feasibility_for_two_inputs():
    """n_u = 2, lam = 0: the cost sees one direction of u, DAQP's answers miss feasibility; none is lost."""
    for trial in range(12):
        rng = np.random.default_rng(trial)
        n = int(rng.integers(2, 4))
        theta = np.c_[rng.uniform(-0.6, 0.6, (n, 1)), rng.uniform(-1.5, 1.5, (n, 2)), rng.uniform(-0.5, 0.5, (n, 1))]
        m = po.PWARX.from_parts(theta, (rng.normal(size=(n, 3)), rng.normal(size=n) * 0.3), 1, 1, "standard", n_u=2)
        h = int(rng.integers(1, 4))
        y0, up, r = rng.uniform(-1, 1), rng.uniform(-0.5, 0.5, 2), rng.uniform(-1, 1, h)
        kw = {"u_bounds": (-1, 1), "rate_limit": 0.4}
        e = PredictiveControl(m, horizon=h, solver="enumerate", **kw)
        e.step([y0], up[None, :], r)
        q = PredictiveControl(m, horizon=h, solver="miqp", **kw)
        q.step([y0], up[None, :], r)
        assert e.last_step.feasible == q.last_step.feasible, trial
        if q.last_step.feasible and q.last_step.optimal:
            assert e.last_step.cost <= e.plan_cost([y0], up[None, :], q.last_step.plan_u, r) + 1e-6, trial


def test_a_plan_on_a_region_boundary_reports_the_models_cost_at_margin_zero():
    """margin 0: the solvers may assume the other mode at a tie; the step reports the classifier's mode and cost."""
    theta = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 2.0]])  # mode 0 for u < 0: y+ = u; mode 1: y+ = u + 2
    m = po.PWARX.from_parts(theta, (np.array([[0.0, -1.0], [0.0, 1.0]]), np.zeros(2)), 1, 1, "standard")
    for solver in ("enumerate", "miqp"):
        c = PredictiveControl(m, horizon=1, solver=solver, u_bounds=(-1, 1), margin=0.0)
        u = c.step([0.0], [], 1.5)
        s = c.last_step
        mode = m.mode(np.array([0.0, u]))
        assert s.plan_modes[0] == mode
        assert s.plan_y[0] == pytest.approx(float(m.predict_from_regressors(np.array([[0.0, u]]))[0]))
        assert s.cost == pytest.approx(c.plan_cost([0.0], [], s.plan_u, [1.5]))
        # the solvers' optimum sits on the boundary u = 0 assuming mode 1; the classifier gives mode 0 there
        assert u == 0.0 and mode == 0 and not s.optimal and "not the classifier's" in s.status


def test_y_bounds_that_no_output_meets_are_refused(model):
    for bounds in ((np.inf, np.inf), (-np.inf, -np.inf)):
        with pytest.raises(ValueError, match="no output lies in"):
            PredictiveControl(model, horizon=2, solver="enumerate", u_bounds=UB, y_bounds=bounds)


def test_a_saturating_model_needs_y_bounds_within_its_limits():
    theta = np.array([[0.5, 1.0, 0.0], [0.5, 1.0, 0.2]])
    m = po.PWARX.from_parts(theta, (np.array([[0.0, -1.0], [0.0, 1.0]]), np.zeros(2)), 1, 1, "standard",
                            output_limits=(None, 1.0))
    with pytest.raises(ValueError, match=r"saturates its output .* give y_bounds within the limits"):
        PredictiveControl(m, horizon=2, solver="enumerate", u_bounds=(-1, 1))
    c = PredictiveControl(m, horizon=2, solver="enumerate", u_bounds=(-1, 1), y_bounds=(-5.0, 1.0))
    c.step([0.0], [0.0], 2.0)
    assert np.all(c.last_step.plan_y <= 1.0 + 1e-9)


def test_hold_fallback_needs_no_method_iv():
    theta = np.array([[0.5, 1.0, 0.0], [0.5, 1.0, 0.2]])
    m = po.PWARX.from_parts(theta, (np.array([[0.0, -1.0], [0.0, 1.0]]), np.zeros(2)), 1, 1, "standard")
    with pytest.raises(ValueError, match="give finite u_bounds, or fallback='hold'"):
        PredictiveControl(m, horizon=2, solver="ipopt", gating="hard")
    c = PredictiveControl(m, horizon=2, solver="ipopt", gating="hard", fallback="hold")
    assert np.isfinite(c.step([0.0], [0.0], 0.5))
    c.reset()


@pytest.mark.parametrize("mi_solver", ["highs", "cbc"])
def test_mixed_integer_time_limits_are_kept(model, mi_solver, capfd):
    """CBC takes the time limit (it answered 'No match for maxSeconds' and ignored it); a HiGHS incumbent at
    the time limit is applied with its gap (it fell back)."""
    ctrl = PredictiveControl(model, horizon=10, solver="milp", mi_solver=mi_solver, u_bounds=UB, rate_limit=DU,
                             time_limit=0.05, fallback="hold")
    ctrl.step(np.array([0.3, 0.1]), np.array([0.2]), 4.0)
    assert "No match" not in capfd.readouterr().out
    s = ctrl.last_step
    if s.feasible:
        assert s.fallback is None and (s.optimal or s.gap > 0)
    else:
        assert s.fallback == "hold"


def test_a_highs_incumbent_at_the_time_limit_is_applied_with_its_gap(model, monkeypatch):
    """HiGHS's own report of a time limit with an incumbent (forced here, so the test does not hang on the clock)."""
    import pwaopt.control.mixed_integer as mi

    real = mi.solver_stats

    def at_time_limit(solver):
        stats = dict(real(solver))
        if "mip_gap" in stats or stats.get("return_status") in ("Optimal", "Time limit reached"):
            stats.update(return_status="Time limit reached", success=False, mip_gap=0.25)
        return stats

    monkeypatch.setattr(mi, "solver_stats", at_time_limit)
    ctrl = PredictiveControl(model, horizon=3, solver="milp", u_bounds=UB, rate_limit=DU, fallback="hold")
    ctrl.step(np.array([0.3, 0.1]), np.array([0.2]), 1.0)
    s = ctrl.last_step
    assert s.feasible and s.fallback is None and not s.optimal and s.gap == pytest.approx(0.25)


def test_an_enumeration_beyond_its_memory_estimate_is_refused_before_allocating():
    from pwaopt.control.enumeration import levels_memory
    from pwaopt.exceptions import SizeLimitError

    theta = np.array([[0.5, 1.0, 0.0], [0.5, 1.0, 0.2]])
    m = po.PWARX.from_parts(theta, (np.array([[0.0, -1.0], [0.0, 1.0]]), np.zeros(2)), 1, 1, "standard")
    assert levels_memory(300, 1, 1, True) == pytest.approx(1.18e9, rel=0.01)  # 1.1 GB resident, measured
    with pytest.raises(SizeLimitError, match=r"horizon 1000 .* exceeds the limit of 4 GB; raise it with max_memory"):
        PredictiveControl(m, horizon=1000, solver="enumerate", u_bounds=(-1, 1))
    with pytest.raises(SizeLimitError, match="horizon 20"):
        PredictiveControl(m, horizon=20, solver="enumerate", u_bounds=(-1, 1), max_memory=1e3)
    PredictiveControl(m, horizon=1000, solver="milp", u_bounds=(-1, 1))  # sparse: no such estimate


def test_a_preview_longer_than_the_run_is_named_at_the_last_step():
    theta = np.array([[0.5, 1.0, 0.0], [0.5, 1.0, 0.2]])
    m = po.PWARX.from_parts(theta, (np.array([[0.0, -1.0], [0.0, 1.0]]), np.zeros(2)), 1, 1, "standard")
    ref = np.sin(np.arange(20) / 3)
    ctrl = PredictiveControl(m, horizon=3, solver="enumerate", u_bounds=(-1, 1), preview=ref)
    for t in range(9):
        ctrl.step([0.0], [0.0], ref[t + 1])
    with pytest.raises(DataError, match=r"repeats r\(9\): either the run ends here"):
        ctrl.step([0.0], [0.0], ref[9])
