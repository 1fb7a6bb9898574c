"""Predictive control of NL2 (4.16) over its identified PWARX model: horizons 1, 2, 5, 10, every solver, oracle NMPC.

NL2 tracks reference (4.21) with ``|u| <= 1.5`` and ``|u(t) - u(t-1)| <= 0.5``,
bounds under which the one-step controller struggles (the reference's
steepest slopes need larger increments).  Rows: Method IV (H = 1, exact
solver), :class:`~pwaopt.control.predictive.PredictiveControl` with each
solver at each horizon (quadratic cost, q = 1, lambda = rho = 0, except
``"milp"``'s 1-norm cost), and the oracle NMPC on the true plant with the same
cost and constraints.  The model: N = 4, polyhedral (pairwise) regions,
identified as :mod:`pwaopt.studies._mpc` describes.

The run also checks that H = 1 is Method IV: on every step of a Method IV
closed loop the horizon-1 problem is solved by ``"enumerate"`` and
``"miqp"`` on the same histories, and the costs (4.11) are compared
(:func:`equivalence_rows` gives the cases).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pwaopt.studies._chapter4 import tracking_figure
from pwaopt.studies._framework import StudyContext, StudyResult, check, study
from pwaopt.studies._mpc import (
    PLANTS,
    Shadow,
    identify,
    load_note,
    tracking_study,
    tracking_verdicts,
)

from pwaopt import signals


def equivalence_rows(ctx: StudyContext, n_steps: int) -> tuple[list[dict[str, Any]], float]:
    """Max |cost(4.11) of H = 1 - cost of Method IV| over Method IV closed loops, per reference and solver.

    Two cases: the study's model (pairwise regions) with margin 0 against Method IV's exact solver, and
    the logistic model (affine scores) with the default margin against Method IV's exact and QP solvers.
    For affine scores the region rows are Method IV's constraints ``score_s - score_j >= margin`` exactly;
    for the pairwise kind the margin acts on the pieces' rows instead of the scores, and the two sets
    agree as the margin tends to 0.
    """
    import pwaopt as po
    from pwaopt.control import OneStepAhead, closed_loop
    from pwaopt.control.predictive import PredictiveControl

    st = PLANTS["nl2"]
    bounds = {"u_bounds": st.u_bounds, "rate_limit": st.rate_limit}
    solvers = ("enumerate",) if ctx.quick else ("enumerate", "miqp")
    cases = [("pairwise model, margin 0", identify("nl2", st.n_models, "standard", quick=ctx.quick, seed=ctx.seed),
              {"margin": 0.0}, ("exact",)),
             ("logistic model, margin 1e-3", identify("nl2", st.n_models, "standard", quick=ctx.quick, seed=ctx.seed,
                                                     kind="logistic"), {}, ("exact", "qp"))]
    ref = signals.reference_4_21(n_steps)
    rows = []
    worst = 0.0
    for label, model, extra, references in cases:
        for iv_solver in references:
            lead = OneStepAhead(model, method="IV", solver=iv_solver, **bounds, **extra)
            shadows = {s: PredictiveControl(model, horizon=1, solver=s, **bounds, **extra) for s in solvers}
            sh = Shadow(lead, shadows)
            closed_loop(po.models.get("nl2"), sh, ref)
            iv_cost = np.array([info.cost for info, _ in sh.lead_log])
            for s in solvers:
                costs = np.array([info.cost for info, _ in sh.log[s]])
                feas = np.array([info.feasible for info, _ in sh.log[s]])
                diff = float(np.max(np.abs(costs - iv_cost)))
                worst = max(worst, diff)
                rows.append({"controller": f"H = 1 vs Method IV ({iv_solver}), {label}", "solver": s, "H": 1,
                             "steps": int(n_steps), "max |cost - cost IV|": diff,
                             "fallback steps": int(np.count_nonzero(~feas)),
                             "ms per step": 1e3 * float(np.mean([t for _, t in sh.log[s]]))})
    return rows, worst


@study("mpc-nl2", title="Predictive control of NL2 on its PWARX model (N = 4, |u| <= 1.5, |du| <= 0.5): "
                        "horizons, solvers, oracle NMPC")
def run(ctx: StudyContext) -> StudyResult:
    """Tracking error variance and ms/step per horizon and solver (quick: H = 5, four solvers, 40 steps)."""
    T = 40 if ctx.quick else 200
    ref = signals.reference_4_21(T)
    rows, summary, runs = tracking_study(ctx, "nl2", reference=ref, horizons=(2, 5, 10), quick_horizons=(5,),
                                         quick_solvers=("enumerate", "milp", "fatrop", "sqp"))
    eq_rows, worst = equivalence_rows(ctx, T)
    rows += eq_rows
    verdicts, notes = tracking_verdicts(summary, 5)
    verdicts.append(check("H = 1 is Method IV", "H = 1 equals Method IV (its exact and qp solvers) to solver tolerance over a "
                          f"{T}-step closed loop", worst, bound=1e-6, sense="<=", tolerance=0.0, source="study",
                          how="largest |cost (4.11) of H = 1 - cost of Method IV| over the steps and solvers"))
    notes.append("Solvers: enumerate, miqp (Bonmin), the NLPs: quadratic cost; milp (HiGHS): 1-norm cost. "
                 f"miqp only up to H = 5. {load_note()}")
    fig = tracking_figure(runs, "NL2, reference (4.21), |u| <= 1.5, |du| <= 0.5")
    return StudyResult(table=rows, figures={"mpc_nl2.png": fig}, notes=notes, verdicts=verdicts,
                       keys=["controller", "solver", "H"])
