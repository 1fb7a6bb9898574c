"""Size guards (models vs samples, memory, steps, N^p sequences) and the divergence rule of closed loops."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

import pwaopt as po
from pwaopt._validation import (
    as_array,
    as_signal,
    check_limit,
    check_samples_per_model,
    divergence_bound,
    first_divergence,
)
from pwaopt.control.closed_loop import closed_loop
from pwaopt.exceptions import DataError, DivergenceWarning, SizeLimitError
from pwaopt.identification.switched_ls import memory_estimate
from pwaopt.limits import DIVERGENCE_FACTOR, MAX_SEQUENCES, MAX_STEPS


# --------------------------------------------------------------------------- models vs samples
@pytest.mark.parametrize("method", ["lgm", "lhm"])
@pytest.mark.parametrize("n_models", [200, 10**6])
def test_more_parameters_than_samples_per_model_is_refused(method, n_models):
    rng = np.random.default_rng(0)
    Phi, Y = rng.normal(size=(99, 5)), rng.normal(size=99)
    with pytest.raises(DataError, match=re.escape(
            f"Phi has 99 samples for n_models={n_models} models of 5 parameters each")) as info:
        getattr(po, method)(Phi, Y, n_models=n_models)
    assert "need at least" in str(info.value) and "at most 19 model(s)" in str(info.value)


def test_exactly_enough_samples_per_model_is_accepted():
    rng = np.random.default_rng(1)
    Phi, Y = rng.normal(size=(20, 5)), rng.normal(size=20)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = po.lhm(Phi, Y, n_models=4, n_init=1, max_iter=2)
    assert fit.theta.shape == (4, 5)
    with pytest.raises(DataError, match="need at least 20 samples"):
        check_samples_per_model(19, 4, 5)


@pytest.mark.parametrize("T", [20, 21])
def test_too_short_a_record_names_the_samples_it_needs(T):
    # PWARX(4, 2, 2): 4 models of 5 parameters need 20 regressor rows; the first max(na, nb) = 2 samples give none
    rng = np.random.default_rng(3)
    u = rng.uniform(-1, 1, 22)
    y = np.sin(np.cumsum(u))
    with pytest.raises(DataError, match=re.escape(
            f"u and y give {T - 2} regressor rows for n_models=4 models of 5 parameters each")) as info:
        po.PWARX(4, 2, 2).fit(u[:T], y[:T])
    assert "need at least 20 regressor rows from at least 22 samples" in str(info.value)
    assert "at most 3 model(s)" in str(info.value)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        po.PWARX(4, 2, 2, refinement="none").fit(u, y)  # 22 samples are enough


def test_memory_estimate_over_the_limit_is_refused_and_the_limit_can_be_raised():
    rng = np.random.default_rng(2)
    Phi, Y = rng.normal(size=(4000, 3)), rng.normal(size=4000)
    need = memory_estimate(4000, 40, 3, n_init=1)
    with pytest.raises(SizeLimitError, match=r"memory estimate .* exceeds the limit of 1 kB; raise it with max_memory"):
        po.lgm(Phi, Y, n_models=40, n_init=1, max_iter=1, max_memory=1e3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        po.lgm(Phi, Y, n_models=40, n_init=1, max_iter=1, max_memory=need)  # at the limit: accepted
    assert need == 8.0 * (4 * 40 * 4000 + 3 * 3 * 4000)


def test_check_limit_names_value_limit_and_option():
    with pytest.raises(SizeLimitError, match=r"x: 1,001 exceeds the limit of 1,000; raise it with --opt"):
        check_limit(1001, 1000, "x", "--opt")
    check_limit(1000, 1000, "x", "--opt")
    with pytest.raises(SizeLimitError, match=r"x: 3.59e\+308 exceeds the limit of 100,000"):  # N**p past any float
        check_limit(2**1025, 10**5, "x", "--opt")  # an OverflowError traceback before


# --------------------------------------------------------------------------- steps and sequences
class _Integrator:
    """y(t+1) = a y(t) + u(t): a minimal unswitched plant."""

    name, n_u, n_y, n_x, ts, n_modes = "integrator", 1, 1, 1, 1.0, None

    def __init__(self, a: float = 1.0) -> None:
        self.a = a

    def initial_state(self):
        return np.zeros(1)

    def step(self, x, u, mode=None):
        return self.a * x + u

    def output(self, x):
        return x[:1]

    def mode_of(self, x, u):
        return None


class _Gain:
    """u(t) = k (r(t+1) - y(t)): with k < 0 the loop runs away."""

    def __init__(self, k: float) -> None:
        self.k = k

    def step(self, y_hist, u_hist, r_next):
        return self.k * (r_next - y_hist[-1])


def test_closed_loop_refuses_more_steps_than_max_steps():
    plant, ctrl = _Integrator(), _Gain(0.5)
    with pytest.raises(SizeLimitError, match=r"a reference of 11 steps .* exceeds the limit of 10; raise it with "
                                             r"max_steps \(pwaopt control --max-steps\)"):
        closed_loop(plant, ctrl, np.ones(11), max_steps=10)
    assert closed_loop(plant, ctrl, np.ones(10), max_steps=10).y.shape == (10,)
    assert MAX_STEPS == 10**6


def test_transition_models_refuse_too_many_sequences():
    p = 7
    As = [np.diag(np.ones(p - 1), 1) + 0.1 * k * np.eye(p) for k in range(10)]
    for A in As:
        A[-1, 0] = 0.3
    with pytest.raises(SizeLimitError, match=re.escape("give 10**7 transition models: 10,000,000 exceeds the limit "
                                                       f"of {MAX_SEQUENCES:,}")):
        po.transition_models(As, [np.ones((p, 1))] * 10, np.eye(1, p))
    As2 = [np.array([[-0.5, 1], [-0.9, 0]]), np.array([[-0.7, 1], [-0.3, 0]])]
    Bs2 = [[0.8, 0.3], [0.2, 0.4]]
    with pytest.raises(SizeLimitError, match="2\\*\\*2"):
        po.transition_models(As2, Bs2, [1, 0], max_sequences=3)
    assert len(po.transition_models(As2, Bs2, [1, 0], max_sequences=4)) == 4


# --------------------------------------------------------------------------- divergence
def test_divergence_bound_and_first_sample():
    assert divergence_bound([0.5, -2.0], [1.0]) == DIVERGENCE_FACTOR * 2.0
    assert divergence_bound([0.0, np.nan]) == DIVERGENCE_FACTOR  # all zero: scale 1
    assert first_divergence([1.0, 2.0, 3.0], 2.5) == 2
    assert first_divergence([1.0, np.nan, 0.0], 2.5) == 1
    assert first_divergence([1.0, 2.0], 2.5) is None
    assert first_divergence(np.zeros((0,)), 1.0) is None


def test_a_diverging_closed_loop_warns_at_the_first_sample_and_stops():
    ref = np.ones(60)
    with pytest.warns(DivergenceWarning, match=r"closed loop diverged at sample t=(\d+): .* exceeds the bound 1e\+03"
                                               r" \(1e3 x max\(\|reference\|, \|y\(0\)\|\)\); the run stops") as rec:
        res = closed_loop(_Integrator(), _Gain(-1.5), ref)
    t = int(re.search(r"t=(\d+)", str(rec[0].message)).group(1))
    assert res.diverged_at == t and len(rec) == 1
    assert abs(res.y[t]) > 1e3 and np.all(np.abs(res.y[:t]) <= 1e3)
    assert np.all(np.isnan(res.y[t + 1:])) and np.all(np.isnan(res.u[t:])) and np.all(np.isfinite(res.u[:t]))
    assert res.y.shape == res.u.shape == res.step_seconds.shape == ref.shape
    assert np.isfinite(res.mean_step_seconds)


def test_a_stable_closed_loop_stays_silent_and_a_given_bound_is_used():
    with warnings.catch_warnings():
        warnings.simplefilter("error", DivergenceWarning)
        res = closed_loop(_Integrator(), _Gain(0.5), np.ones(40))
    assert res.diverged_at is None
    with pytest.warns(DivergenceWarning, match="exceeds the bound 0.1 \\(given\\)"):
        res = closed_loop(_Integrator(), _Gain(0.5), np.ones(40), divergence_bound=0.1)
    assert res.diverged_at == 1


def test_censored_targets_are_counted_as_rows_inside_the_limits_without_a_record_length():
    rng = np.random.default_rng(4)
    u = rng.uniform(-1, 1, 100)
    y = np.clip(np.sin(np.cumsum(u)), -0.2, 0.2)  # most targets at a limit: censored, left out
    with pytest.raises(DataError, match=re.escape("the targets strictly inside output_limits=(-0.2, 0.2)")) as info:
        po.PWARX(4, 2, 2, output_limits=(-0.2, 0.2)).fit(u, y)
    assert "need at least 20 regressor rows" not in str(info.value) and "samples (the first" not in str(info.value)
    assert "need at least 20 samples" in str(info.value)


def test_signals_beyond_the_largest_magnitude_and_complex_values_are_refused():
    u = np.linspace(-1.0, 1.0, 50)
    with pytest.raises(DataError, match=r"^u holds values beyond 1e\+100 in magnitude \(largest 2e\+200\)"):
        po.PWARX(n_models=2, classifier="logistic", refinement="none").fit(u * 2e200, u)
    with pytest.raises(DataError, match="^y holds values beyond 1e\\+100"):
        as_signal(np.r_[u, 1e101], "y")
    assert as_signal(np.r_[u, 1e100], "y").shape == (51, 1)  # the limit itself is accepted
    with pytest.raises(DataError, match="^u must be real, got complex values"):
        po.PWARX(n_models=2, classifier="logistic", refinement="none").fit(u + 1j, u)
    with pytest.raises(DataError, match="must be real"):
        as_array([1.0, 2.0 + 0.5j], "theta")
    # the switched least-squares fits' own data (they square and sum it: overflow, then a solver's error)
    Phi = np.column_stack([u, np.ones_like(u)])
    fits = [lambda: po.lgm(Phi * 1e200, u, 2), lambda: po.OnlineSwitchedLS(2).fit(Phi, u * 1e200)]
    fits += [lambda m=m: po.identification.get_method(m)(Phi * 1e200, u, 2, random_state=0)
             for m in ("bayesian", "hmm-em", "k-linreg", "clustering", "algebraic")]
    for fit in fits:
        with pytest.raises(DataError, match="holds values beyond 1e\\+100 in magnitude"):
            fit()


def test_ragged_data_zero_imaginary_parts_and_allowed_infinities():
    with pytest.raises(DataError, match="^u must be a numeric array"):  # numpy's own ValueError before
        as_array([[1.0, 2.0], [3.0]], "u")
    np.testing.assert_array_equal(as_array(np.array([1 + 0j, 2 + 0j]), "u"), [1.0, 2.0])  # nothing to drop
    # inf is allow_nonfinite's to judge, not the magnitude rule's
    np.testing.assert_array_equal(as_array([np.inf, 5.0], "u", allow_nonfinite=True, max_abs=1e100), [np.inf, 5.0])
    with pytest.raises(DataError, match="beyond 1e\\+100"):
        as_array([np.nan, 1e200], "u", allow_nonfinite=True, max_abs=1e100)
