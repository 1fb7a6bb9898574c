"""Fig. 4.4: NL2 (4.16), Method IV, N = 2, 4, 8, reference (4.21), with the one-step-ahead law (4.9)."""

from __future__ import annotations

from typing import Any

from pwaopt import signals
from pwaopt.studies._chapter4 import better_at_every_n, method_study
from pwaopt.studies._framework import StudyContext, StudyResult, study


def _claims(rows: list[dict[str, Any]], n_seeds: int) -> list[Any]:
    return [better_at_every_n("IV significantly better than I", "Method IV improves the control significantly over "
                              "Method I (Fig. 4.4)", rows, "IV", "I (same data)", n_seeds)]


@study("fig-4-4", title="NL2 (4.16), Method IV, N = 2, 4, 8, reference (4.21)")
def run(ctx: StudyContext) -> StudyResult:
    """Method IV on NL2 (section 4.4.2)."""
    return method_study(
        ctx,
        name="nl2",
        method="IV",
        figure="Fig 4.4",
        reference=signals.reference_4_21(200),
        quick_reference=signals.reference_4_21(40),
        n_models=(2, 4, 8),
        contrast="I",
        claims=_claims,
        lam=0.0,
        thesis="control performance improved significantly compared with Method I; more than two minutes for 200 samples with N = 8.",
    )
