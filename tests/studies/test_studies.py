"""Every study runs in its --quick form, writes the documented outputs, and computes the verdicts pinned here.

The verdict helpers of the framework (check, compare, ordering, combine) are tested on their own first.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pwaopt import studies
from pwaopt.studies import _framework as fw

REQUIRED = {"study", "title", "table", "reference", "figures", "seconds", "verdicts"}
OUTCOMES = {"reproduced", "not reproduced", "holds", "fails", "tie"}

# The outcome of every verdict of every study's quick form (seed 0), by verdict name; timing verdicts
# (wall-clock speed-ups) are not pinned.  A change that moves a study's numbers enough to flip one of
# them fails test_quick_study with the study and the verdict named.  Comments mark where the quick form
# is too small for the thesis's verdict and the outcome pinned is what the quick form computes
# (docs/studies.md gives the full runs' outcomes).
QUICK_VERDICTS: dict[str, dict[str, str]] = {
    "mpc-nl2": {  # quick: 40 steps; the full run's "within 20 % of the oracle" holds (1.17)
        "H = 5 halves Method IV's variance": "holds", "H = 5 within 20 % of the oracle": "fails",
        "H = 1 is Method IV": "holds",
    },
    # mpc-nl3's model is PWARX's defaults: since the boundary placement and the joint refinement's local moves
    # (2026-12-20) its quick closed loop halves Method IV's variance (2.73x)
    # quick: 1.21 since the joint refinement's stopping fix of 2026-12-22 (the identified model changed; 2.73 before);
    # the full run fails too
    "mpc-nl3": {"H = 5 halves Method IV's variance": "fails", "H = 5 within 20 % of the oracle": "fails"},
    "mpc-motor": {"H = 5 halves Method IV's variance": "holds", "H = 5 within 20 % of the oracle": "fails"},
    "stability": {"a certificate found and verified": "holds"},
    # bench-mpc: its speed claims and "miqp equals enumerate" (judged on the steps Bonmin proves optimal
    # within its time limit, which depend on the machine's speed) are timing verdicts
    "bench-mpc": {"exact solvers gap 0": "holds"},
    # the issue-12 targets, at the quick forms' sizes (full runs: docs/studies.md)
    "pwa-regions": {"pwa2-free-run": "holds", "pwa2-regions": "holds", "t-junction-free-run": "holds"},
    "bench-regions": {"NL1 defaults Fit": "fails"},
    # quick: the full run's first four systems, seed 0 (the full run fails the first: docs/studies.md)
    "pwa-random": {"fair systems 97 %": "tie", "at the perfect-label reference": "holds"},
    # quick: draws 0-1 of both shapes (8 systems, 2 of them fair), measurement noise only
    "pwa-shapes": {"measurement noise: fair systems 97 %": "holds",
                   "measurement noise: at the perfect-label reference": "tie"},
    "tanks": {"hard PWARX <= 0.30 V": "fails", "smooth PWARX <= 0.25 V": "fails", "CV free runs finite": "holds"},
    "refine-nl3": {
        "nl2: refine_hard not worse on the fresh record": "holds",
        "nl3: refine_hard not worse on the fresh record": "holds",
        # quick: a step is accepted since the 2026-12-21 environment (scikit-learn 1.9.1, numpy 2.4.6), the same at
        # 2c88243, where it was pinned "holds" (no step accepted); the full run fails too
        "nl2: refine_hard not worse on the test input": "fails",
        "nl3: refine_hard not worse on the test input": "holds",
        "nl2: partition selection not worse than the defaults": "holds",  # the MLP's two steps chosen
        # quick, since the joint refinement's stopping fix of 2026-12-22: the pieces chosen (held-out product
        # 20.94 against the defaults' 19.82 %), and they simulate the test input worse (-12.5 against -3.7 %);
        # before, the defaults were chosen (difference 0); the full run holds (+24.65)
        "nl3: partition selection not worse than the defaults": "fails",
        "nl2: partition selection picks the better family": "holds",
        # quick: the pieces chosen, the defaults simulate better (see above)
        "nl3: partition selection picks the better family": "fails",
    },
    "bench-method-iv": {"exact never worse": "holds", "exact never misses a mode": "holds"},
    "bench-switched-ls": {},  # the growth exponents need T >= 1e4 at two sizes: full version only
    "compare-identification": {  # 3 seeds, 300-sample records
        "LHM vs lgm": "tie", "LHM vs hmm-em": "fails", "LHM vs algebraic": "tie", "LHM vs clustering": "tie",
        "LHM vs bayesian": "fails", "LHM vs k-linreg": "tie",
    },
    "fig-2-1": {"online estimates converge": "not reproduced"},  # quick: 600 samples, too few to settle
    "fig-2-2": {"online estimates converge": "tie"},  # quick: 600 samples
    "fig-2-3": {"specialised": "reproduced", "accurate": "reproduced"},
    "fig-2-4": {"specialised": "reproduced", "accurate": "not reproduced"},  # quick: 200 epochs, one start
    "fig-3-11": {"proportional below saturation": "reproduced", "saturates": "reproduced"},
    "fig-3-2": {"satisfactory at every order (A)": "not reproduced", "satisfactory at every order (B)": "reproduced"},
    "fig-3-3": {"satisfactory at every order (A)": "reproduced", "satisfactory at every order (B)": "reproduced"},
    "fig-3-4": {"parameters exact (noiseless)": "reproduced", "free run very accurate (noiseless)": "reproduced",
                "free run very accurate (noisy)": "tie"},
    "fig-4-1": {"N > 1 better than N = 1": "tie", "sometimes no consistent mode": "reproduced"},  # quick: N = 1, 2
    "fig-4-2": {"IV significantly better than III": "reproduced"},
    "fig-4-3": {"I very poor": "reproduced"},
    "fig-4-4": {"IV significantly better than I": "reproduced"},
    "fig-4-5": {"V tracks well": "reproduced"},
    "fig-4-6": {"I very poor": "tie"},  # quick: 600 training samples, 40 reference samples
    "fig-4-7": {"IV significantly better than I": "tie"},  # quick, as fig-4-6
    "fig-4-8": {"V comparable to IV": "reproduced"},
    "fig-5-1": {"(5.27) holds": "reproduced", "transition model exact": "reproduced",
                "no-switching model exact": "reproduced"},
    "fig-5-2": {"(5.27) holds": "reproduced", "transition model exact": "reproduced",
                "no-switching model wrong at a switch": "reproduced"},
    "fig-5-3": {"4 controllers much better": "reproduced", "4 controllers exact": "holds"},
    "fig-5-4": {"4 controllers much better": "reproduced"},
    "fig-5-6": {"4 MLPs better than 2": "tie"},  # quick: one data set, 100 epochs
    "reliability-2-54": {"LGM: default starts more reliable": "tie", "LHM: default starts more reliable": "tie",
                         "LGM: one-start rate as thesis": "reproduced", "LHM: one-start rate as thesis": "reproduced"},
    "table-2-1": {"correct in under ten sweeps": "not reproduced"},
    "table-2-2": {"good estimates under noise": "tie"},
    "table-2-3": {"LGM better than [77]": "reproduced", "LHM better than [77]": "reproduced"},
    "table-2-4": {"LGM better than [77]": "reproduced", "LHM better than [77]": "reproduced",
                  "LGM more robust than [77]": "reproduced", "LHM more robust than [77]": "reproduced",
                  "LHM least susceptible": "reproduced", "[77] acceptance as thesis": "not reproduced"},
    "table-3-1": {"correct in a few sweeps": "reproduced"},
    "table-3-2": {"correct in a few sweeps": "tie"},
    "table-3-3": {"LHM better than LGM": "reproduced", "LHM as accurate as thesis": "not reproduced",
                  "LHM better than LGM (static)": "reproduced", "LHM as accurate as thesis (static)": "tie"},
    "table-3-4": {"LHM redundant near zero (A)": "not reproduced", "LHM redundant near zero (B)": "reproduced",
                  "LGM redundant near zero (A)": "not reproduced", "LGM redundant near zero (B)": "reproduced"},
    "table-3-5": {"Fit at least the thesis's": "not reproduced", "Fit increases with N": "reproduced"},
    "table-3-6": {"Fit at least the thesis's": "not reproduced", "Fit increases with N": "reproduced",
                  "Classifier I and II similar": "not reproduced"},
    "table-3-7": {"Fit at least the thesis's": "tie", "Fit increases with N": "reproduced",
                  "Classifier I and II similar": "reproduced"},
    "table-3-8": {"PWARX better than linear": "reproduced", "LHM better than LGM": "not reproduced",
                  "LHM submodels as (3.43)": "not reproduced"},
    "table-3-9": {"PWARX (LHM) better than baselines": "tie",  # quick: logistic classifier, short records
                  "PWARX (LGM) better than baselines": "not reproduced"},
    "table-3-10": {"Fit increases with N": "reproduced"},
    "table-4-1": {"errors decrease with N (reference 1)": "reproduced", "V better than PID (reference 1)": "reproduced",
                  "errors decrease with N (reference 2)": "tie",  # quick: N = 1, 2 only, 60 samples
                  "V better than PID (reference 2)": "reproduced"},
    "table-5-1": {"2 models fail": "reproduced", "4 models exact": "reproduced", "4 models in about 8 sweeps": "tie"},
}


@pytest.mark.slow
@pytest.mark.parametrize("name", studies.names())
def test_quick_study(name, tmp_path):
    doc = studies.run_study(name, tmp_path, quick=True, seed=0)
    on_disk = json.loads((tmp_path / f"{name}.json").read_text())
    assert REQUIRED <= set(on_disk) and on_disk["study"] == name
    assert doc["table"], f"{name} produced no rows"
    for fig in doc["figures"]:
        assert (tmp_path / fig).stat().st_size > 0
    assert (tmp_path / f"{name}.md").read_text().startswith(f"# {name}")
    columns = set().union(*doc["table"])
    if doc["reference"]:
        for row in doc["reference"]:
            assert set(row) <= columns | {"source"}, f"{name}: reference columns differ from the table's"
        ref_columns = set().union(*doc["reference"])
        for c in doc.get("compare", []):
            assert c in columns and c in ref_columns, f"{name}: declared result column {c!r} is not in both tables"
    for v in doc["verdicts"]:
        assert v["outcome"] in OUTCOMES and v["seeds"] >= 1 and v["sentence"], f"{name}: malformed verdict {v}"
        assert (v["holds"] is None) == (v["outcome"] == "tie"), f"{name}: verdict {v['name']!r} outcome vs holds"
    # tanks: a clean clone has no ../shared/data (skip); a file that is there but unusable is a failure
    assert doc["table"][0].get("model") != "data unusable", f"{name}: {doc['notes'][0]}"
    if doc["table"][0].get("model") == "data not found":
        pytest.skip(f"{name}: {doc['notes'][0]}")
    computed = {v["name"]: v["outcome"] for v in doc["verdicts"] if not v["timing"]}
    assert name in QUICK_VERDICTS, f"{name}: its quick verdicts {computed} are not pinned in QUICK_VERDICTS"
    expected = QUICK_VERDICTS[name]
    flipped = [f"verdict {k!r} is {computed.get(k, 'missing')!r}, pinned {w!r}" for k, w in expected.items()
               if computed.get(k) != w]
    flipped += [f"verdict {k!r} ({o!r}) is not pinned" for k, o in computed.items() if k not in expected]
    sentences = {v["name"]: v["sentence"] for v in doc["verdicts"]}
    assert not flipped, f"{name}: " + "; ".join(flipped) + " -- " + " | ".join(
        sentences[k] for k in sentences if computed.get(k) != expected.get(k))


def test_every_pinned_study_exists():
    assert set(QUICK_VERDICTS) <= set(studies.names())


def test_unknown_study():
    with pytest.raises(ValueError, match="unknown study"):
        studies.get("no-such-study")


# --------------------------------------------------------------------------- verdict helpers
def test_check_sides_tolerance_and_spread():
    def outcome(values, bound, sense, tol=0.0, spread="std"):
        return fw.check("v", "c", values, bound=bound, sense=sense, tolerance=tol, how="h", spread=spread).outcome

    assert outcome([0.9], 1.0, "<=") == "reproduced" and outcome([1.1], 1.0, "<=") == "not reproduced"
    assert outcome([1.05], 1.0, "<=", tol=0.1) == "reproduced"  # within the tolerance: the allowed miss
    assert outcome([1.1], 1.0, ">=") == "reproduced" and outcome([0.9], 1.0, ">=") == "not reproduced"
    # a spread larger than the tolerance makes a mean within it of the bound a tie, on either side
    assert outcome([0.5, 1.7], 1.0, "<=") == "tie" and outcome([0.2, 1.6], 1.0, "<=") == "tie"
    assert outcome([3.0, 3.2], 1.0, "<=") == "not reproduced" and outcome([-2.0, -1.8], 1.0, "<=") == "reproduced"
    assert outcome([1.02], 1.0, "==", tol=0.05) == "reproduced" and outcome([1.2], 1.0, "==", tol=0.05) == "not reproduced"
    assert outcome([0.5, 1.7], 1.0, "==") == "reproduced"  # within the spread of the bound
    assert outcome([float("nan"), 0.0], 1.0, "<=") == "not reproduced"  # a failed run decides against the claim
    v = fw.check("v", "c", [1.0, 2.0, 3.0, 4.0], bound=0.0, sense=">=", tolerance=0.0, how="h", spread="sem")
    assert v.spread == pytest.approx(np.std([1, 2, 3, 4], ddof=1) / 2) and v.seeds == 4 and v.spread_kind == "sem"
    assert fw.check("v", "c", [1.0], bound=0.0, sense=">=", tolerance=0.0, how="h", seeds=5).seeds == 5


def test_compare_holds_fails_and_ties():
    kw = {"tolerance": 0.1, "how": "h"}
    assert fw.compare("v", "c", [1.0, 1.1], [2.0, 2.2], better="lower", **kw).outcome == "reproduced"
    assert fw.compare("v", "c", [1.0, 1.1], [2.0, 2.2], better="higher", **kw).outcome == "not reproduced"
    assert fw.compare("v", "c", [1.0, 1.0], [1.05, 1.05], better="lower", **kw).outcome == "tie"  # within the tolerance
    # a mean difference smaller than the spread of the paired differences is a tie
    v = fw.compare("v", "c", [0.0, 0.0, 0.0], [1.0, -0.5, 0.8], better="lower", **kw)
    assert v.outcome == "tie" and v.value == pytest.approx(np.mean([1.0, -0.5, 0.8]))
    assert v.spread == pytest.approx(np.std([1.0, -0.5, 0.8], ddof=1))
    # a run that failed (NaN) counts against its side
    assert fw.compare("v", "c", [np.nan, 1.0], [2.0, 2.0], better="lower", **kw).holds is False
    assert fw.compare("v", "c", [1.0, 1.0], [np.nan, 2.0], better="lower", **kw).holds is True
    assert fw.compare("v", "c", [1.0], [2.0], better="lower", source="study", **kw).outcome == "holds"


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)), min_size=1, max_size=8),
       st.floats(0.0, 10.0), st.sampled_from(["std", "sem"]))
def test_compare_is_antisymmetric(pairs, tol, spread):
    a, b = np.array(pairs).T
    ab = fw.compare("v", "c", a, b, better="lower", tolerance=tol, how="h", spread=spread)
    ba = fw.compare("v", "c", b, a, better="lower", tolerance=tol, how="h", spread=spread)
    swapped = fw.compare("v", "c", a, b, better="higher", tolerance=tol, how="h", spread=spread)
    flip = {True: False, False: True, None: None}
    assert ba.holds == flip[ab.holds] and swapped.holds == flip[ab.holds]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=8), st.floats(-1e3, 1e3), st.floats(0.0, 10.0))
def test_check_is_monotone_in_the_bound(values, bound, tol):
    """Raising the bound of a '<=' claim never turns it from holding into failing."""
    lo = fw.check("v", "c", values, bound=bound, sense="<=", tolerance=tol, how="h")
    hi = fw.check("v", "c", values, bound=bound + 1.0 + 3 * lo.spread, sense="<=", tolerance=tol, how="h")
    rank = {False: 0, None: 1, True: 2}
    assert rank[hi.holds] >= rank[lo.holds]


def test_ordering_and_combine():
    kw = {"better": "lower", "tolerance": 0.05, "how": "h"}
    assert fw.ordering("o", "c", {1: [3.0, 3.1], 2: [2.0, 2.1], 4: [1.0, 1.1]}, **kw).outcome == "reproduced"
    mixed = fw.ordering("o", "c", {1: [3.0, 3.1], 2: [2.0, 2.1], 4: [2.0, 2.1]}, **kw)
    assert mixed.outcome == "tie" and mixed.value == 1.0 and "4 vs 2: tie" in mixed.detail
    assert fw.ordering("o", "c", {1: [1.0, 1.0], 2: [2.0, 2.0], 4: [0.0, 0.0]}, **kw).outcome == "not reproduced"
    parts = [fw.check(n, "c", [x], bound=0.0, sense=">=", tolerance=0.0, how="h") for n, x in (("a", 1.0), ("b", -1.0))]
    assert fw.combine("all", "c", parts, how="h").outcome == "not reproduced"
    assert fw.combine("all", "c", parts[:1], how="h").outcome == "reproduced"
    timed = fw.compare("t", "c", [1.0], [2.0], better="lower", tolerance=0.0, how="h", timing=True)
    assert fw.combine("all", "c", [parts[0], timed], how="h").timing


def test_verdict_bad_input():
    with pytest.raises(ValueError, match="sense must be"):
        fw.check("v", "c", [1.0], bound=0.0, sense="<", tolerance=0.0, how="h")
    with pytest.raises(ValueError, match="tolerance must be non-negative"):
        fw.check("v", "c", [1.0], bound=0.0, sense="<=", tolerance=-1.0, how="h")
    with pytest.raises(ValueError, match="bound must be a finite number, got nan"):  # a tie before
        fw.check("v", "c", [1.0], bound=float("nan"), sense="<=", tolerance=0.0, how="h")
    with pytest.raises(ValueError, match="spread must be one of std, sem"):
        fw.check("v", "c", [1.0, 2.0], bound=0.0, sense="<=", tolerance=0.0, how="h", spread="iqr")
    with pytest.raises(ValueError, match="needs at least one value"):
        fw.check("v", "c", [], bound=0.0, sense="<=", tolerance=0.0, how="h")
    with pytest.raises(ValueError, match="paired by seed, got 2 and 3 values"):
        fw.compare("v", "c", [1.0, 2.0], [1.0, 2.0, 3.0], better="lower", tolerance=0.0, how="h")
    with pytest.raises(ValueError, match="better must be 'higher' or 'lower'"):
        fw.compare("v", "c", [1.0], [1.0], better="smaller", tolerance=0.0, how="h")
    with pytest.raises(ValueError, match="source must be"):
        fw.check("v", "c", [1.0], bound=0.0, sense="<=", tolerance=0.0, how="h", source="paper")
    with pytest.raises(ValueError, match="combines no parts"):
        fw.combine("v", "c", [], how="h")
    with pytest.raises(ValueError, match="at least two series"):
        fw.ordering("v", "c", {1: [1.0]}, better="lower", tolerance=0.0, how="h")
    v = fw.check("v", "c", [1.0], bound=0.0, sense="<=", tolerance=0.0, how="h")
    with pytest.raises(ValueError, match="verdict names must be unique"):
        fw.StudyResult(table=[{"a": 1}], verdicts=[v, v])
    with pytest.raises(ValueError, match="declared both as keys and as compared results"):
        fw.StudyResult(table=[{"a": 1}], keys=["a"], compare=["a"])


def test_verdict_record_is_json():
    v = fw.compare("v", "c", [1.0, np.nan], [2.0, 2.0], better="lower", tolerance=0.0, how="h")
    d = json.loads(json.dumps(v.to_dict()))
    assert d["outcome"] == "not reproduced" and d["holds"] is False and d["value"] is None  # NaN -> null
    assert {"name", "claim", "how", "value", "spread", "tolerance", "holds", "seeds", "timing", "sentence"} <= set(d)
    assert "NOT REPRODUCED" in v.sentence() and math.isnan(v.value)


def test_verdicts_reach_the_document_and_page(tmp_path):
    doc = studies.run_study("fig-5-1", tmp_path, quick=True, seed=0)
    assert [v["name"] for v in doc["verdicts"]] == list(QUICK_VERDICTS["fig-5-1"])
    assert "## Verdicts" in (tmp_path / "fig-5-1.md").read_text()


def test_chapter3_mean_std_is_the_sample_std():
    from pwaopt.studies._chapter3 import mean_std

    assert mean_std([1.0, 2.0, 3.0]) == (2.0, 1.0)  # ddof = 1, as the verdicts' spread
    m, s = mean_std([4.0])
    assert m == 4.0 and np.isnan(s)
    m, s = mean_std([1.0, np.inf])
    assert m == np.inf and np.isnan(s)
