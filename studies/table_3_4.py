"""Table 3.4: parameter estimates of PWA system 1 (3.18) with over-estimated orders n_a = 3, n_b = 4."""

from __future__ import annotations

import warnings

import numpy as np
from matplotlib.figure import Figure

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning
from pwaopt.studies._chapter3 import PWA1, padded_truth, pwa1_order_case, pwa1_record, single_thread
from pwaopt.studies._framework import StudyContext, StudyResult, check, study

#: Thesis orders of the extreme case, and pwaopt's.
THESIS_NA, THESIS_NB = 3, 4
NA, NB = THESIS_NA + 1, THESIS_NB + 1
NAMES = ([f"a_{{m{k}}}" for k in range(1, NA + 1)] + [f"b_{{m{k}}}" for k in range(1, NB + 1)] + ["bias_m"])
#: Table 3.4 of the thesis (method not stated): (model 1, model 2) per parameter.
REFERENCE = [
    (2.0003, -1.4954), (0.0216, 0.0004), (-0.0251, 0.0008), (-0.0021, 0.0004),
    (0.0003, -0.0016), (0.0003, 0.0003), (0.0000, -0.0007), (-0.0002, 0.0007), (-0.0002, -0.0003),
    (9.8551, 9.9719),
]
TRUE = [(2.0, -1.5)] + [(0.0, 0.0)] * (NA + NB - 1) + [(10.0, 10.0)]
#: Redundant coefficients should come out below this in magnitude (the thesis's largest is 0.0251).
REDUNDANT_TOL = 0.03
#: Random starts of the full version's check that more starts do not help reading A.
MANY_STARTS = 50


@single_thread
def _from_truth(args: tuple[int, int]) -> dict:
    """Reading A, LHM on the first step alone: cost at the truth, and where LHM goes from the truth or many starts."""
    seed, n_init = args
    u, y = pwa1_record(seed, PWA1.overfit_variance, NA, NB)
    reg = po.arx_regressors(u, y, NA, NB)
    Phi, truth = po.add_constant(reg.X), padded_truth(NA, NB)
    red = np.ones(NA + NB + 1, bool)
    red[[0, -1]] = False
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        moved = po.lhm(Phi, reg.Y, 2, theta0=truth)
        out = {"cost truth": po.switched_cost("lhm", Phi, reg.Y, truth), "cost reached": moved.cost,
               "redundant reached": float(np.abs(moved.theta[:, red]).max())}
        if n_init:
            for init in ("uniform", "subsets"):
                fit = po.lhm(Phi, reg.Y, 2, n_init=n_init, init=init, random_state=seed)
                out[f"redundant {init}"] = float(np.abs(fit.theta[:, red]).max())
    return out


