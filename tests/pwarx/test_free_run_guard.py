"""The free-run guard of PWARX.fit (pwaopt.pwarx.estimator): a model whose own free run diverges is refitted stable."""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np
import pytest

import pwaopt as po
from pwaopt.exceptions import DivergenceWarning
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.estimator import SAFE_MARGIN
from pwaopt.pwarx.kernels import simulation_cost
from pwaopt.pwarx.stability import spectral_radius


@pytest.fixture(scope="module")
def fitted():
    plant = po.models.get("pwa2")
    u = po.signals.uniform(600, -13.0, 13.0, random_state=0)
    return PWARX(n_models=2, na=4, nb=4, random_state=0).fit(u, plant.simulate(u)), u, plant.simulate(u)


def _refit_to(theta, classifier):
    """A stand-in for the joint refinement's re-run: returns ``theta``, records the margins asked for."""
    calls: list[float] = []

    def refit(margin):
        calls.append(margin)
        return SimpleNamespace(theta=np.asarray(theta, dtype=float), labels=np.zeros(3), classifier=classifier)

    return refit, calls


def test_a_model_that_simulates_is_never_refitted(fitted):
    model, u, y = fitted
    assert model.safe_margin_ is None and np.isfinite(simulation_cost(model, u, y))
    refit, calls = _refit_to(model.theta_, model.classifier_)
    model._guard_free_run(u, y, refit)
    assert calls == [] and model.safe_margin_ is None


def test_a_diverging_model_is_replaced_by_the_stable_refit(fitted):
    base, u, y = fitted
    model = PWARX.from_parts(base.theta_.copy(), base.classifier_, 4, 4, "standard")
    good = model.theta_.copy()
    model.theta_[:, 0] += 3.0  # every submodel unstable: the free run explodes
    assert simulation_cost(model, u, y) == np.inf
    refit, calls = _refit_to(good, model.classifier_)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DivergenceWarning)  # a model that is repaired does not warn
        model._guard_free_run(u, y, refit)
    assert calls == [SAFE_MARGIN] and model.safe_margin_ == SAFE_MARGIN
    np.testing.assert_array_equal(model.theta_, good)
    assert np.isfinite(simulation_cost(model, u, y))


def test_a_refit_that_diverges_too_keeps_the_model_and_warns(fitted):
    base, u, y = fitted
    model = PWARX.from_parts(base.theta_.copy(), base.classifier_, 4, 4, "standard")
    model.theta_[:, 0] += 3.0
    bad = model.theta_.copy()
    refit, calls = _refit_to(bad + 1.0, model.classifier_)
    with pytest.warns(DivergenceWarning, match="diverges on its own estimation record"):
        model._guard_free_run(u, y, refit)
    assert calls == [SAFE_MARGIN] and model.safe_margin_ is None
    np.testing.assert_array_equal(model.theta_, bad)


def test_the_guard_s_refit_is_the_joint_refinement_with_the_safe_margin(monkeypatch, fitted, tmp_path):
    """End to end: when the first joint result diverges, fit returns the stable refit's submodels."""
    import pwaopt.pwarx.estimator as est

    _, u, y = fitted
    real = est.joint_identify
    margins = []

    def spy(*args, stable_margin=None, **kwargs):
        margins.append(stable_margin)
        result, runs = real(*args, stable_margin=stable_margin, **kwargs)
        if stable_margin is None:  # make the unconstrained result diverge
            result.theta[:, 0] += 3.0
        return result, runs

    monkeypatch.setattr(est, "joint_identify", spy)
    model = PWARX(n_models=2, na=4, nb=4, random_state=0).fit(u, y)
    assert margins == [None, SAFE_MARGIN] and model.safe_margin_ == SAFE_MARGIN
    assert max(spectral_radius(th[:4]) for th in model.theta_) <= 1.0 - SAFE_MARGIN + 1e-9
    assert np.isfinite(model.simulate(u, y[:4])).all()
    model.save(tmp_path / "m.json")  # the submodels are saved; the guard's record is not
    loaded = po.load_model(tmp_path / "m.json")
    np.testing.assert_array_equal(loaded.theta_, model.theta_)
    assert loaded.safe_margin_ is None
