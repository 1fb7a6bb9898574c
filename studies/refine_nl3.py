"""Simulation-error refinement of the N = 4 PWARX models of nonlinear systems 2 and 3 (Tables 3.6, 3.7).

Identification as in sections 3.6.4-3.6.5: 4000 samples of the plant driven
by a uniform random input (NL2 (3.28): [-2.2, 2.2], na = nb = 2; NL3 (3.35):
[-2.5, 2.5], na = nb = 3), N = 4 submodels by LHM and an MLP classifier on
x(t) (Classifier I, the thesis's two steps).  Test: the thesis's input
(3.26) = (3.33) = (3.38), 200 samples, the hard model's one-step Fit and
its free-run Fit (3.27) started from the first max(na, nb) measured test
outputs; Table 3.6 gives 85.9 % (NL2) and Table 3.7 68.4 % (NL3) for N = 4,
Classifier I.

Refinements of the two-step model (each fitted on training samples
0..n_ref-1 and early-stopped on a separate record, uniform random input with
the training distribution, seed + 1, outside the training data):

* ``refine`` (smooth gate at temperature 0.1, where the smooth start is
  nearly the hard two-step model), gate free and gate fixed; the variant with
  the lower early-stopping error is reported, with its hard limit;
* ``refine_hard`` (the hard model's own free-run error), once with the
  partition fixed and once with it re-fitted to the free run's best
  submodels after every round (``repartition=True``); each accepts no step
  that raises the early-stopping error, nor one that raises the product of
  the early-stopping record's free-run and one-step prediction errors (its
  one-step guard, the default since 2026-12-20), and stops at the first
  round without an acceptable step, so neither is worse than the two-step
  model on that record.  The variant with the lower early-stopping error is "the"
  refine_hard model of the verdict (rule written before either was run on
  the test input).

A third record (seed + 2, the training distribution) that no step has seen
gives the "fresh record" free-run Fit.  In a run the thesis test input is
used only for the reported numbers; but the partition selection's criterion
("product") and its third family were chosen after their test-input Fits on
seeds 0-4 had been seen (history below and :mod:`pwaopt.pwarx.selection`),
so its verdicts at seed 0 are not free of the test input.

Beside the thesis's two steps, the library's defaults (``PWARX(4, na, nb,
regressor="standard")``: polyhedral regions refined jointly) and the
choice among the three partition families that
:func:`~pwaopt.pwarx.selection.select_order` makes on the training record
alone (``pwarx_grid=PARTITION_GRID``, ``criterion="product"``: each fitted
on the first 70 %, scored on the last 30 %); the chosen family's row is
the model of that family fitted on the whole training record (one of the
three family rows).

History, oldest first:

* Before pwaopt 0.2 this study covered NL3 only and early-stopped on
  training samples n_ref..2 n_ref-1, which were part of the two-step
  model's training data (issue 16); the settings (temperature 0.1, 200
  IPOPT iterations, n_ref = 1000) are those of that version, not re-chosen.
* pwaopt 0.3 (issue 12), after the 0.2 numbers (NL3 free-run Fit 52.5 %
  before and 12.0 % after refine_hard, which then returned the round of
  lowest early-stopping error after rounds that had raised it): refine_hard
  monotone on the early-stopping record, the repartition variant and the
  rule choosing between the two.
* pwaopt 0.3, 2026-12-20 (issue 12): refine_hard's one-step guard, after
  the full-run numbers above (52.5 -> 12.0 %, every round having lowered
  the early-stopping free-run error) and a diagnosis of NL3's first round
  on the test input (the module docstring of :mod:`pwaopt.pwarx.hard` gives
  it); the study itself unchanged.
* pwaopt 0.3, 2026-12-21 (issue 12): the defaults' row and the partition
  selection, added after a diagnosis of NL2 and NL3 (seeds 0-4) that had
  seen both families' test-input Fits; the product criterion's protocol
  history is in :mod:`pwaopt.pwarx.selection`; the third family (three
  convex pieces per mode) and its row were added the same day, after its
  test-input Fits on seeds 0-4 had been seen.  The selection's seconds
  are those of ``select_order`` (every family fitted on 70 % and the
  chosen one refitted there), not of the row's model.
* 2026-12-22 (issue 12): ``select_order(holdout="both-ends")`` was tried
  as the study's selection, with a rule written before its run: adopt it
  if, on seeds 5-9 (unused before), it picks the best family at least as
  often as the last 30 % and its choices simulate the test input at least
  as well on average.  It failed on NL3: 1 of 5 seeds against 2 of 5, with
  means 1.26 % against 14.93 %.  NL2 was unchanged: the MLP on all 5.  The
  study keeps the last 30 % (docs/investigations.md, "2026-12-22 partition
  selection on unseen seeds").
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from pwaopt.studies._framework import StudyContext, StudyResult, check, study

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.hard import refine_hard
from pwaopt.pwarx.refine import refine
from pwaopt.pwarx.selection import PARTITION_GRID, select_order

#: (training samples, samples used by the refinements, test samples, IPOPT iterations), full and quick.
_SIZES = {False: (4000, 1000, 200, 200), True: (800, 300, 200, 10)}
_TEMPERATURE = 0.1  # the smooth start is then (nearly) the hard two-step model
#: System -> (orders na = nb, input range, thesis Fit for N = 4, Classifier I, thesis table).
_SYSTEMS: dict[str, tuple[int, float, float, str]] = {
    "nl2": (2, 2.2, 85.9, "Table 3.6"),
    "nl3": (3, 2.5, 68.4, "Table 3.7"),
}
#: Share of the training record on which select_order scores the partition families.
_SELECT_SHARE = 0.3
#: How close (Fit points) a reading of the thesis's Fit must come to be called reproduced.
_READING_TOL = 3.0


def _free_fit(model: Any, u: np.ndarray, y: np.ndarray) -> float:
    return float(model.score(u, y, kind="simulation"))


def _reading(one_step: float, free_run: float, thesis: float, table: str) -> str:
    """Which reading of the thesis's Fit (one-step or free run) the two-step model reproduces."""
    close = [name for name, v in (("one-step", one_step), ("free-run", free_run)) if abs(v - thesis) <= _READING_TOL]
    if close == ["one-step"]:
        return f"{table} reproduces as a one-step Fit, so a free-run Fit above {thesis} % is a stricter target."
    if not close:
        return f"neither reading is within {_READING_TOL:g} points of {table}."
    return f"the {' and '.join(close)} reading(s) are within {_READING_TOL:g} points of {table}."


