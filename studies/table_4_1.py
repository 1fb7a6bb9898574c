"""Table 4.1: tracking-error variance of the robotic arm, Method V with N = 1, 2, 4, 8, and PID.

The thesis's experiment ran on hardware; here the arm is the simulated
stand-in of the catalogue (``robot-arm``: pendulum (3.44) with its PD
stabilising loop, 10 Hz), identified as in section 3.7.2 (reference (3.49)
as input, 4000 samples, LHM, MLP Classifier II on x~(t) = [alpha(t),
alpha(t-1), u(t-1)]) and controlled with Method V and the weighted law
(4.10).  The PID baseline is tuned on the same simulated arm, separately
for each reference, by minimising the tracking-error variance
(:func:`pwaopt.control.tune_pid`).

The arm's models are identified from :data:`pwaopt.studies._chapter4.N_SEEDS`
(quick: ``N_SEEDS_QUICK``) seeds (reference (3.49) and fit); the table gives
means over them.  Verdicts, per reference signal, paired by seed with the
standard deviation as the spread: the tracking-error variance decreases as N
increases (log10, consecutive N), and Method V with N >= 2 tracks better than
the PID (the thesis's N = 1 is worse than its PID on reference 1).  Absolute
variances are not compared with the thesis's hardware numbers (no sensor
noise, friction or backlash here): the reference rows are shown only.
"""

from __future__ import annotations

from typing import Any

import pwaopt as po
from pwaopt import signals
from pwaopt.control.closed_loop import closed_loop
from pwaopt.control import tune_pid
from pwaopt.studies._chapter4 import (N_SEEDS, N_SEEDS_QUICK, TOL_BETTER, U_INIT, identify, log_variances, mean_rows,
                                     result_row, run_controller, tracking_figure)
from pwaopt.studies._framework import StudyContext, StudyResult, combine, compare, ordering, study

#: Input weight of the weighted law (4.10); the thesis does not give it.
LAM_ARM = 1e-3
#: Thesis Table 4.1 (variance of the tracking error).
THESIS = {
    1: {1: 0.0155, 2: 0.0074, 4: 0.0040, 8: 0.0032, "PID": 0.0148},
    2: {1: 0.0112, 2: 0.0059, 4: 0.0031, 8: 0.0026, "PID": 0.0152},
}


@study("table-4-1", title="Robotic arm: tracking-error variance, Method V with N = 1, 2, 4, 8 vs tuned PID")
def run(ctx: StudyContext) -> StudyResult:
    """Method V on the (simulated) arm for references (4.28), (4.29), against PID (section 4.5.1)."""
    n_samples = 60 if ctx.quick else 600
    refs = {1: signals.reference_4_28(n_samples), 2: signals.reference_4_29(n_samples)}
    ns = (1, 2) if ctx.quick else (1, 2, 4, 8)
    arm = po.models.get("robot-arm")
    u0 = U_INIT["robot-arm"]
    n_seeds = N_SEEDS_QUICK if ctx.quick else N_SEEDS
    per_seed: list[dict[str, Any]] = []
    reference_rows: list[dict[str, Any]] = []
    figs = {}
    gains = {}
    verdicts = []
    for k, ref in refs.items():
        runs = []
        label = {"reference signal": k}
        for i in range(n_seeds):
            for n in ns:
                model = identify("robot-arm", n, "modified", quick=ctx.quick, seed=ctx.seed + i)
                res = run_controller("robot-arm", model, "V", ref, lam=LAM_ARM)
                per_seed.append(result_row(res, method=f"Method V, N = {n}", N=n, seed=ctx.seed + i, **label))
                if i == 0:
                    runs.append((f"Method V, N = {n}", res))
        pid = tune_pid(arm, ref, u_offset=u0, u_init=u0, start=(0.5, 0.5, 0.0), maxiter=15 if ctx.quick else 300)
        res = closed_loop(arm, pid, ref, u_init=u0)
        gains[k] = f"{pid.kp:.3g}, {pid.ki:.3g}, {pid.kd:.3g}"
        for i in range(n_seeds):  # the PID does not depend on the identification seed
            per_seed.append(result_row(res, method="PID", N=0, seed=ctx.seed + i, **label))
        runs.append(("PID", res))
        for n in (1, 2, 4, 8):
            reference_rows.append(
                {"reference signal": k, "controller": f"Method V, N = {n}", "tracking error variance": THESIS[k][n]}
            )
        reference_rows.append({"reference signal": k, "controller": "PID", "tracking error variance": THESIS[k]["PID"]})
        figs[f"table_4_1_reference_{k}.png"] = tracking_figure(
            runs, f"Robotic arm, reference ({'4.28' if k == 1 else '4.29'}), seed {ctx.seed}", ylabel="alpha [rad]"
        )
        rows_k = [r for r in per_seed if r["reference signal"] == k]
        series = {n: log_variances(rows_k, f"Method V, N = {n}", n) for n in ns}
        seeds = f"paired over {n_seeds} identification seeds"
        verdicts.append(ordering(
            f"errors decrease with N (reference {k})", f"the tracking errors decrease as the number of subsystems "
            f"increases, reference {k} (Table 4.1)", series, better="lower", tolerance=TOL_BETTER,
            how=f"log10 tracking-error variance of Method V, consecutive N, {seeds}"))
        pid_series = log_variances(rows_k, "PID", 0)
        verdicts.append(combine(
            f"V better than PID (reference {k})", f"Method V with the PWARX model tracks more accurately than the "
            f"tuned PID, reference {k} (Table 4.1, N >= 2)",
            [compare(f"N={n}", f"N = {n} better than PID", series[n], pid_series, better="lower",
                     tolerance=TOL_BETTER, labels=(f"N={n}", "PID"), how="log10 tracking-error variance")
             for n in ns if n >= 2],
            how=f"log10 tracking-error variance of Method V minus the PID's, {seeds}"))
    rows = []
    for row in mean_rows(per_seed, ["reference signal", "method"]):
        ctrl = row.pop("method")
        row = {"reference signal": row.pop("reference signal"), "controller": ctrl, **row}
        if ctrl == "PID":
            row["gains (kp, ki, kd)"] = gains[row["reference signal"]]
        rows.append(row)
    notes = [
        "Simulated arm (models/hardware.py), not the thesis's hardware: no sensor noise, friction or "
        "backlash, so absolute variances are not comparable (the thesis's rows are shown, not compared); "
        "the orderings are the verdicts.",
        f"Method V with the weighted law (4.10), lambda = {LAM_ARM}; before t = 0 the arm rests at pi "
        f"with input pi; {n_seeds} identification seeds from {ctx.seed}, means in the table, the figures show "
        "the first seed.",
        "PID: u = pi + kp e + ki ts sum e + kd de/ts on e(t) = r(t) - alpha(t), gains tuned per reference "
        "by Nelder-Mead on the simulated arm (one PID per reference, beside every seed's models).",
    ]
    return StudyResult(table=rows, reference=reference_rows, figures=figs, notes=notes,
                       keys=["reference signal", "controller"], verdicts=verdicts)
