"""Every first-step method on the thesis's benchmark systems: accuracy, time and failure rate.

The methods: LGM and LHM (the thesis's), and the baselines HMM EM [24],
algebraic [77], clustering [20], Bayesian [29], k-LinReg (Lauer 2013) and, on
small data sets, the MIP of Roll et al. (2004).  Cases:

* **PWA system 1** (3.18), the setting of Table 3.3: 100 samples, equation
  error of variance sigma_n^2, ``Delta_theta`` (3.19); plus a 40-sample case
  where the exact MIP (1-norm) runs;
* **PWA system 2** (3.22), noiseless, ``Delta_theta``;
* **nonlinear system 1** (3.24) with N = 4 models: one-step Fit (3.27) of the
  whole PWARX model (MLP classifier on x(t)) on the test input (3.26);
* **switched system (2.54)**, four modes switched at random, ``Delta_theta``,
  noiseless and with measurement noise.

Every method runs with its documented defaults (no per-case tuning) and the
same seed.  A run **fails** when the method raises, when ``Delta_theta > 0.1``
(parameters off by more than 10 %), or, for NL1, when its Fit is below that
of the linear ARX model (N = 1) on the same data.  The table gives, per case
and method, the mean and median of the accuracy measure over the seeds, the
failure rate and the mean seconds of the first step.

Verdicts (the study's own claims, beyond the thesis): for each other method,
"LHM is more accurate than it on every case" -- per case a paired comparison
over the seeds of log10 Delta_theta (lower is better) or of the NL1 Fit
(higher is better), with the standard deviation over seeds as the spread; a
run that raised counts against its method.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np

import pwaopt as po

# the baselines register themselves on import
import pwaopt.identification.bayesian  # noqa: F401
import pwaopt.identification.clustering  # noqa: F401
import pwaopt.identification.hmm_em  # noqa: F401
import pwaopt.identification.klinreg  # noqa: F401
import pwaopt.identification.mip  # noqa: F401
from pwaopt.exceptions import ConvergenceWarning
from pwaopt.studies._chapter3 import MLP_OPTIONS, MLP_QUICK, fit_quiet, nonlinear_data, pwa1_record, single_thread
from pwaopt.studies._framework import StudyContext, StudyResult, combine, compare, study

#: Methods in table order.
METHODS = ("lgm", "lhm", "hmm-em", "algebraic", "clustering", "bayesian", "k-linreg")
#: Delta_theta above which a run counts as failed.
FAIL_DELTA = 0.1
#: Method options of the NL1 case: EM does not converge on a nonlinear system and each of its
#: 5 starts runs the default 200 iterations (docs/investigations.md); 50 keep the study short.
NL1_OPTIONS: dict[str, dict[str, Any]] = {"hmm-em": {"max_iter": 50}}
#: Seeds of the full and quick versions.
N_SEEDS, N_SEEDS_QUICK = 10, 3
#: Differences that are no differences: in log10 Delta_theta (a factor 1.26), in Fit points.
LOG_TOL, FIT_TOL = 0.1, 0.5
#: Delta_theta at or below this is an exact recovery.
EXACT = 1e-6


def _cases(quick: bool) -> list[dict[str, Any]]:
    variances = (0.01,) if quick else (0.01, 0.05, 0.10)
    cases: list[dict[str, Any]] = [
        {"case": f"PWA1, T=100, var={v:g}", "kind": "pwa1", "T": 100, "variance": v, "methods": METHODS}
        for v in variances
    ]
    if not quick:  # the MIP takes 1-3 s per run; tests/identification/test_baselines.py covers it in the quick suite
        cases.append({"case": "PWA1, T=40, var=0.01", "kind": "pwa1", "T": 40, "variance": 0.01,
                      "methods": METHODS + ("mip",)})
    cases.append({"case": f"PWA2, T={300 if quick else 1000}, noiseless", "kind": "pwa2",
                  "T": 300 if quick else 1000, "methods": METHODS})
    cases.append({"case": f"NL1, N=4, T={300 if quick else 2000}", "kind": "nl1",
                  "T": 300 if quick else 2000, "methods": METHODS, "options": NL1_OPTIONS})
    for std in ((0.0,) if quick else (0.0, 0.2)):
        cases.append({"case": f"(2.54), N=4, T=300, noise std {std:g}", "kind": "switched", "T": 300,
                      "noise": std, "methods": METHODS})
    return cases


def _pwa2(T: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    plant = po.models.get("pwa2")
    u = po.signals.uniform(T + 4, -13, 13, random_state=seed)
    r = po.arx_regressors(u, plant.simulate(u), 4, 4)
    return po.add_constant(r.X), r.Y, plant.true_theta


def _switched(T: int, noise: float, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    plant = po.models.get("switched-linear")
    u = po.signals.uniform(T + 2, 0, 10, random_state=seed)
    y = plant.simulate(u, noise=noise, random_state=seed + 10_000)
    r = po.arx_regressors(u, y, 2, 2)
    return r.X, r.Y, plant.true_theta


def _run_method(method: str, Phi: np.ndarray, Y: np.ndarray, n: int, seed: int) -> tuple[Any, float, str]:
    start = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            fit = po.get_method(method)(Phi, Y, n, random_state=seed)
    except (ValueError, RuntimeError) as exc:
        return None, time.perf_counter() - start, f"{type(exc).__name__}: {exc}"
    return fit, time.perf_counter() - start, ""


@single_thread
def _case(args: tuple[dict[str, Any], int, bool]) -> list[dict[str, Any]]:
    case, seed, quick = args
    kind = case["kind"]
    out = []
    if kind == "nl1":
        u, y, ut, yt = nonlinear_data("nl1", seed, case["T"])
        opts = MLP_QUICK if quick else MLP_OPTIONS

        def pwarx_fit(method: str, n: int) -> tuple[float, float, str]:
            model = po.PWARX(n_models=n, na=1, nb=1, method=method, classifier="mlp", regressor="standard",
                             method_options=case.get("options", {}).get(method), classifier_options=opts,
                             refinement="none", random_state=seed)
            try:
                model, _, _ = fit_quiet(model, u, y)
            except (ValueError, RuntimeError) as exc:
                return float("nan"), float("nan"), f"{type(exc).__name__}: {exc}"
            return float(model.score(ut, yt)), float(model.fit_.seconds), ""

        linear, _, _ = pwarx_fit("lhm", 1)
        for m in case["methods"]:
            fit_value, seconds, err = pwarx_fit(m, 4)
            failed = bool(err) or not (fit_value >= linear)
            out.append({"case": case["case"], "method": m, "seed": seed, "value": fit_value,
                        "seconds": seconds, "failed": failed, "error": err, "linear": linear})
        return out
    if kind == "pwa1":
        uu, yy = pwa1_record(seed, case["variance"], 1, 0, n=case["T"])
        r = po.arx_regressors(uu, yy, 1, 0)
        Phi, Y, truth = po.add_constant(r.X), r.Y, po.models.get("pwa1").true_theta
    elif kind == "pwa2":
        Phi, Y, truth = _pwa2(case["T"], seed)
    else:
        Phi, Y, truth = _switched(case["T"], case["noise"], seed)
    for m in case["methods"]:
        fit, seconds, err = _run_method(m, Phi, Y, truth.shape[0], seed)
        value = float("nan") if fit is None else po.delta_theta(fit.theta, truth)
        failed = bool(err) or not (value <= FAIL_DELTA)
        out.append({"case": case["case"], "method": m, "seed": seed, "value": value,
                    "seconds": seconds, "failed": failed, "error": err})
    return out


def _summarise(runs: list[dict[str, Any]], case: str, method: str, measure: str) -> dict[str, Any]:
    rs = [r for r in runs if r["case"] == case and r["method"] == method]
    vals = np.array([r["value"] for r in rs], dtype=float)
    finite = vals[np.isfinite(vals)]
    return {
        "case": case,
        "method": method,
        "measure": measure,
        "mean": float(np.mean(finite)) if finite.size else float("nan"),
        "median": float(np.median(finite)) if finite.size else float("nan"),
        "failure rate": float(np.mean([r["failed"] for r in rs])),
        "seconds": float(np.mean([r["seconds"] for r in rs])),
        "seeds": len(rs),
    }


@study("compare-identification", "LGM, LHM and the baselines on PWA1, PWA2, NL1 and (2.54): accuracy, time, failures")
def run(ctx: StudyContext) -> StudyResult:
    """Every registered first-step method on the thesis's benchmarks, over several seeds."""
    n_seeds = N_SEEDS_QUICK if ctx.quick else N_SEEDS
    cases = _cases(ctx.quick)
    jobs = [(c, ctx.seed + i, ctx.quick) for c in cases for i in range(n_seeds)]
    runs = [r for rs in ctx.map(_case, jobs) for r in rs]
    table = []
    for c in cases:
        measure = "Fit %" if c["kind"] == "nl1" else "Delta_theta"
        for m in c["methods"]:
            table.append(_summarise(runs, c["case"], m, measure))
    reference = [
        {"case": "PWA1, T=100, var=0.01", "method": "lgm", "measure": "Delta_theta", "mean": 0.0078},
        {"case": "PWA1, T=100, var=0.01", "method": "lhm", "measure": "Delta_theta", "mean": 0.0034},
        {"case": "PWA1, T=100, var=0.1", "method": "lgm", "measure": "Delta_theta", "mean": 0.0695},
        {"case": "PWA1, T=100, var=0.1", "method": "lhm", "measure": "Delta_theta", "mean": 0.0196},
    ]
    notes = [
        f"{n_seeds} seeds per case (seed s seeds the data and every method); defaults of every method; "
        f"failure: an error, Delta_theta > {FAIL_DELTA}, or (NL1) Fit below the linear ARX model's.",
        "PWA1 data as in Table 3.3 (u uniform in [-10, 10], y(0) = 1, equation error); NL1 with "
        f"{'300' if ctx.quick else '2000'} training samples (the thesis: 4000) and the MLP classifier of "
        "the Chapter 3 studies on x(t); (2.54): u uniform in [0, 10], equiprobable modes.",
        f"Exception to the defaults: HMM EM on NL1 with {NL1_OPTIONS['hmm-em']} (EM does not converge "
        "on a nonlinear system with the default 200 iterations; docs/investigations.md).",
        "Bayesian ends with re-attribution / least-squares rounds (estimate='lstsq', refine=20), the same "
        "fixed-point iteration as k-LinReg: where both reach the same assignment their results coincide.",
        "MIP only on the 40-sample PWA1 case (80 binaries; full version only): larger cases exceed its "
        "size guard.",
    ]

    def series(case: dict[str, Any], method: str) -> np.ndarray:
        rs = sorted((r for r in runs if r["case"] == case["case"] and r["method"] == method), key=lambda r: r["seed"])
        vals = np.array([np.nan if r["error"] else r["value"] for r in rs], dtype=float)
        # Delta_theta below EXACT counts as exact recovery: differences at rounding level are no differences
        return vals if case["kind"] == "nl1" else np.log10(np.maximum(vals, EXACT))

    verdicts = []
    for m in [x for x in METHODS if x != "lhm"] + ["mip"]:
        parts = [compare(c["case"], f"LHM more accurate than {m} on {c['case']}", series(c, "lhm"), series(c, m),
                         better="higher" if c["kind"] == "nl1" else "lower",
                         tolerance=FIT_TOL if c["kind"] == "nl1" else LOG_TOL,
                         how="Fit (%)" if c["kind"] == "nl1" else "log10 Delta_theta", labels=("LHM", m),
                         source="study")
                 for c in cases if m in c["methods"]]
        if parts:
            verdicts.append(combine(
                f"LHM vs {m}", f"LHM is more accurate than {m} on every case", parts, source="study",
                how=f"per case, log10 max(Delta_theta, {EXACT:g}) (lower is better) or the NL1 Fit (higher is "
                    f"better), LHM against {m}, paired over {n_seeds} seed(s)"))
    errors = sorted({f"{r['method']}: {r['error']}" for r in runs if r["error"]})
    if errors:
        notes.append("Errors: " + " | ".join(errors[:5]) + (" ..." if len(errors) > 5 else ""))
    return StudyResult(table=table, reference=reference, notes=notes, keys=["case", "method"], compare=["mean"],
                       verdicts=verdicts)
