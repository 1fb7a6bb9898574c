"""First-step methods as objects: same fits as names + options, scikit-learn's clone, checked options."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from sklearn.base import clone

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning
from pwaopt.identification import METHOD_OPTIONS, Constraint, Method, as_method
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.params import REFINEMENT_OPTIONS


@pytest.fixture(scope="module")
def record() -> tuple[np.ndarray, np.ndarray]:
    plant = po.models.get("pwa2")
    u = po.signals.uniform(500, -13.0, 13.0, random_state=3)
    return u, plant.simulate(u)


def _fit(record, **params) -> PWARX:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return PWARX(n_models=2, na=4, nb=4, classifier="logistic", refinement="none", random_state=7,
                     **params).fit(*record)


# ------------------------------------------------------------------ object == string
@pytest.mark.parametrize(
    ("obj", "name", "options"),
    [
        (po.LHM(n_init=3), "lhm", {"n_init": 3}),
        (po.LGM(n_init=2, max_iter=20), "lgm", {"n_init": 2, "max_iter": 20}),
        (Method("k-linreg", n_init=5), "k-linreg", {"n_init": 5}),
    ],
)
def test_object_and_string_give_identical_fits(record, obj, name, options):
    a = _fit(record, method=obj)
    b = _fit(record, method=name, method_options=options)
    np.testing.assert_array_equal(a.theta_, b.theta_)
    np.testing.assert_array_equal(a.labels_, b.labels_)
    assert a.fit_.cost == b.fit_.cost and a.fit_.method == name


def test_method_options_update_a_method_object(record):
    a = _fit(record, method=po.LHM(n_init=1, max_iter=5), method_options={"n_init": 3})
    b = _fit(record, method="lhm", method_options={"n_init": 3, "max_iter": 5})
    np.testing.assert_array_equal(a.theta_, b.theta_)
    assert as_method(po.LHM(n_init=1), {"n_init": 3}).options == {"n_init": 3}


def test_method_fit_is_the_registered_function(record):
    reg = po.arx_regressors(*record, 4, 4)
    Phi = po.add_constant(reg.X)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        a = po.LHM(n_init=2).fit(Phi, reg.Y, 2, random_state=1)
        b = po.lhm(Phi, reg.Y, 2, n_init=2, random_state=1)
    np.testing.assert_array_equal(a.theta, b.theta)


# ------------------------------------------------------------------ scikit-learn protocol
def test_clone_and_params():
    model = PWARX(method=po.LHM(n_init=10, tol=1e-8))
    copy = clone(model)
    assert copy.method is not model.method and type(copy.method) is po.LHM
    assert copy.method.get_params() == {"n_init": 10, "tol": 1e-8}
    assert model.get_params(deep=True)["method__n_init"] == 10
    model.set_params(method__n_init=4)
    assert model.method.options == {"n_init": 4, "tol": 1e-8}
    generic = Method("hmm-em", n_init=2)
    assert generic.get_params() == {"name": "hmm-em", "n_init": 2}
    assert clone(generic).get_params() == generic.get_params()
    assert generic.set_params(name="k-linreg").name == "k-linreg"
    assert repr(po.LGM(n_init=3)) == "LGM(n_init=3)" and repr(generic) == "Method('k-linreg', n_init=2)"


# ------------------------------------------------------------------ bad options
@pytest.mark.parametrize(
    ("build", "error", "match"),
    [
        (lambda: po.LHM(n_init=0), ValueError, r"LHM options\['n_init'\] must be >= 1"),
        (lambda: po.LGM(tol=-1.0), ValueError, r"LGM options\['tol'\] must be >= 0"),
        (lambda: po.LHM(max_iter=2.5), TypeError, r"max_iter'\] must be an integer"),
        (lambda: po.LHM(n_int=3), TypeError, "unknown option.*'n_int'.*its options: n_init"),
        (lambda: po.LHM(random_state=1), ValueError, "must not set random_state"),
        (lambda: po.LHM(n_models=3), ValueError, "must not set n_models"),
        (lambda: Method("nope"), ValueError, "unknown identification method 'nope'; known: .*lhm"),
        (lambda: Method(3), TypeError, "method must be a method name"),
        (lambda: po.LHM(n_init=2).set_params(n_init=-1), ValueError, "n_init"),
    ],
)
def test_bad_options_are_refused_when_built(build, error, match):
    with pytest.raises(error, match=match):
        build()


@pytest.mark.parametrize(
    ("params", "error", "match"),
    [
        ({"method": 5}, TypeError, "method must be a method name"),
        ({"method": "lhm", "method_options": {"n_init": 0}}, ValueError, r"method_options\['n_init'\]"),
        ({"method": "lhm", "method_options": {"bogus": 1}}, TypeError, "method_options has unknown option"),
        ({"method": po.LHM(), "method_options": [1]}, TypeError, "method_options must be a dict"),
        ({"refinement_options": {"patience": 0}}, ValueError, r"refinement_options\['patience'\]"),
        ({"refinement_options": {"cluster_gammas": (1.0, 0.0)}}, ValueError, "cluster_gammas"),
        ({"n_models": 0}, ValueError, "n_models must be >= 1"),
        ({"refinement": "both"}, ValueError, "refinement must be one of"),
    ],
)
def test_bad_parameters_are_refused_by_fit(record, params, error, match):
    with pytest.raises(error, match=match):
        PWARX(**params).fit(*record)


@given(st.integers(-5, 5), st.sampled_from(sorted(METHOD_OPTIONS)))
def test_declared_constraints_accept_exactly_their_range(value, key):
    constraint = METHOD_OPTIONS[key]
    if value >= constraint.minimum:
        assert constraint.check(value, key) == value
    else:
        with pytest.raises(ValueError, match=key):
            constraint.check(value, key)


def test_constraint_kinds():
    assert Constraint("reals", minimum=0.0, strict=True).check([1, 2.5], "g") == (1.0, 2.5)
    with pytest.raises(TypeError, match="sequence"):
        Constraint("reals").check("1", "g")
    with pytest.raises(ValueError, match="loss must be one of"):
        REFINEMENT_OPTIONS["loss"].check("l1", "loss")
