"""Tables 2.3 and 2.4: mean identified parameters of (2.54) under noise, LGM, LHM and the algebraic method [77].

Noise is equation error (white noise added to y(t+1) of (2.54), see
:mod:`pwaopt.studies._chapter2`).  The thesis's claims are decided over runs
(each run new data and new random starts, seeds ``ctx.seed + i``):

* Table 2.3 (std 0.1): LGM and LHM give better estimates than [77] -- the
  largest parameter error of each run, paired by seed, means compared with
  the standard error of the mean difference as the spread (the thesis
  compares means of ten runs);
* Table 2.4 (std 0.2): better estimates (log10 of each run's largest error,
  paired), and "much more robust" / "LHM the least susceptible" -- the share of
  acceptable runs with one random start (the thesis's procedure) over a
  fixed block of seeds, paired, standard error as the spread.
"""

from __future__ import annotations

import warnings

import numpy as np

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning, RankWarning
from pwaopt.studies._chapter2 import ACCEPT_TOL, LABELS, matched, switched_data
from pwaopt.studies._framework import StudyContext, StudyResult, check, compare, study

_TRUE = [-0.5, -0.9, 0.8, 0.3, -0.7, -0.3, 0.2, 0.4, -0.3, -0.2, 0.6, 0.2, -0.6, -0.8, 0.2, 0.1]
# Thesis Table 2.3 (noise std 0.1, mean of 10 runs): LGM, LHM, [77].
_T23 = {
    "LGM": [-0.4949, -0.9024, 0.8027, 0.2900, -0.6981, -0.3075, 0.2043, 0.3950, -0.2688, -0.2011, 0.6070, 0.1682, -0.5896, -0.8025, 0.2013, 0.0990],
    "LHM": [-0.4941, -0.8989, 0.8023, 0.2938, -0.6910, -0.3080, 0.2032, 0.3860, -0.3042, -0.2163, 0.6070, 0.1914, -0.5937, -0.7980, 0.2016, 0.0943],
    "[77]": [-0.4792, -0.8395, 0.7703, 0.2934, -0.6413, -0.2600, 0.1729, 0.3708, -0.3875, -0.2221, 0.6359, 0.1834, -0.5991, -0.8158, 0.1972, 0.0906],
}
# Thesis Table 2.4 (noise std 0.2, mean of 10 acceptable runs) and the runs it needed.
_T24 = {
    "LGM": [-0.5298, -0.9054, 0.8120, 0.2961, -0.6554, -0.3276, 0.1794, 0.3748, -0.3116, -0.2030, 0.6106, 0.1881, -0.6065, -0.7900, 0.1994, 0.0971],
    "LHM": [-0.4868, -0.8955, 0.8051, 0.2837, -0.7009, -0.3218, 0.1969, 0.4010, -0.2715, -0.2129, 0.6022, 0.1942, -0.5878, -0.8007, 0.1943, 0.1022],
    "[77]": [-0.4925, -0.8774, 0.8075, 0.3186, -0.6459, -0.2491, 0.2343, 0.3524, -0.3503, -0.2455, 0.5963, 0.2265, -0.6119, -0.7953, 0.2300, 0.0959],
}
_T24_RUNS = {"LGM": 15, "LHM": 10, "[77]": 31}
_METHODS = {"LGM": "lgm", "LHM": "lhm", "[77]": "algebraic"}
#: Runs of Table 2.3 (full, quick).
_N_RUNS = (10, 5)
#: Acceptable runs collected for Table 2.4 (full, quick), the fixed block of seeds its verdicts use
#: (full, quick), and the cap on attempts.
_N_ACCEPT = (10, 3)
_N_BLOCK = (40, 10)
_MAX_ATTEMPTS = 2000
#: Tolerances of the verdicts: on a parameter error, on log10 of it, on a share of runs.
_ERROR_TOL = 0.005
_LOG_TOL = 0.05
_SHARE_TOL = 0.05


def _run(args: tuple[str, int, float, int | None]) -> np.ndarray:
    """Matched estimate of one run: method, seed, noise std, n_init (None: the method's default)."""
    name, seed, noise, n_init = args
    data = switched_data(seed, noise=noise)
    options = {} if n_init is None or name == "algebraic" else {"n_init": n_init}
    with warnings.catch_warnings():
        # Noisy runs may stop at max_iter; the study reports accuracy, not convergence.
        warnings.simplefilter("ignore", (ConvergenceWarning, RankWarning))
        fit = po.get_method(name)(data.Phi, data.Y, 4, random_state=seed, **options)
    return matched(fit.theta, data.theta_true)


