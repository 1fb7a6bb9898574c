"""Shared settings and helpers of the predictive-control studies (mpc-nl2, mpc-nl3, mpc-motor, bench-mpc, stability).

Identification for predictive control (a choice of these studies, not the
thesis's): the plant is excited by a random walk that respects the
controller's input bounds and rate limit (:func:`walk`), so that the record
covers the closed loop's operating range, and identified by
``pwaopt.PWARX`` with its defaults (Classifier I, pairwise polyhedral
partition, joint refinement of partition and submodels; ``kind="pwarx"``).
The exact solvers use its polyhedral regions; the NLP solvers its
softmax-gated version at temperature :data:`TEMPERATURE` (close to the hard
model; at 1 the gate blurs the pairwise regions).

``kind="logistic"`` (the stability study, which needs few cells) starts from
``PWARX(method="lhm", classifier="logistic")`` and alternates a fixed number
of sweeps: relabel every regressor by the region the classifier assigns,
refit each submodel by least squares on its region, relabel by the smallest
error, refit the classifier -- the two-step procedure of chapter 3 iterated
so that the submodels fit the regions they are used in (with plain LHM labels
a logistic partition of NL2 gives a one-step Fit near 40 %).

Models are cached per process, keyed by every setting.
"""

from __future__ import annotations

import functools
import logging
import os
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

import pwaopt as po

