"""Table 3.7 (and Figs 3.8-3.9): PWARX models of nonlinear system 3 (3.35), Classifiers I and II."""

from __future__ import annotations

from pwaopt.studies._chapter3 import nonlinear_study
from pwaopt.studies._framework import StudyContext, StudyResult, study

#: Table 3.7 of the thesis.
REFERENCE = {
    ("standard", 1): 16.5, ("standard", 2): 50.8, ("standard", 4): 68.4,
    ("modified", 1): 16.5, ("modified", 2): 48.7, ("modified", 4): 62.2,
}


@study("table-3-7", "Fit of PWARX models of nonlinear system 3 (3.35), N = 1, 2, 4, Classifier I and II")
def run(ctx: StudyContext) -> StudyResult:
    """Section 3.6.5: x(t) = [y(t..t-2), u(t..t-2)], x~(t) without u(t), test input (3.38)."""
    return nonlinear_study(
        ctx, name="nl3", na=3, nb=3, n_models=(1, 2, 4), regressors=("standard", "modified"),
        reference=REFERENCE, equation="Nonlinear system 3 (3.35)", figure="fig-3-8-9-{}.png", similar_tol=6.5,
    )
