"""Shared settings and helpers of the Chapter 4 studies (control with PWARX models).

Identification follows Chapter 3 of the thesis:

=============  ==========  =========================================  ==============
plant          na, nb      training input (4000 samples)              thesis section
=============  ==========  =========================================  ==============
``nl1``        1, 1        uniform in [-2, 2]                         3.6.3
``nl2``        2, 2        uniform in [-2.2, 2.2]                     3.6.4
``nl3``        3, 3        uniform in [-2.5, 2.5]                     3.6.5
``robot-arm``  2, 2        reference (3.49) to the PD loop            3.7.2
=============  ==========  =========================================  ==============

with LHM for the parameters and an MLP classifier (Classifier I on x(t) for
Methods I-IV, Classifier II on x~(t) for Method V).  The thesis does not give
the MLP size or training length; we use one hidden layer of
:data:`HIDDEN` units trained for at most :data:`MLP_ITER` L-BFGS iterations,
which takes seconds instead of the tens of seconds of scikit-learn's
default 2000 iterations.  The quick versions use :data:`QUICK_TRAIN`
samples and a smaller network.

Models are cached per process (the test suite runs every quick study in
one process), keyed by every setting.

Seeds: every figure study identifies its models from :data:`N_SEEDS` (full)
or :data:`N_SEEDS_QUICK` independent training records and fits (seeds
``ctx.seed + i``) and runs the same closed loops on each, so that its
verdicts compare the log10 tracking-error variance paired by seed, with the
standard deviation over seeds as the spread (the thesis shows one run).
Tolerances in log10 of the variance: :data:`TOL_BETTER` for "better",
:data:`TOL_SIGNIFICANT` for "significantly better", "very poor" and
"comparable" (a factor of 2).
"""

from __future__ import annotations

import functools
import time
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

import pwaopt as po
from pwaopt.control.closed_loop import ClosedLoopResult, closed_loop
from pwaopt.control import OneStepAhead

__all__ = [
    "N_SEEDS",
    "better_at_every_n",
    "faster",
    "N_SEEDS_QUICK",
    "ORDERS",
    "TOL_BETTER",
    "TOL_SIGNIFICANT",
    "identify",
    "no_consistent_share",
    "result_row",
    "run_controller",
    "tracking_figure",
    "training_data",
]

#: (na, nb) of the PWARX models, thesis (4.14), (4.18), (4.24), (3.46).
ORDERS: dict[str, tuple[int, int]] = {"nl1": (1, 1), "nl2": (2, 2), "nl3": (3, 3), "robot-arm": (2, 2)}
#: Training samples (Chapter 3) and in the quick version.
N_TRAIN = 4000
QUICK_TRAIN = 600
#: MLP classifier: hidden units and L-BFGS iterations (full, quick).
HIDDEN = (20,)
MLP_ITER = 500
QUICK_HIDDEN = (8,)
QUICK_MLP_ITER = 150
#: Input held before t = 0 in closed loop: the arm rests upright for r = pi.
U_INIT: dict[str, float] = {"robot-arm": float(np.pi)}
#: Identification seeds of the figure studies (full, quick); see the module notes.
N_SEEDS = 5
N_SEEDS_QUICK = 3
#: Tolerances of the verdicts, in log10 of the tracking-error variance.
TOL_BETTER = 0.1
TOL_SIGNIFICANT = float(np.log10(2.0))
#: Input bounds in closed loop: the training range, where the PWARX model is
#: valid (the thesis gives no bounds; outside it the model extrapolates and
#: NL1's Method III diverges).
U_BOUNDS: dict[str, tuple[float, float]] = {"nl1": (-2.0, 2.0), "nl2": (-2.2, 2.2), "nl3": (-2.5, 2.5)}


