"""Fig. 4.2: nonlinear system 1 (4.13), Method III against Method IV, N = 4, reference (4.15)."""

from __future__ import annotations

from typing import Any

from pwaopt import signals
from pwaopt.studies._chapter4 import better_at_every_n, method_study
from pwaopt.studies._framework import StudyContext, StudyResult, study
from pwaopt.studies.fig_4_1 import FALLBACK, LAM


def _claims(rows: list[dict[str, Any]], n_seeds: int) -> list[Any]:
    return [better_at_every_n("IV significantly better than III", "tracking is significantly improved by Method IV "
                              "over Method III, N = 4 (Fig. 4.2)", rows, "IV", "III (same data)", n_seeds)]


@study("fig-4-2", title="NL1 (4.13), Method III vs Method IV, N = 4, reference (4.15)")
def run(ctx: StudyContext) -> StudyResult:
    """Method IV engages the classifier in the optimisation (section 4.4.1)."""
    result = method_study(
        ctx,
        name="nl1",
        method="IV",
        figure="Fig 4.2",
        reference=signals.reference_4_15(100),
        quick_reference=signals.reference_4_15(40),
        n_models=(4,),
        lam=LAM,
        contrast="III",
        fallback=FALLBACK,
        thesis="tracking is significantly improved by Method IV.",
        claims=_claims,
    )
    result.notes.append(
        f"Fallback rule of both methods when no mode is consistent, as in fig-4-1: {FALLBACK!r} (the mode whose own "
        "law fails Method III's check least); 'fallback steps' counts those steps (the thesis: the cause of "
        "Method III's inaccurate tracking).")
    return result
