"""Fig. 4.1: control of nonlinear system 1 (4.13) with Method III, N = 1, 2, 4, 16, reference (4.15).

Method III (section 4.3.3) computes the law (4.10) for modes 1, 2, ... in
turn and applies the first whose u(t) makes Classifier I (on x(t) with that
u(t)) pick the mode.  For the steps where no mode is consistent the thesis
only says it "might need to resort to one of the earlier two methods"
(Method I or II).  The figure uses :data:`FALLBACK`, chosen on principle
before any tracking number was looked at: the mode whose own law fails
Method III's check least (largest classifier margin
``score_s - max_{j != s} score_j`` at its own u_s(t)).  The table also
reports the thesis's two options on the same models (``"previous"`` =
Method I, ``"least-cost"`` = Method II).
"""

from __future__ import annotations

from typing import Any

import pwaopt as po
from pwaopt import signals
from pwaopt.studies._chapter4 import TOL_BETTER, identify, log_variances, method_study, result_row, run_controller
from pwaopt.studies._framework import StudyContext, StudyResult, check, combine, compare, study

#: Input weight of the weighted law (4.10); the thesis does not give it.
LAM = 0.01
#: Method III's rule when no mode is consistent (see the module docstring).
FALLBACK = "max-margin"
#: The thesis's own options for that case, reported alongside.
THESIS_FALLBACKS = ("previous", "least-cost")


def _claims(rows: list[dict[str, Any]], n_seeds: int) -> list[Any]:
    """Fig. 4.1's statements, from the per-seed rows of method_study."""
    ns = sorted({r["N"] for r in rows})
    seeds = f"paired by seed over {n_seeds} identification seeds"
    return [
        combine("N > 1 better than N = 1", "with 2, 4 and 16 subsystems NL1 tracks rather well, compared with one "
                "linear model (Fig. 4.1)",
                [compare(f"N={n}", f"N = {n} better than N = 1", log_variances(rows, "III", n),
                         log_variances(rows, "III", 1), better="lower", tolerance=TOL_BETTER,
                         how="log10 tracking-error variance", labels=(f"N={n}", "N=1")) for n in ns if n > 1],
                how=f"log10 tracking-error variance of Method III (fallback {FALLBACK!r}) with N subsystems minus "
                    f"N = 1, {seeds}"),
        check("sometimes no consistent mode", "sometimes none of the computed inputs makes its assumed subsystem "
              "active (Fig. 4.1)", [sum(r["fallback steps"] for r in rows if r["method"] == "III" and r["N"] > 1
                                        and r["seed"] == s) for s in sorted({r["seed"] for r in rows})],
              bound=1.0, sense=">=", tolerance=0.0,
              how="steps on which Method III found no consistent mode, summed over N > 1, mean over seeds"),
    ]


def _model_fits(ns: list[int], *, quick: bool, seed: int) -> dict[int, float]:
    """One-step Fit (3.27), in %, of the study's NL1 models on the test input (3.26)."""
    u = signals.input_3_26(101)
    y = po.models.get("nl1").simulate(u)
    out = {}
    for n in ns:
        y_hat = identify("nl1", n, "standard", quick=quick, seed=seed).predict(u, y)
        out[n] = float(po.fit_percent(y[1:], y_hat[1:]))
    return out


@study("fig-4-1", title="NL1 (4.13), Method III, N = 1, 2, 4, 16, reference (4.15)")
def run(ctx: StudyContext) -> StudyResult:
    """Tracking with Method III for several N (section 4.4.1)."""
    result = method_study(
        ctx,
        name="nl1",
        method="III",
        figure="Fig 4.1",
        reference=signals.reference_4_15(100),
        quick_reference=signals.reference_4_15(40),
        n_models=(1, 2, 4, 16),
        lam=LAM,
        fallback=FALLBACK,
        fallback_contrast=THESIS_FALLBACKS,
        thesis="tracks rather well with 2, 4 and 16 subsystems compared with one linear model; "
        "sometimes inaccurate where no computed u(t) makes its assumed subsystem active.",
        claims=_claims,
    )
    result.notes.append(
        f"When no mode is consistent the figure's rows use fallback {FALLBACK!r} (the mode whose own "
        "law fails Method III's check least; decided before running); the thesis's options, Method I "
        "('previous') and Method II ('least-cost'), are the other rows. When several modes are "
        "consistent the first in mode order is used, as in the thesis (docs/investigations.md records how "
        "much other choices changed)."
    )
    ns = sorted({row["N"] for row in result.table})
    fits = _model_fits(ns, quick=ctx.quick, seed=ctx.seed)
    result.notes.append(
        f"Model check, seed {ctx.seed}: one-step Fit (3.27) on 100 samples of the test input (3.26), as Table 3.5 "
        "(thesis 60/77/85/93 % for N = 1/2/4/16): "
        + ", ".join(f"N = {n}: {f:.0f} %" for n, f in fits.items()) + "."
    )
    if not ctx.quick:
        # are the input bounds why Method III falls back? the same models and loops without them
        ref = signals.reference_4_15(100)
        for n in ns:
            model = identify("nl1", n, "standard", quick=False, seed=ctx.seed)
            res = run_controller("nl1", model, "III", ref, lam=LAM, fallback=FALLBACK, u_bounds=None)
            result.table.append({**result_row(res, method="III (no input bounds)", N=n, fallback=FALLBACK), "seeds": 1})
        bounded = {r["N"]: r for r in result.table if r["method"] == "III" and r.get("fallback") == FALLBACK}
        free = {r["N"]: r for r in result.table if r["method"] == "III (no input bounds)"}
        result.notes.append(
            f"Without input bounds (seed {ctx.seed}): fallback steps "
            + ", ".join(f"N = {n}: {free[n]['fallback steps']:.0f}" for n in ns)
            + " and tracking-error variance " + ", ".join(f"N = {n}: {free[n]['tracking error variance']:.3g}" for n in ns)
            + " (with the bounds, mean over the seeds: fallback steps "
            + ", ".join(f"N = {n}: {bounded[n]['fallback steps']:.1f}" for n in ns) + ").")
    return result
