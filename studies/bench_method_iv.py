"""Benchmark: computing time of Method IV's solvers and of Methods I, III, V on NL2.

For N = 2, 4, 8, 16 the NL2 system (4.16) tracks reference (4.21) under
Method IV with the ``exact`` solver; at every step of that run the same
problem (same histories, same reference) is also solved by ``ipopt`` with
branch and bound over the modes, and by ``ipopt`` on every mode (the
thesis's procedure), so that the costs reached can be compared step by step
and the times come from the same run.  ``qp`` is compared with ``exact`` in
the same way on a model with a linear (logistic) classifier, whose regions
are polyhedral.  Methods I, III (Classifier I model) and V (Classifier II
model) run their own closed loops.

Every N runs on :data:`N_SEEDS` identification seeds (quick: 2); the table
gives, per N and controller, the mean times and tracking-error variance, the
largest cost difference and the summed missed steps over the seeds.  The
verdicts: exact is never worse than another solver (cost tolerance
:data:`COST_TOLERANCE`, and no step where another solver finds a mode that
exact misses), and -- timing verdicts, not pinned by the tests -- exact is
faster than IPOPT on every mode (the thesis's procedure) and branch and
bound, by a factor of 10, paired by seed.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np
from matplotlib.figure import Figure

import pwaopt as po
from pwaopt import signals
from pwaopt.control.closed_loop import closed_loop
from pwaopt.control import OneStepAhead
from pwaopt.studies._chapter4 import U_BOUNDS, identify, result_row, run_controller
from pwaopt.studies._framework import StudyContext, StudyResult, check, combine, compare, study

#: exact may exceed another solver's cost by at most this at any step.
COST_TOLERANCE = 1e-6
#: Input bounds: NL2's training range, as in the figure studies.
UB = U_BOUNDS["nl2"]
#: Identification seeds (full, quick): a full run takes minutes per seed.
N_SEEDS = (3, 2)
#: A speed-up counts from this factor on (timing verdicts, log10).
SPEEDUP_LOG = 1.0
#: How the per-seed rows are summarised: the largest cost difference, the summed missed steps, means otherwise.
_WORST = {"max cost_exact - cost": max, "steps exact infeasible, other feasible": sum}


class _Shadow:
    """Steps a leading controller and, on the same histories, shadow controllers.

    The leading controller's input is applied; the shadows' times and costs
    are recorded.
    """

    def __init__(self, lead: OneStepAhead, shadows: dict[str, OneStepAhead]) -> None:
        self._time = time.perf_counter
        self.lead = lead
        self.shadows = shadows
        self.history_length = max([lead.history_length] + [c.history_length for c in shadows.values()])
        self.reset()

    def reset(self) -> None:
        self.lead.reset()
        for c in self.shadows.values():
            c.reset()
        self.log: dict[str, list[tuple[float, bool, float]]] = {k: [] for k in self.shadows}
        self.lead_log: list[tuple[float, bool, float]] = []

    @property
    def last_step(self) -> Any:
        return self.lead.last_step

    def step(self, y: np.ndarray, u: np.ndarray, r: float) -> float:
        t0 = self._time()
        out = self.lead.step(y, u, r)
        self.lead_log.append((self._time() - t0, self.lead.last_step.feasible, self.lead.last_step.cost))
        for name, c in self.shadows.items():
            t0 = self._time()
            c.step(y, u, r)
            self.log[name].append((self._time() - t0, c.last_step.feasible, c.last_step.cost))
        return out


def _run_lead(
    plant: Any, lead: OneStepAhead, shadows: dict[str, OneStepAhead], ref: np.ndarray, n: int, controller: str
) -> tuple[_Shadow, dict[str, Any]]:
    """Closed loop of ``lead`` with ``shadows`` solving alongside; the lead's table row with its times."""
    sh = _Shadow(lead, shadows)
    res = closed_loop(plant, sh, ref)
    t = np.array([x[0] for x in sh.lead_log])
    row = result_row(res, N=n, controller=controller)
    row.update({
        "total s": float(t.sum()),
        "ms per step": 1e3 * float(t.mean()),
        "median ms": 1e3 * float(np.median(t)),
    })
    return sh, row


