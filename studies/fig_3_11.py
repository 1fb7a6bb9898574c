"""Fig. 3.11: velocity responses of the (simulated) geared motor to steps of different magnitudes."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

import pwaopt as po
from pwaopt.studies._framework import StudyContext, StudyResult, check, study

#: Step magnitudes in V (the thesis's figure gives no values; they span the linear region and saturation).
_STEPS = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0)
#: Step length in seconds (full, quick) and the final window averaged for the steady state.
_DURATION = (3.0, 2.0)
_STEADY = 0.5
#: Relative tolerance of "proportional" and "at the saturation speed".
_REL_TOL = 0.02
#: The specification's saturation speed at the gear output (rad/s).
_V_MAX = 15.7


@study("fig-3-11", "Velocity of the geared motor for step inputs of different magnitudes (Fig. 3.11)")
def run(ctx: StudyContext) -> StudyResult:
    """Steady-state velocity against step size: proportional, then saturated (section 3.7.1)."""
    plant = po.models.get("dc-motor")
    n = int(round((_DURATION[1] if ctx.quick else _DURATION[0]) / plant.ts))
    n_tail = max(1, int(round(_STEADY / plant.ts)))
    t = np.arange(n) * plant.ts
    fig = Figure(figsize=(7, 4))
    ax = fig.add_subplot()
    rows = []
    for a in _STEPS:
        v = plant.simulate(np.full(n, a))
        steady = float(np.mean(v[-n_tail:]))
        rows.append({"step (V)": a, "steady velocity (rad/s)": steady, "velocity per volt": steady / a})
        ax.plot(t, v, label=f"{a:g} V")
    ax.axhline(_V_MAX, color="k", ls=":", lw=0.8, label=f"{_V_MAX} rad/s (specification)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("output-shaft velocity [rad/s]")
    ax.set_title("Simulated motor: step responses (cf. Fig. 3.11)")
    ax.legend(fontsize=7, ncol=2)
    # steps whose proportional response (at the smallest step's gain) stays below / exceeds the saturation speed
    gain = rows[0]["velocity per volt"]
    linear = [r["velocity per volt"] for r in rows if r["step (V)"] * gain < 0.95 * _V_MAX]
    saturated = [r["steady velocity (rad/s)"] / _V_MAX - 1.0 for r in rows if r["step (V)"] * gain > _V_MAX]
    verdicts = [
        check("proportional below saturation", "below saturation the steady velocity is proportional to the step "
              "(Fig. 3.11)", [max(linear) / min(linear) - 1.0] if linear else [float("nan")], bound=0.0, sense="==",
              tolerance=_REL_TOL, how=f"largest / smallest velocity per volt, minus 1, among the steps whose "
                                      f"proportional velocity stays below 95 % of {_V_MAX} rad/s"),
        check("saturates", "larger steps leave the velocity at the saturation speed (Fig. 3.11)",
              [float(np.mean(np.abs(saturated))) if saturated else float("nan")], bound=0.0, sense="==", tolerance=_REL_TOL,
              how=f"|steady velocity / {_V_MAX} - 1| over the steps whose proportional velocity would exceed it, mean"),
    ]
    notes = [
        "The plant is pwaopt's simulated stand-in for the thesis's Maxon motor (models/hardware.py): "
        "armature dynamics, 113:1 gear, voltage-limited amplifier, 500-count encoder; deterministic (one run).",
        f"Below saturation the steady velocity per volt is {min(linear):.2f}-{max(linear):.2f} rad/s per V; the "
        f"thesis's figure gives no numbers, the specification gives 17000 rpm, about {_V_MAX} rad/s at the gear output.",
    ]
    return StudyResult(table=rows, figures={"fig-3-11.png": fig}, notes=notes, keys=["step (V)"], verdicts=verdicts)
