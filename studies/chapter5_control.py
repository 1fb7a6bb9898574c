"""Fig. 5.3 and Fig. 5.4: one-step-ahead control of the switched system (5.20), section 5.5.1.

Two controllers (5.67)-(5.68), built on the no-switching models (5.22),
(5.23), against the N**p = 4 controllers (5.67)-(5.70), which add the
transition models (5.24), (5.25). The switching signal is known and
equiprobable at each step; the desired output is a square wave. Fig. 5.3 is
noiseless, Fig. 5.4 adds white measurement noise of variance 0.0011.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

import pwaopt as po
from pwaopt.studies._chapter5 import CONTROL
from pwaopt.studies._framework import StudyContext, StudyResult, check, compare, study
from pwaopt.control.transition_control import simulate_transition_control

LABELS = {False: "2 controllers (5.67)-(5.68)", True: "4 controllers (5.67)-(5.70)"}
#: "Improved significantly" / "much better": the RMS error smaller by more than a factor of 2 (log10).
TOL_MUCH = float(np.log10(2.0))
#: Noiseless, the 4 controllers invert the exact one-step models: RMS error at rounding level.
EXACT_RMS = 1e-9


def _runs(ctx: StudyContext, noise: float) -> tuple[dict, list[dict], dict]:
    plant = po.models.get("ss-5.20")
    T = CONTROL.n_samples
    ref = po.signals.square_wave(T, period=CONTROL.period, low=CONTROL.low, high=CONTROL.high)
    n_runs = CONTROL.n_runs_quick if ctx.quick else CONTROL.n_runs
    seeds = np.random.SeedSequence(ctx.seed).spawn(n_runs)
    shown = {}
    summary = {ut: [] for ut in (False, True)}
    for k, ss in enumerate(seeds):
        rng = np.random.default_rng(ss)
        sigma = rng.integers(0, plant.n_modes, T)  # equiprobable switching
        noise_seed = rng.integers(2**63)
        for ut in (False, True):
            res = simulate_transition_control(
                plant.As, plant.Bs, plant.C, ref, sigma, use_transitions=ut, noise=noise,
                random_state=noise_seed,
            )
            summary[ut].append(res.rms())
            if k == 0:
                shown[ut] = res
    rows = []
    for ut in (False, True):
        res = shown[ut]
        e = res.error[1:]
        rows.append({
            "controllers": LABELS[ut],
            "RMS error": res.rms(),
            "error variance": float(np.var(e)),
            "max |error|": float(np.max(np.abs(e))),
            "max |u|": float(np.max(np.abs(res.u))),
            f"mean RMS ({n_runs} runs)": float(np.mean(summary[ut])),
            f"max RMS ({n_runs} runs)": float(np.max(summary[ut])),
        })
    ratios = np.array(summary[False]) / np.maximum(np.array(summary[True]), np.finfo(float).tiny)
    rows.append({
        "controllers": "ratio 2 / 4",
        "RMS error": rows[0]["RMS error"] / max(rows[1]["RMS error"], np.finfo(float).tiny),
        "error variance": rows[0]["error variance"] / max(rows[1]["error variance"], np.finfo(float).tiny),
        f"mean RMS ({n_runs} runs)": float(np.mean(ratios)),
        "min ratio over runs": float(np.min(ratios)),
    })
    return shown, rows, {"min_ratio": float(np.min(ratios)), "n_runs": n_runs, "rms": summary}


def _figure(shown: dict, title: str, noisy: bool) -> Figure:
    fig = Figure(figsize=(7.5, 5.5))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, ut, tag in zip(axes, (False, True), ("(a)", "(b)")):
        res = shown[ut]
        t = np.arange(len(res.y))
        ax.step(t, res.reference, where="post", color="k", ls="--", lw=1, label="desired output y*")
        if noisy:
            ax.plot(t, res.y_measured, color="0.6", lw=0.8, label="measured output")
        ax.plot(t, res.y, color="C0" if ut else "C3", lw=1.2, label="output y")
        ax.set_title(f"{tag} {LABELS[ut]}")
        ax.set_ylabel("y")
        ax.legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("t")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def _verdicts(noise: float, info: dict, figure: str) -> list:
    n = info["n_runs"]
    tiny = np.finfo(float).tiny
    verdicts = [compare(
        "4 controllers much better", "tracking with the 4 controllers that take the transition models into account "
        f"is much better than with 2 controllers ({figure}" + (", measurement noise of variance 0.0011)" if noise else ")"),
        np.log10(np.maximum(info["rms"][True], tiny)), np.log10(np.maximum(info["rms"][False], tiny)),
        better="lower", tolerance=TOL_MUCH, labels=("4 controllers", "2 controllers"),
        how=f"log10 RMS tracking error, 4 minus 2 controllers, paired over {n} switching signals; 'much': by more "
            "than a factor of 2")]
    if not noise:
        verdicts.append(check(
            "4 controllers exact", "noiseless, the 4 controllers invert the exact one-step models: the error is at "
            "rounding level", info["rms"][True], bound=EXACT_RMS, sense="<=", tolerance=0.0, source="study",
            how=f"RMS tracking error of the 4 controllers, mean over {n} switching signals"))
    return verdicts


def _notes(noise: float, info: dict) -> list[str]:
    return [
        "System (5.20)-(5.21) with the parameters of section 5.5.1 (plant 'ss-5.20'), xi(0) = 0; "
        "switching signal known to the controllers, each subsystem active with probability 1/2 "
        "at every step.",
        f"Desired output: square wave of period {CONTROL.period} samples and levels "
        f"{CONTROL.low:g}/{CONTROL.high:g} (the thesis gives neither period, levels nor length); "
        f"the figure and the first rows use one run of {CONTROL.n_samples} samples, the 'runs' "
        f"columns {info['n_runs']} independent switching signals.",
        "Errors are y*(t) - y(t) of the true output for t >= 1 (y(0) is fixed by the initial "
        "state); u(t) is computed to make y(t+1) = y*(t+1).",
        f"Measurement noise: std {noise:.4g}" + (" (variance 0.0011, as the thesis)." if noise else " (none)."),
        "The thesis gives no numbers for this figure, only the plots.",
        f"Smallest RMS ratio (2 controllers / 4 controllers) over the runs: {info['min_ratio']:.3g}.",
    ]


@study("fig-5-3", title="One-step-ahead control of (5.20): 2 vs 4 controllers, noiseless (Fig. 5.3)")
def run_fig_5_3(ctx: StudyContext) -> StudyResult:
    """Fig. 5.3: tracking with the N no-switching controllers vs the N**p transition-aware ones."""
    shown, rows, info = _runs(ctx, 0.0)
    fig = _figure(shown, "Fig. 5.3: tracking with (a) 2 controllers, (b) 4 controllers", noisy=False)
    return StudyResult(table=rows, figures={"fig-5-3.png": fig}, notes=_notes(0.0, info),
                       verdicts=_verdicts(0.0, info, "Fig. 5.3"))


@study("fig-5-4", title="One-step-ahead control of (5.20) with measurement noise of variance 0.0011 (Fig. 5.4)")
def run_fig_5_4(ctx: StudyContext) -> StudyResult:
    """Fig. 5.4: as Fig. 5.3 with white output-measurement noise of variance 0.0011."""
    noise = float(np.sqrt(CONTROL.noise_variance))
    shown, rows, info = _runs(ctx, noise)
    fig = _figure(
        shown, "Fig. 5.4: tracking with (a) 2 controllers, (b) 4 controllers, noisy output", noisy=True
    )
    return StudyResult(table=rows, figures={"fig-5-4.png": fig}, notes=_notes(noise, info),
                       verdicts=_verdicts(noise, info, "Fig. 5.4"))
