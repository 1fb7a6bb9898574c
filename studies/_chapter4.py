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
"""

from __future__ import annotations

import functools
import time
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

import pwaopt as po
from pwaopt.control.closed_loop import ClosedLoopResult, closed_loop
from pwaopt.control import OneStepAhead

__all__ = [
    "ORDERS",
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
        random_state=seed,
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
    contrast: bool = True,
    thesis: str = "",
    fallback: str | None = None,
    fallback_contrast: Sequence[str] = (),
) -> Any:
    """Closed-loop tracking of plant ``name`` with one method for several N (Figs 4.1-4.8).

    With ``contrast``, Method I on the same models is run too (cheap), so
    that each table shows the thesis's ordering.  ``fallback`` is the
    controller's rule when Method III/IV finds no consistent mode (None: the
    controller's default); each rule in ``fallback_contrast`` adds a row of
    the same method with that rule (the figure shows ``fallback``).
    """
    from pwaopt.studies import StudyResult

    ref = quick_reference if ctx.quick else reference
    ns = tuple(n_models)[:2] if ctx.quick else tuple(n_models)
    regressor = "modified" if method == "V" else "standard"
    rows: list[dict[str, Any]] = []
    runs: list[tuple[str, ClosedLoopResult]] = []
    fb_opts: dict[str, Any] = {} if fallback is None else {"fallback": fallback}
    fb_label: dict[str, Any] = {} if fallback is None else {"fallback": fallback}
    shares: dict[int, float] = {}
    for n in ns:
        model = identify(name, n, regressor, quick=ctx.quick, seed=ctx.seed)
        res = run_controller(name, model, method, ref, lam=lam, **fb_opts)
        rows.append(result_row(res, method=method, N=n, **fb_label))
        runs.append((f"Method {method}, N = {n}", res))
        for other in fallback_contrast:
            res_fb = run_controller(name, model, method, ref, lam=lam, fallback=other)
            rows.append(result_row(res_fb, method=method, N=n, fallback=other))
        if method == "III":
            shares[n] = no_consistent_share(name, model, ref, lam=lam, y_values=(-2.0, 0.0, 2.0))
        if contrast and method != "I":
            res_i = run_controller(name, model, "I", ref, lam=lam)
            rows.append(result_row(res_i, method="I (same model)", N=n))
    fig = tracking_figure(runs, f"{figure}: {name.upper()}, Method {method} (solid: reference, dashed: output)")
    reference_rows = [r for r in THESIS_TIMES.get(name, []) if r["method"] == method]
    notes = [
        f"PWARX models: LHM + MLP classifier ({'Classifier II on x~(t)' if regressor == 'modified' else 'Classifier I on x(t)'}), "
        f"{QUICK_TRAIN if ctx.quick else N_TRAIN} training samples, na, nb = {ORDERS[name]}; lambda = {lam}.",
        "Tracking error variance of r(t) - y(t) for t >= 1; times are controller time only (this machine).",
        f"Inputs bounded to the training range {U_BOUNDS.get(name)} (the thesis gives no bounds).",
    ]
    if method == "IV":
        notes.append(
            "Method IV solved exactly (solver='exact': global optimum of (4.12) per mode); "
            "the thesis used a general NLP solver, see bench-method-iv for IPOPT."
        )
    if shares:
        notes.append(
            "Share of targets r(t+1) over the reference's range (y(t) = -2, 0, 2) for which no mode's "
            "own law (4.10) makes the classifier pick that mode, i.e. Method III must fall back: "
            + ", ".join(f"N = {n}: {100 * v:.0f} %" for n, v in shares.items())
            + ". This is a property of the identified models (the PWARX map is discontinuous at region "
            "boundaries and a mode's region can be several u-intervals, so its inverse has gaps), not of "
            "the closed loop."
        )
    if thesis:
        notes.append(f"Thesis: {thesis}")
    return StudyResult(table=rows, reference=reference_rows, figures={f"{figure.replace('.', '_').replace(' ', '_').lower()}.png": fig}, notes=notes)
