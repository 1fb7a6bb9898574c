"""Table 3.6 (and Figs 3.6-3.7): PWARX models of nonlinear system 2 (3.28), Classifiers I and II."""

from __future__ import annotations

from pwaopt.studies._chapter3 import nonlinear_study
from pwaopt.studies._framework import StudyContext, StudyResult, study

#: Table 3.6 of the thesis.
REFERENCE = {
    ("standard", 1): 59.1, ("standard", 2): 80.2, ("standard", 4): 85.9, ("standard", 8): 87.7,
    ("modified", 1): 59.1, ("modified", 2): 79.9, ("modified", 4): 85.3, ("modified", 8): 86.7,
}


@study("table-3-6", "Fit of PWARX models of nonlinear system 2 (3.28), N = 1..8, Classifier I and II")
def run(ctx: StudyContext) -> StudyResult:
    """Section 3.6.4: x(t) = [y(t), y(t-1), u(t), u(t-1)], x~(t) without u(t), test input (3.33)."""
    return nonlinear_study(
        ctx, name="nl2", na=2, nb=2, n_models=(1, 2, 4, 8), regressors=("standard", "modified"),
        reference=REFERENCE, equation="Nonlinear system 2 (3.28)", figure="fig-3-6-7-{}.png", similar_tol=2.0,
    )