@study("table-3-4", "Parameters of PWA system 1 (3.18) with over-estimated orders n_a = 3, n_b = 4")
def run(ctx: StudyContext) -> StudyResult:
    """Section 3.6.1: regressor [y(t..t-3), u(t..t-4), 1], noise variance 0.01, LHM and LGM."""
    n_seeds = 3 if ctx.quick else PWA1.n_seeds_maps
    cases = [(m, NA, NB, ctx.seed + i, ctx.quick, rd) for rd in ("dynamic", "static")
             for m in ("lhm", "lgm") for i in range(n_seeds)]
    every = ctx.map(pwa1_order_case, cases)
    static = [r for r in every if r["reading"] == "static"]
    results = [r for r in every if r["reading"] == "dynamic"]
    first_b = {m: next(r["theta"] for r in static if r["method"] == m and r["seed"] == ctx.seed) for m in ("lhm", "lgm")}
    by = {(r["method"], r["seed"]): r for r in results}
    first = {m: by[(m, ctx.seed)]["theta"] for m in ("lhm", "lgm")}
    worst = {m: np.max(np.abs(np.stack([r["theta"] for r in results if r["method"] == m])), axis=0)
             for m in ("lhm", "lgm")}
    table, ref = [], []
    for model in range(2):
        for j, name in enumerate(NAMES):
            pname = name.replace("m", str(model + 1))
            redundant = 0 < j < len(NAMES) - 1
            row = {"parameter": pname, "true": TRUE[j][model], "estimate": first["lhm"][model, j],
                   "LHM": first["lhm"][model, j], "LGM": first["lgm"][model, j],
                   "LHM (static [30])": first_b["lhm"][model, j], "LGM (static [30])": first_b["lgm"][model, j]}
            if redundant:
                row["LHM max |.| over seeds"] = float(worst["lhm"][model, j])
                row["LGM max |.| over seeds"] = float(worst["lgm"][model, j])
                row["LHM (static) max |.| over seeds"] = float(np.max(np.abs(
                    [r["theta"][model, j] for r in static if r["method"] == "lhm"])))
            table.append(row)
            ref.append({"parameter": pname, "true": TRUE[j][model], "estimate": REFERENCE[j][model]})
    red = np.ones(NA + NB + 1, bool)
    red[[0, -1]] = False
    largest = {(m, rd): np.array([np.abs(r["theta"][:, red]).max() for r in every
                                  if r["method"] == m and r["reading"] == rd])
               for m in ("lhm", "lgm") for rd in ("dynamic", "static")}
    seeds = f"seeds {ctx.seed}..{ctx.seed + n_seeds - 1}"
    verdicts = [
        check(f"{m.upper()} redundant near zero ({label})",
              f"with over-estimated orders n_a = 3, n_b = 4 the redundant coefficients are approximately zero "
              f"(Table 3.4: at most {max(abs(v) for pair in REFERENCE[1:-1] for v in pair):.4f}); "
              f"{m.upper()}, {reading}", largest[(m, rd)], bound=REDUNDANT_TOL, sense="<=", tolerance=0.0,
              how=f"largest |redundant coefficient| of each seed's model, mean over {seeds}")
        for m in ("lhm", "lgm")
        for rd, label, reading in (("dynamic", "A", "reading A (the dynamic (3.18))"),
                                   ("static", "B", "reading B (the static [30])"))
    ]
    probe = ctx.map(_from_truth, [(ctx.seed, 0 if ctx.quick else MANY_STARTS)])[0]
    fig = Figure(figsize=(7, 3.5))
    ax = fig.add_subplot()
    xs = np.arange(red.sum())
    labels = [n for n, keep in zip(NAMES, red) if keep]
    for model, marker in ((0, "o"), (1, "s")):
        ax.plot(xs, first["lhm"][model, red], marker, label=f"LHM, model {model + 1}")
        ax.plot(xs, first["lgm"][model, red], marker, mfc="none", label=f"LGM, model {model + 1}")
    ax.axhspan(-REDUNDANT_TOL, REDUNDANT_TOL, color="0.9")
    ax.set_xticks(xs, labels, fontsize=7)
    ax.set_ylabel("estimate (true value 0)")
    ax.set_title("Redundant coefficients, n_a = 3, n_b = 4 (grey: |.| < 0.03)")
    ax.legend(fontsize=7, ncol=2)
    seconds = {m: float(np.mean([r["seconds"] for r in results if r["method"] == m])) for m in ("lhm", "lgm")}
    notes = [
        f"PWA system 1 (3.18), {PWA1.n_samples} samples, eta(t) of variance {PWA1.overfit_variance} (equation "
        "error), u uniform in [-10, 10] (it does not enter (3.18)); regressor [y(t), ..., y(t-3), u(t), ..., "
        f"u(t-4), 1] (pwaopt na = {NA}, nb = {NB}); PWARX with {PWA1.overfit_n_init} random starts and an MLP on x(t).",
        f"Random starts init={PWA1.overfit_init!r} (least squares on random subsets of 2d samples, on the data's "
        "scale), chosen once for every seed and both readings (pwaopt.studies._chapter3.PWA1; docs/investigations.md "
        "records why).",
        f"Columns LHM, LGM: seed {ctx.seed}; 'max |.| over seeds' is over {seeds}. Models are matched to the true "
        "subsystems. The thesis does not say which method gave its Table 3.4; its values are compared with the "
        "'estimate' column, LHM's (the method section 3.6.1 prefers).",
        "Largest redundant coefficient, mean over the seeds: "
        + ", ".join(f"{m.upper()} {'A' if rd == 'dynamic' else 'B'} {v.mean():.4f} (max {v.max():.4f})"
                    for (m, rd), v in largest.items()) + ".",
        f"Reading A, seed {ctx.seed}, LHM's first step alone: cost (2.9) {probe['cost truth']:.3f} at the true "
        f"parameters; started at them LHM reaches cost {probe['cost reached']:.3f} with largest redundant "
        f"coefficient {probe['redundant reached']:.3f}. Along the chaotic orbit the lags y(t-1), ... are functions "
        "of y(t), and with 100 samples the harmonic-mean cost can be lower at a wrong over-parameterised model "
        "than at the truth."
        + ("" if ctx.quick else f" With {MANY_STARTS} random starts the largest redundant coefficient is "
           f"{probe['redundant uniform']:.3f} (uniform starts) and {probe['redundant subsets']:.3f} (subsets)."),
        f"Identification seconds per fit (first step and classifier): LHM {seconds['lhm']:.2f}, LGM {seconds['lgm']:.2f}.",
    ]
    return StudyResult(table=table, reference=ref, figures={"table-3-4.png": fig}, notes=notes, keys=["parameter"],
                       compare=["estimate"], verdicts=verdicts)
