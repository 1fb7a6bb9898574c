"""Table 5.1: LGM identification of the switched state-space system (5.71) with 2 and with 4 models.

Section 5.5.2: 100 samples y(1..100) from xi(0) = 0, u(0..99) uniform in
[0, 10], each subsystem active with probability 1/2. With two ARX models
(one per state-space subsystem) LGM cannot fit the data, because at the
switching instants the data follow the transition models (5.75), (5.76);
with N**p = 4 models it recovers (5.73)-(5.76) exactly.

Verdicts over :data:`N_DATASETS` data sets (quick: :data:`N_DATASETS_QUICK`),
each with its own input, switching and random starts: two models fail
(largest error to the no-switching models above :data:`FAIL_ERROR` on
average), four models recover (5.73)-(5.76) within :data:`TOL` on every data
set (a share of data sets), in about the thesis's 7-8 sweeps.  Only the
converged estimates are compared with the thesis's table (its iterations
follow its own random start).
"""

from __future__ import annotations

import warnings

import numpy as np
from matplotlib.figure import Figure

import pwaopt as po
from pwaopt.studies._chapter2 import first_sweep_within
from pwaopt.studies._framework import StudyContext, StudyResult, check, study
from pwaopt.control.transition_control import np_model_setup

N_SAMPLES = 100
N_DATASETS = 50
N_DATASETS_QUICK = 5
TOL = 1e-6
#: Two models "fail" when the largest error to the no-switching models exceeds this (parameters are O(1)).
FAIL_ERROR = 0.1
#: Sweeps to the thesis's 4 decimals: Table 5.1 shows them reached at iteration 7-8.
SWEEP_TOL = 1e-4
THESIS_SWEEPS = 8
SWEEP_SLACK = 2.0
#: Share of data sets allowed to miss the exact recovery.
SHARE_TOL = 0.05
COLS = ("a1", "a2", "b1", "b2")  # coefficients of y(t), y(t-1), u(t), u(t-1), as in Table 5.1
MODEL_NAMES = {
    (0, 0): "1: stays in 1 (5.73)",
    (1, 1): "2: stays in 2 (5.74)",
    (0, 1): "3: switches 1 -> 2 (5.75)",
    (1, 0): "4: switches 2 -> 1 (5.76)",
}

# Table 5.1 of the thesis: (model, iteration, a_m1, a_m2, b_m1, b_m2).
THESIS = [
    (1, 0, 0.3993, 0.7857, 0.5059, 0.5624), (1, 1, -0.7742, -0.6712, 0.4785, 0.4501),
    (1, 2, -0.7860, -0.9261, 0.6568, 0.3799), (1, 6, -0.5000, -0.8986, 0.8002, 0.2992),
    (1, 7, -0.5000, -0.9000, 0.8000, 0.3000), (1, 8, -0.5000, -0.9000, 0.8000, 0.3000),
    (2, 0, 0.0138, 0.9875, 0.1740, 0.4030), (2, 1, -0.2858, -0.3686, 0.1383, 0.4020),
    (2, 2, -0.3690, -0.2429, 0.1321, 0.5347), (2, 6, -0.6995, -0.2996, 0.2000, 0.3998),
    (2, 7, -0.7000, -0.3000, 0.2000, 0.4000), (2, 8, -0.7000, -0.3000, 0.2000, 0.4000),
    (3, 0, 0.0694, 0.1874, 0.3490, 0.9143), (3, 1, -1.3195, -0.8629, 0.7445, 0.4713),
    (3, 2, -1.0171, -0.8996, 0.4526, 0.3935), (3, 6, -0.7102, -0.8991, 0.2033, 0.3074),
    (3, 7, -0.7000, -0.9000, 0.2000, 0.3000), (3, 8, -0.7000, -0.9000, 0.2000, 0.3000),
    (4, 0, 0.7012, 0.2854, 0.9866, 0.2243), (4, 1, -0.7264, -0.3493, 0.7884, 0.3534),
    (4, 2, -0.6594, -0.3409, 0.8410, 0.3372), (4, 6, -0.5001, -0.3000, 0.8000, 0.4000),
    (4, 7, -0.5000, -0.3000, 0.8000, 0.4000), (4, 8, -0.5000, -0.3000, 0.8000, 0.4000),
]


def _data(plant, rng: np.random.Generator) -> po.regressors.Regression:
    """100 regressors x(t) = [y(t), y(t-1), u(t), u(t-1)], t = 0..99, with zero history."""
    u = rng.uniform(0.0, 10.0, N_SAMPLES + 1)  # u(100) is not used by any target
    y = plant.simulate(u, random_state=rng)  # y(0) = 0 ... y(100)
    return po.arx_regressors(np.concatenate([[0.0], u]), np.concatenate([[0.0], y]), 2, 2)


