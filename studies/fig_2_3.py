"""Fig. 2.3 and Fig. 2.4: three MLPs trained by weighted back-propagation on the switched system (2.68).

Sections 2.6.2-2.6.3: 1000 samples from y(0) = 0 with u uniform in [0, 1] and
equiprobable switching among three nonlinear subsystems; three MLPs (inputs
y(t), u(t); nine sigmoid hidden nodes; linear output) trained together by
weighted back-propagation (2.64)-(2.67), 20000 epochs at learning rate 0.1.
Then, for each subsystem, a new noiseless 40-sample record without switching
tests how well one of the MLPs approximates it. Fig. 2.4 trains on data with
white noise of standard deviation 0.2.
"""

from __future__ import annotations

import numpy as np

import pwaopt as po
from pwaopt.studies._chapter5 import MLP, match_networks, network_rms, plot_tests, train_mlps
from pwaopt.studies._framework import StudyContext, StudyResult, check, study

N_TRAIN = 1000
EPOCHS = 20000
N_RUNS = 3  # independent data sets / initialisations in the full version (a run trains for minutes)
#: "Accurate approximation": every subsystem's matched test RMS at most this.
RMS_TOL = 0.1
SUBSYSTEMS = (
    "1: (3 + sin 2y) u",
    "2: 0.1 y + u (2 + u^2) / (1 + 2 u^2)",
    "3: y - 0.1 y^3 - u",
)


def _case(args: tuple[np.random.SeedSequence, float, int, bool]) -> dict:
    ss, noise, epochs, quick = args
    plant = po.models.get("switched-nonlinear")
    rng = np.random.default_rng(ss)
    u = rng.uniform(0.0, 1.0, N_TRAIN + 1)  # u(0..999) drive y(1..1000); u(1000) unused
    y = plant.simulate(u, noise=noise, random_state=rng)
    reg = po.arx_regressors(u, y, 1, 1)  # x(t) = [y(t), u(t)] -> y(t+1)
    model, seconds, caught = train_mlps(
        reg.X, reg.Y, plant.n_modes, epochs, int(rng.integers(2**31)),
        **({"n_init": 1, "jit": False} if quick else {}),
    )
    tests = []
    for k in range(plant.n_modes):
        ut = rng.uniform(0.0, 1.0, MLP.n_test + 1)
        yt = plant.simulate(ut, modes=np.full(MLP.n_test + 1, k))  # noiseless, no switching
        rt = po.arx_regressors(ut, yt, 1, 1)
        tests.append((f"subsystem {SUBSYSTEMS[k]}", rt.X, rt.Y))
    rms = np.vstack([network_rms(model, X, Y) for _, X, Y in tests])
    return {
        "model": model, "seconds": seconds, "warnings": caught, "tests": tests, "rms": rms,
        "matched": match_networks(rms), "train_y": (float(reg.X[:, 0].min()), float(reg.X[:, 0].max())),
        "share_y_above_2": float(np.mean(reg.X[:, 0] > 2.0)),
        "epochs": int(model.n_iter_),
    }


