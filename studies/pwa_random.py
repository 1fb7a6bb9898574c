"""Random polyhedral PWARX systems: the defaults beside a perfect-label reference of their region estimator.

``pwa-regions`` judges the defaults on five hand-made systems; this study draws
many.  System ``draw`` (:func:`voronoi_system`): N in {2, 3, 4} modes, orders
na, nb in {1, 2}, x(t) = [y(t) .. y(t-na+1), u(t) .. u(t-nb+1)]; submodel m is
``y(t+1) = theta_m^T [x(t); 1]`` with an autoregressive part of spectral
radius below 0.85, input gains of magnitude 0.3-1.2 and an offset in
[-0.3, 0.3]; the regions are the Voronoi cells of N centres in x-space (every
pair of cells is cut by a hyperplane, so the pairwise partition can draw the
truth exactly), the centres drawn among the regressors of a 400-sample linear
run of submodel 0, which does not guarantee that every cell is visited: the
``fewest in a mode`` column gives the training samples of the least visited
mode (draw 18 has 11-15).  The modes do not agree on the boundaries: the
systems are discontinuous, like ``box3`` and ``oblique4`` of
docs/investigations.md.  Records and test classes are those of ``pwa-regions``
(2000 samples of u uniform in [-1, 1], noise std 0.01 on y; sines and steps,
600 samples after a burn-in, noiseless).

Rows per system and seed (the worst of the two test classes' free-run Fit (3.27)):

* ``defaults``: ``PWARX(N, na, nb, regressor="standard")``;
* ``perfect-label reference``: the *true* submodels with the ``"pairwise"``
  partition (the kind ``"pairwise-select"``, the defaults' estimator, keeps
  where every mode is convex) fitted, unweighted, to the *true* modes of the
  noisy training regressors: what this region estimator makes of the record
  with perfect labels and submodels.  It is a reference, not a bound: the
  defaults' cost-weighted labels and joint refinement beat it on many cases;
* ``true model, centres moved by 1e-3``: the true plant with every centre
  moved by 1e-3 in a random direction (two draws, the lower Fit), as
  ``pwa-regions``' boundary reference; a (system, seed) case whose reference
  is at least :data:`FAIR` % on both classes counts as *fair* (a 97 % free
  run is then not ruled out by the plant's own sensitivity to its boundaries).

Verdicts: (1) on the fair cases, the defaults' worst-class free-run Fit is at
least 97 % (issue 12's target); (2) the defaults are at most
:data:`REFERENCE_GAP` points below the perfect-label reference (the regions the
defaults estimate are as good as perfect labels make this estimator's).  Both
are means over systems (each system's value the mean over its seeds, or over
its fair seeds), judged with the standard error over systems.

Protocol history: the generator and draws 0-11 (seeds 0-1) were run on
2026-12-22 while diagnosing the held-back systems, before this study existed;
the defaults' failures there were 2-4 test regressors within 0.001-0.018 of a
true boundary, with the training regressors' nearest-neighbour spacing at
0.07-0.10.  Verdict (2) and its bound were written after those runs; draws
12-19 were first run by this study.  No estimator setting was changed because
of either.  The first full run (at 938e333) judged both verdicts over the 40
(system, seed) cases with their standard deviation as the spread, and both were
ties (91.00 +- 15.1 and 1.96 +- 6.66); the spread was then changed to the
standard error (483ce93: fails 91.00 +- 3.38, holds 1.96 +- 1.05), and, after a
review, taken over systems rather than cases (the two seeds of a system are not
independent), the reference renamed from "separator limit" (it is no limit), and
the quick form given the full records (its 4 draws' 800-sample records left the second verdict 0.7
points from a tie, and 8 such draws 0.01 points; with the full records it is a subset of the full run).
The cases' values were the same each time.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np
from pwaopt.models._arx import ArxPlant, linear_rhs
from pwaopt.studies._framework import StudyContext, StudyResult, check, study
from pwaopt.studies.pwa_regions import NOISE, OWN_TARGET, unseen_records, worst_reference_fit

import pwaopt as po
from pwaopt.classifiers import PairwiseClassifier
from pwaopt.exceptions import ConvergenceWarning
from pwaopt.regressors import arx_regressors

#: Rows of the table.
DEFAULTS = "defaults"
PERFECT = "perfect-label reference (true submodels, pairwise on true modes)"
MOVED = "true model, centres moved by 1e-3"
#: How far the reference moves each centre.
CENTRE_SHIFT = 1e-3
#: A system is fair when its reference reaches this free-run Fit (%) on both classes.
FAIR = 99.0
#: Verdict (2): the defaults' mean worst-class Fit at most this many points below the perfect-label reference's.
REFERENCE_GAP = 2.0
#: Draws and seeds, full and quick; record and test lengths (the quick form is the full run's first cases).
_DRAWS = {False: range(20), True: range(4)}
_SEEDS = {False: 2, True: 1}
_SIZES = {False: (2000, 600), True: (2000, 600)}


def voronoi_system(draw: int) -> tuple[np.ndarray, np.ndarray, int, int]:
    """``(theta, centres, na, nb)`` of system ``draw`` (module docstring)."""
    rng = np.random.default_rng(10_000 + draw)
    n_models, na, nb = int(rng.integers(2, 5)), int(rng.integers(1, 3)), int(rng.integers(1, 3))
    theta = []
    for _ in range(n_models):
        a = rng.uniform(-0.9, 0.9, na)
        while np.max(np.abs(np.roots(np.r_[1.0, -a]))) >= 0.85:
            a = rng.uniform(-0.9, 0.9, na)
        b = rng.uniform(0.3, 1.2, nb) * rng.choice([-1.0, 1.0], nb)
        theta.append(np.r_[a, b, rng.uniform(-0.3, 0.3)])
    theta = np.array(theta)
    u = po.signals.uniform(400, -1.0, 1.0, random_state=draw)
    X = arx_regressors(u, voronoi_plant(theta[:1], np.zeros((1, na + nb)), na, nb).simulate(u), na, nb).X
    return theta, X[rng.choice(X.shape[0], n_models, replace=False)], na, nb


def voronoi_plant(theta: np.ndarray, centres: np.ndarray, na: int, nb: int) -> ArxPlant:
    """The PWARX plant whose mode is the nearest centre to x(t) (ties: the lower index)."""

    def region(x: Any) -> Any:
        dist = [sum(-2.0 * float(c[i]) * x[i] for i in range(c.size)) + float(c @ c) for c in centres]
        best, low = 0, dist[0]
        for k in range(1, len(dist)):
            closer = dist[k] < low
            best, low = ca.if_else(closer, k, best), ca.if_else(closer, dist[k], low)
        return best

    return ArxPlant(na=na, nb=nb, rhs=linear_rhs(theta, affine=True), switching="state", n_modes=theta.shape[0],
                    region=region)


def case_rows(
    plant: Any, moved: list[Any], theta: np.ndarray, na: int, nb: int, u: np.ndarray, train: Any, seed: int,
    base: dict[str, Any], own: Callable[[np.ndarray], dict[str, Any]], *, moved_label: str = MOVED,
    n_test: int = 600,
) -> list[dict[str, Any]]:
    """The three rows of one case (module docstring), each with its test classes' free-run Fits and the worst.

    ``train`` is the plant's noisy training record (``simulate(..., return_state=True)``: its ``mode`` are
    the true modes); the defaults (``PWARX(N, na, nb, regressor="standard")``) are fitted to it, the
    perfect-label reference is the true ``theta`` with the ``"pairwise"`` partition fitted to its true
    modes, and ``moved`` are the perturbed true plants of the reference row ``moved_label``.  ``own(truth)``
    gives the defaults row's own columns from the true modes of the training regressors.
    """
    n_models = theta.shape[0]
    tests = [(name, ut, res.y, res.x[0]) for name, ut, res in unseen_records(plant, seed, n_test)]
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model = po.PWARX(n_models=n_models, na=na, nb=nb, regressor="standard", random_state=seed).fit(u, train.y)
    seconds = time.perf_counter() - t0
    reg = arx_regressors(u, train.y, na, nb)
    truth = np.asarray(train.mode, dtype=int)[reg.t]
    gate = PairwiseClassifier(random_state=seed).fit(reg.X, truth, n_models)
    perfect = po.PWARX.from_parts(theta, gate, na, nb, regressor="standard")
    fits: dict[str, dict[str, float]] = {DEFAULTS: {}, PERFECT: {}, moved_label: {}}
    one_step: dict[str, float] = {}
    for name, ut, yt, x0 in tests:
        fits[DEFAULTS][name] = model.score(ut, yt, kind="simulation")
        one_step[name] = model.score(ut, yt)
        fits[PERFECT][name] = perfect.score(ut, yt, kind="simulation")
        fits[moved_label][name] = worst_reference_fit(yt, [p.simulate(ut, x0=x0) for p in moved], max(na, nb))
    own_columns = {**own(truth), "seconds": seconds}
    rows = []
    for label, by_class in fits.items():
        mine = label == DEFAULTS
        rows.append({**base, "row": label, "sines (%)": by_class["sines"], "steps (%)": by_class["steps"],
                     "worst (%)": min(by_class.values()),
                     "one-step worst (%)": min(one_step.values()) if mine else np.nan,
                     **{k: (v if mine else np.nan) for k, v in own_columns.items()}})
    return rows


def _case(case: tuple[int, int, bool]) -> list[dict[str, Any]]:
    """The three rows of one system and seed (module docstring)."""
    draw, seed, quick = case
    theta, centres, na, nb = voronoi_system(draw)
    n_models = theta.shape[0]
    plant = voronoi_plant(theta, centres, na, nb)
    n, n_test = _SIZES[quick]
    u = po.signals.uniform(n, -1.0, 1.0, random_state=seed)
    train = plant.simulate(u, noise=NOISE, random_state=seed + 1000, return_state=True)
    rng = np.random.default_rng(seed + 5000)
    moves = [rng.normal(size=centres.shape) for _ in range(2)]
    moved = [voronoi_plant(theta, centres + CENTRE_SHIFT * m / np.linalg.norm(m, axis=1, keepdims=True), na, nb)
             for m in moves]
    base = {"draw": draw, "seed": seed, "N": n_models, "na": na, "nb": nb}
    return case_rows(plant, moved, theta, na, nb, u, train, seed, base, n_test=n_test,
                     own=lambda truth: {"fewest in a mode": int(np.bincount(truth, minlength=n_models).min())})


def _fair(rows: list[dict[str, Any]]) -> set[tuple[int, int]]:
    return {(r["draw"], r["seed"]) for r in rows if r["row"] == MOVED and r["worst (%)"] >= FAIR}


def _per_system(values: dict[tuple[int, int], float]) -> list[float]:
    """Means over each system's seeds of ``{(draw, seed): value}``, in draw order."""
    draws = sorted({d for d, _ in values})
    return [float(np.mean([v for (d, _), v in values.items() if d == draw])) for draw in draws]


