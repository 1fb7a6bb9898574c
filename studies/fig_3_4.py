"""Fig. 3.4: free-run prediction of PWA system 2 (3.22) on the test input (3.23), noiseless and noisy."""

from __future__ import annotations

import numpy as np

import pwaopt as po
from pwaopt.studies._chapter3 import MLP_OPTIONS, MLP_QUICK, PWA2, fit_quiet, plot_outputs, single_thread
from pwaopt.studies._framework import StudyContext, StudyResult, check, study


#: "Very accurate": the free-run Fit on (3.23) at least this (%), and, noiseless, every parameter within PARAM_TOL.
FIT_TARGET = 95.0
PARAM_TOL = 1e-3
#: Seeds of the quick version.
N_SEEDS_QUICK = 3


@single_thread
def _case(args: tuple[str, float, int, int, bool]) -> dict:
    method, variance, seed, n_train, quick = args
    plant = po.models.get("pwa2")
    u = po.signals.uniform(n_train, *plant.default_input_range, random_state=seed)
    y = plant.simulate(u, process_noise=float(np.sqrt(variance)), random_state=seed + 1)
    u_test = po.signals.input_3_23(PWA2.n_test)
    y_test = plant.simulate(u_test)  # the noise-free test output is the reference
    model = po.PWARX(n_models=2, na=4, nb=4, method=method, classifier="mlp", regressor="standard",
                     classifier_options=MLP_QUICK if quick else MLP_OPTIONS, refinement="none", random_state=seed)
    model, seconds, conv = fit_quiet(model, u, y)
    return {
        "method": method, "variance": variance, "seed": seed,
        "max error": po.max_parameter_error(model.theta_, plant.true_theta),
        "delta": po.delta_theta(model.theta_, plant.true_theta),
        "one": model.score(u_test, y_test), "free": model.score(u_test, y_test, kind="simulation"),
        "seconds": seconds, "first": model.fit_.seconds, "conv": conv,
        "traj": (y_test, model.predict(u_test, y_test), model.simulate(u_test, y_test[:4])),
    }


@study("fig-3-4", "PWA system 2 (3.22): identified PWARX model on the test input (3.23), noiseless and noisy")
def run(ctx: StudyContext) -> StudyResult:
    """Section 3.6.2: 4000 samples, u uniform in [-13, 13], LGM (and LHM) + MLP on x(t)."""
    n_train = PWA2.n_train_quick if ctx.quick else PWA2.n_train
    n_seeds = N_SEEDS_QUICK if ctx.quick else PWA2.n_seeds
    methods = ("lgm",) if ctx.quick else ("lgm", "lhm")
    cases = [(m, v, ctx.seed + i, n_train, ctx.quick) for v in (0.0, PWA2.noise_variance)
             for m in methods for i in range(n_seeds)]
    results = ctx.map(_case, cases)
    table = []
    for v in (0.0, PWA2.noise_variance):
        for m in methods:
            runs = [r for r in results if r["method"] == m and r["variance"] == v]
            table.append({
                "case": "noiseless" if v == 0 else f"noisy (eta variance {v})", "method": m.upper(),
                "max |theta - theta*|": float(max(r["max error"] for r in runs)),
                "Delta_theta": float(np.mean([r["delta"] for r in runs])),
                "Fit one-step (%)": float(np.mean([r["one"] for r in runs])),
                "Fit free-run (%)": float(np.mean([r["free"] for r in runs])),
                "Fit free-run min (%)": float(min(r["free"] for r in runs)),
                "identification seconds": float(np.mean([r["seconds"] for r in runs])),
                "first-step seconds": float(np.mean([r["first"] for r in runs])),
                "runs": len(runs),
            })
    panels = []
    y_true = None
    for v, label in ((0.0, "noiseless"), (PWA2.noise_variance, "noisy")):
        r = next(r for r in results if r["method"] == "lgm" and r["variance"] == v and r["seed"] == ctx.seed)
        y_true, one, free = r["traj"]
        panels.append((f"{label} training data, LGM: free-run Fit {r['free']:.2f} %", one, free))
    fig = plot_outputs("PWA system 2 (3.22), test input (3.23): true (solid) and estimated outputs",
                       np.arange(PWA2.n_test), y_true, panels)
    noiseless = [r for r in results if r["variance"] == 0]
    seeds = f"seeds {ctx.seed}..{ctx.seed + n_seeds - 1}"
    verdicts = [
        check("parameters exact (noiseless)", "from noiseless data LGM identifies the parameters of (3.22) "
              "(section 3.6.2)", [r["max error"] for r in noiseless if r["method"] == "lgm"], bound=PARAM_TOL,
              sense="<=", tolerance=0.0, how=f"largest |theta - theta*| of LGM, mean over {seeds}"),
    ]
    for v, label in ((0.0, "noiseless"), (PWA2.noise_variance, "noisy")):
        verdicts.append(check(
            f"free run very accurate ({label})", f"the identified PWARX model is very accurate on the test input "
            f"(3.23): the true output is almost completely covered (Fig. 3.4, {label} case)",
            [r["free"] for r in results if r["method"] == "lgm" and r["variance"] == v], bound=FIT_TARGET,
            sense=">=", tolerance=0.0, how=f"free-run Fit (%) of LGM + MLP on {PWA2.n_test} samples of (3.23), "
                                           f"mean over {seeds}"))
    notes = [
        f"Training: {n_train} samples of (3.22) from zero initial values, u uniform in [-13, 13]; "
        f"noisy case: equation error eta(t) of variance {PWA2.noise_variance} (the thesis gives no level). "
        "PWARX(N = 2, na = nb = 4), 10 random starts, MLP on x(t) (Classifier I: the regions h^T x(t) of (3.22) "
        "involve u(t)).",
        f"Test: {PWA2.n_test} samples of (3.23) from zero initial values, compared with the noise-free output; "
        f"means over {n_seeds} seed(s) from {ctx.seed}. The figure shows the free run, as Fig. 3.4 does, and the "
        "one-step prediction.",
        f"Noiseless: largest parameter error {max(r['max error'] for r in noiseless):.1e}, lowest free-run Fit "
        f"{min(r['free'] for r in noiseless):.2f} %.",
    ]
    return StudyResult(table=table, figures={"fig-3-4.png": fig}, notes=notes, verdicts=verdicts)
