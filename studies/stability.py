"""Stability certificates of identified PWARX models and closed loops (thesis section 6.2, items 3 and 4).

For each case a PWA system is built (:mod:`pwaopt.analysis.systems`) and a
common quadratic and a piecewise-quadratic Lyapunov function are searched
(:func:`pwaopt.analysis.lyapunov`, Johansson-Rantzer LMIs with the
S-procedure, checked independently); the table says which were found and
verified, and why not otherwise.

Cases:

* NL2's model (N = 4, Classifier II x~(t) with logistic regions, identified as
  :mod:`pwaopt.studies._mpc` describes for ``kind="logistic"``) in closed loop with Method V's law
  (4.10) at constant references r and weights lambda: globally, and on the
  box ``|z - z*| <= 1.5`` around the equilibrium (decrease certified
  inside the box only);
* the same model under zero input;
* NL1's model (N = 4, Classifier II) under Method V's law (4.9);
* PWA system 2 (3.22) with its true parameters and partition, zero input.

Model error (item 4): for each certified NL2 closed loop the true plant runs
the same law (``OneStepAhead(method="V")``, no bounds) from random initial
states; the table gives the share of plant steps on which the model's
certificate V decreased and the final distance to the model's equilibrium.
For Method V at lambda = 0 the tracking error variance on reference (4.21) of
the model in closed loop (the model as the plant) and of the true plant
shows what the model error costs.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pwaopt.studies._framework import StudyContext, StudyResult, check, study
from pwaopt.studies._mpc import identify

import pwaopt as po


class ModelPlant:
    """A PWARX model as a plant (state ``[y(t..t-na+1), u(t-1..t-nb+1)]``), for closed-loop runs of the model."""

    n_modes = None

    def __init__(self, model: Any) -> None:
        self.model, self.name = model, "pwarx-model"
        self.na, self.nb, self.n_u, self.n_y = model.na, model.nb, 1, 1
        self.n_x = self.na + self.nb - 1

    def initial_state(self) -> np.ndarray:
        return np.zeros(self.n_x)

    def output(self, x: np.ndarray) -> np.ndarray:
        return np.array([x[0]])

    def mode_of(self, x: np.ndarray, u: np.ndarray) -> None:
        return None

    def step(self, x: np.ndarray, u: np.ndarray, mode: Any = None) -> np.ndarray:
        na = self.na
        u0 = float(np.asarray(u).reshape(-1)[0])
        reg = np.concatenate((x[:na], [u0], x[na:]))
        y1 = float(self.model.predict_from_regressors(reg[None, :])[0])
        return np.concatenate(([y1], x[: na - 1], [u0], x[na: self.n_x - 1]))[: self.n_x]


def _pwa2_model() -> Any:
    plant = po.models.get("pwa2")
    h = plant.h_region
    W = np.vstack((-h, h))  # mode 1 where h^T x >= 0 (ties go to mode 0 in the plant, a null set)
    return po.PWARX.from_parts(plant.true_theta, (W, np.zeros(2)), 4, 4, "standard")


def _certify(label: str, build: Any, kinds: tuple[str, ...], domain: float | None = None, **kw: Any) -> list[dict[str, Any]]:
    from pwaopt.analysis import lyapunov

    rows = []
    try:
        import cvxpy  # noqa: F401
    except ImportError:
        return [{"case": label, "kind": k, "certificate": "not searched",
                 "status": "cvxpy is not installed: pip install 'pwaopt[analysis]'"} for k in kinds]
    try:
        system = build()
    except ValueError as exc:
        return [{"case": label, "kind": k, "domain": "global" if domain is None else f"|z| <= {domain:g}",
                 "certificate": "not found", "status": f"no PWA system: {exc}"} for k in kinds]
    for kind in kinds:
        dom = None if domain is None else (-domain * np.ones(system.n_states), domain * np.ones(system.n_states))
        res = lyapunov(system, kind, domain=dom, **kw)
        rows.append({
            "case": label, "kind": kind, "domain": "global" if domain is None else f"|z| <= {domain:g}",
            "cells": system.n_cells, "transitions": len(res.transitions),
            "certificate": "verified" if res.certified else "not found",
            "status": res.status, "min positivity eig": res.min_positivity_eig,
            "max decrease eig": res.max_decrease_eig, "sampled steps": res.sampled_steps,
            "SDP s": res.solve_seconds, "_result": res,
        })
    return rows


def _plant_check(model: Any, res: Any, r: float, lam: float, n_traj: int, n_steps: int, seed: int) -> dict[str, Any]:
    """Does the model's certificate decrease along the true plant's closed loop (Method V, constant r)?"""
    from pwaopt.control import OneStepAhead

    plant = po.models.get("nl2")
    ctrl = OneStepAhead(model, method="V", lam=lam)
    system = res.system
    rng = np.random.default_rng(seed)
    dec = total = dec_out = total_out = 0
    final = []
    for _ in range(n_traj):
        x = system.equilibrium + rng.uniform(-1.0, 1.0, system.n_states)  # [y(t), y(t-1), u(t-1)]
        ctrl.reset()
        for _ in range(n_steps):
            z = x - system.equilibrium
            u = ctrl.step(np.array([x[1], x[0]]), np.array([x[2]]), r)
            x_next = plant.step(x, np.array([u]))  # NL2's state is [y(t), y(t-1), u(t-1)]
            z1 = x_next - system.equilibrium
            total += 1
            down = res.value(z1) < res.value(z)
            dec += down
            if np.max(np.abs(z)) > 0.1:
                total_out += 1
                dec_out += down
            x = x_next
        final.append(abs(x[0] - system.equilibrium[0]))
    return {"plant steps with V decreasing": dec / max(total, 1),
            "same, where |z|_inf > 0.1": dec_out / max(total_out, 1),
            "plant final |y - y*| (mean)": float(np.mean(final))}


@study("stability", title="Lyapunov certificates of identified PWARX models and their Method V closed loops")
def run(ctx: StudyContext) -> StudyResult:
    """Which models and closed loops have certificates (quick: NL2 at r = 0, lambda = 0, and PWA2)."""
    from pwaopt.analysis import closed_loop_system, model_system
    from pwaopt.control import OneStepAhead, closed_loop

    nl2 = identify("nl2", 4, "modified", quick=ctx.quick, seed=ctx.seed, kind="logistic")
    kinds = ("common", "piecewise")
    refs = (0.0,) if ctx.quick else (0.0, 0.5, 1.0)
    lams = (0.0,) if ctx.quick else (0.0, 1.0)
    kw = {"n_trajectories": 10 if ctx.quick else 40, "random_state": ctx.seed}
    rows: list[dict[str, Any]] = []
    for r in refs:
        for lam in lams:
            label = f"NL2 model, Method V law (4.10), lambda = {lam:g}, r = {r:g}"
            rows += _certify(label, lambda r=r, lam=lam: closed_loop_system(nl2, r, lam), kinds, **kw)
            if not ctx.quick:
                rows += _certify(label, lambda r=r, lam=lam: closed_loop_system(nl2, r, lam), ("piecewise",),
                                 domain=1.5, **kw)
    rows += _certify("NL2 model, zero input", lambda: model_system(nl2), kinds, **kw)
    rows += _certify("PWA system 2 (3.22), true model, zero input", lambda: model_system(_pwa2_model()), kinds, **kw)
    if not ctx.quick:
        nl1 = _nl1_model(ctx)
        rows += _certify("NL1 model, Method V law (4.9), r = 0.5", lambda: closed_loop_system(nl1, 0.5, 0.0), kinds,
                         **kw)
    # model error: the certificate along the true plant's trajectories
    for row in rows:
        res = row.pop("_result", None)
        if res is not None and res.certified and row["case"].startswith("NL2 model, Method V") and row["domain"] == "global":
            lam = float(row["case"].split("lambda = ")[1].split(",")[0])
            r = float(row["case"].split("r = ")[1])
            row.update(_plant_check(nl2, res, r, lam, 5 if ctx.quick else 20, 30 if ctx.quick else 60, ctx.seed))
    T = 60 if ctx.quick else 200
    ref = po.signals.reference_4_21(T)
    track = []
    for label, plant in (("PWARX model as the plant", ModelPlant(nl2)), ("true NL2", po.models.get("nl2"))):
        res = closed_loop(plant, OneStepAhead(nl2, method="V"), ref)
        track.append(res.tracking_error_variance())
        rows.append({"case": f"Method V on reference (4.21): {label}", "tracking error variance": track[-1]})
    found = [r for r in rows if r.get("certificate") == "verified"]
    names = ", ".join(sorted({r["case"] + " [" + r["kind"] + ", " + r["domain"] + "]" for r in found})) or "none"
    searched = sum(1 for r in rows if "certificate" in r)
    exact_model = " (law (4.9) makes the model track its own prediction exactly: the plant's variance is all model error)."
    notes = [
        f"Certificates found and verified: {len(found)} of {searched} searches ({names}).",
        (f"Model error: Method V's tracking error variance is {track[0]:.3g} with the model as the plant and "
         f"{track[1]:.3g} on the true NL2" + (exact_model if track[0] < 1e-12 else f" ({track[1] / track[0]:.2f}x).")),
        ("Verification: every LMI block recomputed with half the margin and clipped multipliers (numpy "
         "eigenvalues), and V decreasing by eps/2 |z|^2 at every sampled step; 'not found' gives the solver's status."),
    ]
    checked = [r for r in rows if "plant steps with V decreasing" in r]
    if checked:
        notes.append("Certificate of the model along the true plant's trajectories (same law): V decreased on "
                     + ", ".join(f"{100 * r['plant steps with V decreasing']:.0f} % ({100 * r['same, where |z|_inf > 0.1']:.0f} % "
                                 "away from the equilibrium)" for r in checked)
                     + " of the steps; the plant settles at a distance from the model's equilibrium (final |y - y*| "
                     + ", ".join(f"{r['plant final |y - y*| (mean)']:.2g}" for r in checked) + "), where V > 0 "
                     "cannot keep decreasing.")
    verdicts = [check("a certificate found and verified", "at least one thesis closed loop has a Lyapunov "
                      "certificate, found and verified independently", len(found), bound=1.0, sense=">=",
                      tolerance=0.0, source="study", how="number of verified certificates in the table")]
    return StudyResult(table=rows, notes=notes, verdicts=verdicts, keys=["case", "kind", "domain"])


def _nl1_model(ctx: StudyContext) -> Any:
    """NL1's PWARX model (Classifier II on y(t), logistic regions, N = 4), fitted on the uniform input of (3.24)."""
    import warnings

    plant = po.models.get("nl1")
    u = po.signals.uniform(2001, -2.0, 2.0, random_state=ctx.seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", po.exceptions.ConvergenceWarning)
        return po.PWARX(n_models=4, na=1, nb=1, classifier="logistic", regressor="modified",
                        random_state=ctx.seed).fit(u, plant.simulate(u))
