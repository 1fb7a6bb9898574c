"""Table 3.3: mean Delta_theta (3.19) of LGM and LHM on PWA system 1 (3.18) versus the noise variance."""

from __future__ import annotations

import time

import numpy as np
from matplotlib.figure import Figure

import pwaopt as po
from pwaopt.studies._chapter3 import PWA1, padded_truth, pwa1_record, single_thread
from pwaopt.studies._framework import StudyContext, StudyResult, check, combine, compare, study

#: Table 3.3 of the thesis: variance -> (LGM, LHM).
REFERENCE = {
    0.01: (0.0078, 0.0034), 0.02: (0.0135, 0.0067), 0.04: (0.0301, 0.0086), 0.06: (0.0374, 0.0104),
    0.08: (0.0607, 0.0193), 0.10: (0.0695, 0.0196), 0.12: (0.0779, 0.0275), 0.14: (0.1145, 0.0279),
}
#: Runs per noise level (full: the thesis's ten; quick).
N_RUNS_QUICK = 5
#: Tolerance of the verdicts on a mean Delta_theta.
DELTA_TOL = 0.002


@single_thread
def _case(args: tuple[float, int]) -> dict:
    variance, seed = args
    u, y = pwa1_record(seed, variance, 1, 0)
    reg = po.arx_regressors(u, y, 1, 0)
    Phi = po.add_constant(reg.X)
    out = {"variance": variance, "seed": seed}
    truth = padded_truth(1, 0)
    for method in ("lgm", "lhm"):
        start = time.perf_counter()
        fit = po.get_method(method)(Phi, reg.Y, 2, random_state=seed)
        out[method] = po.delta_theta(fit.theta, truth)
        out[f"{method}_seconds"] = time.perf_counter() - start
    # oracle: least squares with the true regions (the best any partition-free method can hope for)
    mode = (reg.X[:, 0] >= 0).astype(int)
    oracle = np.array([np.linalg.lstsq(Phi[mode == k], reg.Y[mode == k], rcond=None)[0] for k in (0, 1)])
    out["oracle"] = po.delta_theta(oracle, truth)
    # reading B, the static benchmark of [30]: regressor uniform in [-10, 10], not fed back
    rng = np.random.default_rng([seed, 3183])
    x = rng.uniform(-10.0, 10.0, PWA1.n_samples)
    yb = np.where(x < 0, 2.0 * x + 10.0, -1.5 * x + 10.0) + np.sqrt(variance) * rng.standard_normal(x.size)
    Phib = np.column_stack([x, np.ones_like(x)])
    for method in ("lgm", "lhm"):
        out[f"{method}_static"] = po.delta_theta(po.get_method(method)(Phib, yb, 2, random_state=seed).theta, truth)
    return out