def _family(settings: dict[str, Any]) -> str:
    """The name of a PARTITION_GRID entry: "defaults", "two-step" (the MLP) or "pieces" (convex pieces per mode)."""
    return {"mlp": "two-step", "pairwise": "pieces"}.get(settings.get("classifier", ""), "defaults")


def _select_partition(ctx: StudyContext, u: np.ndarray, y: np.ndarray, order: int,
                      mlp_options: dict[str, Any] | None) -> tuple[Any, str]:
    """select_order's choice between the partition families on the training record (module docstring)."""
    grid = [dict(g, classifier_options=mlp_options) if g.get("classifier") == "mlp" and mlp_options else g
            for g in PARTITION_GRID]
    choice = select_order(u, y, n_models=4, na=order, nb=order, pwarx_grid=grid, criterion="product",
                          val_fraction=_SELECT_SHARE, random_state=ctx.seed)
    return choice, _family(choice.best["settings"])


def _system(name: str, ctx: StudyContext) -> tuple[list[dict[str, Any]], list[str], list[Any], dict[str, Any]]:
    n_train, n_ref, n_test, max_iter = _SIZES[ctx.quick]
    order, amp, thesis, table = _SYSTEMS[name]
    plant = po.models.get(name)
    u = po.signals.uniform(n_train, -amp, amp, random_state=ctx.seed)
    y = plant.simulate(u)
    ut = po.signals.input_3_26(n_test)
    yt = plant.simulate(ut)
    records = []
    for k in (1, 2):  # early-stopping record, then the fresh record
        uk = po.signals.uniform(n_ref, -amp, amp, random_state=ctx.seed + k)
        records.append((uk, plant.simulate(uk)))
    val, fresh = records
    opts = {"max_iter": 300} if ctx.quick else None
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model = PWARX(n_models=4, na=order, nb=order, method="lhm", classifier="mlp", regressor="standard",
                      classifier_options=opts, refinement="none", random_state=ctx.seed).fit(u, y)
        t_fit = time.perf_counter() - t0
        t0 = time.perf_counter()
        defaults = PWARX(n_models=4, na=order, nb=order, regressor="standard", random_state=ctx.seed).fit(u, y)
        t_defaults = time.perf_counter() - t0
        t0 = time.perf_counter()
        pieces = PWARX(n_models=4, na=order, nb=order, regressor="standard", random_state=ctx.seed,
                       **next(g for g in PARTITION_GRID if _family(g) == "pieces")).fit(u, y)
        t_pieces = time.perf_counter() - t0
        runs = {gate: refine(model, u[:n_ref], y[:n_ref], temperature=_TEMPERATURE, max_iter=max_iter,
                             refine_gate=gate, validation=val) for gate in (True, False)}
        hards = {part: refine_hard(model, u[:n_ref], y[:n_ref], validation=val, rounds=2 if ctx.quick else 5,
                                   repartition=part) for part in (False, True)}
    gate = min(runs, key=lambda g: runs[g].validation_cost)
    res = runs[gate]
    part = min(hards, key=lambda p: hards[p].validation_cost)  # a tie keeps the fixed partition
    hard = hards[part]
    models = [("two-step PWARX (hard)", model, t_fit),
              (f"refine, smooth (tau={_TEMPERATURE:g}), gate {'free' if gate else 'fixed'}", res.model,
               sum(r.seconds for r in runs.values())),
              ("refine, its hard limit", res.pwarx, float("nan")),
              (f"refine_hard (hard, partition {'re-fitted' if part else 'fixed'}; chosen)", hard.model,
               hard.seconds),
              (f"refine_hard (hard, partition {'fixed' if part else 're-fitted'}; not chosen)",
               hards[not part].model, hards[not part].seconds)]
    choice, chosen = _select_partition(ctx, u, y, order, opts)
    families = {"defaults": defaults, "two-step": model, "pieces": pieces}
    models += [("PWARX defaults (polyhedral, joint refinement)", defaults, t_defaults),
               ("PWARX, 3 convex pieces per mode (polyhedral, joint refinement)", pieces, t_pieces),
               (f"partition chosen by select_order: {chosen}", families[chosen], choice.seconds)]
    rows = []
    for label, m, sec in models:
        rows.append({"system": name, "model": label, "N": 4, "one-step Fit (%)": m.score(ut, yt),
                     "free-run Fit (%)": _free_fit(m, ut, yt), "fresh record free-run Fit (%)": _free_fit(m, *fresh),
                     "seconds": sec})
    before, after = rows[0], rows[3]
    two_step, defaults_row, pieces_row, chosen_row = rows[0], rows[-3], rows[-2], rows[-1]
    best_family = max(r["free-run Fit (%)"] for r in (two_step, defaults_row, pieces_row))
    notes = [
        (f"{name}: training {n_train} samples, u uniform in [-{amp:g}, {amp:g}] (seed {ctx.seed}), noiseless; LHM + "
        f"MLP on x(t), na = nb = {order}; refinements fitted on training samples 0..{n_ref - 1}, early-stopped on "
        f"a separate {n_ref}-sample record (seed {ctx.seed + 1})."),
        *[f"{name}, gate {'free' if g else 'fixed'}: early-stopping RMS {np.sqrt(r.initial_validation_cost):.4g} -> "
          f"{np.sqrt(r.validation_cost):.4g} (iterate {r.best_iteration} of {r.iterations}, {r.seconds:.1f} s, "
          f"status {r.status})." for g, r in runs.items()],
        *[f"{name}, refine_hard, partition {'re-fitted' if p else 'fixed'}: early-stopping RMS "
          f"{np.sqrt(h.initial_validation_cost):.4g} -> {np.sqrt(h.validation_cost):.4g}, one-step RMS "
          f"{np.sqrt(h.initial_one_step_cost):.4g} -> {np.sqrt(h.one_step_cost):.4g} ({h.rounds} rounds, "
          f"{h.repartitions} partition re-fits accepted, steps rejected by test: "
          + ", ".join(f"{k} {v}" for k, v in h.rejections.items())
          + f"; {'refined' if h.accepted else 'no step accepted, the two-step model returned'}, {h.seconds:.1f} s)."
          for p, h in hards.items()],
        f"{name}: hard model on the test input, one-step Fit {before['one-step Fit (%)']:.1f} % ({table}: {thesis} %), "
        f"free-run Fit {before['free-run Fit (%)']:.1f} % before and {after['free-run Fit (%)']:.1f} % after "
        f"refine_hard (one-step {after['one-step Fit (%)']:.1f} %); "
        + _reading(before["one-step Fit (%)"], before["free-run Fit (%)"], thesis, table),
        f"{name}: select_order on the training record (last {_SELECT_SHARE:.0%} held out), held-out one-step / "
        "free-run / product Fit: " + "; ".join(
            f"{_family(r['settings'])} {r['fit_one_step']:.2f} / {r['fit_simulation']:.2f} / {r['fit_product']:.2f} %"
            for r in choice.table) + f"; chosen: {chosen}.",
    ]
    verdicts = [
        check(f"{name}: refine_hard not worse on the fresh record", f"{name}: the hard model refined for its free "
              "run (early-stopped outside the training data) simulates the fresh record at least as well as the "
              "two-step model", [after["fresh record free-run Fit (%)"] - before["fresh record free-run Fit (%)"]],
              bound=0.0, sense=">=", tolerance=0.0, source="study",
              how="difference of the free-run Fits on the fresh record (after - before)"),
        check(f"{name}: refine_hard not worse on the test input", f"{name}: the hard model refined for its free run "
              "simulates the thesis test input (3.26), another input class than every record it saw, at least as "
              "well as the two-step model (the failure issue 12 reported; docs/investigations.md)",
              [after["free-run Fit (%)"] - before["free-run Fit (%)"]], bound=0.0, sense=">=", tolerance=0.0,
              source="study", how="difference of the free-run Fits on the test input (after - before)"),
        check(f"{name}: partition selection not worse than the defaults", f"{name}: the partition family that "
              "select_order chooses on the training record alone (product criterion) simulates the test input "
              "(3.26) at least as well as the defaults",
              [chosen_row["free-run Fit (%)"] - defaults_row["free-run Fit (%)"]], bound=0.0, sense=">=",
              tolerance=0.0, source="study", how="difference of the free-run Fits on the test input (chosen - defaults)"),
        check(f"{name}: partition selection picks the better family", f"{name}: of the three partition families, "
              "select_order's choice on the training record is the one that simulates the test input (3.26) best",
              [chosen_row["free-run Fit (%)"] - best_family], bound=0.0, sense=">=", tolerance=0.0, source="study",
              how="free-run Fit of the chosen family - the best of the three families' (test input)"),
    ]
    return rows, notes, verdicts, {"ut": ut, "yt": yt, "models": models, "n0": order}


