"""Benchmark: solve time per step and optimality of the predictive-control solvers vs horizon H and modes N (NL2).

For each N and H one closed loop of NL2 (4.16) on reference (4.21) with
``|u| <= 1.5``, ``|du| <= 0.5`` is run with the exact ``"enumerate"``
solver applied; at every step the same problem (same histories, same
reference preview) is also solved by ``"milp"`` (HiGHS, 1-norm cost),
``"miqp"`` (Bonmin), and the multiple-shooting NLP of the smooth model with
FATROP, sqpmethod (qrqp) and IPOPT, so that all times come from the same run
on the same problems.  Per solver: ms per step (mean, median), the share of
steps proven optimal, the largest optimality gap reported, and the largest
excess of the plan's quadratic cost on the hard model over the exact
optimum (the enumeration's; 0 for an exact quadratic solver, positive for
the 1-norm MILP and for the NLPs, which optimise the smooth model), also on
the steps the solver proved optimal only.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure
from pwaopt.studies._framework import StudyContext, StudyResult, check, study
from pwaopt.studies._mpc import (
    FAILED_FITS,
    MI_TIME_LIMIT,
    PLANTS,
    TEMPERATURE,
    Shadow,
    identify,
    load_note,
)

import pwaopt as po
from pwaopt import signals

#: Exact solvers and the NLPs; Bonmin only where its time stays reasonable.
SHADOWS: tuple[str, ...] = ("milp", "miqp", "fatrop", "sqp", "ipopt")
MIQP_LIMIT = {"H": 5, "N": 4}


def _bench(ctx: StudyContext, n: int, H: int, T: int) -> list[dict[str, Any]]:
    from pwaopt.control import closed_loop
    from pwaopt.control.predictive import PredictiveControl

    st = PLANTS["nl2"]
    model = identify("nl2", n, "standard", quick=ctx.quick, seed=ctx.seed)
    ref = signals.reference_4_21(T)
    kw = {"u_bounds": st.u_bounds, "rate_limit": st.rate_limit, "preview": ref}
    lead = PredictiveControl(model, horizon=H, solver="enumerate", **kw)
    names = [s for s in SHADOWS if not (s == "miqp" and (H > MIQP_LIMIT["H"] or n > MIQP_LIMIT["N"]))]
    if ctx.quick:
        names = [s for s in names if s != "ipopt" or H <= 5]
    extra = {"milp": {"time_limit": MI_TIME_LIMIT}, "miqp": {"time_limit": MI_TIME_LIMIT}}
    extra.update({s: {"temperature": TEMPERATURE} for s in ("fatrop", "sqp", "ipopt")})
    shadows = {s: PredictiveControl(model, horizon=H, solver=s, **kw, **extra.get(s, {})) for s in names}
    sh = Shadow(lead, shadows)
    res = closed_loop(po.models.get("nl2"), sh, ref)
    best = []
    for (info, _), (y, u, r) in zip(sh.lead_log, sh.inputs):
        best.append(lead.plan_cost(y, u, info.plan_u, r) if info.feasible else np.nan)
    best = np.array(best)

    def row(name: str, log: list[tuple[Any, float]]) -> dict[str, Any]:
        t = np.array([s for _, s in log])
        infos = [i for i, _ in log]
        quad = np.array([lead.plan_cost(y, u, i.plan_u, r) for i, (y, u, r) in zip(infos, sh.inputs)])
        ok = np.isfinite(best)
        excess = quad[ok] - best[ok]
        proven = np.array([i.optimal for i in infos])[ok]
        gaps = np.array([i.gap for i in infos if i.feasible and np.isfinite(i.gap)])
        return {"N": n, "H": H, "solver": name, "ms per step": 1e3 * float(t.mean()),
                "median ms": 1e3 * float(np.median(t)),
                "proven optimal share": float(np.mean([i.optimal for i in infos])),
                "max gap": float(gaps.max()) if gaps.size else (0.0 if all(i.optimal for i in infos) else float("inf")),
                "max quadratic cost excess": float(excess.max()) if excess.size else float("nan"),
                "max excess where proven optimal": float(excess[proven].max()) if proven.any() else float("nan"),
                "fallback steps": int(sum(not i.feasible for i in infos))}

    rows = [row("enumerate", sh.lead_log)]
    rows[0]["partition"] = model.classifier_.kind
    rows[0]["tracking error variance"] = res.tracking_error_variance()
    rows += [row(s, sh.log[s]) for s in names]
    return rows


@study("bench-mpc", title="Predictive control solvers on NL2: ms per step and optimality gap vs horizon and N")
def run(ctx: StudyContext) -> StudyResult:
    """Time per step and gaps (quick: N = 4, H = 5, 15 steps)."""
    ns = (4,) if ctx.quick else (2, 4, 8)
    hs = (5,) if ctx.quick else (1, 2, 5, 10)
    T = 15 if ctx.quick else 200
    rows: list[dict[str, Any]] = []
    for n in ns:
        for H in hs:
            rows += _bench(ctx, n, H, T)
    at = {r["solver"]: r for r in rows if r["N"] == 4 and r["H"] == 5}
    notes = []
    verdicts = []
    exact = {s: at[s] for s in ("enumerate", "milp", "miqp") if s in at}
    if exact:
        fastest = min(exact, key=lambda s: exact[s]["ms per step"])
        ms = exact[fastest]["ms per step"]
        notes.append(
            "H = 5, N = 4, exact solvers: " + ", ".join(
                f"{s} {r['ms per step']:.3g} ms/step (proven optimal on {100 * r['proven optimal share']:.0f} % "
                f"of steps, largest gap {r['max gap']:.2g})" for s, r in exact.items())
            + f"; fastest: {fastest}, {ms:.3g} ms/step ({'under' if ms < 20 else 'not under'} 20 ms).")
        gap = max(r["max gap"] for r in exact.values())
        verdicts.append(check("exact solvers gap 0", "the mixed-integer solvers and the enumeration are proven "
                              "optimal (gap 0) at H = 5, N = 4", gap, bound=1e-6, sense="<=", tolerance=0.0,
                              source="study", how="largest optimality gap reported on the solved steps"))
        verdicts.append(check("fastest exact under 20 ms", "the fastest exact solver takes under 20 ms per step at "
                              "H = 5, N = 4", ms, bound=20.0, sense="<=", tolerance=0.0, source="study",
                              how=f"ms per step of {fastest}, wall clock", timing=True))
        if "miqp" in exact:
            diff = exact["miqp"]["max excess where proven optimal"]
            notes.append(f"miqp's plans against the enumeration's (both exact, quadratic cost): largest cost "
                         f"difference {diff:.2g} on the steps Bonmin proved optimal, "
                         f"{exact['miqp']['max quadratic cost excess']:.2g} on all steps.")
            verdicts.append(check("miqp equals enumerate", "Bonmin's MIQP and the enumeration reach the same cost",
                                  abs(diff), bound=1e-6, sense="<=", tolerance=0.0, source="study",
                                  how="largest |cost of miqp's plan - cost of the enumeration's| on the hard model, steps "
                                  "Bonmin proved optimal", timing=True))  # which steps those are depends on the speed
    nlp = {s: at[s] for s in ("fatrop", "sqp", "ipopt") if s in at}
    if nlp:
        fast = min((s for s in nlp if s != "ipopt"), key=lambda s: nlp[s]["ms per step"], default=None)
        txt = ", ".join(f"{s} {r['ms per step']:.3g} ms/step" for s, r in nlp.items())
        if fast is not None:
            ms = nlp[fast]["ms per step"]
            txt += f"; fastest of FATROP/sqpmethod: {fast}, {ms:.3g} ms/step ({'under' if ms < 5 else 'not under'} 5 ms)"
            verdicts.append(check("FATROP or sqpmethod under 5 ms", "the smooth NLP with FATROP or sqpmethod takes "
                                  "under 5 ms per step at H = 5, N = 4", ms, bound=5.0, sense="<=", tolerance=0.0,
                                  source="study", how=f"ms per step of {fast}, wall clock", timing=True))
            if "ipopt" in nlp:
                txt += f", {nlp['ipopt']['ms per step'] / ms:.1f}x faster than IPOPT on the same problems"
        notes.append("H = 5, N = 4, smooth-model NLP (same run, same problems): " + txt + ".")
    for key, err in FAILED_FITS.items():
        if key[0] == "nl2" and key[3] == ctx.quick:
            notes.append(f"N = {key[1]}: PWARX's default fit failed ({err}); that N uses the logistic model "
                         "(column 'partition').")
    notes.append(f"Bonmin (miqp) runs for H <= 5 and N <= 4 only; milp and miqp have {MI_TIME_LIMIT:g} s per step "
                 "(a time-out without an incumbent falls back, counted in 'fallback steps'). " + load_note())
    fig = Figure(figsize=(6.5, 4.0))
    ax = fig.add_subplot()
    for s in ("enumerate",) + SHADOWS:
        pts = [(r["H"], r["ms per step"]) for r in rows if r["solver"] == s and r["N"] == (4 if 4 in ns else ns[0])]
        if pts:
            ax.semilogy(*zip(*pts), marker="o", label=s)
    ax.set_xlabel("horizon H")
    ax.set_ylabel("ms per step")
    ax.set_title("NL2, N = 4: solve time per step")
    ax.legend(fontsize=7)
    return StudyResult(table=rows, figures={"bench_mpc.png": fig}, notes=notes, verdicts=verdicts,
                       keys=["N", "H", "solver"])
