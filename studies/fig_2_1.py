"""Figures 2.1 and 2.2: online identification of (2.54) by the weighted projection algorithm (2.59)-(2.60)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

import pwaopt as po
from pwaopt.studies._chapter2 import LABELS, as_row, matched, switched_data
from pwaopt.studies._framework import StudyContext, StudyResult, check, study

#: Length of the online data stream (full, quick).  The thesis's figures do
#: not state it; 3000 samples let one pass settle in the noiseless case.
_T_STREAM = (3000, 600)
#: Seeds of the verdict (new data and initial parameters each).
_N_SEEDS = 5
#: "Identified correctly" (noiseless, Fig. 2.1) / "can still be estimated" (noise std 0.1, Fig. 2.2):
#: every final parameter within this of the truth.
_FINAL_TOL = {0.0: 0.01, 0.1: 0.1}


def _final_error(args: tuple[int, float, int]) -> float:
    """Largest final parameter error of one pass of the online algorithm (seed, noise std, samples)."""
    seed, noise, T = args
    data = switched_data(seed, noise=noise, T=T)
    est = po.OnlineSwitchedLS(4, random_state=seed).fit(data.Phi, data.Y)
    return po.max_parameter_error(est.theta_, data.theta_true)


def _online(ctx: StudyContext, noise: float, name: str) -> StudyResult:
    T = _T_STREAM[1] if ctx.quick else _T_STREAM[0]
    data = switched_data(ctx.seed, noise=noise, T=T)
    est = po.OnlineSwitchedLS(4, random_state=ctx.seed).fit(data.Phi, data.Y)
    perm = po.match_models(est.theta_, data.theta_true)
    hist = est.history_[:, perm]  # (T + 1, 4, 4)
    err = np.abs(hist - data.theta_true[None]).reshape(len(hist), -1).max(axis=1)
    settle = {}
    for tol in (0.1, 0.01):
        hit = np.flatnonzero(err < tol)
        after = [k for k in hit if np.all(err[k:] < tol)]
        settle[tol] = int(after[0]) if after else None
    table = [
        {"row": "final estimate", **as_row(matched(est.theta_, data.theta_true))},
        {"row": "true", **as_row(data.theta_true)},
    ]
    finals = np.array(ctx.map(_final_error, [(ctx.seed + i, noise, T) for i in range(_N_SEEDS)]))
    claim = ("the subsystem parameters can be identified correctly by the online algorithm (Fig. 2.1)" if noise == 0
             else f"despite the noise (std {noise:g}) the parameters can still be estimated online (Fig. 2.2)")
    verdict = check("online estimates converge", claim, finals, bound=_FINAL_TOL[noise], sense="<=", tolerance=0.0,
                    how=f"largest |theta - theta*| after one pass over {T} samples, mean over seeds "
                        f"{ctx.seed}..{ctx.seed + _N_SEEDS - 1} (data and initial parameters)")
    notes = [
        f"One pass over {T} samples of (2.54), u uniform in [0, 10], random switching, noise std {noise}; "
        f"random initial parameters in [0, 1) (seed {ctx.seed}).",
        f"Largest final parameter error {err[-1]:.3g}; every parameter stays within 0.1 from sample "
        f"{settle[0.1]} and within 0.01 from sample {settle[0.01]} (None: never).",
        "The thesis's figures give no numbers; compare the shapes of the trajectories.",
    ]
    fig = Figure(figsize=(8, 6))
    axes = fig.subplots(2, 2, sharex=True)
    for m, ax in enumerate(axes.ravel()):
        for k in range(4):
            line = ax.plot(hist[:, m, k], label=LABELS[4 * m + k])[0]
            ax.axhline(data.theta_true[m, k], color=line.get_color(), ls=":", lw=0.8)
        ax.set_title(f"subsystem {m + 1}")
        ax.legend(fontsize=7, loc="lower right")
    for ax in axes[1]:
        ax.set_xlabel("sample")
    fig.suptitle(f"Online estimates, noise std {noise}")
    return StudyResult(table=table, figures={f"{name}.png": fig}, notes=notes, verdicts=[verdict])


@study("fig-2-1", "Online parameter estimates of (2.54), noiseless")
def fig_2_1(ctx: StudyContext) -> StudyResult:
    """Fig. 2.1: parameter trajectories of the projection algorithm, noiseless."""
    return _online(ctx, 0.0, "fig-2-1")


@study("fig-2-2", "Online parameter estimates of (2.54), noise std 0.1")
def fig_2_2(ctx: StudyContext) -> StudyResult:
    """Fig. 2.2: parameter trajectories of the projection algorithm, noise std 0.1."""
    return _online(ctx, 0.1, "fig-2-2")
