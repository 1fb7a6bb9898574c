"""Simulation-error refinement on nonlinear system 3 (3.35), against Table 3.7.

Identification as in section 3.6.5: 4000 samples of (3.35) driven by a
uniform random input in [-2.5, 2.5], x(t) = [y(t), y(t-1), y(t-2), u(t),
u(t-1), u(t-2)] (na = nb = 3), N = 4 submodels by LHM and an MLP classifier
on x(t) (Classifier I).  Test: the input (3.38) for 200 samples, Fit (3.39)
of the free-run simulation started from the first max(na, nb) = 3 measured
test outputs, before and after :func:`pwaopt.pwarx.refine.refine`; the thesis's
Table 3.7 gives 68.4 % for N = 4, Classifier I.

Rule for every refinement choice (training data only, fixed before any test
number was computed): the refinement is fitted on training samples
0..n_ref-1 and early-stopped on the held-out training samples n_ref..2 n_ref-1
(``refine(..., validation=...)``: the IPOPT iterate with the lowest held-out
free-run error, never worse than the start); two variants, gate free and gate
fixed (only theta refined), are run and the one with the lower held-out error
is reported.  The test record is used only for the final numbers.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np
from matplotlib.figure import Figure

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.refine import refine
from pwaopt.studies._framework import StudyContext, StudyResult, study

#: (training samples, samples used by the refinement, test samples, IPOPT iterations), full and quick.
_SIZES = {False: (4000, 1000, 200, 200), True: (800, 300, 200, 10)}
_TEMPERATURE = 0.1  # the smooth start is then (nearly) the hard two-step model
_THESIS_FIT = 68.4
#: How close (Fit points) a reading of Table 3.7 must come to be called reproduced.
_READING_TOL = 3.0


def _free_fit(model: Any, u: np.ndarray, y: np.ndarray) -> float:
    n0 = model.n_start
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = model.simulate(u, y[:n0])
    if not np.all(np.isfinite(sim)):
        return float("-inf")
    return float(po.fit_percent(y[n0:], sim[n0:]))


def _reading(one_step: float, free_run: float) -> str:
    """Which reading of Table 3.7's Fit (one-step or free run) the two-step model reproduces."""
    close = [name for name, v in (("one-step", one_step), ("free-run", free_run))
             if abs(v - _THESIS_FIT) <= _READING_TOL]
    if close == ["one-step"]:
        return ("Table 3.7 reproduces as a one-step Fit (see table-3-7), so a free-run Fit above 68.4 % is a "
                "stricter target than the thesis's own number.")
    if not close:
        return f"neither reading is within {_READING_TOL:g} points of Table 3.7 here."
    return f"the {' and '.join(close)} reading(s) are within {_READING_TOL:g} points of Table 3.7."


