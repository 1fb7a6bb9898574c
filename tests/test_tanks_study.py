"""The tanks study's cross-validation pieces (the study itself runs in quick form in test_studies.py)."""

from __future__ import annotations

import numpy as np
from pwaopt.studies import tanks

from pwaopt.pwarx import PWARX


def test_a_failing_candidate_scores_inf_and_says_why(monkeypatch):
    def broken(*args, **kwargs):
        raise ValueError("no regressors left")

    monkeypatch.setattr(tanks, "_identify", broken)
    u = np.zeros(1024)
    out = tanks._cv_case((u, u, tanks._Candidate(2, 2, 2, 1.0, True), 0, 5))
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
