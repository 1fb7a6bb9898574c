"""The tanks study's cross-validation pieces (the study itself runs in quick form in test_studies.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from pwaopt.studies import tanks

from pwaopt.pwarx import PWARX


def test_a_failing_candidate_scores_inf_and_says_why(monkeypatch):
    def broken(*args, **kwargs):
        raise ValueError("no regressors left")

    monkeypatch.setattr(tanks, "_identify", broken)
    u = np.zeros(1024)
    out = tanks._cv_case((u, u, tanks._Candidate(2, 2, 2, 1.0, True), 0, 5, 1))
    assert out["refined"] == [np.inf, np.inf] and out["converged"] == [False, False]
    assert "no regressors left" in out["error"]


def test_heldout_windows_score_only_the_held_out_part():
    # a model that repeats y(t): its free run is constant, so the error counts exactly the scored samples
    hold = PWARX.from_parts(np.array([[1.0, 0.0, 0.0]]), None, 1, 1, "standard")
    y = np.zeros(1024)
    y[768:] = 1.0  # fold A: run from y[767] = 0, every scored sample 768..1023 is off by 1
    u = np.zeros(1024)
    assert tanks._heldout(hold, u, y, tanks._FOLDS[0]) == 1.0
    y = np.zeros(1024)
    y[256:] = 5.0  # fold B scores 1..255 only: the fitting part's samples do not count
    assert tanks._heldout(hold, u, y, tanks._FOLDS[1]) == 0.0


def test_a_failing_hard_candidate_scores_inf(monkeypatch):
    def broken(*args, **kwargs):
        raise ValueError("singular")

    monkeypatch.setattr(tanks, "_identify_hard", broken)
    u = np.zeros(1024)
    out = tanks._cv_hard_case((u, u, tanks._Candidate(2, 2, 2, float("nan"), True), 0, 1))
    assert out["hard"] == [np.inf, np.inf] and out["joint"] == [np.inf, np.inf] and "singular" in out["error"]


def test_fresh_check_scores_a_window_no_earlier_version_held_out():
    # earlier held-out windows: 768..1023 (the 75/25 split and fold A) and 0..255 (fold B)
    fresh = range(tanks._FRESH[2], tanks._FRESH[3])
    for fold in tanks._FOLDS:
        assert not set(fresh) & set(range(fold[2], fold[3]))
    assert not set(fresh) & set(range(768, 1024))
    # and its fitting part ends where the scored part starts
    assert tanks._FRESH[1] == tanks._FRESH[2] and tanks._FRESH[0] == 0


def test_hard_search_early_stops_on_the_fitting_records_tail(monkeypatch):
    # pwaopt 0.3: every hard candidate has the 10 V limit, and refine_hard early-stops on the last quarter of
    # the record it is given (never on a scored part); 2026-12-20: the margin is searched, the partition fixed;
    # 2026-12-21: early stopping on the quarter or none is searched too
    cands = tanks._hard_candidates(quick=False)
    assert all(c.limited for c in cands) and {c.stable_margin for c in cands} == {0.02, None}
    assert {c.holdout for c in cands} == {0.25, None}
    assert not any(c.repartition for c in cands)
    assert len({(c.na, c.n_models, c.stable_margin, c.holdout) for c in cands}) == len(cands) == 16
    seen = {}

    def fake_refine_hard(start, u, y, **kwargs):
        seen.update(kwargs, n=len(y))

        class Result:
            model = start
            validation_cost = given_validation_cost = final_cost = given_cost = 1.0

        return Result()

    monkeypatch.setattr(tanks, "refine_hard", fake_refine_hard)
    u = np.sin(np.arange(300) / 7.0)
    y = np.convolve(u, [0.5, 0.3], mode="full")[:300]
    tanks._identify_hard(u, y, tanks._Candidate(1, 1, 2, float("nan"), True, True), 0, 1)
    assert seen["holdout"] == tanks._HARD_HOLDOUT == 0.25 and seen["repartition"] is True and seen["n"] == 300
    assert seen["mode_retries"] == tanks._HARD_MODE_RETRIES == 3  # 2026-12-21
    assert seen["stable_margin"] is None


@pytest.mark.parametrize("holdout", [0.25, None])
def test_refine_hard_replaces_the_defaults_only_where_it_is_better(monkeypatch, holdout):
    """With the early-stopping quarter the test is its held-out cost against the unprojected start's (2026-12-20:
    refine_hard's start is projected onto the stable set, which alone can make it worse); without it (2026-12-21)
    the training free-run cost against the unprojected start's."""
    refined = PWARX.from_parts(np.array([[0.5, 0.3, 0.0]]), None, 1, 1, "standard")
    costs = {}

    def fake_refine_hard(start, u, y, **kwargs):
        assert kwargs["holdout"] == holdout
        held = holdout is not None

        class Result:
            model = refined
            validation_cost = costs["refined"] if held else float("nan")
            given_validation_cost = costs["given"] if held else float("nan")
            final_cost = float("nan") if held else costs["refined"]
            given_cost = float("nan") if held else costs["given"]

        return Result()

    monkeypatch.setattr(tanks, "refine_hard", fake_refine_hard)
    u = np.sin(np.arange(300) / 7.0)
    y = np.convolve(u, [0.5, 0.3], mode="full")[:300]
    kw = {} if holdout is not None else {"holdout": None}
    cand = tanks._Candidate(1, 1, 2, float("nan"), True, **kw)
    costs.update(refined=0.5, given=1.0)
    start, hard = tanks._identify_hard(u, y, cand, 0, 1)
    assert hard is refined and start is not refined
    costs.update(refined=1.0, given=1.0)  # not below: the defaults' model stays
    start, hard = tanks._identify_hard(u, y, cand, 0, 1)
    assert hard is start


