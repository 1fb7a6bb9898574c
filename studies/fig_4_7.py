"""Fig. 4.7: NL3 (4.22), Method IV, N = 2, 4, reference (4.27), with the weighted law (4.10)."""

from __future__ import annotations

from typing import Any

from pwaopt import signals
from pwaopt.studies._chapter4 import better_at_every_n, method_study
from pwaopt.studies._framework import StudyContext, StudyResult, study
from pwaopt.studies.fig_4_6 import LAM_NL3


def _claims(rows: list[dict[str, Any]], n_seeds: int) -> list[Any]:
    return [better_at_every_n("IV significantly better than I", "Method IV, although not perfect, improves the "
                              "control significantly over Method I (Fig. 4.7)", rows, "IV", "I (same data)", n_seeds)]


@study("fig-4-7", title="NL3 (4.22), Method IV, N = 2, 4, reference (4.27)")
def run(ctx: StudyContext) -> StudyResult:
    """Method IV on NL3 (section 4.4.3)."""
    return method_study(
        ctx,
        name="nl3",
        method="IV",
        figure="Fig 4.7",
        reference=signals.reference_4_27(200),
        quick_reference=signals.reference_4_27(40),
        n_models=(2, 4),
        contrast="I",
        claims=_claims,
        lam=LAM_NL3,
        thesis="not yet perfect but improved significantly compared with Method I; more than three minutes with N = 4.",
    )
