"""Fig. 4.3: NL2 (4.16), Method I, N = 2, 4, 8, reference (4.21), with the one-step-ahead law (4.9)."""

from __future__ import annotations

from typing import Any

from pwaopt import signals
from pwaopt.studies._chapter4 import better_at_every_n, method_study
from pwaopt.studies._framework import StudyContext, StudyResult, study


def _claims(rows: list[dict[str, Any]], n_seeds: int) -> list[Any]:
    return [better_at_every_n("I very poor", "Method I tracks very poorly: far worse than Method IV on the same "
                              "models (Figs 4.3-4.4)", rows, "IV (same data)", "I", n_seeds,
                              meaning="'far worse': by more than a factor of 2")]


@study("fig-4-3", title="NL2 (4.16), Method I, N = 2, 4, 8, reference (4.21)")
def run(ctx: StudyContext) -> StudyResult:
    """Method I on NL2 (section 4.4.2)."""
    return method_study(
        ctx,
        name="nl2",
        method="I",
        figure="Fig 4.3",
        reference=signals.reference_4_21(200),
        quick_reference=signals.reference_4_21(40),
        n_models=(2, 4, 8),
        contrast="IV",
        claims=_claims,
        lam=0.0,
        thesis="very poor: the assumption sigma(t) = sigma(t-1) does not hold well.",
    )
