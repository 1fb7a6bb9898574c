"""``pwaopt demo``: the main job, end to end, on nonlinear system 2 (4.16).

1. Excite NL2 with a uniform random input in [-2.2, 2.2] (section 3.6.4).
2. Identify two PWARX models with N = 4 (LHM + MLP classifier): Classifier I
   on x(t) and Classifier II on x~(t).
3. Track reference (4.21) with the one-step-ahead law (4.9) under Method I
   (previous mode), Method IV (classifier engaged, solved exactly) and
   Method V (Classifier II), with the input bounded to the training range.
4. Print a table (tracking-error variance, ms per step) and save a figure.

It uses a smaller training set than the thesis (:data:`N_TRAIN` samples, a
20-unit MLP trained for :data:`MLP_ITER` iterations) to stay under a minute.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from pwaopt.studies._framework import compare, markdown_table

import pwaopt as po
from pwaopt.control import OneStepAhead
from pwaopt.control.closed_loop import closed_loop
from pwaopt.output import check_output, check_output_folder, save_figure

N_MODELS = 4
N_TRAIN = 2000
MLP_ITER = 300
N_REF = 200
#: Method I "very poor" against IV and V: a tracking-error variance larger by more than a factor of 2 (log10).
TOL_POOR = float(np.log10(2.0))


def _verdict(rows: list[dict]) -> str:
    """Thesis section 4.4.2 (Method I tracks far worse than IV and V), decided on this one run."""
    var = {r["method"]: r["tracking error variance"] for r in rows}
    worse = max(var["IV"], var["V"])
    v = compare("I worse than IV and V", "Method I (assumes the mode does not switch) tracks far worse than the "
                "worse of Methods IV and V (thesis section 4.4.2)", [np.log10(worse)], [np.log10(var["I"])],
                better="lower", tolerance=TOL_POOR, labels=("IV/V", "I"),
                how="log10 tracking-error variance of this one run; 'far worse': by more than a factor of 2")
    ratio = var["I"] / worse if worse > 0 else float("inf")
    return (f"\nMethod I has {ratio:.3g} times the error variance of the worse of Methods IV (classifier inside "
            f"the optimisation) and V (classifier without u(t)). Thesis section 4.4.2, Method I far worse "
            f"(a factor of 2 or more): {v.outcome} in this run (one seed).\n")


def run_demo(out: Path | str, *, seed: int = 0) -> str:
    """Run the demo, save its figure under ``out`` and return the text to print."""
    from pwaopt.pwarx import PWARX

    out = check_output_folder(out, "out")
    check_output(out / "demo.png", "figure", figure=True)  # before the work, as every output
    start = time.perf_counter()
    plant = po.models.get("nl2")
    lo, hi = plant.default_input_range
    u = po.signals.uniform(N_TRAIN + 1, lo, hi, random_state=seed)
    y = plant.simulate(u)
    models = {}
    fit_seconds = {}
    for regressor in ("standard", "modified"):
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", po.exceptions.ConvergenceWarning)
            models[regressor] = PWARX(
                n_models=N_MODELS, na=2, nb=2, method="lhm", classifier="mlp", regressor=regressor, refinement="none",
                classifier_options={"hidden_layer_sizes": (20,), "max_iter": MLP_ITER},
                random_state=seed,
            ).fit(u, y)
        fit_seconds[regressor] = time.perf_counter() - t0
    u_test = po.signals.input_3_26(300)
    y_test = plant.simulate(u_test)
    ref = po.signals.reference_4_21(N_REF)
    cases = [
        ("I", "standard", "Method I: previous mode"),
        ("IV", "standard", "Method IV: classifier in the optimisation (exact)"),
        ("V", "modified", "Method V: Classifier II"),
    ]
    rows = []
    runs = []
    for method, regressor, label in cases:
        ctrl = OneStepAhead(models[regressor], method=method, solver="exact", lam=0.0, u_bounds=(lo, hi))
        res = closed_loop(plant, ctrl, ref)
        runs.append((label, res))
        rows.append({
            "method": method,
            "classifier": "I (x)" if regressor == "standard" else "II (x~)",
            "model Fit %": models[regressor].score(u_test, y_test),
            "tracking error variance": res.tracking_error_variance(),
            "ms per step": 1e3 * res.mean_step_seconds,
            "fallback steps": res.n_infeasible,
        })

    fig = Figure(figsize=(7.5, 7.5))
    axes = fig.subplots(len(runs) + 1, 1, sharex=True)
    t = np.arange(N_REF)
    for ax, (label, res) in zip(axes, runs):
        ax.plot(t, res.reference, "-", color="k", lw=1.2, label="reference (4.21)")
        ax.plot(t, res.y, "--", color="tab:red", lw=1.2, label="NL2 output")
        ax.set_title(f"{label}: error variance {res.tracking_error_variance():.3g}", fontsize=9)
        ax.set_ylabel("y")
    axes[0].legend(loc="upper right", fontsize=8)
    for (label, res), mk in zip(runs, ("o", "s", "^")):
        axes[-1].plot(t, res.mode, mk, ms=3, label=label.split(":")[0])
    axes[-1].set_ylabel("mode used")
    axes[-1].set_xlabel("t (samples)")
    axes[-1].legend(fontsize=7, ncol=3)
    fig.suptitle(f"pwaopt demo: NL2 (4.16), PWARX with N = {N_MODELS}, one-step-ahead control (4.9)", fontsize=10)
    fig.tight_layout()
    path = out / "demo.png"
    save_figure(fig, path)
    total = time.perf_counter() - start
    return (
        f"pwaopt demo: identified nonlinear system 2 (4.16) as a PWARX model with N = {N_MODELS} "
        f"from {N_TRAIN} random input-output samples (LHM + MLP classifier, "
        f"{fit_seconds['standard']:.1f} s with Classifier I, {fit_seconds['modified']:.1f} s with Classifier II), "
        f"then made it track r(t) = sin(2 pi t/10) + sin(2 pi t/50) for {N_REF} samples.\n\n"
        + markdown_table(rows)
        + _verdict(rows)
        + f"\nfigure: {path}\ntotal time: {total:.1f} s"
    )