@study("refine-nl3", title="Simulation-error refinement of the PWARX model of nonlinear system 3 (Table 3.7)")
def run(ctx: StudyContext) -> StudyResult:
    """Free-run Fit of the N = 4, Classifier I model of (3.35) before and after refinement."""
    n_train, n_ref, n_test, max_iter = _SIZES[ctx.quick]
    plant = po.models.get("nl3")
    u = po.signals.uniform(n_train, -2.5, 2.5, random_state=ctx.seed)
    y = plant.simulate(u)
    ut = po.signals.input_3_26(n_test)
    yt = plant.simulate(ut)
    # a record neither step has seen, from the training input's distribution
    u_fresh = po.signals.uniform(n_ref, -2.5, 2.5, random_state=ctx.seed + 1)
    fresh = (u_fresh, plant.simulate(u_fresh))
    opts = {"max_iter": 300} if ctx.quick else None
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model = PWARX(n_models=4, na=3, nb=3, method="lhm", classifier="mlp", regressor="standard",
                               classifier_options=opts, random_state=ctx.seed).fit(u, y)
        t_fit = time.perf_counter() - t0
        val = (u[n_ref : 2 * n_ref], y[n_ref : 2 * n_ref])
        runs = {gate: refine(model, u[:n_ref], y[:n_ref], temperature=_TEMPERATURE, max_iter=max_iter,
                             refine_gate=gate, validation=val) for gate in (True, False)}
    gate = min(runs, key=lambda g: runs[g].validation_cost)
    res = runs[gate]
    rows = [
        {"model": "two-step PWARX (hard)", "N": 4, "one-step Fit (%)": model.score(ut, yt),
         "free-run Fit (%)": _free_fit(model, ut, yt), "fresh random record free-run Fit (%)": _free_fit(model, *fresh),
         "train sim RMS": float("nan"), "seconds": t_fit},
        {"model": f"smooth start (tau={_TEMPERATURE:g})", "N": 4, "one-step Fit (%)": float("nan"),
         "free-run Fit (%)": _free_fit(res.start, ut, yt), "fresh random record free-run Fit (%)": _free_fit(res.start, *fresh),
         "train sim RMS": res.initial_rmse, "seconds": float("nan")},
        {"model": f"refined (smooth), early-stopped, gate {'free' if gate else 'fixed'}", "N": 4,
         "one-step Fit (%)": float("nan"), "free-run Fit (%)": _free_fit(res.model, ut, yt),
         "fresh random record free-run Fit (%)": _free_fit(res.model, *fresh), "train sim RMS": res.final_rmse,
         "seconds": sum(r.seconds for r in runs.values())},
        {"model": "refined (hard limit)", "N": 4, "one-step Fit (%)": float("nan"),
         "free-run Fit (%)": _free_fit(res.pwarx, ut, yt), "fresh random record free-run Fit (%)": _free_fit(res.pwarx, *fresh),
         "train sim RMS": float("nan"), "seconds": float("nan")},
    ]
    reference = [{"model": "thesis Table 3.7, Classifier I", "N": 4, "free-run Fit (%)": _THESIS_FIT,
                  "source": "thesis (Fit (3.39); the thesis does not say one-step or free run)"}]
    notes = [
        f"Training: {n_train} samples, u uniform in [-2.5, 2.5] (seed {ctx.seed}), noiseless; LHM + MLP "
        "on x(t) (Classifier I), na = nb = 3.  Test: input (3.38), "
        f"{n_test} samples, free run from the first 3 measured outputs.",
        f"Rule (training data only, fixed before any test run): refine on training samples 0..{n_ref - 1}, "
        f"early-stop on the held-out training samples {n_ref}..{2 * n_ref - 1} (the iterate with the lowest "
        "held-out free-run error, never worse than the start); of the two variants gate free / gate fixed "
        "the one with the lower held-out error is reported. Temperature, reg, segments and max_iter are "
        "the previous settings, not tuned.",
        *[f"Gate {'free' if g else 'fixed'}: held-out RMS {np.sqrt(r.initial_validation_cost):.4g} -> "
          f"{np.sqrt(r.validation_cost):.4g} (iterate {r.best_iteration} of {r.iterations}, {r.seconds:.1f} s, "
          f"status {r.status}), training cost {r.initial_cost:.4g} -> {r.final_cost:.4g}."
          for g, r in runs.items()],
        f"Reported: gate {'free' if gate else 'fixed'} (lower held-out error).",
        "The held-out record has the training input's distribution (uniform random), not the test "
        "input's (3.38): a lower held-out error need not carry over to the sinusoidal test input.",
        f"The two-step model's one-step Fit on the test input is {rows[0]['one-step Fit (%)']:.1f} % "
        f"(thesis {_THESIS_FIT} %) and its free-run Fit {rows[0]['free-run Fit (%)']:.1f} %: "
        + _reading(rows[0]["one-step Fit (%)"], rows[0]["free-run Fit (%)"])
        + " On a fresh uniform-random record (seed + 1, seen by neither step) the N = 4 model "
        f"simulates poorly ({rows[0]['fresh random record free-run Fit (%)']:.1f} % before, "
        f"{rows[2]['fresh random record free-run Fit (%)']:.1f} % after refinement): the model class, not "
        "only the fitting criterion, limits its free run.",
    ]
    if ctx.quick:
        notes.append("Quick version: fewer samples and iterations; not the study's result.")
    fig = Figure(figsize=(8, 3.5))
    ax = fig.subplots()
    ax.plot(yt, "k", lw=1.2, label="system (3.35)")
    for m, lab in ((model, "two-step"), (res.model, "refined (smooth), early-stopped")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ax.plot(np.clip(m.simulate(ut, yt[:3]), -10, 10), lw=0.9, label=f"{lab}, Fit {_free_fit(m, ut, yt):.1f} %")
    ax.set_xlabel("t")
    ax.set_ylabel("y")
    ax.legend(fontsize=7)
    ax.set_title("Nonlinear system 3, free run on the test input (3.38)")
    return StudyResult(table=rows, reference=reference, figures={"refine-nl3.png": fig}, notes=notes)