def test_the_cross_validation_chooses_between_both_hard_variants_and_a_tie_keeps_the_defaults():
    a = tanks._Candidate(2, 2, 2, float("nan"), True, stable_margin=0.02)
    b = tanks._Candidate(3, 3, 2, float("nan"), True)
    cv = [{"joint": [0.5, 0.7], "hard": [0.4, 0.6], "seconds": 1.0, "error": None},
          {"joint": [0.3, 0.5], "hard": [np.inf, 0.1], "seconds": 1.0, "error": None}]
    best, rows = tanks._choose_hard([a, b], cv)
    assert best[True] == (pytest.approx(0.4), b, "defaults")
    assert [r["margin"] for r in rows] == ["0.02", "0.02", "none", "none"] and len(rows) == 4
    tie = [{"joint": [0.5, 0.5], "hard": [0.5, 0.5], "seconds": 1.0, "error": None}]
    assert tanks._choose_hard([a], tie)[0][True][2] == "defaults"
    better = [{"joint": [0.5, 0.5], "hard": [0.5, 0.4], "seconds": 1.0, "error": None}]
    assert tanks._choose_hard([a], better)[0][True][2] == "refine_hard"


def test_smooth_search_adds_hard_starts_with_the_limit():
    # 2026-12-22: every (na, tau) with the 10 V limit and N=2 is also refined from the hard pipeline's model, which
    # has no stability margin and no early stopping; the two-step candidates are unchanged
    cands = tanks._candidates(quick=False)
    hard = [c for c in cands if c.hard_start]
    assert len(hard) == 4 and all(c.limited and c.n_models == 2 and not c.cost_sensitive for c in hard)
    assert all(c.stable_margin is None and c.holdout is None and not c.repartition for c in hard)
    assert {(c.na, c.n_models, c.temperature) for c in hard} == {
        (c.na, 2, c.temperature) for c in cands if not c.hard_start and c.limited}


def test_smooth_search_adds_a_cost_sensitive_twin_of_every_two_step_candidate_with_the_limit():
    # 2026-12-22, later: the twins differ from their two-step candidates in the start's region fit only
    cands = tanks._candidates(quick=False)
    twins = [c for c in cands if c.cost_sensitive]
    plain = [c for c in cands if not c.cost_sensitive and not c.hard_start]
    assert len(cands) == 28 and len(plain) == 16 and len(twins) == 8 and len(set(cands)) == 28
    assert [replace(c, cost_sensitive=False) for c in twins] == [c for c in plain if c.limited]
    assert len({c.start_label for c in cands}) == 3


@pytest.mark.parametrize(("hard_start", "cost_sensitive"), [(False, False), (False, True), (True, False)])
def test_each_start_kind_refines_its_own_model(monkeypatch, hard_start, cost_sensitive):
    hard_model = PWARX.from_parts(np.array([[0.5, 0.3, 0.0]]), None, 1, 1, "standard")
    seen = {}

    def fake_identify_hard(u, y, cand, seed, rounds):
        seen["hard"] = (cand, rounds)
        return None, hard_model

    def fake_refine(start, u, y, **kwargs):
        seen["start"] = start
        return "refined"

    monkeypatch.setattr(tanks, "_identify_hard", fake_identify_hard)
    monkeypatch.setattr(tanks, "refine", fake_refine)
    u = np.sin(np.arange(300) / 7.0)
    y = np.convolve(u, [0.5, 0.3], mode="full")[:300]
    cand = tanks._Candidate(1, 1, 2, 1.0, True, holdout=None, hard_start=hard_start, cost_sensitive=cost_sensitive)
    plain, res = tanks._identify(u, y, cand, 0, 5, 2)
    assert res == "refined" and seen["start"] is plain
    if hard_start:
        assert plain is hard_model and seen["hard"] == (cand, 2)
    else:  # the two-step model: LHM + logistic, never the hard pipeline; its region fit as the candidate says
        assert "hard" not in seen and plain.classifier_.kind == "logistic"
        assert plain.refinement == ("cost-sensitive" if cost_sensitive else "none")
