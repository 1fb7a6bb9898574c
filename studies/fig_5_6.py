"""Fig. 5.6: identification of the switched nonlinear system (5.77) with 4 MLPs against 2 MLPs.

Section 5.5.3: (5.77) has N**p = 2**2 = 4 input-output maps near the origin,
(5.78)-(5.81), two of them transition maps. 2000 training samples from
xi(0) = 0 with u uniform in [0, 1] and equiprobable switching; MLPs with
inputs y(t+1), y(t), u(t+1), u(t), nine sigmoid hidden nodes and a linear
output, trained by weighted back-propagation for 10000 epochs at learning
rate 0.1. Test: 40 samples of each subsystem without switching (the thesis's
Fig. 5.6), and, beyond the thesis, a record with random switching whose
targets are grouped by their switching sequence (sigma(t), sigma(t+1)).
"""

from __future__ import annotations

import numpy as np

import pwaopt as po
from pwaopt.studies._chapter5 import MLP, network_rms, plot_tests, train_mlps
from pwaopt.studies._framework import StudyContext, StudyResult, combine, compare, study
from pwaopt.control.transition_control import np_model_setup

N_TRAIN = 2000
EPOCHS = 10000
EPOCHS_QUICK = 100
N_RUNS = 3  # independent data sets / initialisations in the full version (a run trains for minutes)
#: "Improves significantly": test RMS smaller by more than a factor of 2 (log10).
TOL_MUCH = float(np.log10(2.0))
N_SWITCH_TEST = 400
NAMES = {
    (0, 0): "stays in 1, F11 (5.78)",
    (1, 1): "stays in 2, F22 (5.79)",
    (0, 1): "switches 1 -> 2, F21 (5.80)",
    (1, 0): "switches 2 -> 1, F12 (5.81)",
}


def _regress(u: np.ndarray, y: np.ndarray) -> po.regressors.Regression:
    # x(t) = [y(t), y(t-1), u(t), u(t-1)] -> y(t+1): the thesis's inputs, shifted by one step
    return po.arx_regressors(u, y, 2, 2)


def _case(args: tuple[int, int, int, int, bool]) -> dict:
    seed, n_networks, epochs, data_seed, quick = args
    plant = po.models.get("ss-nl-5.77")
    rng = np.random.default_rng(data_seed)  # same data for 4 and 2 MLPs
    u = rng.uniform(0.0, 1.0, N_TRAIN + 2)
    y = plant.simulate(u, random_state=rng)
    reg = _regress(u, y)
    test_rng = np.random.default_rng([data_seed, 1])
    stays = []
    for k in range(plant.n_modes):
        ut = test_rng.uniform(0.0, 1.0, MLP.n_test + 2)
        yt = plant.simulate(ut, modes=np.full(MLP.n_test + 2, k))
        rt = _regress(ut, yt)
        stays.append((f"subsystem {k + 1} without switching, {NAMES[(k, k)]}", rt.X, rt.Y))
    us = test_rng.uniform(0.0, 1.0, N_SWITCH_TEST + 2)
    sim = plant.simulate(us, random_state=test_rng, return_state=True)
    rs = _regress(us, sim.y)
    seq = np.column_stack([sim.mode[rs.t - 1], sim.mode[rs.t]])  # (sigma(t-1), sigma(t)) for y(t+1)
    model, seconds, caught = train_mlps(
        reg.X, reg.Y, n_networks, epochs, seed, **({"n_init": 1, "jit": False} if quick else {})
    )
    return {
        "n": n_networks, "data_seed": data_seed, "model": model, "seconds": seconds, "warnings": caught, "stays": stays,
        "switch": (rs.X, rs.Y, seq), "epochs": int(model.n_iter_),
    }


def _rows(res: dict, keys: tuple) -> tuple[list[dict], np.ndarray]:
    model = res["model"]
    X, Y, seq = res["switch"]
    cases = []
    for key in keys:
        if key[0] == key[1]:
            label, Xs, Ys = res["stays"][key[0]]
            cases.append((f"no switching: subsystem {key[0] + 1}", NAMES[key], Xs, Ys))
        else:
            sel = np.all(seq == key, axis=1)
            cases.append((f"random switching: {int(sel.sum())} targets", NAMES[key], X[sel], Y[sel]))
    rms = np.vstack([network_rms(model, Xc, Yc) for _, _, Xc, Yc in cases])
    matched = np.argmin(rms, axis=1)  # best network of each map
    rows = []
    for (test, name, _, Yc), r, j in zip(cases, rms, matched):
        others = np.delete(r, j)
        rows.append({
            "MLPs": res["n"],
            "map": name,
            "test data": test,
            "best MLP": int(j) + 1,
            "test RMS": float(r[j]),
            "best other MLP RMS": float(others.min()),
            "test y std": float(np.std(Yc)),
            "epochs": res["epochs"],
            "training seconds": res["seconds"],
        })
    return rows, matched


