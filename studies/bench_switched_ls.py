"""Benchmark of LGM and LHM: wall time and peak memory against T and N (d = 7).

Each case runs one random start for a fixed 30 sweeps (``tol=0``), so the
times compare like with like.  Data: d = 7 Gaussian regressors and N random
models with equiprobable switching and noise std 0.01.  Peak memory is the
peak of Python/numpy allocations during the fit (``tracemalloc``), which
excludes the data themselves.  Growth exponents are least-squares slopes of
``log(seconds)`` against ``log T`` and ``log N`` over the cases with
``T >= 1e4`` (smaller ones are dominated by per-sweep overhead).

Verdicts (full version only; timing verdicts, not pinned by the tests): a
sweep costs O(T N d^2), so the exponents of T and of N are 1 within
:data:`EXPONENT_TOL`.
"""

from __future__ import annotations

import time
import tracemalloc
import warnings

import numpy as np

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning, RankWarning
from pwaopt.studies._framework import StudyContext, StudyResult, check, study

_D = 7
_SWEEPS = 30
_FULL = {"T": (1_000, 10_000, 100_000, 1_000_000), "N": (2, 4, 8, 16)}
_QUICK = {"T": (1_000, 10_000), "N": (2, 4)}
#: Tolerance of the verdicts on the growth exponents.
EXPONENT_TOL = 0.25


def _case(T: int, N: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    Phi = rng.normal(size=(T, _D))
    theta = rng.normal(size=(N, _D))
    modes = rng.integers(0, N, size=T)
    Y = np.einsum("ij,ij->i", Phi, theta[modes]) + 0.01 * rng.normal(size=T)
    return Phi, Y


def _measure(method: str, Phi: np.ndarray, Y: np.ndarray, N: int, seed: int) -> tuple[float, float]:
    func = po.get_method(method)
    tracemalloc.start()
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", (ConvergenceWarning, RankWarning))
        func(Phi, Y, N, n_init=1, max_iter=_SWEEPS, tol=0.0, random_state=seed)
    seconds = time.perf_counter() - start
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return seconds, peak / 2**20


def _exponents(rows: list[dict[str, object]], method: str) -> tuple[float, float]:
    pts = [(r["T"], r["N"], r["seconds"]) for r in rows if r["method"] == method and r["T"] >= 10_000]
    if len({p[0] for p in pts}) < 2 or len({p[1] for p in pts}) < 2:
        return float("nan"), float("nan")
    A = np.column_stack([np.ones(len(pts)), np.log([p[0] for p in pts]), np.log([p[1] for p in pts])])
    coef = np.linalg.lstsq(A, np.log([p[2] for p in pts]), rcond=None)[0]
    return float(coef[1]), float(coef[2])


@study("bench-switched-ls", "LGM and LHM wall time and peak memory against T and N (d = 7, 30 sweeps)")
def bench_switched_ls(ctx: StudyContext) -> StudyResult:
    """Time and memory of one start of 30 sweeps for every (T, N) of the grid."""
    grid = _QUICK if ctx.quick else _FULL
    rows: list[dict[str, object]] = []
    for T in grid["T"]:
        for N in grid["N"]:
            Phi, Y = _case(T, N, ctx.seed)
            for method in ("lgm", "lhm"):
                seconds, peak = _measure(method, Phi, Y, N, ctx.seed)
                rows.append({
                    "method": method, "T": T, "N": N, "seconds": seconds,
                    "ms per sweep": 1e3 * seconds / _SWEEPS, "peak MiB": peak,
                    "bytes per T*N": peak * 2**20 / (T * N),
                })
    notes = []
    verdicts = []
    for method in ("lgm", "lhm"):
        a, b = _exponents(rows, method)
        if np.isfinite(a):
            notes.append(f"{method.upper()}: seconds grow as T^{a:.2f} N^{b:.2f} (fit over T >= 1e4).")
            for what, value in (("T", a), ("N", b)):
                verdicts.append(check(
                    f"{method.upper()} linear in {what}", f"{method.upper()}'s time per sweep grows linearly in "
                    f"{what} (O(T N d^2))", [value], bound=1.0, sense="==", tolerance=EXPONENT_TOL, source="study",
                    timing=True, how=f"least-squares exponent of {what} in log(seconds) over the cases with T >= 1e4"))
        else:
            notes.append(f"{method.upper()}: too few cases with T >= 1e4 for growth exponents (run the full study).")
    big = [r for r in rows if r["T"] == max(grid["T"]) and r["N"] == max(grid["N"])]
    for r in big:
        notes.append(f"{r['method'].upper()} at T = {r['T']}, N = {r['N']}: {r['seconds']:.1f} s for {_SWEEPS} sweeps, "
                     f"peak {r['peak MiB']:.0f} MiB beyond the data.")
    notes.append("Shared 2-core machine: times are indicative; compare ratios within one run.")
    return StudyResult(table=rows, notes=notes, verdicts=verdicts)
