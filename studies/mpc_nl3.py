"""Predictive control of NL3 (4.22), the Narendra-Li benchmark, over its identified PWARX model.

NL3 tracks reference (4.27) with ``|u| <= 2`` and ``|u(t) - u(t-1)| <= 0.4``.
Rows as in ``mpc-nl2``: Method IV (H = 1), every solver at H = 2, 5, 10, and
the oracle NMPC on the true state-space plant (its state replayed from the
known initial state and the applied inputs).  The model: N = 4, na = nb = 3
(Classifier I on x(t) of (4.24)), polyhedral (pairwise) regions
(:mod:`pwaopt.studies._mpc`).
"""

from __future__ import annotations

from pwaopt.studies._chapter4 import tracking_figure
from pwaopt.studies._framework import StudyContext, StudyResult, study
from pwaopt.studies._mpc import load_note, tracking_study, tracking_verdicts

from pwaopt import signals


@study("mpc-nl3", title="Predictive control of NL3 on its PWARX model (N = 4, |u| <= 2, |du| <= 0.4): "
                        "horizons, solvers, oracle NMPC")
def run(ctx: StudyContext) -> StudyResult:
    """Tracking error variance and ms/step per horizon and solver (quick: H = 5, two solvers, 30 steps)."""
    T = 30 if ctx.quick else 200
    ref = signals.reference_4_27(T)
    rows, summary, runs = tracking_study(ctx, "nl3", reference=ref, horizons=(2, 5, 10), quick_horizons=(5,),
                                         quick_solvers=("enumerate", "fatrop"))
    verdicts, notes = tracking_verdicts(summary, 5)
    notes.append("Solvers: enumerate, miqp (Bonmin), the NLPs: quadratic cost; milp (HiGHS): 1-norm cost. "
                 f"miqp only up to H = 5. {load_note()}")
    fig = tracking_figure(runs, "NL3, reference (4.27), |u| <= 2, |du| <= 0.4")
    return StudyResult(table=rows, figures={"mpc_nl3.png": fig}, notes=notes, verdicts=verdicts,
                       keys=["controller", "solver", "H"])
