"""Tests of pwaopt.pwarx.selection.select_order (thesis section 6.2, item 6)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

import pwaopt as po
from pwaopt.exceptions import DataError, SolverError
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.selection import OrderSelection, select_order


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """Small problems: multithreaded BLAS only slows the MLP training (about 10x on a loaded machine)."""
    with threadpool_limits(limits=1):
        yield

@pytest.fixture(scope="module")
def data() -> tuple:
    """A PWARX system with N = 2, na = 1, nb = 2, regions by the sign of y(t) - 0.5 u(t-1)."""
    theta = np.array([[0.6, 1.0, 0.4, 0.5], [-0.5, 0.8, -0.3, -0.5]])
    true = PWARX.from_parts(theta, (np.array([[1.0, -0.5], [-1.0, 0.5]]), np.zeros(2)),
                            na=1, nb=2, regressor="modified")
    u = po.signals.uniform(1200, -1.0, 1.0, random_state=0)
    y = true.simulate(u, [0.0, 0.0])
    u_val = po.signals.uniform(400, -1.0, 1.0, random_state=1)
    return true, u, y, u_val, true.simulate(u_val, [0.0, 0.0])


# the regions are half-planes: a weakly regularised logistic classifier finds them exactly
GRID = {"n_models": (1, 2), "na": (1, 2), "nb": (1, 2), "classifier": "logistic",
        "classifier_options": {"C": 1e3}}


def test_finds_the_true_structure(data):
    true, u, y, u_val, y_val = data
    res = select_order(u, y, u_val, y_val, **GRID, tolerance=0.5, random_state=0)
    assert isinstance(res, OrderSelection)
    assert len(res.table) == 8
    assert (res.best["n_models"], res.best["na"], res.best["nb"]) == (2, 1, 2)
    assert res.best["fit_one_step"] > 99.0
    assert isinstance(res.model, PWARX) and res.model.theta_.shape == (2, 4)
    assert po.max_parameter_error(res.model.theta_, true.theta_) < 1e-6
    # the returned model is the one that was scored
    assert res.model.score(u_val, y_val) == pytest.approx(res.best["fit_one_step"])
    one = [r for r in res.table if r["n_models"] == 1]
    assert max(r["fit_one_step"] for r in one) < 95.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.kind = "simulation"  # type: ignore[misc]


def test_simulation_criterion_and_columns(data):
    _, u, y, u_val, y_val = data
    res = select_order(u, y, u_val, y_val, n_models=2, na=1, nb=(1, 2), classifier="logistic",
                       criterion="simulation", random_state=0)
    assert res.criterion == "fit_simulation" and res.kind == "simulation"
    assert res.best["nb"] == 2
    for row in res.table:
        assert set(row) >= {"n_models", "na", "nb", "n_params", "fit_estimation", "fit_one_step",
                            "fit_simulation", "seconds", "error"}


def test_holdout_split_and_classifier_grid(data):
    _, u, y, _, _ = data
    res = select_order(u, y, n_models=2, na=1, nb=2, classifier="mlp",
                       classifier_grid=[{"hidden_layer_sizes": (5,), "max_iter": 200},
                                        {"hidden_layer_sizes": (10,), "max_iter": 200}],
                       val_fraction=0.25, random_state=0)
    assert len(res.table) == 2
    assert [r["classifier_options"]["hidden_layer_sizes"] for r in res.table] == [(5,), (10,)]
    assert any("last 300" in n for n in res.notes)


@pytest.mark.slow
def test_parallel_same_as_serial(data):
    _, u, y, u_val, y_val = data
    kw = dict(n_models=(1, 2), na=1, nb=(1, 2), classifier="logistic", random_state=3)
    a = select_order(u, y, u_val, y_val, **kw)
    b = select_order(u, y, u_val, y_val, **kw, n_jobs=2)
    strip = [{k: v for k, v in r.items() if k != "seconds"} for r in a.table]
    assert strip == [{k: v for k, v in r.items() if k != "seconds"} for r in b.table]
    np.testing.assert_array_equal(a.model.theta_, b.model.theta_)


def test_failed_cases_are_reported(data):
    _, u, y, u_val, y_val = data
    # na = 0, nb = 1 has an empty modified regressor: that case fails, the others run
    res = select_order(u, y, u_val, y_val, n_models=2, na=(0, 1), nb=1, classifier="logistic",
                       regressor="modified", random_state=0)
    failed = [r for r in res.table if r["error"] is not None]
    assert len(failed) == 1 and failed[0]["na"] == 0 and np.isnan(failed[0]["fit_one_step"])
    assert res.best["na"] == 1
    assert any("could not be fitted" in n for n in res.notes)


def test_bad_input_rejected(data):
    _, u, y, u_val, y_val = data
    with pytest.raises(DataError):
        select_order(u[:-1], y)
    with pytest.raises(ValueError):
        select_order(u, y, u_val)
    with pytest.raises(ValueError, match="criterion"):
        select_order(u, y, criterion="free")
    with pytest.raises(ValueError):
        select_order(u, y, n_models=())
    with pytest.raises(ValueError):
        select_order(u, y, method="nope")
    with pytest.raises(DataError):
        select_order(u[:3], y[:3])
    with pytest.raises(DataError, match="no case"):
        select_order(u, y, u_val, y_val, n_models=1, na=0, nb=1, regressor="modified", random_state=0)
    y_nan = y.copy()
    y_nan[5] = np.nan
    with pytest.raises(DataError):
        select_order(u, y_nan)
    for bad in (2.0, None, "2"):
        with pytest.raises(TypeError, match="n_models must be an int or an iterable of ints"):
            select_order(u, y, n_models=bad)
    with pytest.raises(TypeError, match="classifier_grid must be a sequence of dicts"):
        select_order(u, y, classifier_grid=[1])


def test_classifier_options_are_checked_before_any_case(data, monkeypatch):
    _, u, y, _, _ = data
    from pwaopt.pwarx import selection

    def no_case(*args, **kwargs):
        raise AssertionError("a case ran")

    monkeypatch.setattr(selection, "_run_case", no_case)
    with pytest.raises(ValueError, match="classifier 'mlp' with options .*'alpha'"):
        select_order(u, y, n_models=[1, 2], classifier="mlp", classifier_options={"alpha": -1.0})
    with pytest.raises(ValueError, match="activation must be one of"):
        select_order(u, y, n_models=[1, 2], classifier="mlp", classifier_options={"activation": "bogus"})


def test_output_limits_reach_every_candidate(data):
    _, u, y, u_val, y_val = data
    hi = float(np.quantile(y, 0.9))
    res = select_order(u, np.minimum(y, hi), u_val, np.minimum(y_val, hi), n_models=2, na=1, nb=(1, 2),
                       classifier="logistic", output_limits=(None, hi), random_state=0)
    assert res.model.output_limits == (None, hi)
    assert np.nanmax(res.model.simulate(u_val, y_val[: res.model.n_start])) <= hi
    with pytest.raises(ValueError):
        select_order(u, y, n_models=1, na=1, nb=1, output_limits=(1.0, 0.0))


def test_kind_is_a_deprecated_name_of_criterion(data):
    _, u, y, u_val, y_val = data
    kw = {"n_models": 2, "na": 1, "nb": 2, "classifier": "logistic", "random_state": 0}
    with pytest.warns(DeprecationWarning, match="criterion"):
        old = select_order(u, y, u_val, y_val, kind="simulation", **kw)
    new = select_order(u, y, u_val, y_val, criterion="simulation", **kw)
    assert old.kind == new.kind == "simulation" and old.best == {**new.best, "seconds": old.best["seconds"]}


def test_simulation_criterion_chooses_by_free_run_and_skips_diverged(data, monkeypatch):
    _, u, y, u_val, y_val = data
    res = select_order(u, y, u_val, y_val, n_models=(1, 2), na=1, nb=(1, 2), classifier="logistic",
                       criterion="simulation", random_state=0)
    finite = [r["fit_simulation"] for r in res.table if np.isfinite(r["fit_simulation"])]
    assert res.best["fit_simulation"] == max(finite)
    # a candidate whose free run diverges scores -inf and is never chosen, however good its one-step Fit
    real = PWARX.score

    def diverging_if_two(self, u, y, kind="one-step"):
        if kind == "simulation" and self.n_models == 2:
            return -np.inf
        return real(self, u, y, kind)

    monkeypatch.setattr(PWARX, "score", diverging_if_two)
    res = select_order(u, y, u_val, y_val, n_models=(1, 2), na=1, nb=2, classifier="logistic",
                       criterion="simulation", random_state=0)
    assert res.best["n_models"] == 1
    assert max(r["fit_one_step"] for r in res.table) > res.best["fit_one_step"]


def test_product_fit_formula():
    from pwaopt.pwarx.selection import product_fit

    assert product_fit(90.0, 90.0) == pytest.approx(90.0)
    assert product_fit(96.0, 75.0) == pytest.approx(100.0 - np.sqrt(4.0 * 25.0))
    assert product_fit(99.0, -np.inf) == -np.inf and product_fit(100.0, -np.inf) == -np.inf
    assert np.isnan(product_fit(np.nan, 50.0)) and np.isnan(product_fit(np.float64(100.0), np.nan))
    # orders two candidates as the product of their root mean squared errors does (100 - Fit is proportional to RMS)
    assert (product_fit(80.0, 20.0) > product_fit(60.0, 45.0)) == (20.0 * 80.0 < 40.0 * 55.0)


def test_product_criterion_and_pwarx_grid(data):
    from pwaopt.pwarx.selection import PARTITION_GRID, product_fit

    _, u, y, u_val, y_val = data
    grid = [{"classifier": "logistic", "classifier_options": {"C": 1e3}, "refinement": "none"},
            {"classifier": "linear-svm", "refinement": "none"}]
    res = select_order(u, y, u_val, y_val, n_models=2, na=1, nb=2, pwarx_grid=grid, criterion="product",
                       random_state=0)
    assert res.kind == "product" and res.criterion == "fit_product"
    assert [r["settings"] for r in res.table] == grid
    for row in res.table:
        assert row["fit_product"] == pytest.approx(product_fit(row["fit_one_step"], row["fit_simulation"]))
    assert res.best["fit_product"] == max(r["fit_product"] for r in res.table)
    # the returned model has the chosen row's settings and is the model that was scored
    chosen = res.best["settings"]
    assert res.model.classifier == chosen["classifier"] and res.model.refinement == "none"
    assert res.model.classifier_options == chosen.get("classifier_options")
    assert res.model.score(u_val, y_val) == pytest.approx(res.best["fit_one_step"])
    assert PARTITION_GRID[0] == {} and PARTITION_GRID[1]["classifier"] == "mlp"
    assert PARTITION_GRID[2] == {"classifier": "pairwise", "classifier_options": {"pieces": 3}}


def test_pwarx_grid_bad_entries(data):
    _, u, y, u_val, y_val = data
    with pytest.raises(ValueError, match="n_models"):
        select_order(u, y, u_val, y_val, n_models=2, na=1, nb=1, pwarx_grid=[{"n_models": 3}])
    with pytest.raises(ValueError, match="at least one"):
        select_order(u, y, u_val, y_val, n_models=2, na=1, nb=1, pwarx_grid=[])
    with pytest.raises(ValueError):  # an unknown classifier fails before any case is fitted
        select_order(u, y, u_val, y_val, n_models=2, na=1, nb=1, pwarx_grid=[{"classifier": "nope"}])
    with pytest.raises(TypeError):
        select_order(u, y, u_val, y_val, n_models=2, na=1, nb=1, pwarx_grid=[{"colour": "red"}])
    for grid in (["mlp"], [None], {"classifier": "logistic"}):
        with pytest.raises(TypeError, match="pwarx_grid"):
            select_order(u, y, u_val, y_val, n_models=2, na=1, nb=1, pwarx_grid=grid)
    # an entry's classifier options are checked before any case is fitted
    with pytest.raises(TypeError, match="bogus"):
        select_order(u, y, u_val, y_val, n_models=2, na=1, nb=1,
                     pwarx_grid=[{}, {"classifier": "logistic", "classifier_options": {"bogus": 1}}])


def test_an_entry_with_its_own_classifier_takes_neither_shared_nor_grid_options(data):
    _, u, y, u_val, y_val = data
    # "pieces" belongs to the shared pairwise classifier: the logistic entry must not receive it
    grid = [{}, {"classifier": "logistic", "refinement": "none"}]
    res = select_order(u, y, u_val, y_val, n_models=2, na=1, nb=1, classifier="pairwise",
                       classifier_options={"pieces": 1}, classifier_grid=[{"pieces": 1}, {"pieces": 2}],
                       pwarx_grid=grid, refinement="none", random_state=0)
    # the shared entry is swept over classifier_grid, the logistic entry once, with no options
    assert [(r["settings"], r.get("classifier_options")) for r in res.table] == [
        ({}, {"pieces": 1}), ({}, {"pieces": 2}), (grid[1], None)]


def test_both_ends_holdout_averages_two_splits(data, monkeypatch):
    _, u, y, u_val, y_val = data
    kw = {"n_models": (1, 2), "na": 1, "nb": 2, "classifier": "logistic", "criterion": "product",
          "val_fraction": 0.25, "random_state": 0}
    last = select_order(u, y, **kw)
    both = select_order(u, y, holdout="both-ends", **kw)
    assert any("last and the first 300 of 1200" in n for n in both.notes)
    keys = ("fit_estimation", "fit_one_step", "fit_simulation", "fit_product")
    for a, b in zip(last.table, both.table):
        assert "splits" not in a and len(b["splits"]) == 2
        # the first split is the "last" holdout's, fit and scores alike (the seed is shared)
        assert {k: b["splits"][0][k] for k in keys} == {k: a[k] for k in keys}
        for k in keys:
            assert b[k] == pytest.approx(np.mean([s[k] for s in b["splits"]]))
    # the second split fits on samples 300.. and scores on 0..299
    m = PWARX(2, 1, 2, classifier="logistic", random_state=both.model.random_state).fit(u[300:], y[300:])
    two = next(r for r in both.table if r["n_models"] == 2)
    assert two["splits"][1]["fit_one_step"] == pytest.approx(m.score(u[:300], y[:300]))
    # the chosen model is fitted on the whole record
    assert both.model.labels_.size == y.size - both.model.n_start
    # a free run that diverges in one split only makes the case's mean -inf
    real = PWARX.score

    def diverging_on_the_first_samples(self, uu, yy, kind="one-step"):
        if kind == "simulation" and self.n_models == 2 and len(yy) == 300 and np.array_equal(yy, y[:300]):
            return -np.inf
        return real(self, uu, yy, kind)

    monkeypatch.setattr(PWARX, "score", diverging_on_the_first_samples)
    res = select_order(u, y, holdout="both-ends", **kw)
    two = next(r for r in res.table if r["n_models"] == 2)
    assert np.isfinite(two["splits"][0]["fit_product"]) and two["fit_product"] == -np.inf
    assert res.best["n_models"] == 1
    with pytest.raises(ValueError, match="holdout"):
        select_order(u, y, holdout="middle", **kw)
    with pytest.raises(ValueError, match="u_val"):
        select_order(u, y, u_val, y_val, holdout="both-ends", **kw)


def test_settings_that_repeat_an_earlier_case_are_fitted_once(data):
    _, u, y, u_val, y_val = data
    # the shared settings are the grid's second entry: one case, said in the notes
    res = select_order(u, y, u_val, y_val, n_models=2, na=1, nb=2, classifier="logistic", refinement="none",
                       pwarx_grid=[{}, {"classifier": "logistic", "refinement": "none"}], random_state=0)
    assert len(res.table) == 1 and any("fitted once" in n for n in res.notes)
    res = select_order(u, y, u_val, y_val, n_models=2, na=1, nb=2, classifier="logistic",
                       classifier_grid=[{"C": 1.0}, {"C": 1.0}, {"C": 10.0}], random_state=0)
    assert [r["classifier_options"]["C"] for r in res.table] == [1.0, 10.0]
    assert any("classifier options {'C': 1.0} (a classifier_grid entry" in n for n in res.notes)


def test_both_ends_failure_names_its_split(data, monkeypatch):
    _, u, y, _, _ = data
    real = PWARX.fit

    def fails_on_the_later_part(self, uu, yy):
        if len(yy) == 900 and np.array_equal(yy, y[300:]) and self.n_models == 2:
            raise DataError("no luck")
        return real(self, uu, yy)

    monkeypatch.setattr(PWARX, "fit", fails_on_the_later_part)
    res = select_order(u, y, n_models=(1, 2), na=1, nb=2, classifier="logistic", val_fraction=0.25,
                       holdout="both-ends", random_state=0)
    two = next(r for r in res.table if r["n_models"] == 2)
    assert two["error"] == "DataError: split 2 of 2 (scored on its first samples): no luck"
    assert np.isnan(two["fit_product"]) and res.best["n_models"] == 1


def test_a_solver_failure_of_one_candidate_is_recorded(data, monkeypatch):
    _, u, y, _, _ = data
    real = PWARX.fit

    def lp_fails(self, uu, yy):
        if self.n_models == 2:  # e.g. a HiGHS LP of the partition failing: it ended the whole sweep before
            raise SolverError("HiGHS: the LP failed")
        return real(self, uu, yy)

    monkeypatch.setattr(PWARX, "fit", lp_fails)
    res = select_order(u, y, n_models=(1, 2), na=1, nb=2, classifier="logistic", random_state=0)
    two = next(r for r in res.table if r["n_models"] == 2)
    assert two["error"] == "SolverError: HiGHS: the LP failed" and res.best["n_models"] == 1