def verdicts_of(rows: list[dict[str, Any]], *, fair: set[Any] | None = None, prefix: str = "",
                what: str = "random systems") -> list[Any]:
    """The two verdicts of the module docstring, one value per system (the mean over its seeds).

    ``fair`` gives the fair ``(draw, seed)`` cases (default: :func:`_fair`'s);
    ``prefix`` starts every verdict's name and ``what`` names the systems in
    its claim (``pwaopt.studies.pwa_shapes`` judges each noise kind apart).
    """
    by = {(r["draw"], r["seed"], r["row"]): r["worst (%)"] for r in rows}
    cases = sorted({(r["draw"], r["seed"]) for r in rows})
    n_seeds = len({s for _, s in cases})
    fair_cases = sorted(_fair(rows) if fair is None else fair)
    out = []
    if fair_cases:
        values = _per_system({c: by[(*c, DEFAULTS)] for c in fair_cases})
        out.append(check(f"{prefix}fair systems 97 %", f"defaults on the fair {what} (noise std {NOISE}): worst test "
                         f"class's free-run Fit at least {OWN_TARGET} %", values,
                         bound=OWN_TARGET, sense=">=", tolerance=0.0, spread="sem", source="study", seeds=n_seeds,
                         how=f"worst class's free-run Fit (3.27) over the {len(fair_cases)} fair (system, seed) cases, "
                         f"mean over their {len(values)} systems"))
    values = _per_system({c: by[(*c, DEFAULTS)] - by[(*c, PERFECT)] for c in cases})
    out.append(check(f"{prefix}at the perfect-label reference", f"the defaults at most {REFERENCE_GAP:g} points below "
                     "the perfect-label reference (true submodels, pairwise partition on the true modes)", values,
                     bound=-REFERENCE_GAP, sense=">=", tolerance=0.0, spread="sem", source="study", seeds=n_seeds,
                     how=f"defaults' worst-class free-run Fit minus the reference's, mean over {len(values)} systems"))
    return out


