"""Table 3.10 (and Figs 3.21-3.22): PWARX models of the single-link robotic arm, N = 1, 2, 4, 8."""

from __future__ import annotations

import numpy as np

import pwaopt as po
from pwaopt.studies._chapter3 import ARM, MLP_OPTIONS, MLP_QUICK, fit_quiet, single_thread
from pwaopt.studies._framework import StudyContext, StudyResult, combine, ordering, study
from matplotlib.figure import Figure

#: Table 3.10 of the thesis: N -> (training, test).
REFERENCE = {1: (96.26, 96.37), 2: (97.49, 97.59), 4: (98.14, 98.14), 8: (98.33, 98.49)}
#: Seeds of the quick version (the full one uses ARM.n_seeds), and the Fit difference (points) that is none.
N_SEEDS_QUICK = 3
FIT_TOL = 0.005


@single_thread
def _case(args: tuple[int, int, bool]) -> dict:
    n_models, seed, quick = args
    plant = po.models.get("robot-arm")
    n_train = 800 if quick else ARM.n_train
    n_test = 300 if quick else ARM.n_test
    u = po.signals.reference_3_49(n_train, random_state=seed)
    y = plant.simulate(u)
    u_test = po.signals.reference_3_51(n_test)
    y_test = plant.simulate(u_test)
    model = po.PWARX(n_models=n_models, na=ARM.na, nb=ARM.nb, method="lhm", classifier="mlp",
                     regressor="modified", classifier_options=MLP_QUICK if quick else MLP_OPTIONS,
                     refinement="none", random_state=seed)
    model, seconds, conv = fit_quiet(model, u, y)
    return {
        "N": n_models, "seed": seed, "seconds": seconds, "conv": conv,
        "train": (model.score(u, y), model.score(u, y, kind="simulation")),
        "test": (model.score(u_test, y_test), model.score(u_test, y_test, kind="simulation")),
        "errors": (y - model.predict(u, y), y_test - model.predict(u_test, y_test)),
    }


@study("table-3-10", "Fit of PWARX models of the single-link robotic arm, N = 1, 2, 4, 8, training and test")
def run(ctx: StudyContext) -> StudyResult:
    """Section 3.7.2: (3.45)-(3.48), LHM + MLP on x~(t), training reference (3.49), test (3.51)."""
    Ns = ARM.n_models[:2] if ctx.quick else ARM.n_models
    n_seeds = N_SEEDS_QUICK if ctx.quick else ARM.n_seeds
    results = ctx.map(_case, [(N, ctx.seed + i, ctx.quick) for N in Ns for i in range(n_seeds)])
    table, ref = [], []
    for N in Ns:
        runs = [r for r in results if r["N"] == N]
        table.append({
            "N": N,
            "training one-step (%)": float(np.mean([r["train"][0] for r in runs])),
            "test one-step (%)": float(np.mean([r["test"][0] for r in runs])),
            "training free-run (%)": float(np.mean([r["train"][1] for r in runs])),
            "test free-run (%)": float(np.mean([r["test"][1] for r in runs])),
            "identification seconds": float(np.mean([r["seconds"] for r in runs])),
            "runs": len(runs),
        })
        if N in REFERENCE:
            ref.append({"N": N, "training one-step (%)": REFERENCE[N][0], "test one-step (%)": REFERENCE[N][1]})
    figures = {}
    for idx, fname, label in ((0, "fig-3-21.png", "training"), (1, "fig-3-22.png", "test")):
        fig = Figure(figsize=(8, 1.6 * len(Ns) + 0.6))
        axes = fig.subplots(len(Ns), 1, sharex=True, squeeze=False)[:, 0]
        for ax, N in zip(axes, Ns):
            r = next(r for r in results if r["N"] == N and r["seed"] == ctx.seed)
            e = r["errors"][idx]
            ax.plot(np.arange(e.shape[0]) * 0.1, e, "k-", lw=0.7)
            ax.set_ylabel("error [rad]")
            ax.set_title(f"N = {N}: one-step Fit {r['train' if idx == 0 else 'test'][0]:.2f} %", fontsize=9)
        axes[-1].set_xlabel("t [s]")
        fig.suptitle(f"Robotic arm, {label} set: one-step identification error alpha - alpha_hat")
        fig.tight_layout()
        figures[fname] = fig
    fits = {(k, N): np.array([r[k][0] for r in sorted((r for r in results if r["N"] == N), key=lambda r: r["seed"])])
            for k in ("train", "test") for N in Ns}
    verdicts = [combine(
        "Fit increases with N", "the data fit improves as the number of subsystems increases, on the training and "
        "the test set (Table 3.10)",
        [ordering(label, f"{label} Fit increases with N", {N: fits[(k, N)] for N in Ns}, better="higher",
                  tolerance=FIT_TOL, how="one-step Fit (%)") for k, label in (("train", "training"), ("test", "test"))],
        how=f"one-step Fit (%) of consecutive N, paired by seed over {n_seeds} seed(s) from {ctx.seed}")]
    notes = [
        "Plant 'robot-arm': a simulated stand-in for the thesis's arm (pendulum (3.44) with a PD loop, 10 Hz), "
        "not the hardware; its input is the PD reference r(t), as in the thesis.",
        f"Training: {800 if ctx.quick else ARM.n_train} samples of (3.49) (eps(t) seeded by the run's seed); test: "
        f"{300 if ctx.quick else ARM.n_test} samples of (3.51). x(t) = [alpha(t), alpha(t-1), u(t), u(t-1)], "
        f"LHM, Classifier II (MLP on x~(t), {MLP_QUICK if ctx.quick else MLP_OPTIONS}).",
        f"Means over {n_seeds} seed(s) from {ctx.seed}. Fit (3.50) is one-step; the free-run Fit is given beside it.",
        "Figs 3.21-3.22 plot the identification errors (one-step), as the thesis's do.",
    ]
    return StudyResult(table=table, reference=ref, figures=figures, notes=notes, keys=["N"],
                       compare=["training one-step (%)", "test one-step (%)"], verdicts=verdicts)
