"""How often LGM and LHM recover the switched system (2.54), with one and with the default number of starts."""

from __future__ import annotations

import warnings

import numpy as np

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning, RankWarning
from pwaopt.studies._chapter2 import switched_data
from pwaopt.studies._framework import StudyContext, StudyResult, check, compare, study

#: (noise std, noise kind, success tolerance on every parameter): exact recovery
#: without noise, 0.1 at std 0.2 (see pwaopt.studies._chapter2 for the noise kinds).
_CASES = ((0.0, "equation", 1e-6), (0.2, "equation", 0.1), (0.2, "measurement", 0.1))
_N_SEEDS = (30, 8)
#: Tolerance of the verdicts on a success rate.
_RATE_TOL = 0.05
#: Table 2.4's one-start runs: ten acceptable results in 15 (LGM) and 10 (LHM) runs.
_THESIS_RUNS = {"LGM": 15, "LHM": 10}


def _one(args: tuple[str, int, float, str, int | None]) -> float:
    method, seed, noise, kind, n_init = args
    data = switched_data(seed, noise=noise, kind=kind)
    options = {} if n_init is None else {"n_init": n_init}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", (ConvergenceWarning, RankWarning))
        fit = po.get_method(method)(data.Phi, data.Y, 4, random_state=seed, **options)
    return po.max_parameter_error(fit.theta, data.theta_true)


@study("reliability-2-54", "Success rate of LGM and LHM on (2.54) over seeds, one start vs the default starts")
def reliability(ctx: StudyContext) -> StudyResult:
    """Fraction of seeds on which every parameter is recovered within the tolerance."""
    n = _N_SEEDS[1] if ctx.quick else _N_SEEDS[0]
    rows = []
    ok: dict[tuple[str, float, str, int | None], np.ndarray] = {}
    for noise, kind, tol in _CASES:
        for method in ("lgm", "lhm"):
            for n_init in (1, None):
                errs = np.array(ctx.map(_one, [(method, ctx.seed + i, noise, kind, n_init) for i in range(n)]))
                ok[(method.upper(), noise, kind, n_init)] = (errs < tol).astype(float)
                rows.append({
                    "method": method.upper(), "noise std": noise, "noise": kind if noise else "none",
                    "starts": n_init or "default (10)", "tolerance": tol, "successes": int(np.sum(errs < tol)),
                    "seeds": n, "success rate": float(np.mean(errs < tol)), "median max error": float(np.median(errs)),
                })
    reference = [
        {"method": m, "noise std": 0.2, "noise": "equation", "starts": 1, "tolerance": "acceptable",
         "successes": 10, "seeds": runs, "success rate": 10 / runs} for m, runs in _THESIS_RUNS.items()
    ]
    seeds = f"seeds {ctx.seed}..{ctx.seed + n - 1}, noise std 0.2 (equation error), success: every parameter within 0.1"
    verdicts = []
    for m in ("LGM", "LHM"):
        verdicts.append(compare(
            f"{m}: default starts more reliable", f"{m} with its default 10 random starts (chosen by the cost) "
            "recovers (2.54) more often than with one start", ok[(m, 0.2, "equation", None)],
            ok[(m, 0.2, "equation", 1)], better="higher", tolerance=_RATE_TOL, spread="sem", source="study",
            how=f"success rate, default minus one start, paired by seed ({seeds})", labels=("default", "one start")))
    for m, runs in _THESIS_RUNS.items():
        verdicts.append(check(
            f"{m}: one-start rate as thesis", f"{m} with one random start gives 10 acceptable results in {runs} "
            "runs at noise std 0.2 (Table 2.4)", ok[(m, 0.2, "equation", 1)], bound=10 / runs, sense="==",
            tolerance=_RATE_TOL, spread="sem", how=f"success rate with one start ({seeds}; the thesis's "
            "acceptance rule is not stated)"))
    notes = [
        "Each seed draws new data (T = 100, u uniform in [0, 10], random switching) and new random starts.",
        "Thesis rows: Table 2.4's runs needed for ten acceptable results (its acceptance rule is not stated); "
        "the success rates are compared.",
    ]
    return StudyResult(table=rows, reference=reference, notes=notes, keys=["method", "noise std", "noise", "starts"],
                       compare=["success rate"], verdicts=verdicts)