@study("table-3-3", "Mean Delta_theta of LGM and LHM on PWA system 1 (3.18) for noise variances 0.01..0.14")
def run(ctx: StudyContext) -> StudyResult:
    """Section 3.6.1: 100 noisy samples, ten runs per noise level, mean of (3.19)."""
    variances = PWA1.variances[::3] if ctx.quick else PWA1.variances
    n_runs = N_RUNS_QUICK if ctx.quick else PWA1.n_runs
    results = ctx.map(_case, [(v, ctx.seed + i) for v in variances for i in range(n_runs)])
    table, ref = [], []
    series: dict[str, dict[float, np.ndarray]] = {k: {} for k in ("lgm", "lhm", "lgm_static", "lhm_static")}
    for v in variances:
        runs = [r for r in results if r["variance"] == v]
        for k in series:
            series[k][v] = np.array([r[k] for r in runs])
        lgm, lhm = series["lgm"][v], series["lhm"][v]
        table.append({
            "sigma_n^2": v, "LGM": float(lgm.mean()), "LHM": float(lhm.mean()),
            "oracle LS": float(np.mean([r["oracle"] for r in runs])),
            "LGM (static [30])": float(series["lgm_static"][v].mean()),
            "LHM (static [30])": float(series["lhm_static"][v].mean()),
            "LGM median": float(np.median(lgm)), "LHM median": float(np.median(lhm)),
            "LGM max": float(lgm.max()), "LHM max": float(lhm.max()),
            "LGM seconds": float(np.mean([r["lgm_seconds"] for r in runs])),
            "LHM seconds": float(np.mean([r["lhm_seconds"] for r in runs])),
        })
        ref.append({"sigma_n^2": v, "LGM": REFERENCE[v][0], "LHM": REFERENCE[v][1]})
    fig = Figure(figsize=(6, 3.5))
    ax = fig.add_subplot()
    vs = [r["sigma_n^2"] for r in table]
    ax.plot(vs, [r["LGM"] for r in table], "o-", label="LGM (pwaopt)")
    ax.plot(vs, [r["LHM"] for r in table], "s-", label="LHM (pwaopt)")
    ax.plot(vs, [REFERENCE[v][0] for v in vs], "o:", color="gray", label="LGM (thesis)")
    ax.plot(vs, [REFERENCE[v][1] for v in vs], "s:", color="k", label="LHM (thesis)")
    ax.set_xlabel("noise variance sigma_n^2")
    ax.set_ylabel("mean Delta_theta (3.19)")
    ax.set_title("PWA system 1: parameter error versus noise")
    ax.legend(fontsize=8)
    runs_text = f"mean over {n_runs} runs per level, standard error as the spread (the thesis's means of ten runs)"
    verdicts = []
    for suffix, reading in (("", "reading A, the dynamic (3.18)"), ("_static", "reading B, the static [30]")):
        verdicts.append(combine(
            f"LHM better than LGM{' (static)' if suffix else ''}",
            f"LHM gives more accurate estimates than LGM at every noise level (Table 3.3; {reading})",
            [compare(f"var {v:g}", f"LHM better than LGM at {v:g}", series[f"lhm{suffix}"][v], series[f"lgm{suffix}"][v],
                     better="lower", tolerance=DELTA_TOL, spread="sem", how="Delta_theta, paired by seed",
                     labels=("LHM", "LGM")) for v in variances],
            how=f"Delta_theta (3.19) of LHM minus LGM per level, paired by seed, {runs_text}"))
        verdicts.append(combine(
            f"LHM as accurate as thesis{' (static)' if suffix else ''}",
            f"LHM's mean Delta_theta is at most the thesis's at every noise level (Table 3.3; {reading})",
            [check(f"var {v:g}", f"LHM <= thesis at {v:g}", series[f"lhm{suffix}"][v], bound=REFERENCE[v][1],
                   sense="<=", tolerance=DELTA_TOL, spread="sem", how="Delta_theta") for v in variances],
            how=f"mean Delta_theta (3.19) of LHM per level against the thesis's, {runs_text}"))
    notes = [
        f"PWA system 1 (3.18), {PWA1.n_samples} samples from y(0) = 1 per run, eta(t) white Gaussian of variance "
        "sigma_n^2 added to y(t+1) (equation error, as (3.18) writes it); regressor phi = [y(t), 1].",
        f"Mean of Delta_theta (3.19) over {n_runs} runs per level (seeds {ctx.seed}..{ctx.seed + n_runs - 1}, each "
        "its own noise and its own random starts); po.lgm / po.lhm defaults (best of 10 random starts by the cost).",
        "Reading A: the dynamic (3.18) as written (plant 'pwa1'). Its chaotic orbit returns again and again near "
        "y = 0 (its unstable period-3 orbit 0, 10, -5), where both affine pieces give 10; there the harmonic-mean "
        "weights split a sample between the two models and noise biases the estimates ('oracle LS', least "
        "squares with the true regions, shows what the data allow).",
        "Reading B ('static [30]'): the benchmark of Juloski et al. [30], which the thesis follows, is a static "
        "map y = f(x) + eta with x uniform in [-10, 10] (not fed back).",
        "Identification seconds are per run, first step only (Delta_theta does not involve the classifier).",
    ]
    return StudyResult(table=table, reference=ref, figures={"table-3-3.png": fig}, notes=notes, keys=["sigma_n^2"],
                       compare=["LGM", "LHM"], verdicts=verdicts)