def _compare(
    lead: list[tuple[float, bool, float]], other: list[tuple[float, bool, float]], lead_ms: float
) -> dict[str, Any]:
    """Times of a shadow solver, its costs against the lead's, and the lead's speed-up over it."""
    t = np.array([o[0] for o in other])
    lf = np.array([x[1] for x in lead])
    of = np.array([o[1] for o in other])
    both = lf & of
    diff = np.array([lead[k][2] - other[k][2] for k in np.flatnonzero(both)])
    ms = 1e3 * float(t.mean())
    return {
        "ms per step": ms,
        "median ms": 1e3 * float(np.median(t)),
        "max cost_exact - cost": float(diff.max()) if diff.size else 0.0,
        "steps exact infeasible, other feasible": int(np.count_nonzero(of & ~lf)),
        "speed-up of exact": ms / lead_ms,
    }


@study("bench-method-iv", title="Method IV solvers (exact, ipopt, qp) and Methods I, III, V: time per step on NL2")
def run(ctx: StudyContext) -> StudyResult:
    """Time per step and cost reached, N = 2, 4, 8, 16 (quick: 2)."""
    ns = (2,) if ctx.quick else (2, 4, 8, 16)
    ref = signals.reference_4_21(20 if ctx.quick else 200)
    plant = po.models.get("nl2")
    n_seeds = N_SEEDS[1] if ctx.quick else N_SEEDS[0]
    per_seed: list[dict[str, Any]] = []
    for seed in range(ctx.seed, ctx.seed + n_seeds):
        for n in ns:
            std = identify("nl2", n, "standard", quick=ctx.quick, seed=seed)
            mod = identify("nl2", n, "modified", quick=ctx.quick, seed=seed)
            lin = identify("nl2", n, "standard", quick=ctx.quick, seed=seed, classifier="logistic")

            exact = OneStepAhead(std, method="IV", solver="exact", u_bounds=UB)
            shadows = {
                "IV exact (every mode)": OneStepAhead(std, method="IV", solver="exact", prune=False, u_bounds=UB),
                "IV ipopt (branch and bound)": OneStepAhead(std, method="IV", solver="ipopt", u_bounds=UB),
                "IV ipopt (every mode)": OneStepAhead(std, method="IV", solver="ipopt", prune=False, u_bounds=UB),
            }
            sh, row = _run_lead(plant, exact, shadows, ref, n, "IV exact")
            per_seed.append({**row, "seed": seed})
            for name in shadows:
                per_seed.append({"N": n, "controller": name, "seed": seed,
                                 **_compare(sh.lead_log, sh.log[name], row["ms per step"])})

            exact_lin = OneStepAhead(lin, method="IV", solver="exact", u_bounds=UB)
            qp = {"IV qp (logistic classifier)": OneStepAhead(lin, method="IV", solver="qp", u_bounds=UB)}
            sh, row = _run_lead(plant, exact_lin, qp, ref, n, "IV exact (logistic classifier)")
            per_seed.append({**row, "seed": seed})
            per_seed.append({"N": n, "controller": "IV qp (logistic classifier)", "seed": seed,
                             **_compare(sh.lead_log, sh.log["IV qp (logistic classifier)"], row["ms per step"])})

            for method, model in (("I", std), ("III", std), ("V", mod)):
                res = run_controller("nl2", model, method, ref)
                row = result_row(res, N=n, controller=method)
                row["median ms"] = 1e3 * float(np.median(res.step_seconds))
                per_seed.append({**row, "seed": seed})
    rows: list[dict[str, Any]] = []
    for key in dict.fromkeys((r["N"], r["controller"]) for r in per_seed):
        group = [r for r in per_seed if (r["N"], r["controller"]) == key]
        row = {"N": key[0], "controller": key[1]}
        for col in [c for c in group[0] if c not in ("N", "controller", "seed")]:
            row[col] = _WORST.get(col, lambda v: float(np.mean(v)))([g[col] for g in group])
        row["seeds"] = len(group)
        rows.append(row)

    def ms(controller: str, n: int) -> np.ndarray:
        return np.log10([r["ms per step"] for r in per_seed if r["controller"] == controller and r["N"] == n])

    worst = max((r.get("max cost_exact - cost", 0.0) for r in per_seed), default=0.0)
    missed = sum(r.get("steps exact infeasible, other feasible", 0) for r in per_seed)
    seeds = f"over {n_seeds} identification seeds and every N"
    verdicts = [
        check("exact never worse", "solver='exact' reaches the least cost of (4.12) at every step: never worse "
              "than IPOPT or the QP", [worst], bound=COST_TOLERANCE, sense="<=", tolerance=0.0, source="study",
              seeds=n_seeds, how=f"largest cost_exact - cost_other over all steps, {seeds}"),
        check("exact never misses a mode", "solver='exact' finds a consistent mode whenever another solver does",
              [missed], bound=0.0, sense="<=", tolerance=0.0, source="study", seeds=n_seeds,
              how=f"steps where exact found no mode but another solver did, summed {seeds}"),
    ]
    for shadow in ("IV ipopt (every mode)", "IV ipopt (branch and bound)"):
        verdicts.append(combine(
            f"exact faster than {shadow[3:]}", f"Method IV with solver='exact' is at least 10 times faster than "
            f"{shadow}" + (" (the thesis's procedure)" if "every" in shadow else ""),
            [compare(f"N={n}", f"faster at N = {n}", ms(shadow, n), ms("IV exact", n), better="higher",
                     tolerance=SPEEDUP_LOG, labels=(shadow, "IV exact"), source="study", timing=True,
                     how="log10 ms per step") for n in ns],
            how=f"log10 ms per step of {shadow} minus exact's on the same steps, paired by seed ({n_seeds} seeds)",
            source="study"))
    ratio = {n: {name: float(np.mean(10 ** (ms(name, n) - ms("IV exact", n))))
                 for name in ("IV ipopt (branch and bound)", "IV ipopt (every mode)")} for n in ns}
    fig = Figure(figsize=(6.5, 4.0))
    ax = fig.add_subplot()
    for name in ("IV exact", "IV exact (every mode)", "IV ipopt (branch and bound)", "IV ipopt (every mode)", "IV qp (logistic classifier)", "I", "III", "V"):
        pts = [(r["N"], r["ms per step"]) for r in rows if r["controller"] == name]
        if pts:
            ax.loglog(*zip(*pts), marker="o", label=name)
    ax.set_xlabel("N (subsystems)")
    ax.set_ylabel("ms per step")
    ax.set_title("NL2, reference (4.21): controller time per step")
    ax.legend(fontsize=7)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    notes = [
        f"Largest cost_exact - cost_other over all steps, N and seeds: {worst:.3g} (tolerance {COST_TOLERANCE:g}); "
        f"steps where exact found no mode but another solver did: {missed}.",
        "ipopt and qp solve the same problems as exact at every step of the exact closed loop "
        "(same histories and reference), so their times and costs are from the same run.",
        "Speed-up of exact (mean over seeds of the ratio of ms per step): "
        + "; ".join(f"N={n}: " + ", ".join(f"{k.replace('IV ipopt ', 'ipopt ')} {v:.0f}x" for k, v in d.items())
                    for n, d in ratio.items()),
        f"Times are wall clock on this machine (1-min load average {load:.1f} at the end of the run); "
        "the thesis's are MATLAB on a Core 2 Duo 2.53 GHz, total for 200 samples (shown, not compared).",
        "'IV ipopt (every mode)' is the thesis's procedure: (4.12) solved for every mode; "
        "'branch and bound' skips modes whose lower bound cannot beat the best cost found.",
    ]
    reference = [
        {"N": 8, "controller": "IV (thesis, fmincon)", "ms per step": 600.0,
         "source": "more than two minutes for 200 samples"},
        {"N": 8, "controller": "V (thesis)", "ms per step": 10.0, "source": "two seconds for 200 samples"},
    ]
    return StudyResult(table=rows, reference=reference, figures={"bench_method_iv.png": fig}, notes=notes,
                       keys=["N", "controller"], verdicts=verdicts)