@study("refine-nl3", title="Simulation-error refinement of the PWARX models of nonlinear systems 2 and 3 (N = 4)")
def run(ctx: StudyContext) -> StudyResult:
    """Hard-model free-run and one-step Fit of NL2 and NL3 (N = 4) before and after refinement."""
    rows: list[dict[str, Any]] = []
    notes: list[str] = []
    verdicts: list[Any] = []
    plots = {}
    for name in _SYSTEMS:
        r, n, v, p = _system(name, ctx)
        rows += r
        notes += n
        verdicts += v
        plots[name] = p
    reference = [{"system": name, "model": f"thesis {table}, Classifier I", "N": 4, "one-step Fit (%)": thesis,
                  # in the one-step column, where the report puts reference values; the source says the reading
                  "source": "thesis (Fit (3.27); the thesis does not say one-step or free run)"}
                 for name, (_, _, thesis, table) in _SYSTEMS.items()]
    notes.append("The early-stopping and fresh records have the training input's distribution (uniform random), not "
                 "the test input's (3.26): a lower error on them need not carry over to the sinusoidal test input.")
    notes.append("The partition selection's criterion and its third family were chosen after their test-input Fits "
                 "on seeds 0-4 (this run's seed among them) had been seen: its verdicts are not free of the test "
                 "input (module docstring).")
    if ctx.quick:
        notes.append("Quick version: fewer samples and iterations; not the study's result.")
    fig = Figure(figsize=(9, 6))
    axes = fig.subplots(len(plots), 1)
    for ax, (name, p) in zip(np.atleast_1d(axes), plots.items(), strict=True):
        ax.plot(p["yt"], "k", lw=1.2, label=name)
        for label, m, _ in p["models"]:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sim = m.simulate(p["ut"], p["yt"][: m.n_start])
            ax.plot(np.clip(sim, -10, 10), lw=0.9, label=f"{label}, Fit {_free_fit(m, p['ut'], p['yt']):.1f} %")
        ax.set_ylabel("y")
        ax.legend(fontsize=6)
    fig.axes[-1].set_xlabel("t")
    fig.suptitle("Free run on the test input (3.26): two-step and refined N = 4 models")
    return StudyResult(table=rows, reference=reference, figures={"refine-nl3.png": fig}, notes=notes,
                       verdicts=verdicts, keys=["system", "model"])
