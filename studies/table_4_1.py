"""Table 4.1: tracking-error variance of the robotic arm, Method V with N = 1, 2, 4, 8, and PID.

The thesis's experiment ran on hardware; here the arm is the simulated
stand-in of the catalogue (``robot-arm``: pendulum (3.44) with its PD
stabilising loop, 10 Hz), identified as in section 3.7.2 (reference (3.49)
as input, 4000 samples, LHM, MLP Classifier II on x~(t) = [alpha(t),
alpha(t-1), u(t-1)]) and controlled with Method V and the weighted law
(4.10).  The PID baseline is tuned on the same simulated arm, separately
for each reference, by minimising the tracking-error variance
(:func:`pwaopt.control.tune_pid`).
"""

from __future__ import annotations

from typing import Any

import pwaopt as po
from pwaopt import signals
from pwaopt.control.closed_loop import closed_loop
from pwaopt.control import tune_pid
from pwaopt.studies._chapter4 import U_INIT, identify, result_row, run_controller, tracking_figure
from pwaopt.studies._framework import StudyContext, StudyResult, study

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
    rows: list[dict[str, Any]] = []
    reference_rows: list[dict[str, Any]] = []
    figs = {}
    for k, ref in refs.items():
        runs = []
        for n in ns:
            model = identify("robot-arm", n, "modified", quick=ctx.quick, seed=ctx.seed)
            res = run_controller("robot-arm", model, "V", ref, lam=LAM_ARM)
            rows.append(result_row(res, **{"reference signal": k, "controller": f"Method V, N = {n}"}))
            runs.append((f"Method V, N = {n}", res))
        pid = tune_pid(arm, ref, u_offset=u0, u_init=u0, start=(0.5, 0.5, 0.0), maxiter=15 if ctx.quick else 300)
        res = closed_loop(arm, pid, ref, u_init=u0)
        row = result_row(res, **{"reference signal": k, "controller": "PID"})
        row["gains (kp, ki, kd)"] = f"{pid.kp:.3g}, {pid.ki:.3g}, {pid.kd:.3g}"
        rows.append(row)
        runs.append(("PID", res))
        for n in (1, 2, 4, 8):
            reference_rows.append(
                {"reference signal": k, "controller": f"Method V, N = {n}", "tracking error variance": THESIS[k][n]}
            )
        reference_rows.append({"reference signal": k, "controller": "PID", "tracking error variance": THESIS[k]["PID"]})
        figs[f"table_4_1_reference_{k}.png"] = tracking_figure(
            runs, f"Robotic arm, reference ({'4.28' if k == 1 else '4.29'})", ylabel="alpha [rad]"
        )
    best_v = {k: min(r["tracking error variance"] for r in rows if r["reference signal"] == k and r["controller"] != "PID") for k in refs}
    pid_v = {k: next(r["tracking error variance"] for r in rows if r["reference signal"] == k and r["controller"] == "PID") for k in refs}
    notes = [
        "Simulated arm (models/hardware.py), not the thesis's hardware: no sensor noise, friction or "
        "backlash, so absolute variances are not comparable; the orderings are.",
        f"Method V with the weighted law (4.10), lambda = {LAM_ARM}; before t = 0 the arm rests at pi "
        "with input pi.",
        "PID: u = pi + kp e + ki ts sum e + kd de/ts on e(t) = r(t) - alpha(t), gains tuned per reference "
        "by Nelder-Mead on the simulated arm.",
        "Best Method V variance vs PID: "
        + "; ".join(f"reference {k}: {best_v[k]:.3g} vs {pid_v[k]:.3g}" for k in refs),
    ]
    return StudyResult(table=rows, reference=reference_rows, figures=figs, notes=notes)