def _row(models: str, model: str, iteration, theta: np.ndarray, err: float | None = None) -> dict:
    row = {"models": models, "model": model, "iteration": iteration}
    row.update({c: float(v) for c, v in zip(COLS, theta)})
    if err is not None:
        row["max abs error"] = float(err)
    return row


def _fit(X: np.ndarray, Y: np.ndarray, n_models: int, seed: int, history: bool = False):
    with warnings.catch_warnings():
        # a 2-model fit of 4-model data may stop at max_iter: that failure is the point
        warnings.simplefilter("ignore", po.exceptions.ConvergenceWarning)
        return po.lgm(X, Y, n_models, random_state=seed, record_history=history)


@study("table-5-1", title="LGM on the switched system (5.71) with 2 and with N^p = 4 models (Table 5.1)")
def run(ctx: StudyContext) -> StudyResult:
    """Table 5.1: parameter estimates of the four models per iteration; the two-model failure."""
    plant = po.models.get("ss-5.71")
    setup = np_model_setup(plant.n_modes, plant.As[0].shape[0])
    tm = po.transition_models(plant.As, plant.Bs, plant.C)
    true = setup.true_theta(tm)
    n_sets = N_DATASETS_QUICK if ctx.quick else N_DATASETS
    seeds = np.random.SeedSequence(ctx.seed).spawn(n_sets)

    def case(ss: np.random.SeedSequence) -> dict:
        rng = np.random.default_rng(ss)
        reg = _data(plant, rng)
        fit_seed = int(rng.integers(2**31))
        f4 = _fit(reg.X, reg.Y, setup.n_models, fit_seed, history=True)
        f2 = _fit(reg.X, reg.Y, plant.n_modes, fit_seed)
        m4 = setup.match(f4.theta, tm)
        e2 = reg.Y[:, None] - reg.X @ f2.theta.T
        e4 = reg.Y[:, None] - reg.X @ f4.theta.T
        order = [m4.index[key] for key in setup.keys]
        return {
            "f4": f4, "f2": f2, "m4": m4, "sweeps": first_sweep_within(f4.theta_history[:, order], true, SWEEP_TOL),
            "err2": po.max_parameter_error(f2.theta, true[: plant.n_modes]),
            "res2": float(np.sqrt(np.mean(np.min(e2**2, axis=1)))),
            "res4": float(np.sqrt(np.mean(np.min(e4**2, axis=1)))),
            "y_rms": float(np.sqrt(np.mean(reg.Y**2))),
        }

    results = ctx.map(case, seeds)
    first = results[0]
    f4, m4, f2 = first["f4"], first["m4"], first["f2"]
    rows = []
    hist = f4.theta_history  # (n_iter + 1, 4, 4), rows in LGM's order
    n_it = hist.shape[0] - 1
    shown_its = sorted({0, 1, 2, max(n_it - 2, 0), max(n_it - 1, 0), n_it})
    for k, key in enumerate(setup.keys):
        j = m4.index[key]
        for it in shown_its:
            rows.append(_row("4 (N^p)", MODEL_NAMES[key], it, hist[it, j],
                             np.max(np.abs(hist[it, j] - true[k]))))
    perm2 = po.match_models(f2.theta, true[: plant.n_modes])
    for k in range(plant.n_modes):
        key = setup.keys[k]
        rows.append(_row("2 (one per subsystem)", MODEL_NAMES[key], f"final ({f2.n_iter})",
                         f2.theta[perm2[k]], np.max(np.abs(f2.theta[perm2[k]] - true[k]))))
    for k, key in enumerate(setup.keys):
        rows.append(_row("4 (N^p)", MODEL_NAMES[key], "final", f4.theta[m4.index[key]],
                         np.max(np.abs(f4.theta[m4.index[key]] - true[k]))))
    for k, key in enumerate(setup.keys):
        rows.append(_row("true", MODEL_NAMES[key], "", true[k]))
    ok4 = [r["m4"].max_error < TOL for r in results]
    errs4 = np.array([r["m4"].max_error for r in results])
    errs2 = np.array([r["err2"] for r in results])
    rows.append({
        "models": f"summary over {n_sets} data sets",
        "model": "4 models: max abs error (worst data set)",
        "max abs error": float(errs4.max()),
    })
    rows.append({
        "models": f"summary over {n_sets} data sets",
        "model": "2 models: max abs error (best data set)",
        "max abs error": float(errs2.min()),
    })
    reference = [
        _row("4 (N^p)", MODEL_NAMES[setup.keys[m - 1]], it, np.array([a1, a2, b1, b2]))
        for m, it, a1, a2, b1, b2 in THESIS
    ]
    last = max(it for _, it, *_ in THESIS)
    reference += [_row("4 (N^p)", MODEL_NAMES[setup.keys[m - 1]], "final", np.array(v))
                  for m, it, *v in THESIS if it == last]
    sweeps = [np.inf if r["sweeps"] is None else r["sweeps"] for r in results]
    sets = f"{n_sets} data sets (own input, switching and random starts each)"
    verdicts = [
        check("2 models fail", "with two models, one per subsystem, LGM does not identify the system parameters "
              "(section 5.5.2)", errs2, bound=FAIL_ERROR, sense=">=", tolerance=0.0,
              how=f"largest error of the 2-model fit to the no-switching models (5.73), (5.74), mean over {sets}"),
        check("4 models exact", "with N^p = 4 models LGM identifies (5.73)-(5.76) perfectly (Table 5.1)",
              np.array(ok4, dtype=float), bound=1.0, sense=">=", tolerance=SHARE_TOL, spread="sem",
              how=f"share of the {sets} with every coefficient within {TOL:g}"),
        check("4 models in about 8 sweeps", "LGM with 4 models reaches the true values in about 7-8 iterations "
              "(Table 5.1)", sweeps, bound=THESIS_SWEEPS, sense="<=", tolerance=SWEEP_SLACK,
              how=f"first sweep with every coefficient within {SWEEP_TOL:g}, mean over {sets} (inf if never)"),
    ]
    fig = _figure(f4, m4, setup, true, f2)
    notes = [
        "System (5.71)-(5.72) (plant 'ss-5.71'), xi(0) = 0, u(t) uniform in [0, 10], equiprobable "
        f"switching, {N_SAMPLES} targets y(1..100); the regressor of y(1) uses y(-1) = u(-1) = 0.",
        "LGM (po.lgm) with its defaults: 10 random starts in [0, 1), the start of lowest cost "
        "kept (the thesis shows one start, so its iteration-0 values cannot be reproduced), "
        "at most 100 sweeps. Models are mapped to switching sequences with "
        "np_model_setup(2, 2).match against the exact transition models.",
        f"4 models: largest coefficient error {first['m4'].max_error:.2e} after {f4.n_iter} sweeps on the "
        f"data set shown; {sum(ok4)}/{n_sets} data sets within {TOL:g} of (5.73)-(5.76) "
        f"(worst {errs4.max():.2e}). The thesis needed 7-8 iterations.",
        f"2 models: largest error to the matched no-switching models (5.73), (5.74) "
        f"{first['err2']:.3f} on the data set shown, at least {errs2.min():.3f} on every data set; "
        f"RMS of the smallest residual {first['res2']:.3f} against {first['res4']:.1e} with 4 models "
        f"(RMS of y: {first['y_rms']:.2f}). The thesis reports the failure without numbers.",
        "Only the final estimates ('final' rows) are compared with the thesis's last iteration: its earlier "
        "iterations follow its own random start.",
        "Columns a1, a2, b1, b2 are the coefficients of y(t), y(t-1), u(t), u(t-1), as in Table 5.1 "
        "(e.g. model 1 is y(t+1) = -0.5 y(t) - 0.9 y(t-1) + 0.8 u(t) + 0.3 u(t-1)).",
    ]
    return StudyResult(table=rows, reference=reference, figures={"table-5-1.png": fig}, notes=notes,
                       keys=["models", "model", "iteration"], compare=list(COLS), compare_rows={"iteration": ["final"]},
                       verdicts=verdicts)


def _figure(f4, m4, setup, true, f2) -> Figure:
    fig = Figure(figsize=(8, 5))
    axes = fig.subplots(2, 2, sharex=True).ravel()
    hist = f4.theta_history
    its = np.arange(hist.shape[0])
    for k, (ax, key) in enumerate(zip(axes, setup.keys)):
        j = m4.index[key]
        for c, name in enumerate(COLS):
            ax.plot(its, hist[:, j, c], marker="o", ms=3, color=f"C{c}", label=name)
            ax.axhline(true[k, c], color=f"C{c}", ls=":", lw=0.8)
        ax.set_title(f"model {MODEL_NAMES[key]}", fontsize=9)
        if k >= 2:
            ax.set_xlabel("LGM sweep")
    axes[0].legend(fontsize=7, ncol=4)
    fig.suptitle(
        f"LGM with 4 models on (5.71): estimates per sweep (dotted: (5.73)-(5.76)); "
        f"with 2 models the error stays {po.max_parameter_error(f2.theta, true[:2]):.2f}",
        fontsize=9,
    )
    fig.tight_layout()
    return fig
