"""Table 3.8 (and Figs 3.12-3.14): linear and PWARX models of the geared motor with velocity saturation."""

from __future__ import annotations

import numpy as np

import pwaopt as po
from pwaopt.studies._chapter3 import MOTOR, fit_quiet, plot_outputs, single_thread
from pwaopt.studies._framework import StudyContext, StudyResult, check, combine, compare, study

#: Table 3.8 of the thesis: data set -> (Linear, PWARX (LGM), PWARX (LHM)).
REFERENCE = {"training": (97.3, 97.8, 98.0), "test 1": (96.8, 98.2, 98.7), "test 2": (97.8, 98.3, 98.6)}
MODELS = ("Linear", "PWARX (LGM)", "PWARX (LHM)")
DATA = ("training", "test 1", "test 2")
#: Seeds of the quick version (the full one uses MOTOR.n_seeds).
N_SEEDS_QUICK = 3
#: Fit differences (points) below this are not differences.
FIT_TOL = 0.05
#: (3.43): the two submodels [v coefficient, u coefficient] and the tolerance on a coefficient.
THESIS_343 = ((0.948, 0.283), (0.999, 0.001))
COEF_TOL = 0.01


def _records(quick: bool) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    plant = po.models.get("dc-motor")
    if quick:
        inputs = {"training": po.signals.motor_chirp(seconds_per_frequency=2.0),
                  "test 1": po.signals.motor_stairs(seconds_per_level=1.0),
                  "test 2": po.signals.motor_sine_stairs(seconds_per_level=2.0)}
    else:
        inputs = {"training": po.signals.motor_chirp(), "test 1": po.signals.motor_stairs(),
                  "test 2": po.signals.motor_sine_stairs()}
    return {k: (u, plant.simulate(u)) for k, u in inputs.items()}


@single_thread
def _case(args: tuple[str, int, bool]) -> dict:
    kind, seed, quick = args
    data = _records(quick)
    u, y = data["training"]
    if kind == "Linear":
        model = po.PWARX(n_models=1, na=MOTOR.na, nb=MOTOR.nb, classifier="logistic", regressor="standard",
                         refinement="none", random_state=seed)
    else:
        method = "lgm" if "LGM" in kind else "lhm"
        model = po.PWARX(n_models=MOTOR.n_models, na=MOTOR.na, nb=MOTOR.nb, method=method, classifier="mlp",
                         regressor="standard", classifier_options=dict(MOTOR.mlp), refinement="none", random_state=seed)
    model, seconds, conv = fit_quiet(model, u, y)
    out = {"kind": kind, "seed": seed, "seconds": seconds, "conv": conv, "theta": model.theta_}
    for name, (ut, yt) in data.items():
        out[name] = (model.score(ut, yt), model.score(ut, yt, kind="simulation"))
        out[f"{name} traj"] = (yt, model.predict(ut, yt), model.simulate(ut, yt[:1]))
    return out