def _error(est: np.ndarray) -> float:
    return float(np.max(np.abs(est.ravel() - _TRUE)))


def _table(means: dict[str, np.ndarray]) -> list[dict[str, object]]:
    rows = []
    for i, label in enumerate(LABELS):
        row: dict[str, object] = {"parameter": label, "true": _TRUE[i]}
        row.update({k: float(v.ravel()[i]) for k, v in means.items()})
        rows.append(row)
    return rows


def _ref(values: dict[str, list[float]]) -> list[dict[str, object]]:
    return [
        {"parameter": label, "true": _TRUE[i], **{k: v[i] for k, v in values.items()}}
        for i, label in enumerate(LABELS)
    ]


def _error_row(name: str, means: dict[str, np.ndarray]) -> dict[str, object]:
    return {"parameter": name, "true": "", **{k: _error(v) for k, v in means.items()}}


def _better_than_77(name: str, errors: dict[str, np.ndarray], method: str, table: str, *, log: bool,
                    n: int) -> object:
    a, b = (np.log10(errors[method]), np.log10(errors["[77]"])) if log else (errors[method], errors["[77]"])
    what = "log10 of each run's largest parameter error" if log else "each run's largest parameter error"
    return compare(name, f"{method} gives better estimates than the algebraic method [77] ({table})", a, b,
                   better="lower", tolerance=_LOG_TOL if log else _ERROR_TOL, spread="sem",
                   how=f"{what} (matched to the true subsystems), {method} minus [77], paired over {n} runs",
                   labels=(method, "[77]"))


@study("table-2-3", "Mean identified parameters of (2.54), noise std 0.1: LGM, LHM, algebraic [77]")
def table_2_3(ctx: StudyContext) -> StudyResult:
    """Table 2.3: mean over 10 runs (different data and starts) at noise std 0.1."""
    n_runs = _N_RUNS[1] if ctx.quick else _N_RUNS[0]
    means, errors = {}, {}
    for label, name in _METHODS.items():
        runs = ctx.map(_run, [(name, ctx.seed + i, 0.1, None) for i in range(n_runs)])
        means[label] = np.mean(runs, axis=0)
        errors[label] = np.array([_error(r) for r in runs])
    table = _table(means) + [_error_row("max abs(mean - true)", means)]
    ref_means = {k: np.array(v) for k, v in _T23.items()}
    reference = _ref(_T23) + [_error_row("max abs(mean - true)", ref_means)]
    verdicts = [_better_than_77(f"{m} better than [77]", errors, m, "Table 2.3", log=False, n=n_runs)
                for m in ("LGM", "LHM")]
    notes = [
        f"Mean over {n_runs} runs, each on new data (seed {ctx.seed}+i) with the methods' defaults "
        "(LGM/LHM: best of 10 random starts by cost); estimates matched to the true subsystems before averaging.",
        "Noise is equation error: white noise of std 0.1 added to y(t+1) of (2.54) (pwaopt.studies._chapter2).",
        "Largest parameter error per run, mean over the runs: "
        + ", ".join(f"{k} {v.mean():.4f} (max {v.max():.4f})" for k, v in errors.items()) + ".",
    ]
    return StudyResult(table=table, reference=reference, notes=notes, keys=["parameter"],
                       compare=list(_METHODS), verdicts=verdicts)


def _collect(ctx: StudyContext, name: str, n_init: int | None, n_accept: int, n_block: int) -> tuple[list[np.ndarray], int]:
    """Runs on seeds ctx.seed, ctx.seed + 1, ... until at least ``n_block`` ran and ``n_accept`` were acceptable.

    Returns the estimates in seed order and the attempts the ``n_accept``-th acceptable run needed
    (``_MAX_ATTEMPTS + 1`` if the cap came first).
    """
    runs: list[np.ndarray] = []
    batch = max(2 * ctx.jobs, 4)
    accepted = 0
    needed = _MAX_ATTEMPTS + 1
    while (len(runs) < n_block or accepted < n_accept) and len(runs) < _MAX_ATTEMPTS:
        seeds = range(ctx.seed + len(runs), ctx.seed + len(runs) + (n_block if not runs else batch))
        for est in ctx.map(_run, [(name, s, 0.2, n_init) for s in seeds]):
            runs.append(est)
            if _error(est) < ACCEPT_TOL:
                accepted += 1
                if accepted == n_accept:
                    needed = len(runs)
    return runs, needed