__all__ = ["PLANTS", "MpcSetting", "Shadow", "identify", "run_row", "walk"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class MpcSetting:
    """Plant, orders and constraints of a predictive-control study."""

    plant: str
    na: int
    nb: int
    n_models: int
    u_bounds: tuple[float, float]
    rate_limit: float
    u_init: float = 0.0


#: The settings of the studies (bounds and rate limits that make one-step control struggle).
PLANTS: dict[str, MpcSetting] = {
    "nl2": MpcSetting("nl2", 2, 2, 4, (-1.5, 1.5), 0.5),
    "nl3": MpcSetting("nl3", 3, 3, 4, (-2.0, 2.0), 0.4),
    "dc-motor": MpcSetting("dc-motor", 1, 1, 2, (0.0, 5.0), 0.25),
}
#: Training samples (full, quick) and alternation sweeps (full, quick).
N_TRAIN = (4000, 800)
SWEEPS = (30, 10)
#: Softmax temperature of the smooth model the NLP solvers use.
TEMPERATURE = 0.05
#: Default fits that failed (the study then uses kind="logistic"), by identify's arguments -> error.
FAILED_FITS: dict[tuple, str] = {}


def walk(n: int, lo: float, hi: float, rate: float, seed: int) -> np.ndarray:
    """Random walk ``u(t) = clip(u(t-1) + U(-rate, rate), lo, hi)`` from 0, ``n`` samples."""
    rng = np.random.default_rng(seed)
    steps = rng.uniform(-rate, rate, n)
    u = np.empty(n)
    prev = 0.0
    for t in range(n):
        prev = min(hi, max(lo, prev + steps[t]))
        u[t] = prev
    return u


@functools.lru_cache(maxsize=32)
def identify(name: str, n_models: int, regressor: str, *, quick: bool, seed: int, kind: str = "pwarx") -> Any:
    """Polyhedral PWARX model of plant ``name`` for predictive control (module docstring)."""
    from pwaopt.classifiers import get as get_classifier

    st = PLANTS[name]
    plant = po.models.get(name)
    n = N_TRAIN[1] if quick else N_TRAIN[0]
    u = walk(n + 1, st.u_bounds[0], st.u_bounds[1], st.rate_limit, seed)
    y = np.asarray(plant.simulate(u), dtype=float)
    if kind == "pwarx":
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", po.exceptions.ConvergenceWarning)
                return po.PWARX(n_models=n_models, na=st.na, nb=st.nb, regressor=regressor,
                                random_state=seed).fit(u, y)
        except po.exceptions.SolverError as exc:  # the partition's LPs can fail; the logistic form always fits
            logger.warning("PWARX(n_models=%d) of %s failed (%s): using kind='logistic'", n_models, name, exc)
            FAILED_FITS[(name, n_models, regressor, quick, seed)] = str(exc)
            kind = "logistic"
    if kind != "logistic":
        raise ValueError(f"kind must be 'pwarx' or 'logistic', got {kind!r}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", po.exceptions.ConvergenceWarning)
        start = po.PWARX(n_models=n_models, na=st.na, nb=st.nb, method="lhm", classifier="logistic",
                         regressor=regressor, classifier_options={"C": 100.0},
                         method_options={"n_init": 2 if quick else 5}, random_state=seed).fit(u, y)
        reg = po.arx_regressors(u, y, st.na, st.nb)
        X, Y = reg.X, reg.Y
        Phi = np.column_stack((X, np.ones(X.shape[0])))
        ci = start.regressor_layout.classifier_index
        theta, clf = start.theta_.copy(), start.classifier_
        for _ in range(SWEEPS[1] if quick else SWEEPS[0]):
            lab = clf.predict(X[:, ci])
            for s in range(n_models):
                idx = lab == s
                if idx.sum() > Phi.shape[1] + 2:
                    theta[s] = np.linalg.lstsq(Phi[idx], Y[idx], rcond=None)[0]
            lab = np.argmin((Phi @ theta.T - Y[:, None]) ** 2, axis=1)
            clf = get_classifier("logistic", C=100.0, random_state=seed).fit(X[:, ci], lab, n_classes=n_models)
    return po.PWARX.from_parts(theta, clf, st.na, st.nb, regressor, random_state=seed)


class Shadow:
    """Steps a leading controller (whose input is applied) and shadow controllers on the same histories.

    ``log[name]`` collects, per step, the shadow's ``last_step`` and its wall-clock seconds.
    """

    def __init__(self, lead: Any, shadows: dict[str, Any]) -> None:
        self.lead, self.shadows = lead, shadows
        self.history_length = max([lead.history_length] + [c.history_length for c in shadows.values()])
        self.reset()

    def reset(self) -> None:
        self.lead.reset()
        for c in self.shadows.values():
            c.reset()
        self.log: dict[str, list[tuple[Any, float]]] = {k: [] for k in self.shadows}
        self.lead_log: list[tuple[Any, float]] = []
        self.inputs: list[tuple[np.ndarray, np.ndarray, Any]] = []

    @property
    def last_step(self) -> Any:
        return self.lead.last_step

    def step(self, y: np.ndarray, u: np.ndarray, r: Any) -> Any:
        t0 = time.perf_counter()
        out = self.lead.step(y, u, r)
        self.lead_log.append((self.lead.last_step, time.perf_counter() - t0))
        self.inputs.append((np.array(y, dtype=float), np.array(u, dtype=float), r))
        for name, c in self.shadows.items():
            t0 = time.perf_counter()
            c.step(y, u, r)
            self.log[name].append((c.last_step, time.perf_counter() - t0))
        return out


def run_row(plant: Any, ctrl: Any, ref: np.ndarray, u_init: float, **labels: Any) -> tuple[dict[str, Any], Any]:
    """Closed loop of ``ctrl`` on ``plant``: the table row and the result."""
    from pwaopt.control import closed_loop

    res = closed_loop(plant, ctrl, ref, u_init=u_init)
    row = dict(labels)
    row["tracking error variance"] = res.tracking_error_variance()
    row["ms per step"] = 1e3 * res.mean_step_seconds
    row["median ms"] = 1e3 * float(np.median(res.step_seconds))
    row["fallback steps"] = res.n_infeasible
    return row, res


def load_note() -> str:
    """The machine's load when the run ended (timings are wall clock, shared cores)."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"Times are wall clock on this machine ({os.cpu_count()} cores, 1-min load average {load:.1f} at the "
            "end of the run).")


def check_names(names: Sequence[str]) -> None:
    """Raise ValueError for a plant without a setting."""
    for n in names:
        if n not in PLANTS:
            raise ValueError(f"no predictive-control setting for plant {n!r}; known: {', '.join(PLANTS)}")


#: Solvers of the tracking studies; Bonmin ("miqp") only up to this horizon (its time grows fastest).
TRACKING_SOLVERS: tuple[str, ...] = ("enumerate", "milp", "miqp", "fatrop", "sqp", "ipopt")
MIQP_MAX_HORIZON = 5
#: Seconds per step allowed to the mixed-integer solvers (a time-out without incumbent falls back, flagged).
MI_TIME_LIMIT = 2.0


def tracking_study(
    ctx: Any,
    name: str,
    *,
    reference: np.ndarray,
    horizons: Sequence[int],
    quick_horizons: Sequence[int],
    quick_solvers: Sequence[str],
    oracle_solver: str = "ipopt",
    regressor: str = "standard",
) -> tuple[list[dict[str, Any]], dict[str, Any], list[tuple[str, Any]]]:
    """Closed-loop rows of Method IV (H = 1), every solver at every horizon, and the oracle NMPC.

    Returns ``(rows, summary, runs)``: the table, the numbers the notes cite
    (variances by label) and the closed-loop results for the figure.
    """
    from pwaopt.control import OneStepAhead
    from pwaopt.control.predictive import PredictiveControl
    from pwaopt.control.shooting import OracleNMPC

    st = PLANTS[name]
    plant = po.models.get(name)
    model = identify(name, st.n_models, regressor, quick=ctx.quick, seed=ctx.seed)
    hs = tuple(quick_horizons) if ctx.quick else tuple(horizons)
    solvers = tuple(quick_solvers) if ctx.quick else TRACKING_SOLVERS
    bounds = {"u_bounds": st.u_bounds, "rate_limit": st.rate_limit}
    rows: list[dict[str, Any]] = []
    runs: list[tuple[str, Any]] = []
    summary: dict[str, Any] = {"var": {}, "ms": {}}
    method = "IV" if regressor == "standard" else "V"
    iv = OneStepAhead(model, method=method, solver="exact", **bounds)
    row, res = run_row(plant, iv, reference, st.u_init, controller=f"Method {method} (one step)", solver="exact",
                       H=1)
    rows.append(row)
    runs.append((f"Method {method}", res))
    summary["var"]["IV"] = row["tracking error variance"]
    for H in hs:
        for solver in solvers:
            if solver == "miqp" and H > MIQP_MAX_HORIZON:
                continue
            limit = {"time_limit": MI_TIME_LIMIT} if solver in ("milp", "miqp") else {}
            if solver in ("ipopt", "fatrop", "sqp"):
                limit = {"temperature": TEMPERATURE}
            ctrl = PredictiveControl(model, horizon=H, solver=solver, preview=reference, **limit, **bounds)
            row, res = run_row(plant, ctrl, reference, st.u_init, controller="PredictiveControl", solver=solver, H=H)
            rows.append(row)
            summary["var"][(solver, H)] = row["tracking error variance"]
            summary["ms"][(solver, H)] = row["ms per step"]
            if H == max(hs) and solver == solvers[0]:
                runs.append((f"H = {H}, {solver}", res))
        oracle = OracleNMPC(plant, horizon=H, solver=oracle_solver, preview=reference,
                            u_init=st.u_init, **bounds)
        row, res = run_row(plant, oracle, reference, st.u_init, controller="oracle NMPC (true plant)",
                           solver=oracle_solver, H=H)
        rows.append(row)
        summary["var"][("oracle", H)] = row["tracking error variance"]
        if H == max(hs):
            runs.append((f"oracle NMPC, H = {H}", res))
    summary["model"] = model
    return rows, summary, runs


def tracking_verdicts(summary: dict[str, Any], H: int, exact: str = "enumerate") -> tuple[list[Any], list[str]]:
    """Verdicts of issue 13 from the run's variances: H beats Method IV 2x, and comes within 20 % of the oracle."""
    from pwaopt.studies._framework import check

    var = summary["var"]
    if (exact, H) not in var or ("oracle", H) not in var:
        return [], []
    v_iv, v_h, v_o = var["IV"], var[(exact, H)], var[("oracle", H)]
    ratio_iv = v_iv / v_h if v_h > 0 else float("inf")
    ratio_o = v_h / v_o if v_o > 0 else float("inf")
    verdicts = [
        check("H = 5 halves Method IV's variance", f"H = {H} ({exact}) reduces the tracking error variance at "
              "least 2x below Method IV's", ratio_iv, bound=2.0, sense=">=", tolerance=0.0, source="study",
              how="variance of Method IV / variance at H = 5, one closed loop"),
        check("H = 5 within 20 % of the oracle", f"H = {H} ({exact}) comes within 20 % of the oracle NMPC's "
              "tracking error variance", ratio_o, bound=1.2, sense="<=", tolerance=0.0, source="study",
              how="variance at H = 5 / variance of the oracle NMPC at H = 5, one closed loop each"),
    ]
    notes = [(f"Tracking error variance: Method IV {v_iv:.4g}, H = {H} ({exact}) {v_h:.4g}, oracle NMPC {v_o:.4g}: "
             f"Method IV / H = {H} = {ratio_iv:.3g}, H = {H} / oracle = {ratio_o:.3g}.")]
    return verdicts, notes
