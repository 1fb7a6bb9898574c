"""Benchmark of the new partition estimators and refinements, measured side by side in one run.

Three parts, each run in turn (no parallel cases, so the times compare):

1. **Joint refinement, 3000 samples, 4 modes**: the ``u-dependent`` system of
   the ``pwa-regions`` study (noise std 0.01, u uniform in [-1, 1]),
   ``PWARX(4, 1, 1)``: the two steps alone (the default partition) and the defaults
   (two steps + joint refinement); wall time and free-run Fit on the
   sum-of-sines test input of that study.
2. **Nonlinear system 1**, (3.24), T = 4000 samples of u uniform in [-2, 2],
   N = 8, x = [y(t), u(t)]: the thesis's pipeline (LHM + MLP on x(t),
   pwaopt 0.1's classifier), the two steps with the logistic partition, the
   defaults, the defaults with the partition moves of pwaopt 0.3 (every
   submodel reachable, no split-merge trials; :mod:`pwaopt.pwarx.joint_moves`;
   the start is chosen as the defaults choose it),
   and the joint refinement with the plain ``"pairwise"`` partition; one-step
   Fit (3.27) and free-run Fit on the test input (3.26), 300 samples, and
   wall time (the median of :data:`NL1_ROUNDS` rounds, every case once per
   round, in turn).
3. **Simulation-error refinement of 4000 samples** (:func:`pwaopt.pwarx.refine`,
   its default settings) of a two-step model of nonlinear system 2 (N = 4,
   na = nb = 2, u uniform in [-2.2, 2.2]) with each classifier as the gate;
   wall time, or the SizeLimitError with which ``refine`` refuses a gate
   whose simulations would take hours (naming the faster options).
4. **Temperature continuation** (:func:`pwaopt.pwarx.hard.anneal`,
   temperatures 1, 0.3, 0.1, 0.03, 100 IPOPT iterations each) of the
   two-step pairwise model of nonlinear system 2 on 1000 samples, with a
   separate 500-sample record for the choice of stage: free-run RMS of the
   smooth model and of its hard limit at every stage (how close the hard
   model comes to the smooth one), and of ``refine_hard`` from the same start.

Verdicts (issue 12's targets): part 1 under 20 s; part 2: the defaults reach
a one-step Fit of 91 % in a fifth of the MLP pipeline's time; part 3: every
refinement under 2 minutes or refused.  The time verdicts are timing
verdicts (this shared machine, under its load), the Fit verdict is not.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np
from pwaopt.studies._framework import StudyContext, StudyResult, check, study
from pwaopt.studies.pwa_regions import NOISE, sines, u_dependent

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning, SizeLimitError
from pwaopt.pwarx.hard import anneal, refine_hard
from pwaopt.pwarx.refine import refine

#: Targets (issue 12).
JOINT_SECONDS = 20.0
NL1_FIT = 91.0
NL1_SPEEDUP = 5.0
REFINE_SECONDS = 120.0
#: Rounds of part 2's timings (full, quick): every case is fitted once per round, in turn, and its
#: seconds are the median over the rounds, so that a load spike on the shared machine during one
#: fit does not decide the ratio (2026-12-22: the defaults took 9.0 s in one full run, 3.9-4.2 s in
#: three repeats; docs/investigations.md, "BLAS threads").
NL1_ROUNDS = {False: 3, True: 1}
#: Sizes: (part 1 samples, part 2 samples, part 2 N, part 3 samples), full and quick.
_SIZES = {False: (3000, 4000, 8, 4000), True: (600, 800, 4, 400)}
#: Classifiers of part 3.
REFINE_KINDS = ("logistic", "linear-svm", "rlp", "pairwise", "polyhedral", "mlp", "svm")
QUICK_REFINE_KINDS = ("logistic", "pairwise")


def _timed(func: Any) -> tuple[Any, float]:
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        out = func()
    return out, time.perf_counter() - t0


def _part_joint(n: int, seed: int) -> list[dict[str, Any]]:
    plant = u_dependent()
    u = po.signals.uniform(n, -1.0, 1.0, random_state=seed)
    y = plant.simulate(u, noise=NOISE, random_state=seed + 1)
    ut = sines(600)
    yt = plant.simulate(ut)
    rows = []
    for label, kw in (("two steps (default partition)", {"refinement": "none"}), ("two steps + joint (defaults)", {})):
        m, sec = _timed(lambda kw=kw: po.PWARX(n_models=4, na=1, nb=1, random_state=seed, **kw).fit(u, y))
        rows.append({"part": "1: joint, 4 modes", "case": label, "samples": n, "seconds": sec,
                     "free-run Fit (%)": m.score(ut, yt, kind="simulation"), "one-step Fit (%)": m.score(ut, yt)})
    return rows


def _part_nl1(n: int, n_models: int, seed: int, quick: bool) -> list[dict[str, Any]]:
    plant = po.models.get("nl1")
    u = po.signals.uniform(n, -2.0, 2.0, random_state=seed)
    y = plant.simulate(u)
    ut = po.signals.input_3_26(300)
    yt = plant.simulate(ut)
    mlp = {"max_iter": 200} if quick else None
    cases = (("thesis: LHM + MLP (pwaopt 0.1)", {"classifier": "mlp", "refinement": "none", "classifier_options": mlp}),
             ("two steps, logistic", {"classifier": "logistic", "refinement": "none"}),
             ("defaults (pairwise-select + joint)", {}),
             ("defaults, global moves, no split-merge", {"refinement_options": {"moves": "global", "escapes": 0}}),
             ("pairwise + joint", {"classifier": "pairwise"}))
    seconds: dict[str, list[float]] = {label: [] for label, _ in cases}
    models = {}
    for _ in range(NL1_ROUNDS[quick]):  # every case once per round, in turn (the fits are deterministic)
        for label, kw in cases:
            models[label], sec = _timed(lambda kw=kw: po.PWARX(n_models=n_models, na=1, nb=1, regressor="standard",
                                                               random_state=seed, **kw).fit(u, y))
            seconds[label].append(sec)
    return [{"part": "2: nonlinear system 1", "case": label, "samples": n, "N": n_models,
             "seconds": float(np.median(seconds[label])), "rounds": len(seconds[label]),
             "one-step Fit (%)": m.score(ut, yt), "free-run Fit (%)": m.score(ut, yt, kind="simulation")}
            for label, m in models.items()]


def _part_refine(n: int, seed: int, kinds: tuple[str, ...], quick: bool) -> list[dict[str, Any]]:
    plant = po.models.get("nl2")
    u = po.signals.uniform(n, -2.2, 2.2, random_state=seed)
    y = plant.simulate(u)
    rows = []
    for kind in kinds:
        m, fit_sec = _timed(lambda kind=kind: po.PWARX(n_models=4, na=2, nb=2, classifier=kind, refinement="none",
                                                       random_state=seed).fit(u, y))
        row: dict[str, Any] = {"part": "3: refine", "case": f"gate {kind}", "samples": n, "fit seconds": fit_sec}
        try:
            res, sec = _timed(lambda m=m: refine(m, u, y, **({"max_iter": 5} if quick else {})))
            row.update(seconds=sec, iterations=res.iterations, status=res.status,
                       **{"train RMS before": res.initial_rmse, "train RMS after": res.final_rmse})
        except SizeLimitError as exc:
            row.update(seconds=float("nan"), status="refused", refusal=str(exc))
        rows.append(row)
    return rows


def _part_anneal(seed: int, quick: bool) -> list[dict[str, Any]]:
    plant = po.models.get("nl2")
    n, n_val = (300, 200) if quick else (1000, 500)
    u = po.signals.uniform(n, -2.2, 2.2, random_state=seed)
    y = plant.simulate(u)
    uv = po.signals.uniform(n_val, -2.2, 2.2, random_state=seed + 1)
    yv = plant.simulate(uv)
    m = po.PWARX(n_models=4, na=2, nb=2, refinement="none", random_state=seed).fit(u, y)
    temps = (1.0, 0.3) if quick else (1.0, 0.3, 0.1, 0.03)
    res, _ = _timed(lambda: anneal(m, u, y, temperatures=temps, validation=(uv, yv), max_iter=10 if quick else 100))
    rows = [{"part": "4: anneal", "case": f"temperature {st['temperature']:g}", "samples": n,
             "seconds": st["seconds"], "smooth held-out RMS": float(np.sqrt(st["smooth_validation"])),
             "hard held-out RMS": float(np.sqrt(st["hard_validation"])), "chosen": k == res.chosen}
            for k, st in enumerate(res.stages)]
    hard, sec_h = _timed(lambda: refine_hard(m, u, y, validation=(uv, yv), rounds=2 if quick else 5))
    rows.append({"part": "4: anneal", "case": "refine_hard (same start)", "samples": n, "seconds": sec_h,
                 "hard held-out RMS": float(np.sqrt(hard.validation_cost)),
                 "start held-out RMS": float(np.sqrt(hard.initial_validation_cost))})
    return rows


@study("bench-regions", title="Benchmark: joint refinement, NL1 partitions against the MLP, refine with every gate")
def run(ctx: StudyContext) -> StudyResult:
    """The three parts of the module docstring, in turn."""
    t0 = time.perf_counter()
    n1, n2, N2, n3 = _SIZES[ctx.quick]
    rows = _part_joint(n1, ctx.seed)
    rows += _part_nl1(n2, N2, ctx.seed, ctx.quick)
    rows += _part_refine(n3, ctx.seed, QUICK_REFINE_KINDS if ctx.quick else REFINE_KINDS, ctx.quick)
    rows += _part_anneal(ctx.seed, ctx.quick)
    joint = next(r for r in rows if r["case"] == "two steps + joint (defaults)")
    mlp = next(r for r in rows if r["case"].startswith("thesis"))
    new = next(r for r in rows if r["part"].startswith("2") and r["case"] == "defaults (pairwise-select + joint)")
    floor = next(r for r in rows if r["part"].startswith("2") and r["case"] == "two steps, logistic")
    refine_rows = [r for r in rows if r["part"] == "3: refine"]
    ok = [1.0 if (r["status"] == "refused" or r["seconds"] <= REFINE_SECONDS) else 0.0 for r in refine_rows]
    verdicts = [
        check("joint under 20 s", f"two steps + joint refinement of a {n1}-sample 4-mode model under "
              f"{JOINT_SECONDS:g} s", [joint["seconds"]], bound=JOINT_SECONDS, sense="<=", tolerance=0.0,
              source="study", timing=True, how="wall time of PWARX(4, 1, 1).fit"),
        check("NL1 defaults Fit", f"nonlinear system 1 (T = {n2}, N = {N2}): the defaults reach a one-step Fit of "
              f"{NL1_FIT:g} %", [new["one-step Fit (%)"]], bound=NL1_FIT, sense=">=", tolerance=0.0, source="study",
              how="one-step Fit (3.27) on the test input (3.26)"),
        check("NL1 a fifth of the MLP time", f"nonlinear system 1: the defaults in at most 1/{NL1_SPEEDUP:g} of the "
              "MLP pipeline's time", [mlp["seconds"] / new["seconds"]], bound=NL1_SPEEDUP, sense=">=",
              tolerance=0.0, source="study", timing=True, how="MLP pipeline seconds / defaults seconds (medians over alternating rounds)"),
        check("refine under 2 min or refused", f"refine of {n3} samples under {REFINE_SECONDS:g} s, or refused, "
              "with every gate", [float(np.mean(ok))], bound=1.0, sense=">=", tolerance=0.0, source="study",
              timing=True, how="share of the gates whose refinement took at most 2 min or was refused",
              detail=", ".join(f"{r['case']}: " + ("refused" if r["status"] == "refused" else f"{r['seconds']:.0f} s")
                               for r in refine_rows)),
    ]
    notes = [
        (f"Part 1: u-dependent system, {n1} samples, noise std {NOISE}: two steps {rows[0]['seconds']:.1f} s, "
        f"two steps + joint {joint['seconds']:.1f} s (free-run Fit on the sines input {rows[0]['free-run Fit (%)']:.2f} "
        f"-> {joint['free-run Fit (%)']:.2f} %)."),
        (f"Part 2: nonlinear system 1, T = {n2}, N = {N2}: MLP pipeline one-step / free-run Fit "
        f"{mlp['one-step Fit (%)']:.2f} / {mlp['free-run Fit (%)']:.2f} % in {mlp['seconds']:.1f} s; defaults "
        f"{new['one-step Fit (%)']:.2f} / {new['free-run Fit (%)']:.2f} % in {new['seconds']:.1f} s "
        f"(x{mlp['seconds'] / new['seconds']:.1f} faster"
        + (f"; medians of {new['rounds']} alternating rounds)." if new["rounds"] > 1 else ").")
        + f" The ratio {NL1_SPEEDUP:g} needs the defaults within {mlp['seconds'] / NL1_SPEEDUP:.2f} s; the first "
        f"step that every pipeline shares, with the cheapest partition after it (two steps, logistic), takes "
        f"{floor['seconds']:.2f} s."),
        "Part 3: " + "; ".join(f"{r['case']} " + ("refused" if r["status"] == "refused" else
                                                  f"{r['seconds']:.1f} s, {r['iterations']} iterations, {r['status']}")
                               for r in refine_rows) + ".",
        "Part 4 (anneal, held-out free-run RMS): " + "; ".join(
            f"{r['case']}: " + (f"smooth {r['smooth held-out RMS']:.4g}, hard {r['hard held-out RMS']:.4g}"
                                if "smooth held-out RMS" in r else
                                f"{r['start held-out RMS']:.4g} -> {r['hard held-out RMS']:.4g}")
            for r in rows if r["part"] == "4: anneal") + ".",
        "Shared 2-core machine: times are indicative and include its load; compare them within this run.",
        f"Study time {time.perf_counter() - t0:.0f} s.",
    ]
    if ctx.quick:
        notes.append("Quick version: small records, N = 4 for part 2, 5 IPOPT iterations; not the benchmark result.")
    return StudyResult(table=rows, notes=notes, verdicts=verdicts, keys=["part", "case"])