@study("table-2-4", "Mean identified parameters of (2.54), noise std 0.2, over acceptable runs")
def table_2_4(ctx: StudyContext) -> StudyResult:
    """Table 2.4: means over 10 acceptable runs at noise std 0.2, and the runs needed."""
    n_accept = _N_ACCEPT[1] if ctx.quick else _N_ACCEPT[0]
    n_block = _N_BLOCK[1] if ctx.quick else _N_BLOCK[0]
    means: dict[str, np.ndarray] = {}
    errors: dict[str, np.ndarray] = {}
    accept1: dict[str, np.ndarray] = {}
    runs_row: dict[str, object] = {"parameter": "runs needed", "true": ""}
    single_row: dict[str, object] = {"parameter": "runs needed, one start per run", "true": ""}
    for label, name in _METHODS.items():
        runs, needed = _collect(ctx, name, None, n_accept, n_block)
        good = [r for r in runs if _error(r) < ACCEPT_TOL][:n_accept]
        means[label] = np.mean(good, axis=0) if len(good) == n_accept else np.full(16, np.nan)
        errors[label] = np.array([_error(r) for r in runs[:n_block]])
        runs_row[label] = needed if needed <= _MAX_ATTEMPTS else f">{_MAX_ATTEMPTS}"
        if name != "algebraic":
            runs1, needed1 = _collect(ctx, name, 1, n_accept, n_block)
        else:
            runs1, needed1 = runs, needed
        single_row[label] = needed1 if needed1 <= _MAX_ATTEMPTS else f">{_MAX_ATTEMPTS}"
        accept1[label] = np.array([_error(r) < ACCEPT_TOL for r in runs1[:n_block]], dtype=float)
    table = _table(means) + [_error_row("max abs(mean - true)", means), runs_row, single_row]
    ref_means = {k: np.array(v) for k, v in _T24.items()}
    reference = _ref(_T24) + [
        _error_row("max abs(mean - true)", ref_means),
        {"parameter": "runs needed, one start per run", "true": "", **_T24_RUNS},
    ]
    block = f"one random start per run, seeds {ctx.seed}..{ctx.seed + n_block - 1}"
    verdicts = [_better_than_77(f"{m} better than [77]", errors, m, "Table 2.4", log=True, n=n_block)
                for m in ("LGM", "LHM")]
    for m in ("LGM", "LHM"):
        verdicts.append(compare(
            f"{m} more robust than [77]", f"{m} is much more robust to noise than [77]: fewer attempts per "
            "acceptable result (Table 2.4)", accept1[m], accept1["[77]"], better="higher", tolerance=_SHARE_TOL,
            spread="sem", how=f"share of acceptable runs ({block}), {m} minus [77], paired by seed",
            labels=(m, "[77]")))
    verdicts.append(compare(
        "LHM least susceptible", "LHM is the least susceptible to noise: acceptable more often than LGM (Table 2.4)",
        accept1["LHM"], accept1["LGM"], better="higher", tolerance=_SHARE_TOL, spread="sem",
        how=f"share of acceptable runs ({block}), LHM minus LGM, paired by seed", labels=("LHM", "LGM")))
    verdicts.append(check(
        "[77] acceptance as thesis", "the algebraic method [77] gives 10 acceptable results in 31 attempts "
        "(Table 2.4)", accept1["[77]"], bound=10 / 31, sense="==", tolerance=_SHARE_TOL, spread="sem",
        how=f"share of acceptable [77] runs over seeds {ctx.seed}..{ctx.seed + n_block - 1}"))
    rates = ", ".join(f"{k} {v.mean():.2f}" for k, v in accept1.items())
    notes = [
        f"A run is acceptable when every matched parameter is within {ACCEPT_TOL} of the truth "
        "(the thesis only says 'unacceptably wrong' results were ignored).",
        f"{n_accept} acceptable runs are collected per method; each run uses new data (seed {ctx.seed}+i). "
        "'runs needed' uses the methods' defaults (LGM/LHM: best of 10 starts by cost); "
        "'one start per run' is the thesis's single random start, and is the row compared with the thesis.",
        f"Share of acceptable runs with one start over the first {n_block} seeds: {rates} (thesis: "
        + ", ".join(f"{k} 10/{v} = {10 / v:.2f}" for k, v in _T24_RUNS.items()) + ").",
        f"The algebraic method is capped at {_MAX_ATTEMPTS} attempts; with T = 100 its 69 HDC coefficients "
        "are poorly determined under noise.",
    ]
    # the runs needed for fewer than the thesis's ten acceptable results are not comparable with its counts
    rows = {} if n_accept == _N_ACCEPT[0] else {"parameter": [*LABELS, "max abs(mean - true)"]}
    return StudyResult(table=table, reference=reference, notes=notes, keys=["parameter"],
                       compare=list(_METHODS), compare_rows=rows, verdicts=verdicts)
