"""Random PWARX systems of issue 12's two shapes: the defaults beside a perfect-label reference, two noise kinds.

``pwa-random`` draws Voronoi systems; this study draws systems shaped as issue
12 describes its own (:func:`shaped_system`):

* shape ``A``: 3 regions, x(t) = [y(t), y(t-1), u(t)]; region 0 is a
  half-space ``h_0^T x < c_0``, the rest is cut by a second hyperplane
  ``h_1^T x < c_1`` into regions 1 and 2;
* shape ``B``: 4 regions, x(t) = [y(t), u(t)]; a threshold on u(t) first
  (``h_0 = [0, 1]``), each side cut again by an oblique hyperplane of its own.

The normals are random unit vectors, the offsets ``c_k`` random quantiles
(0.3-0.7) of ``h_k^T x`` along a 3000-sample pilot run of submodel 0; the
submodels are drawn with a stable autoregressive part (roots of modulus
0.2-0.85, or real in [-0.85, 0.85]), input gains of magnitude 0.3-1.0 and
offsets in [-0.3, 0.3].  Each shape is drawn *discontinuous* as is, and
*chained* (suffix ``c``): each next submodel then equals the previous one on
the previous hyperplane (``theta_k = theta_{k-1} + g [h_{k-1}; -c_{k-1}]``,
``|g|`` in [0.4, 0.8]), which makes the model continuous across that
hyperplane where regions k-1 and k meet on it, and nowhere else: in shape A
across the 0|1 and 1|2 boundaries but not where region 2 meets region 0; in
shape B only across the 2|3 boundary (the 0|1 boundary on h_1 and every boundary on h_0 jump).
The chained variant's later submodels are moved away from the drawn ranges
(a record that diverges is left out).  The training record is 2000 samples of u
uniform in [-1, 1], with noise std 0.01 added to the measured output
(*measurement* noise: the regressors are noisy) or to the equation
(*process* noise: the regressors are exact); a draw whose record diverges
(beyond 1e3) is left out.  Test records and classes are ``pwa-regions``'
(sines and steps, 600 noiseless samples after a burn-in).

Rows per system, noise kind and seed (the worst of the two classes' free-run Fit (3.27)):

* ``defaults``: ``PWARX(N, na, nb)``;
* ``perfect-label reference``: as in ``pwa-random``, the true submodels with
  the ``"pairwise"`` partition fitted to the true modes of the noisy training
  regressors;
* ``true model, thresholds moved by +-1e-3``: the true plant with every
  threshold moved by +1e-3 and by -1e-3 (the lower Fit).  A case is *fair*
  when this reference reaches :data:`FAIR` % on both classes and every mode
  holds at least :data:`MIN_SHARE` of the training samples.

Verdicts, for each noise kind apart: ``pwa-random``'s two
(:func:`pwaopt.studies.pwa_random.verdicts_of`): the fair systems' worst-class
free-run Fit at least 97 % (issue 12's target), and the defaults at most 2
points below the perfect-label reference; means over systems, standard error
over systems.

Protocol history: the generator is the exploratory battery of
docs/investigations.md (2026-12-22, "a battery of systems shaped like the
issue's", where the chained variant is called continuous), run then with
draws 0-7 and seed 0 (fair cases at 97 %: 22 of 30
with measurement noise, 26 of 30 with process noise, before the global polish
of the joint refinement); its draws 8-15 served as development systems of the
polish's adoption rule.  The battery judged each (system, test class) apart;
the verdicts here judge a system by its worst class, as ``pwa-random`` does,
and the notes give the battery's count beside them.  This study runs draws
0-7 (full) again; no setting of the library or of the study was chosen on its
numbers.
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np
from pwaopt.models._arx import ArxPlant, linear_rhs
from pwaopt.studies._framework import StudyContext, StudyResult, study
from pwaopt.studies.pwa_random import DEFAULTS, PERFECT, case_rows, verdicts_of
from pwaopt.studies.pwa_regions import BOUNDARY_SHIFT, NOISE, OWN_TARGET

import pwaopt as po
from pwaopt.regressors import arx_regressors

#: The reference row (module docstring).
MOVED = "true model, thresholds moved by +-1e-3"
#: A case is fair when its reference reaches this free-run Fit (%) on both classes ...
FAIR = 99.0
#: ... and every mode holds at least this share of the training samples.
MIN_SHARE = 0.02
#: Shapes, noise kinds, draws and seeds, full and quick (the quick form is a subset of the full run).
SHAPES = ("A", "B")
NOISE_KINDS = {False: ("measurement", "process"), True: ("measurement",)}
_DRAWS = {False: range(8), True: range(2)}
#: Training and test lengths.
N_TRAIN, N_TEST = 2000, 600
#: Records that leave this bound are divergent draws (left out).
_DIVERGED = 1e3


def _stable_ar(rng: np.random.Generator, na: int) -> np.ndarray:
    """Autoregressive coefficients whose roots are random and inside the disc of radius 0.85."""
    if na == 2:
        roots = rng.uniform(0.2, 0.85, na) * np.exp(1j * rng.uniform(0, np.pi, na))
        roots = np.array([roots[0], np.conj(roots[0])]) if rng.random() < 0.5 else rng.uniform(-0.85, 0.85, 2)
    else:
        roots = rng.uniform(-0.85, 0.85, 1)
    return -np.real(np.poly(roots))[1:]


def shaped_system(shape: str, draw: int, chained: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
    """``(theta, H, c, na, nb)`` of system ``draw`` of ``shape`` (module docstring): submodels, normals, offsets.

    ``chained`` draws the chained variant (the battery's "continuous": continuous only across the
    boundaries the module docstring lists).
    """
    if shape not in SHAPES:
        raise ValueError(f"shape must be one of {SHAPES}, got {shape!r}")
    rng = np.random.default_rng(10_000 + draw)
    na, nb, n_modes = (2, 1, 3) if shape == "A" else (1, 1, 4)
    d = na + nb
    H = rng.normal(size=(n_modes - 1, d))
    H /= np.linalg.norm(H, axis=1, keepdims=True)
    if shape == "B":
        H[0] = [0.0, 1.0]
    theta = np.array([np.r_[_stable_ar(rng, na), rng.uniform(0.3, 1.0, nb) * rng.choice([-1, 1]),
                            rng.uniform(-0.3, 0.3)] for _ in range(n_modes)])
    pilot_u = po.signals.uniform(3000, -1, 1, random_state=draw)
    pilot = ArxPlant(na=na, nb=nb, rhs=linear_rhs(theta[:1], affine=True), switching="state", n_modes=1,
                     region=lambda x: 0)
    Xp = arx_regressors(pilot_u, pilot.simulate(pilot_u), na, nb).X
    c = np.array([np.quantile(Xp @ H[k], rng.uniform(0.3, 0.7)) for k in range(n_modes - 1)])
    if chained:  # module docstring
        for k in range(1, n_modes):
            theta[k] = theta[k - 1] + rng.uniform(0.4, 0.8) * rng.choice([-1, 1]) * np.r_[H[k - 1], -c[k - 1]]
    return theta, H, c, na, nb


def shaped_plant(shape: str, theta: np.ndarray, H: np.ndarray, c: np.ndarray, na: int, nb: int,
                 shift: float = 0.0) -> ArxPlant:
    """The plant of a shaped system; ``shift`` moves every threshold ``c_k`` (the reference)."""
    d = na + nb

    def region(x: Any) -> Any:
        v = [sum(float(H[k, i]) * x[i] for i in range(d)) for k in range(H.shape[0])]
        lo = [float(ck) + shift for ck in c]
        if shape == "A":
            return ca.if_else(v[0] < lo[0], 0, ca.if_else(v[1] < lo[1], 1, 2))
        return ca.if_else(v[0] < lo[0], ca.if_else(v[1] < lo[1], 0, 1), ca.if_else(v[2] < lo[2], 2, 3))

    return ArxPlant(na=na, nb=nb, rhs=linear_rhs(theta, affine=True), switching="state", n_modes=theta.shape[0],
                    region=region)


def _case(case: tuple[str, int, bool, str, int]) -> list[dict[str, Any]]:
    """The three rows of one system, noise kind and seed (module docstring); none for a divergent draw."""
    shape, draw, chained, noise_kind, seed = case
    theta, H, c, na, nb = shaped_system(shape, draw, chained)
    n_models = theta.shape[0]
    plant = shaped_plant(shape, theta, H, c, na, nb)
    u = po.signals.uniform(N_TRAIN, -1.0, 1.0, random_state=seed)
    noise = {"noise": NOISE} if noise_kind == "measurement" else {"process_noise": NOISE}
    train = plant.simulate(u, random_state=seed + 1000, return_state=True, **noise)
    if not np.all(np.isfinite(train.y)) or np.max(np.abs(train.y)) > _DIVERGED:
        return []
    moved = [shaped_plant(shape, theta, H, c, na, nb, s) for s in (BOUNDARY_SHIFT, -BOUNDARY_SHIFT)]
    base = {"system": f"{shape}{draw}{'c' if chained else 'd'}", "noise": noise_kind, "seed": seed,
            "N": n_models, "na": na, "nb": nb}
    return case_rows(plant, moved, theta, na, nb, u, train, seed, base, moved_label=MOVED, n_test=N_TEST,
                     own=lambda truth: {"smallest mode share":
                                        float(np.bincount(truth, minlength=n_models).min() / truth.size)})


def fair_cases(rows: list[dict[str, Any]]) -> set[tuple[str, int]]:
    """``(system, seed)`` of the fair cases (module docstring) among ``rows`` of one noise kind."""
    share = {(r["system"], r["seed"]): r["smallest mode share"] for r in rows if r["row"] == DEFAULTS}
    return {(r["system"], r["seed"]) for r in rows
            if r["row"] == MOVED and r["worst (%)"] >= FAIR and share[(r["system"], r["seed"])] >= MIN_SHARE}


def _fair_classes(rows: list[dict[str, Any]]) -> dict[tuple[str, int, str], float]:
    """The defaults' free-run Fit of every fair (system, seed, test class): a class judged on its own."""
    by = {(r["system"], r["seed"], r["row"]): r for r in rows}
    out = {}
    for (system, seed, label), r in by.items():
        if label != DEFAULTS or r["smallest mode share"] < MIN_SHARE:
            continue
        for cls in ("sines (%)", "steps (%)"):
            if by[(system, seed, MOVED)][cls] >= FAIR:
                out[(system, seed, cls)] = r[cls]
    return out