@study("pwa-random", title="Random polyhedral (Voronoi) PWARX systems: the defaults beside a perfect-label reference")
def run(ctx: StudyContext) -> StudyResult:
    """Every draw and seed (module docstring)."""
    t0 = time.perf_counter()
    cases = [(d, ctx.seed + s, ctx.quick) for d in _DRAWS[ctx.quick] for s in range(_SEEDS[ctx.quick])]
    rows = [r for part in ctx.map(_case, cases, desc="systems") for r in part]
    fair = _fair(rows)

    def mean_worst(label: str, keep: set[tuple[int, int]] | None = None) -> float:
        vals = [r["worst (%)"] for r in rows if r["row"] == label and (keep is None or (r["draw"], r["seed"]) in keep)]
        return float(np.mean(vals)) if vals else float("nan")

    def reached(label: str) -> int:
        return sum(r["row"] == label and (r["draw"], r["seed"]) in fair and r["worst (%)"] >= OWN_TARGET for r in rows)

    draws = _DRAWS[ctx.quick]
    notes = [
        f"{len(cases)} cases: draws {draws.start}-{draws.stop - 1} x {_SEEDS[ctx.quick]} seed(s) from {ctx.seed}; "
        f"noise std {NOISE} on the training output; noiseless test records.",
        f"Mean worst-class free-run Fit over all cases: defaults {mean_worst(DEFAULTS):.2f} %, perfect-label "
        f"reference {mean_worst(PERFECT):.2f} %, true model with centres moved by {CENTRE_SHIFT:g}: "
        f"{mean_worst(MOVED):.2f} %.",
        f"Fair cases (reference >= {FAIR:g} % on both classes): {len(fair)} of {len(cases)}; there the defaults "
        f"average {mean_worst(DEFAULTS, fair):.2f} % and reach {OWN_TARGET:g} % in {reached(DEFAULTS)}, the "
        f"perfect-label reference averages {mean_worst(PERFECT, fair):.2f} % and reaches it in {reached(PERFECT)}.",
    ]
    if ctx.quick:
        notes.append(f"Quick version: {len(draws)} systems, one seed, {_SIZES[True][0]}-sample records; not the "
                     "study's result.")
    notes.append(f"Study time {time.perf_counter() - t0:.0f} s (shared 2-core machine).")
    return StudyResult(table=rows, notes=notes, verdicts=verdicts_of(rows), keys=["draw", "seed", "row"])
