"""Fig. 4.5: NL2 (4.16), Method V, N = 2, 4, 8, reference (4.21), with the one-step-ahead law (4.9)."""

from __future__ import annotations

from typing import Any

import numpy as np

from pwaopt import signals
from pwaopt.studies._chapter4 import faster, log_variances, method_study
from pwaopt.studies._framework import StudyContext, StudyResult, check, combine, study

#: "Tracks rather well": tracking-error variance at most this, a tenth of the variance of (4.21) (1.0).
GOOD_TRACKING = 0.1


def _claims(rows: list[dict[str, Any]], n_seeds: int) -> list[Any]:
    ns = [n for n in sorted({r["N"] for r in rows}) if n >= 4] or sorted({r["N"] for r in rows})[-1:]
    return [
        combine("V tracks well", f"with {' or '.join(map(str, ns))} subsystems Method V tracks the reference rather "
                "well (Fig. 4.5)",
                [check(f"N={n}", "error variance small", log_variances(rows, "V", n), bound=np.log10(GOOD_TRACKING),
                       sense="<=", tolerance=0.0, how="log10 tracking-error variance") for n in ns],
                how=f"log10 tracking-error variance of Method V, mean over {n_seeds} identification seeds, against "
                    f"log10 {GOOD_TRACKING} ('rather well': at most {GOOD_TRACKING:.0%} of the variance of (4.21), "
                    "1.0)"),
        faster("V much faster than IV", f"Method V is much faster than Method IV (section 4.4.2: two seconds against "
               f"more than two minutes), N = {max(ns)}", rows, "V", "IV (same data)", max(ns)),
    ]


@study("fig-4-5", title="NL2 (4.16), Method V, N = 2, 4, 8, reference (4.21)")
def run(ctx: StudyContext) -> StudyResult:
    """Method V on NL2 (section 4.4.2)."""
    return method_study(
        ctx,
        name="nl2",
        method="V",
        figure="Fig 4.5",
        reference=signals.reference_4_21(200),
        quick_reference=signals.reference_4_21(40),
        n_models=(2, 4, 8),
        contrast="IV",
        claims=_claims,
        lam=0.0,
        thesis="tracks rather well with 4 or 8 subsystems; two seconds for 200 samples with N = 8.",
    )