@study("pwa-shapes", title="Random PWARX systems of the issue's two shapes: the defaults beside a perfect-label "
       "reference, measurement and process noise")
def run(ctx: StudyContext) -> StudyResult:
    """Every shape, draw, continuity and noise kind (module docstring)."""
    t0 = time.perf_counter()
    cases = [(shape, draw, chained, kind, ctx.seed) for kind in NOISE_KINDS[ctx.quick] for shape in SHAPES
             for chained in (False, True) for draw in _DRAWS[ctx.quick]]
    rows = [r for part in ctx.map(_case, cases, desc="systems") for r in part]
    verdicts, notes = [], []
    for kind in NOISE_KINDS[ctx.quick]:
        sub = [{**r, "draw": r["system"]} for r in rows if r["noise"] == kind]
        fair = fair_cases(sub)
        verdicts += verdicts_of(sub, fair=fair, prefix=f"{kind} noise: ", what="issue-shaped systems")

        def worst(label: str, keep: set[tuple[str, int]] | None = None, sub: list[dict[str, Any]] = sub) -> list[float]:
            return [r["worst (%)"] for r in sub
                    if r["row"] == label and (keep is None or (r["system"], r["seed"]) in keep)]

        n_sys = len({r["system"] for r in sub})
        notes.append(
            f"{kind} noise: {n_sys} usable systems of {len(cases) // len(NOISE_KINDS[ctx.quick])}; fair cases "
            f"{len(fair)}; there the defaults average {np.mean(worst(DEFAULTS, fair)):.2f} % and reach "
            f"{OWN_TARGET:g} % in {sum(v >= OWN_TARGET for v in worst(DEFAULTS, fair))}, the perfect-label reference "
            f"averages {np.mean(worst(PERFECT, fair)):.2f} % and reaches it in "
            f"{sum(v >= OWN_TARGET for v in worst(PERFECT, fair))}; over all systems the defaults average "
            f"{np.mean(worst(DEFAULTS)):.2f} %, the reference {np.mean(worst(PERFECT)):.2f} %."
            if fair else f"{kind} noise: {n_sys} usable systems, no fair case.")
        classes = _fair_classes(sub)
        notes.append(f"{kind} noise, counted per (system, test class) as the exploratory battery counted: "
                     f"{len(classes)} fair, the defaults reach {OWN_TARGET:g} % in "
                     f"{sum(v >= OWN_TARGET for v in classes.values())}.")
    if ctx.quick:
        notes.append(f"Quick version: draws {_DRAWS[True].start}-{_DRAWS[True].stop - 1} of both shapes, "
                     "discontinuous and chained, "
                     "measurement noise, one seed; not the study's result.")
    notes.append(f"Study time {time.perf_counter() - t0:.0f} s (shared 2-core machine).")
    return StudyResult(table=rows, notes=notes, verdicts=verdicts, keys=["noise", "system", "seed", "row"])