@study("table-3-8", "Fit of linear and PWARX (LGM, LHM) models of the geared motor with velocity saturation")
def run(ctx: StudyContext) -> StudyResult:
    """Section 3.7.1: (3.40) identified on the chirp, tested on the stair and sine-on-stair inputs."""
    n_seeds = N_SEEDS_QUICK if ctx.quick else MOTOR.n_seeds
    results = ctx.map(_case, [(k, ctx.seed + i, ctx.quick) for k in MODELS for i in range(n_seeds)])
    by = {k: sorted((r for r in results if r["kind"] == k), key=lambda r: r["seed"]) for k in MODELS}
    fit = {(k, name): np.array([r[name][0] for r in by[k]]) for k in MODELS for name in DATA}
    table, ref = [], []
    for name in DATA:
        row = {"data": name}
        for k in MODELS:
            row[f"{k} one-step (%)"] = float(fit[(k, name)].mean())
        for k in MODELS:
            row[f"{k} free-run (%)"] = float(np.mean([r[name][1] for r in by[k]]))
        table.append(row)
        ref.append({"data": name, **{f"{k} one-step (%)": v for k, v in zip(MODELS, REFERENCE[name])}})
    thetas = [r["theta"][np.argsort(-r["theta"][:, 1])] for r in by["PWARX (LHM)"]]  # unsaturated (larger u gain) first
    theta = thetas[0]
    figures = {}
    for name, fname in (("training", "fig-3-12.png"), ("test 1", "fig-3-13.png"), ("test 2", "fig-3-14.png")):
        panels = []
        for k in MODELS:
            r = next(r for r in results if r["kind"] == k and r["seed"] == ctx.seed)
            yt, one, free = r[f"{name} traj"]
            panels.append((f"{k}: one-step Fit {r[name][0]:.1f} %, free run {r[name][1]:.1f} %", one, free))
        figures[fname] = plot_outputs(f"Motor, {name} data: measured (solid) and estimated velocity",
                                      np.arange(yt.shape[0]) * 0.02, yt, panels, ylabel="v [rad/s]")
    secs = {k: float(np.mean([r["seconds"] for r in results if r["kind"] == k])) for k in MODELS}
    seeds = f"paired by seed over {n_seeds} seed(s) from {ctx.seed} (random starts; plant and inputs are deterministic)"
    verdicts = [
        combine("PWARX better than linear", "the PWARX models (LGM and LHM) are better than the linear model on "
                "the training and both test records (Table 3.8)",
                [compare(f"{k[7:10]} {name}", f"{k} better than linear on {name}", fit[(k, name)], fit[("Linear", name)],
                         better="higher", tolerance=FIT_TOL, how="one-step Fit (%)", labels=(k, "Linear"))
                 for k in MODELS[1:] for name in DATA],
                how=f"one-step Fit (%) of each PWARX model minus the linear model's, {seeds}"),
        combine("LHM better than LGM", "the model identified by LHM is slightly better than LGM's (Table 3.8)",
                [compare(name, f"LHM better than LGM on {name}", fit[("PWARX (LHM)", name)], fit[("PWARX (LGM)", name)],
                         better="higher", tolerance=FIT_TOL, how="one-step Fit (%)", labels=("LHM", "LGM"))
                 for name in DATA],
                how=f"one-step Fit (%) of LHM minus LGM on each record, {seeds}"),
    ]
    if theta.shape[0] > 1:
        verdicts.append(combine(
            "LHM submodels as (3.43)", "the LHM submodels are (3.43): v(t+1) = 0.948 v + 0.283 u + 0.022 (linear "
            "region) and 0.999 v + 0.001 u (saturation)",
            [check(f"submodel {i + 1} {c}", f"{c} coefficient as (3.43)", [th[i, j] for th in thetas],
                   bound=THESIS_343[i][j], sense="==", tolerance=COEF_TOL, how=f"{c} coefficient")
             for i in range(2) for j, c in enumerate(("v", "u"))],
            how=f"LHM's coefficients of v(t) and u(t) per submodel (the one of larger u gain first), mean over "
                f"{n_seeds} seed(s)"))
    notes = [
        "Plant 'dc-motor': a simulated stand-in for the thesis's Maxon motor (voltage-limited amplifier, "
        "velocity from 500-count encoder differences over 1 ms, small-signal dynamics of (3.43)), not the "
        "hardware, so the numbers can only be compared qualitatively.",
        "Inputs: pwaopt.signals.motor_chirp (training, 4000 samples at 50 Hz), motor_stairs (test 1), "
        "motor_sine_stairs (test 2), with the hold times documented there"
        + (" (shortened in the quick version)." if ctx.quick else "."),
        f"Models (3.40)/(3.41): x(t) = [v(t), u(t)] (na = nb = 1), Classifier I; PWARX N = 2 with a 2-12-2 MLP "
        f"({dict(MOTOR.mlp)}); linear = one affine ARX model. Means over {n_seeds} seed(s).",
        "Fit (3.42) is a one-step prediction (v_hat(t+1) from measured v(t)); the free-run Fit is given beside it.",
        "LHM model, seed {}: v(t+1) = {:.3f} v + {:.3f} u + {:.3f} and {:.3f} v + {:.3f} u + {:.3f} "
        "(thesis (3.43): 0.948 v + 0.283 u + 0.022 and 0.999 v + 0.001 u + 0.000).".format(
            ctx.seed, *theta[0], *(theta[1] if theta.shape[0] > 1 else [np.nan] * 3)),
        "Identification seconds: " + ", ".join(f"{k} {v:.2f}" for k, v in secs.items()) + ".",
    ]
    u_train, v_train = _records(ctx.quick)["training"]
    plant = po.models.get("dc-motor")
    u_limit = plant.params.max_voltage / plant.params.amplifier_gain
    plateau = np.abs(v_train[:-1]) > 0.98 * plant.max_velocity
    limited = (np.abs(u_train[:-1]) > u_limit) & ~plateau
    notes.append(
        f"Plant check: steady velocity {plant.max_velocity:.2f} rad/s from u = {u_limit:.2f} V on. Of the training "
        f"samples, {plateau.mean():.1%} are on the saturation plateau and {limited.mean():.1%} have the amplifier at "
        "its voltage limit while the velocity is still below it (the 5 V peaks of every segment exceed the limit).")
    if theta.shape[0] > 1 and not verdicts[-1].holds and limited.sum() > 2:
        # the voltage-limited regime, fitted on its own samples: v(t+1) = a v(t) + c sign(u)
        sel = np.flatnonzero(limited)
        A = np.column_stack([v_train[sel], np.sign(u_train[sel])])
        a, c = np.linalg.lstsq(A, v_train[sel + 1], rcond=None)[0]
        notes.append(
            f"Why the second submodel differs from (3.43): on this plant the voltage-limited samples follow "
            f"v(t+1) = {a:.3f} v(t) +/- {c:.2f} (least squares on those {sel.size} training samples: a first-order "
            f"approach to the limit, independent of u), which over u in [{u_limit:.1f}, 5] V LHM fits as a smaller "
            "u gain, and they outnumber the plateau's samples; the thesis does not give its chirp's segment lengths.")
    return StudyResult(table=table, reference=ref, figures=figures, notes=notes, keys=["data"],
                       compare=[f"{k} one-step (%)" for k in MODELS], verdicts=verdicts)
