"""Predictive control of the simulated geared motor (section 3.7.1) over its two-mode PWARX model (3.40).

The motor's velocity saturates (the amplifier's voltage limit): the
identified model has a linear mode and a saturated one whose input gain is
nearly zero, the situation (3.43) describes.  The velocity tracks a
sinusoidal reference that reaches into the saturation,

    r(t) = min(1, t / 50) (9 + 5 sin(2 pi 0.25 t ts) + 2.5 sin(2 pi 0.75 t ts))  [rad/s],  ts = 0.02 s,

(a one-second ramp from rest, then between 1.5 and 16.5 rad/s (the saturation is about 15.7 rad/s) with
``0 <= u <= 5 V`` (the thesis's positive inputs, so that one saturated mode
suffices) and ``|u(t) - u(t-1)| <= 0.25 V`` (the thesis has no motor control
experiment; this reference and these limits are ours).
Rows: Method IV (H = 1), every solver at H = 2, 5, 10, and the oracle NMPC
on the simulated motor.  The oracle tracks the velocity the encoder
estimates before quantisation, ``(theta(t) - theta(t - w)) / (w ratio)``
(the plant's ``smooth_output``, which OracleNMPC uses by default), since the
quantised measurement has a zero gradient.
"""

from __future__ import annotations

import numpy as np
from pwaopt.studies._chapter4 import tracking_figure
from pwaopt.studies._framework import StudyContext, StudyResult, study
from pwaopt.studies._mpc import load_note, tracking_study, tracking_verdicts


def reference(n: int, ts: float = 0.02) -> np.ndarray:
    """The velocity reference of this study (module docstring)."""
    t = np.arange(n) * ts
    ramp = np.minimum(1.0, np.arange(n) / 50.0)
    return ramp * (9.0 + 5.0 * np.sin(2 * np.pi * 0.25 * t) + 2.5 * np.sin(2 * np.pi * 0.75 * t))


@study("mpc-motor", title="Predictive control of the geared motor on its two-mode PWARX model "
                          "(0 <= u <= 5 V, |du| <= 0.25 V): horizons, solvers, oracle NMPC")
def run(ctx: StudyContext) -> StudyResult:
    """Tracking error variance and ms/step per horizon and solver (quick: H = 5, three solvers, 60 steps)."""
    T = 60 if ctx.quick else 200
    ref = reference(T)
    rows, summary, runs = tracking_study(ctx, "dc-motor", reference=ref, horizons=(2, 5, 10), quick_horizons=(5,),
                                         quick_solvers=("enumerate", "milp", "sqp"))
    theta = summary["model"].theta_
    verdicts, notes = tracking_verdicts(summary, 5)
    notes.append("Identified submodels v(t+1) = a v(t) + b u(t) + c: "
                 + "; ".join(f"mode {s}: a = {r[0]:.3f}, b = {r[1]:.3f}, c = {r[2]:.3f}" for s, r in enumerate(theta))
                 + " (thesis (3.43): 0.948, 0.283, 0.022 and 0.999, 0.001, 0.000).")
    notes.append("Solvers: enumerate, miqp (Bonmin), the NLPs: quadratic cost; milp (HiGHS): 1-norm cost. "
                 f"miqp only up to H = 5. {load_note()}")
    fig = tracking_figure(runs, "Geared motor, velocity reference, 0 <= u <= 5 V, |du| <= 0.25 V", ylabel="v (rad/s)")
    return StudyResult(table=rows, figures={"mpc_motor.png": fig}, notes=notes, verdicts=verdicts,
                       keys=["controller", "solver", "H"])