def training_data(name: str, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Excitation record of Chapter 3 for plant ``name``: ``(u, y)`` of ``n + 1`` samples."""
    plant = po.models.get(name)
    if name == "robot-arm":
        u = po.signals.reference_3_49(n + 1, random_state=seed)
    else:
        lo, hi = plant.default_input_range
        u = po.signals.uniform(n + 1, lo, hi, random_state=seed)
    return u, np.asarray(plant.simulate(u), dtype=float)


@functools.lru_cache(maxsize=64)
def identify(
    name: str,
    n_models: int,
    regressor: str,
    *,
    quick: bool,
    seed: int,
    classifier: str = "mlp",
) -> Any:
    """PWARX model of plant ``name`` with ``n_models`` submodels, identified as in Chapter 3.

    Parameters
    ----------
    name : str
        ``"nl1"``, ``"nl2"``, ``"nl3"`` or ``"robot-arm"``.
    n_models : int
        N.
    regressor : {"standard", "modified"}
        Classifier I or II.
    quick : bool
        Small training set and network.
    seed : int
        Seed of the excitation and of the fit.
    classifier : str, default "mlp"
        Classifier kind (``"logistic"`` gives polyhedral regions for the QP solver).
    """
    from pwaopt.pwarx import PWARX

    na, nb = ORDERS[name]
    u, y = training_data(name, QUICK_TRAIN if quick else N_TRAIN, seed)
    opts: dict[str, Any] = {}
    if classifier == "mlp":
        opts = {
            "hidden_layer_sizes": QUICK_HIDDEN if quick else HIDDEN,
            "max_iter": QUICK_MLP_ITER if quick else MLP_ITER,
        }
    elif classifier == "logistic":
        opts = {"C": 100.0}
    model = PWARX(
        n_models=n_models,
        na=na,
        nb=nb,
        method="lhm",
        classifier=classifier,
        regressor=regressor,
        method_options={"n_init": 3 if quick else 10},
        classifier_options=opts,
        random_state=seed, refinement="none",
    )
    with warnings.catch_warnings():
        # a classifier stopped at its iteration cap is still usable; the
        # setting is documented above
        warnings.simplefilter("ignore", po.exceptions.ConvergenceWarning)
        return model.fit(u, y)


def run_controller(
    name: str,
    model: Any,
    method: str,
    reference: np.ndarray,
    *,
    solver: str = "exact",
    lam: float = 0.0,
    **options: Any,
) -> ClosedLoopResult:
    """Closed loop of plant ``name`` under ``OneStepAhead(model, method, solver, lam)``.

    Inputs are bounded to :data:`U_BOUNDS` unless ``u_bounds`` is given.
    """
    plant = po.models.get(name)
    options.setdefault("u_bounds", U_BOUNDS.get(name))
    ctrl = OneStepAhead(model, method=method, solver=solver, lam=lam, **options)
    return closed_loop(plant, ctrl, reference, u_init=U_INIT.get(name, 0.0))


def no_consistent_share(
    name: str, model: Any, reference: np.ndarray, *, lam: float, y_values: Sequence[float] = (0.0,), n: int = 161
) -> float:
    """Share of targets for which Method III finds no consistent mode, for the model alone.

    For each output ``y(t)`` in ``y_values`` (with past inputs 0) and each of
    ``n`` targets r(t+1) spread over the range of ``reference``, Method III is
    stepped once (inputs bounded as in :func:`run_controller`) and it is
    recorded whether a mode's own law (4.10) made the classifier pick that
    mode.  This measures the gaps of the identified PWARX model's inverse,
    independently of the closed loop.
    """
    ctrl = OneStepAhead(model, method="III", lam=lam, u_bounds=U_BOUNDS.get(name))
    na, nb = ORDERS[name]
    targets = np.linspace(float(np.min(reference)), float(np.max(reference)), n)
    misses = total = 0
    for yv in y_values:
        for r in targets:
            ctrl.step(np.full(max(na, 1), float(yv)), np.zeros(max(nb - 1, 0)), float(r))
            misses += not ctrl.last_step.feasible
            total += 1
    return misses / total


def result_row(res: ClosedLoopResult, **labels: Any) -> dict[str, Any]:
    """Table row: labels, tracking-error variance, total and per-step controller time."""
    row = dict(labels)
    row["tracking error variance"] = res.tracking_error_variance()
    row["total s"] = res.total_seconds
    row["ms per step"] = 1e3 * res.mean_step_seconds
    row["fallback steps"] = res.n_infeasible
    return row


def tracking_figure(
    runs: Sequence[tuple[str, ClosedLoopResult]], title: str, *, ylabel: str = "y"
) -> Figure:
    """One panel per run: reference solid, plant output dashed (as the thesis's figures)."""
    fig = Figure(figsize=(7.0, 1.9 * len(runs) + 0.6))
    axes = fig.subplots(len(runs), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (label, res) in zip(axes, runs):
        t = np.arange(res.reference.size)
        ax.plot(t, res.reference, "-", color="k", lw=1.2, label="reference")
        ax.plot(t, res.y, "--", color="tab:red", lw=1.2, label="output")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{label}: error variance {res.tracking_error_variance():.3g}", fontsize=9)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t (samples)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


class Timer:
    """Wall-clock seconds of a block: ``with Timer() as t: ...; t.seconds``."""

    def __enter__(self) -> Timer:
        self._start = time.perf_counter()
        self.seconds = 0.0
        return self

    def __exit__(self, *exc: Any) -> None:
        self.seconds = time.perf_counter() - self._start


#: Thesis statements on computing time, as reference rows (section 4.4).
THESIS_TIMES: dict[str, list[dict[str, Any]]] = {
    "nl2": [
        {"method": "IV", "N": 8, "total s": 120.0,
         "source": "more than two minutes for 200 samples (MATLAB, Core 2 Duo 2.53 GHz)"},
        {"method": "V", "N": 8, "total s": 2.0, "source": "two seconds for 200 samples"},
    ],
    "nl3": [
        {"method": "IV", "N": 4, "total s": 180.0, "source": "more than three minutes"},
        {"method": "V", "N": 4, "total s": 2.0, "source": "two seconds"},
    ],
}


def log_variances(rows: Sequence[dict[str, Any]], method: str, n: int) -> np.ndarray:
    """log10 tracking-error variance of the per-seed rows of ``method`` and ``N = n``, in seed order."""
    return np.log10([r["tracking error variance"] for r in sorted(rows, key=lambda r: r["seed"])
                     if r["method"] == method and r["N"] == n])


def better_at_every_n(name: str, claim: str, rows: Sequence[dict[str, Any]], better: str, worse: str, n_seeds: int,
                      *, tolerance: float = TOL_SIGNIFICANT,
                      meaning: str = "'significantly': by more than a factor of 2") -> Any:
    """Verdict: method row ``better`` tracks better than ``worse`` at every N, paired by seed (log10 variance)."""
    from pwaopt.studies._framework import combine, compare

    ns = sorted({r["N"] for r in rows if r["method"] == better})
    return combine(name, claim, [
        compare(f"N={n}", f"{better} better than {worse} at N = {n}", log_variances(rows, better, n),
                log_variances(rows, worse, n), better="lower", tolerance=tolerance, labels=(better, worse),
                how="log10 tracking-error variance") for n in ns],
        how=f"log10 tracking-error variance of {better} minus {worse}, paired over {n_seeds} identification "
            f"seeds; {meaning}")


def faster(name: str, claim: str, rows: Sequence[dict[str, Any]], fast: str, slow: str, n: int) -> Any:
    """Timing verdict: ``fast`` takes at least 10 times less controller time per step than ``slow`` at N = n."""
    from pwaopt.studies._framework import compare

    def log_ms(method: str) -> np.ndarray:
        return np.log10([r["ms per step"] for r in sorted(rows, key=lambda r: r["seed"])
                         if r["method"] == method and r["N"] == n])

    return compare(name, claim, log_ms(slow), log_ms(fast), better="higher", tolerance=1.0, labels=(slow, fast),
                   timing=True, how=f"log10 ms per step of {slow} minus {fast}, paired by seed; 'much': a factor of 10")


def mean_rows(rows: Sequence[dict[str, Any]], labels: Sequence[str]) -> list[dict[str, Any]]:
    """One row per distinct ``labels`` of the per-seed ``rows``: means over seeds, and the log10 variance's spread."""
    out: list[dict[str, Any]] = []
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(r.get(c) for c in labels), []).append(r)
    for key, rs in groups.items():
        logv = np.log10([r["tracking error variance"] for r in rs])
        row = {c: v for c, v in zip(labels, key) if v is not None}
        row["tracking error variance"] = float(np.mean([r["tracking error variance"] for r in rs]))
        row["log10 variance"] = float(logv.mean())
        row["log10 variance std"] = float(np.std(logv, ddof=1)) if len(rs) > 1 else 0.0
        for c in ("total s", "ms per step", "fallback steps"):
            row[c] = float(np.mean([r[c] for r in rs]))
        row["seeds"] = len(rs)
        out.append(row)
    return out


def method_study(
    ctx: Any,
    *,
    name: str,
    method: str,
    figure: str,
    reference: np.ndarray,
    quick_reference: np.ndarray,
    n_models: Sequence[int],
    lam: float,
    contrast: str | None = None,
    thesis: str = "",
    fallback: str | None = None,
    fallback_contrast: Sequence[str] = (),
    claims: Callable[[list[dict[str, Any]], int], list[Any]] | None = None,
) -> Any:
    """Closed-loop tracking of plant ``name`` with one method for several N (Figs 4.1-4.8).

    Every seed's models (module notes) run ``method``; with ``contrast``, that
    method also runs on the same data (labelled ``"<contrast> (same data)"``: the same models, or for
    Method V against another the Classifier II model of the same record and seed).
    ``fallback`` is the controller's rule when Method III/IV finds no
    consistent mode (None: the controller's default); each rule in
    ``fallback_contrast`` adds a row of the same method with that rule (the
    figure shows ``fallback``).  ``claims(rows, n_seeds)`` computes the
    verdicts from the per-seed rows (:func:`log_variances`); the table shows
    their means over seeds (:func:`mean_rows`).
    """
    from pwaopt.studies import StudyResult

    ref = quick_reference if ctx.quick else reference
    ns = tuple(n_models)[:2] if ctx.quick else tuple(n_models)
    n_seeds = N_SEEDS_QUICK if ctx.quick else N_SEEDS
    regressor = "modified" if method == "V" else "standard"
    per_seed: list[dict[str, Any]] = []
    runs: list[tuple[str, ClosedLoopResult]] = []
    fb_opts: dict[str, Any] = {} if fallback is None else {"fallback": fallback}
    shares: dict[int, float] = {}
    for i in range(n_seeds):
        seed = ctx.seed + i
        for n in ns:
            model = identify(name, n, regressor, quick=ctx.quick, seed=seed)
            res = run_controller(name, model, method, ref, lam=lam, **fb_opts)
            per_seed.append(result_row(res, method=method, N=n, fallback=fallback, seed=seed))
            if i == 0:
                runs.append((f"Method {method}, N = {n}", res))
            for other in fallback_contrast:
                res_fb = run_controller(name, model, method, ref, lam=lam, fallback=other)
                per_seed.append(result_row(res_fb, method=f"{method} (fallback {other})", N=n, fallback=other,
                                           seed=seed))
            if method == "III" and i == 0:
                shares[n] = no_consistent_share(name, model, ref, lam=lam, y_values=(-2.0, 0.0, 2.0))
            if contrast is not None:
                other_model = model if (contrast == "V") == (regressor == "modified") else identify(
                    name, n, "modified" if contrast == "V" else "standard", quick=ctx.quick, seed=seed)
                res_c = run_controller(name, other_model, contrast, ref, lam=lam,
                                       **(fb_opts if contrast in ("III", "IV") else {}))
                per_seed.append(result_row(res_c, method=f"{contrast} (same data)", N=n, seed=seed))
    rows = mean_rows(per_seed, ["method", "N", "fallback"])
    fig = tracking_figure(runs, f"{figure}: {name.upper()}, Method {method}, seed {ctx.seed} "
                                "(solid: reference, dashed: output)")
    reference_rows = [r for r in THESIS_TIMES.get(name, []) if r["method"] == method]
    notes = [
        f"PWARX models: LHM + MLP classifier ({'Classifier II on x~(t)' if regressor == 'modified' else 'Classifier I on x(t)'}), "
        f"{QUICK_TRAIN if ctx.quick else N_TRAIN} training samples, na, nb = {ORDERS[name]}; lambda = {lam}; "
        f"{n_seeds} identification seeds from {ctx.seed} (new training record and fit each); the table gives "
        "means over the seeds, the figure the first seed.",
        "Tracking error variance of r(t) - y(t) for t >= 1; times are controller time only (this machine).",
        f"Inputs bounded to the training range {U_BOUNDS.get(name)} (the thesis gives no bounds).",
    ]
    if contrast is not None:
        notes.append(f"'{contrast} (same data)': Method {contrast} on the models of the same seed (Classifier "
                     f"{'II' if contrast == 'V' else 'I'}), for the thesis's comparison.")
    if "IV" in (method, contrast):
        notes.append(
            "Method IV solved exactly (solver='exact': global optimum of (4.12) per mode); "
            "the thesis used a general NLP solver, see bench-method-iv for IPOPT."
        )
    if shares:
        notes.append(
            f"Share of targets r(t+1) over the reference's range (y(t) = -2, 0, 2; seed {ctx.seed}) for which no "
            "mode's own law (4.10) makes the classifier pick that mode, i.e. Method III must fall back: "
            + ", ".join(f"N = {n}: {100 * v:.0f} %" for n, v in shares.items())
            + ". This is a property of the identified models (the PWARX map is discontinuous at region "
            "boundaries and a mode's region can be several u-intervals, so its inverse has gaps), not of "
            "the closed loop."
        )
    if reference_rows:
        notes.append("The thesis's times (reference rows) are MATLAB with a general NLP solver on a 2011 laptop; "
                     "they are shown, not compared.")
    if thesis:
        notes.append(f"Thesis: {thesis}")
    verdicts = claims(per_seed, n_seeds) if claims is not None else []
    return StudyResult(table=rows, reference=reference_rows, notes=notes, verdicts=verdicts, keys=["method", "N"],
                       figures={f"{figure.replace('.', '_').replace(' ', '_').lower()}.png": fig})
