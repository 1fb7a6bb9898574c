"""Fig. 4.6: NL3 (4.22), Method I, N = 2, 4, reference (4.27), with the weighted law (4.10)."""

from __future__ import annotations

from typing import Any

from pwaopt import signals
from pwaopt.studies._chapter4 import better_at_every_n, method_study
from pwaopt.studies._framework import StudyContext, StudyResult, study

#: Input weight of the weighted law (4.10) for NL3; the thesis does not give it.
LAM_NL3 = 0.01


def _claims(rows: list[dict[str, Any]], n_seeds: int) -> list[Any]:
    return [better_at_every_n("I very poor", "Method I tracks very poorly: far worse than Method IV on the same "
                              "models (Figs 4.6-4.7)", rows, "IV (same data)", "I", n_seeds,
                              meaning="'far worse': by more than a factor of 2")]


@study("fig-4-6", title="NL3 (4.22), Method I, N = 2, 4, reference (4.27)")
def run(ctx: StudyContext) -> StudyResult:
    """Method I on NL3 (section 4.4.3)."""
    return method_study(
        ctx,
        name="nl3",
        method="I",
        figure="Fig 4.6",
        reference=signals.reference_4_27(200),
        quick_reference=signals.reference_4_27(40),
        n_models=(2, 4),
        contrast="IV",
        claims=_claims,
        lam=LAM_NL3,
        thesis="very poor for Method I.",
    )