@study("fig-5-6", title="Switched nonlinear system (5.77): 4 MLPs (N^p) vs 2 MLPs (Fig. 5.6)")
def run(ctx: StudyContext) -> StudyResult:
    """Fig. 5.6: test data of each subsystem vs the outputs of 4 (and of 2) MLPs."""
    epochs = EPOCHS_QUICK if ctx.quick else EPOCHS
    n_runs = 1 if ctx.quick else N_RUNS
    setup = np_model_setup(2, 2)
    jobs = []
    for run, ss in enumerate(np.random.SeedSequence(ctx.seed).spawn(n_runs)):
        data_seed, net_seed = (int(s.generate_state(1)[0]) for s in ss.spawn(2))
        jobs += [(net_seed, n, epochs, data_seed, ctx.quick) for n in (setup.n_models, 2)]
    results = ctx.map(_case, jobs)
    rows, figures = [], {}
    stay = {setup.n_models: [], 2: []}  # per run: test RMS of the two no-switching subsystems
    distinct = {setup.n_models: [], 2: []}
    for k, res in enumerate(results):
        run = k // 2
        r, matched = _rows(res, setup.keys)
        rows += [{"run": run, **row} for row in r]
        stay[res["n"]].append([row["test RMS"] for row in r[:2]])
        distinct[res["n"]].append(len(set(matched.tolist())))
        if run == 0:
            figures[f"fig-5-6-{res['n']}mlp.png"] = plot_tests(
                res["model"], res["stays"], matched[:2],
                f"Fig. 5.6: test data vs the outputs of {res['n']} MLPs (no switching)", tag="best",
            )
    mean = {n: np.mean(v, axis=0) for n, v in stay.items()}
    per_run = "; ".join(
        f"run {i}: 4 MLPs {a[0]:.3f} / {a[1]:.3f}, 2 MLPs {b[0]:.3f} / {b[1]:.3f}"
        for i, (a, b) in enumerate(zip(stay[4], stay[2]))
    )
    notes = [
        f"Plant 'ss-nl-5.77' (5.77): {N_TRAIN} training targets from xi(0) = 0, u uniform in [0, 1], "
        f"equiprobable switching; the same data for 4 and 2 MLPs; {n_runs} data set(s).",
        f"po.MultipleMLP: hidden {MLP.hidden}, sigmoid / linear output, weighting '{MLP.weighting}' (2.67), "
        f"{MLP.mode} updates, learning rate {MLP.learning_rate} / (1 + {MLP.decay:g} k) at epoch k (the "
        f"thesis: eta_0 = 0.1), at most {epochs} epochs"
        + (" (quick version, one start; the thesis uses 10000)" if ctx.quick
           else f" (the thesis's 10000), early stopping on {MLP.validation_fraction:.0%} of the training "
           f"samples held out (patience {MLP.n_iter_no_change} epochs, best epoch kept), best of "
           f"{MLP.n_init} starts by held-out loss")
        + ", same initialisation seed for 4 and 2 MLPs. Settings shared with fig-2-3/fig-2-4 "
        "(studies/_chapter5.py), chosen without the test records; docs/investigations.md records the earlier "
        "settings and their numbers.",
        "Stays: 40 noiseless test samples per subsystem without switching (the thesis's test). "
        f"Transitions (beyond the thesis): a {N_SWITCH_TEST}-sample record with random switching, "
        "targets y(t+1) grouped by (sigma(t-1), sigma(t)). 'best MLP' is the network of least test "
        f"RMS for each map; distinct best networks of the 4 maps per run: 4 MLPs {distinct[4]}, "
        f"2 MLPs {distinct[2]}.",
        f"Test RMS of the two no-switching subsystems, mean over {n_runs} run(s): 4 MLPs "
        f"{mean[4][0]:.3f} / {mean[4][1]:.3f}, 2 MLPs {mean[2][0]:.3f} / {mean[2][1]:.3f} ({per_run}). "
        "The thesis gives the figure only: two of the four MLPs approximate the subsystems "
        "accurately, two MLPs give a rather poor test result.",
    ]
    four, two = np.array(stay[setup.n_models]), np.array(stay[2])  # (runs, 2 subsystems)
    verdicts = [combine(
        "4 MLPs better than 2", "with N^p = 4 MLPs the identification improves significantly over 2 MLPs: two of "
        "the four approximate the no-switching subsystems accurately (Fig. 5.6)",
        [compare(f"subsystem {k + 1}", f"4 MLPs better on subsystem {k + 1}", np.log10(four[:, k]),
                 np.log10(two[:, k]), better="lower", tolerance=TOL_MUCH, labels=("4 MLPs", "2 MLPs"),
                 how="log10 test RMS") for k in range(2)],
        how=f"log10 test RMS of the best network for each no-switching subsystem, 4 minus 2 MLPs, paired over "
            f"{n_runs} data set(s); 'significantly': by more than a factor of 2")]
    for res in results:
        notes += [f"{res['n']} MLPs warning: {w}" for w in res["warnings"]]
    return StudyResult(table=rows, figures=figures, notes=notes, verdicts=verdicts)