def _run(ctx: StudyContext, noise: float, fig_name: str, fig_title: str) -> StudyResult:
    epochs = MLP.quick_epochs if ctx.quick else EPOCHS
    n_runs = 1 if ctx.quick else N_RUNS
    seeds = np.random.SeedSequence([ctx.seed, int(round(noise * 1000))]).spawn(n_runs)
    results = ctx.map(_case, [(ss, noise, epochs, ctx.quick) for ss in seeds])
    rows = []
    for run, res in enumerate(results):
        for k, (label, X, Y) in enumerate(res["tests"]):
            j = int(res["matched"][k])
            others = np.delete(res["rms"][k], j)
            rows.append({
                "run": run,
                "subsystem": label,
                "matched MLP": j + 1,
                "test RMS": float(res["rms"][k, j]),
                "best other MLP RMS": float(others.min()) if others.size else float("nan"),
                "test y range": f"[{X[:, 0].min():.2f}, {X[:, 0].max():.2f}]",
                "training y range": f"[{res['train_y'][0]:.2f}, {res['train_y'][1]:.2f}]",
                "epochs": res["epochs"],
                "training seconds": res["seconds"],
            })
    first = results[0]
    fig = plot_tests(first["model"], first["tests"], first["matched"], fig_title)
    distinct = np.array([len(set(r["matched"].tolist())) == len(r["matched"]) and
                         all(r["rms"][k, r["matched"][k]] == r["rms"][k].min() for k in range(len(r["matched"])))
                         for r in results], dtype=float)
    matched_rms = np.array([r["rms"][np.arange(3), r["matched"]] for r in results])  # (runs, 3)
    worst_per_run = matched_rms.max(axis=1)
    mean = matched_rms.mean(axis=0)
    figure = "Fig. 2.4" if noise else "Fig. 2.3"
    verdicts = [
        check("specialised", f"each of the three MLPs specialises on one subsystem ({figure})", distinct,
              bound=1.0, sense=">=", tolerance=0.0, spread="sem",
              how="share of runs in which every subsystem is matched to a distinct MLP that is also its best one"),
        check("accurate", "the MLPs approximate the three subsystems accurately"
              + (", even from noisy training data" if noise else "") + f" ({figure})", worst_per_run,
              bound=RMS_TOL, sense="<=", tolerance=0.0,
              how="largest matched test RMS of the three subsystems per run (noiseless 40-sample records), "
                  "mean over runs"),
    ]
    notes = [
        f"Plant 'switched-nonlinear' (2.68): {N_TRAIN} training samples from y(0) = 0, u uniform in "
        f"[0, 1], equiprobable switching" + (f", training outputs with white noise of std {noise:g}" if noise else "")
        + "; test records noiseless, 40 samples per subsystem without switching.",
        f"po.MultipleMLP: 3 networks, hidden {MLP.hidden}, sigmoid hidden / linear output, "
        f"weighting '{MLP.weighting}' (2.67), {MLP.mode} updates, learning rate "
        f"{MLP.learning_rate} / (1 + {MLP.decay:g} k) at epoch k (the thesis: 0.1, no schedule named), "
        f"at most {epochs} epochs" + (" (quick version, one start; the thesis uses 20000)" if ctx.quick
        else f" (the thesis's 20000), early stopping on {MLP.validation_fraction:.0%} of the training "
        f"samples held out (patience {MLP.n_iter_no_change} epochs, best epoch kept), best of "
        f"{MLP.n_init} starts by held-out loss") + "; inputs and output standardised inside the model. "
        "The settings are shared with fig-5-6 (studies/_chapter5.py) and chosen without the test records; "
        "docs/investigations.md records the earlier settings and their numbers.",
        "Each subsystem is matched to one MLP by the assignment of least total test RMS; 'best other "
        "MLP RMS' shows whether the others fit it too (no specialisation).",
        f"Runs with every subsystem matched to a distinct MLP that is also its best one: "
        f"{int(distinct.sum())}/{len(results)}; matched test RMS per subsystem, mean over the {len(results)} "
        f"run(s): {mean[0]:.3f} / {mean[1]:.3f} / {mean[2]:.3f}, largest {worst_per_run.max():.3f}; epochs run "
        f"{', '.join(str(r['epochs']) for r in results)}.",
        "The thesis gives the figures only (no RMS, no timing): each MLP specialised on one subsystem.",
    ]
    poorest = int(np.argmax(matched_rms.max(axis=0)))
    if not verdicts[1].holds:
        notes.append(
            f"The poorest subsystem is {SUBSYSTEMS[poorest]}; its no-switching test record reaches y = "
            f"{max(float(r['tests'][poorest][1][:, 0].max()) for r in results):.2f}, while "
            f"{100 * np.mean([r['share_y_above_2'] for r in results]):.0f} % of the switched training samples "
            "have y > 2 (mean over the runs)"
            + ("; with noisy training data the noisy input y(t) and the mis-assignment of samples where two "
               "subsystems' outputs lie within the noise also bias the fits." if noise else ".")
        )
    for r in results:
        notes += [f"run warning: {w}" for w in r["warnings"]]
    return StudyResult(table=rows, figures={fig_name: fig}, notes=notes, verdicts=verdicts)


@study("fig-2-3", title="Three MLPs by weighted back-propagation on (2.68), noiseless (Fig. 2.3)")
def run_fig_2_3(ctx: StudyContext) -> StudyResult:
    """Fig. 2.3: test data of each subsystem vs the outputs of the three MLPs."""
    return _run(ctx, 0.0, "fig-2-3.png", "Fig. 2.3: test data vs the outputs of the three MLPs")


@study("fig-2-4", title="Three MLPs by weighted back-propagation on (2.68), training noise std 0.2 (Fig. 2.4)")
def run_fig_2_4(ctx: StudyContext) -> StudyResult:
    """Fig. 2.4: as Fig. 2.3 with training data corrupted by white noise of std 0.2."""
    return _run(ctx, 0.2, "fig-2-4.png", "Fig. 2.4: test data vs the outputs of the three MLPs, noisy training data")
