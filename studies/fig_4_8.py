"""Fig. 4.8: NL3 (4.22), Method V, N = 2, 4, reference (4.27), with the weighted law (4.10)."""

from __future__ import annotations

from typing import Any

from pwaopt import signals
from pwaopt.studies._chapter4 import TOL_SIGNIFICANT, faster, log_variances, method_study
from pwaopt.studies._framework import StudyContext, StudyResult, check, combine, study
from pwaopt.studies.fig_4_6 import LAM_NL3


def _claims(rows: list[dict[str, Any]], n_seeds: int) -> list[Any]:
    ns = sorted({r["N"] for r in rows})
    return [
        combine("V comparable to IV", "Method V tracks comparably to Method IV (Fig. 4.8)",
                [check(f"N={n}", f"V comparable to IV at N = {n}",
                       log_variances(rows, "V", n) - log_variances(rows, "IV (same data)", n), bound=0.0, sense="==",
                       tolerance=TOL_SIGNIFICANT, how="log10 variance of V minus IV") for n in ns],
                how=f"log10 tracking-error variance of Method V minus Method IV (same training records), paired over "
                    f"{n_seeds} identification seeds; 'comparable': within a factor of 2"),
        faster("V much faster than IV", f"Method V is much faster than Method IV (section 4.4.3: two seconds against "
               f"more than three minutes), N = {max(ns)}", rows, "V", "IV (same data)", max(ns)),
    ]


@study("fig-4-8", title="NL3 (4.22), Method V, N = 2, 4, reference (4.27)")
def run(ctx: StudyContext) -> StudyResult:
    """Method V on NL3 (section 4.4.3)."""
    return method_study(
        ctx,
        name="nl3",
        method="V",
        figure="Fig 4.8",
        reference=signals.reference_4_27(200),
        quick_reference=signals.reference_4_27(40),
        n_models=(2, 4),
        contrast="IV",
        claims=_claims,
        lam=LAM_NL3,
        thesis="comparable to Method IV; only two seconds.",
    )
