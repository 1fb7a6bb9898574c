"""Tables 3.8 and 3.9: PWARX models of the (simulated) motor by LGM, LHM and the baselines.

Section 3.7.1: a two-mode PWARX model (3.40) of the geared motor with velocity
saturation, ``v(t+1) = theta_i^T [v(t), u(t), 1]`` with the regions estimated
by a 2-12-2 MLP on ``[v(t), u(t)]`` (Classifier I), trained on the chirp-like
input and tested on the stair input (test 1) and the sine-on-stairs input
(test 2).  Table 3.8 compares a linear model (3.41), LGM and LHM; Table 3.9
the HMM EM [24], algebraic [77], clustering [20] and Bayesian [29] methods,
whose "tuning parameters ... were carefully chosen so as to obtain the best
result".  We add k-LinReg (Lauer 2013).

Choices (documented in the notes as well):

* plant: ``pwaopt.models.get("dc-motor")``, a simulation of the testbed (not
  the hardware), inputs from :mod:`pwaopt.signals` (4000 / 2000 / 1500 samples
  at 50 Hz); Fit (3.42) one step ahead on each record;
* tuning: every baseline's parameters are chosen by a small grid
  (:data:`GRID`) on the **training data only**, by the training one-step Fit
  of the whole PWARX model with a logistic-regression classifier (fast); the
  chosen setting is then refitted with the 2-12-2 MLP and evaluated on the
  three records;
* the MIP method is not run: 4000 samples x 2 modes = 8000 binaries, far
  above its size guard;
* model settings (orders, 2-12-2 MLP) are the table-3-8 study's
  (:data:`pwaopt.studies._chapter3.MOTOR`); the tuning search uses the base
  seed, the chosen settings are then run on :data:`N_SEEDS` seeds (random
  starts and classifier initialisation; the plant and inputs are
  deterministic), and the table gives means with the standard deviation;
* verdicts: LHM (and LGM) better than each of the thesis's baselines, on the
  mean one-step Fit of the two test records, paired by seed (differences
  within the spread over seeds are ties);
* seconds: wall time of the first step (the switched regression) alone, and
  of the whole fit including the MLP.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

import pwaopt as po

# the baselines register themselves on import
import pwaopt.identification.bayesian  # noqa: F401
import pwaopt.identification.clustering  # noqa: F401
import pwaopt.identification.hmm_em  # noqa: F401
import pwaopt.identification.klinreg  # noqa: F401
from pwaopt.studies._chapter3 import MOTOR, fit_quiet, single_thread
from pwaopt.studies._framework import StudyContext, StudyResult, combine, compare, study

#: Algorithms in table order; "linear" is the single model (3.41), N = 1.
METHODS = ("linear", "lgm", "lhm", "hmm-em", "algebraic", "clustering", "bayesian", "k-linreg")
#: Thesis label of each method.
LABEL = {"linear": "Linear", "lgm": "PWARX (LGM)", "lhm": "PWARX (LHM)", "hmm-em": "HMM EM",
         "algebraic": "Algebraic", "clustering": "Clustering", "bayesian": "Bayesian", "k-linreg": "k-LinReg"}
#: Tables 3.8 and 3.9: training, test 1, test 2 Fit in %.
REFERENCE = {
    "linear": (97.3, 96.8, 97.8), "lgm": (97.8, 98.2, 98.3), "lhm": (98.0, 98.7, 98.6),
    "hmm-em": (98.1, 98.1, 98.4), "algebraic": (97.6, 97.2, 97.8), "clustering": (96.7, 97.2, 97.7),
    "bayesian": (97.6, 98.1, 98.1),
}
#: Tuning grid of each method (searched on the training data only).
GRID: dict[str, list[dict[str, Any]]] = {
    "linear": [{}],
    "lgm": [{}],
    "lhm": [{}],
    "hmm-em": [{"init": "normal"}, {"init": "samples"}],
    "algebraic": [{"solver": "fixed"}, {"solver": "svd"}],
    "clustering": [{"c": c} for c in (5, 7, 11, 21, 41)],
    "bayesian": [{"noise_std": s} for s in (0.02, 0.1, 0.5)],
    "k-linreg": [{}],
}
#: Cheaper options of the quick version.
QUICK_OPTIONS: dict[str, dict[str, Any]] = {
    "hmm-em": {"n_init": 2}, "bayesian": {"n_particles": 200, "n_init": 2}, "k-linreg": {"n_init": 20},
    "lgm": {"n_init": 3}, "lhm": {"n_init": 3},
}
#: The 2-12-2 MLP of section 3.7.1, as in the table-3-8 study.
MLP = dict(MOTOR.mlp)
#: Seeds of the chosen settings (full, quick), and the Fit difference (points) that is no difference.
N_SEEDS = (MOTOR.n_seeds, 3)
FIT_TOL = 0.05
#: The thesis's baselines (k-LinReg is beyond it).
BASELINES = ("hmm-em", "algebraic", "clustering", "bayesian")


def _records(quick: bool) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    plant = po.models.get("dc-motor")
    s = po.signals
    if quick:
        inputs = {"training": s.motor_chirp(seconds_per_frequency=2.5),
                  "test 1": s.motor_stairs(seconds_per_level=1.0),
                  "test 2": s.motor_sine_stairs(seconds_per_level=2.5)}
    else:
        inputs = {"training": s.motor_chirp(), "test 1": s.motor_stairs(), "test 2": s.motor_sine_stairs()}
    return {k: (u, plant.simulate(u)) for k, u in inputs.items()}


@single_thread
def _case(args: tuple[str, dict[str, Any], str, int, bool]) -> dict[str, Any]:
    method, options, classifier, seed, quick = args
    rec = _records(quick)
    u, y = rec["training"]
    n_models = 1 if method == "linear" else MOTOR.n_models
    opts = dict(QUICK_OPTIONS.get(method, {})) if quick else {}
    opts.update(options)
    model = po.PWARX(
        n_models=n_models, na=MOTOR.na, nb=MOTOR.nb, method="lhm" if method == "linear" else method,
        method_options=opts, classifier=classifier, regressor="standard",
        classifier_options=MLP if classifier == "mlp" else None, refinement="none", random_state=seed,
    )
    out: dict[str, Any] = {"method": method, "options": options, "classifier": classifier}
    try:
        model, seconds, n_conv = fit_quiet(model, u, y)
    except (ValueError, RuntimeError) as exc:  # a failed method is reported, not fatal
        out["error"] = f"{type(exc).__name__}: {exc}"
        return out
    out.update(seconds=seconds, first_step_seconds=float(model.fit_.seconds), n_conv=n_conv,
               theta=model.theta_.tolist())
    for name, (ur, yr) in rec.items():
        out[name] = float(model.score(ur, yr))
    out["test1_pred"] = model.predict(*rec["test 1"]).tolist()
    return out


def _figure(rows: list[dict[str, Any]], quick: bool) -> Figure:
    u1, y1 = _records(quick)["test 1"]
    t = np.arange(y1.size) * po.signals.MOTOR_TS
    fig = Figure(figsize=(8, 1.6 * len(rows) + 0.6))
    axes = fig.subplots(len(rows), 1, sharex=True, squeeze=False)[:, 0]
    for ax, r in zip(axes, rows):
        ax.plot(t, y1, color="0.6", lw=1.5, label="measured (simulated plant)")
        if "test1_pred" in r:
            ax.plot(t, r["test1_pred"], "k-", lw=0.8, label="estimated, one step")
        ax.set_title(f"{LABEL[r['method']]}: Fit {r.get('test 1', float('nan')):.2f} %", fontsize=8)
        ax.set_ylabel("v [rad/s]", fontsize=8)
    axes[0].legend(fontsize=7, loc="lower right")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Test data 1 (stairs), cf. Figs 3.13 and 3.16", fontsize=10)
    fig.tight_layout()
    return fig


@study("table-3-9", "Fit of the motor's PWARX models (Tables 3.8, 3.9): LGM, LHM and the baselines")
def run(ctx: StudyContext) -> StudyResult:
    """Section 3.7.1 with every identification method, tuned on the training data only."""
    seed = ctx.seed
    notes: list[str] = []
    chosen: dict[str, dict[str, Any]] = {}
    tuning_rows: list[str] = []
    if ctx.quick:
        chosen = {m: GRID[m][0] for m in METHODS}
        notes.append("Quick version: shorter records (1000/500/750 samples), logistic classifier, "
                     "fewer random starts, no tuning search (first grid value).")
    else:
        cases = [(m, o, "logistic", seed, False) for m in METHODS for o in GRID[m] if len(GRID[m]) > 1]
        results = ctx.map(_case, cases)
        for m in METHODS:
            if len(GRID[m]) == 1:
                chosen[m] = GRID[m][0]
                continue
            cand = [r for r in results if r["method"] == m and "error" not in r]
            if not cand:
                chosen[m] = GRID[m][0]
                continue
            best = max(cand, key=lambda r: r["training"])
            chosen[m] = best["options"]
            tuning_rows.append(f"{m}: " + ", ".join(
                f"{r['options']} -> {r['training']:.2f} %" for r in cand) + f"; chose {best['options']}")
    classifier = "logistic" if ctx.quick else "mlp"
    n_seeds = N_SEEDS[1] if ctx.quick else N_SEEDS[0]
    runs = ctx.map(_case, [(m, chosen[m], classifier, seed + i, ctx.quick) for m in METHODS for i in range(n_seeds)])
    by = {m: [r for r in runs if r["method"] == m] for m in METHODS}
    rows = [by[m][0] for m in METHODS]  # the base seed's runs (parameters, figure)
    table = []
    for m in METHODS:
        good = [r for r in by[m] if "error" not in r]
        row: dict[str, Any] = {"algorithm": LABEL[m], "options": str(chosen[m]) if chosen[m] else "defaults"}
        for k in ("training", "test 1", "test 2"):
            vals = [r[k] for r in good]
            row[k] = float(np.mean(vals)) if vals else float("nan")
            row[f"{k} std"] = float(np.std(vals, ddof=1)) if len(vals) > 1 else float("nan")
        row["seconds"] = float(np.mean([r["seconds"] for r in good])) if good else float("nan")
        row["first-step seconds"] = float(np.mean([r["first_step_seconds"] for r in good])) if good else float("nan")
        row["runs"] = len(good)
        for r in by[m]:
            if "error" in r:
                notes.append(f"{LABEL[m]} failed: {r['error']}")
        table.append(row)
    reference = [
        {"algorithm": LABEL[m], "training": v[0], "test 1": v[1], "test 2": v[2]} for m, v in REFERENCE.items()
    ]

    def test_fit(m: str) -> np.ndarray:
        # a failed run scores NaN: compare() then decides against the side that failed
        return np.array([0.5 * (r["test 1"] + r["test 2"]) if "error" not in r else np.nan for r in by[m]])

    seeds = f"paired by seed over {n_seeds} seed(s) from {seed}"
    verdicts = [
        combine(f"{LABEL[ours]} better than baselines", f"{LABEL[ours]} outperforms the other compared methods "
                f"(HMM EM, algebraic, clustering, Bayesian) on the test data (Table 3.9)",
                [compare(LABEL[m], f"{LABEL[ours]} better than {LABEL[m]}", test_fit(ours), test_fit(m),
                         better="higher", tolerance=FIT_TOL, how="mean one-step Fit (%) of test 1 and 2",
                         labels=(LABEL[ours], LABEL[m])) for m in BASELINES],
                how=f"mean one-step Fit (%) of the two test records, {LABEL[ours]} minus each baseline, {seeds}")
        for ours in ("lhm", "lgm")
    ]
    ok = {r["method"]: r for r in rows if "error" not in r}
    if "lhm" in ok:
        lhm = table[METHODS.index("lhm")]
        notes.append("Thesis LHM: " + "/".join(f"{v:.1f}" for v in REFERENCE["lhm"]) + " %; ours (mean over "
                     f"{lhm['runs']} seeds): " + "/".join(f"{lhm[k]:.2f}" for k in ("training", "test 1", "test 2")) + " %.")
        notes.append(f"LHM parameters, seed {seed}: " + str(np.round(np.array(ok["lhm"]["theta"]), 3).tolist())
                     + " against the thesis's (3.43) [[0.948, 0.283, 0.022], [0.999, 0.001, 0.000]].")
    if "bayesian" in ok:
        notes.append(f"Bayesian parameters, seed {seed}: " + str(np.round(np.array(ok["bayesian"]["theta"]), 3).tolist()) + ".")
    if "hmm-em" in ok:
        notes.append(f"HMM EM parameters, seed {seed}: " + str(np.round(np.array(ok["hmm-em"]["theta"]), 3).tolist()) + ".")
    notes.append("The plant is pwaopt's simulated motor (models/hardware.py), not the thesis's hardware: the "
                 "velocity is quantised by the 500-count encoder differenced over 1 ms (steps of 0.11 rad/s) and the "
                 "saturation is "
                 "the amplifier limit, so the numbers are comparable in kind, not in value.")
    notes.append("Tuning (training data, logistic classifier, training one-step Fit, base seed): "
                 + ("; ".join(tuning_rows) if tuning_rows else "none in the quick version") + ".")
    notes.append("MIP (Roll et al. 2004) is not run: 4000 samples x 2 modes = 8000 binaries, above its "
                 "size guard of 100.")
    n_conv = sum(r.get("n_conv", 0) for r in runs)
    if n_conv:
        notes.append(f"{n_conv} ConvergenceWarning(s) (classifier or method at its iteration limit).")
    figures = {"fig-3-16.png": _figure([r for r in rows if r["method"] in ("linear", "lhm", "hmm-em",
                                                                           "clustering", "bayesian")], ctx.quick)}
    return StudyResult(table=table, reference=reference, figures=figures, notes=notes, keys=["algorithm"],
                       compare=["training", "test 1", "test 2"], verdicts=verdicts)
