"""Choice of the number of submodels and of the orders of a PWARX model.

The thesis leaves open "how best to determine the optimal number of affine
subsystems in a PWARX model as well as the order of these subsystems"
(section 6.2, item 6).  :func:`select_order` answers it empirically, the
way the thesis compares models in Tables 3.5-3.10: fit a :class:`PWARX`
for every combination of N, na, nb (and, optionally, classifier sizes) on
estimation data, score every model by its Fit (3.27) on separate
validation data, one step ahead or in free run, and keep the best, or the
most parsimonious model within ``tolerance`` percentage points of the best.

``criterion="simulation"`` scores each candidate by the Fit of its free run
on the held-out record, started from that record's first ``max(na, nb)``
measured outputs and scored over the samples after them (the hard model's
own free run, :meth:`PWARX.score` with ``kind="simulation"``); a candidate
whose free run diverges scores ``-inf`` and is never chosen.

``criterion="product"`` (pwaopt 0.3, issue 12) scores each candidate by
``100 - sqrt((100 - Fit_one_step) (100 - Fit_simulation))`` on the held-out
record, which orders candidates of the same orders (scored over the same
samples) as the product of their held-out one-step and free-run mean
squared errors does (there ``100 - Fit`` is proportional to the root mean
squared error), the rule of
:func:`~pwaopt.pwarx.hard.refine_hard`'s one-step guard: when no candidate
can track the held-out record in free run, the free-run error alone rewards
a model that is damped towards the record's mean, and the one-step error
shows that at once.  A diverging free run still scores ``-inf``.  It is a
geometric mean of the two errors: a near-perfect one-step Fit (noiseless
data) pulls the score up even where the free run is poor, so it ranks
candidates rather than saying how well any of them simulates.

``pwarx_grid`` sweeps whole PWARX settings as well (partition families, a
refinement or none, methods), each entry overriding the shared parameters;
:data:`PARTITION_GRID` holds the library's three partition families: the
defaults' convex polyhedral regions refined jointly, the thesis's MLP
regions in two steps, and three convex pieces per mode refined jointly
(non-convex modes, still polyhedral).  Why: on systems whose regions are
polyhedra the defaults recover them (``pwaopt study pwa-regions``), while
on the smooth nonlinear systems 2 and 3 of the thesis (N = 4, four- and
six-dimensional regressors) the MLP's non-convex regions simulate the
thesis's test input better.  On NL3 the MLP's test free-run Fit averages
30.6 % over seeds 0-4 (seen when the pieces family was added), against
29.1 % for the pieces and -8.4 % for the defaults.  Over the unseen seeds 5-9
it averages 31.2 %, against -5.0 % and 5.4 % (``pwaopt study
refine-nl3``; docs/investigations.md, "2026-12-21 partition selection",
"a polyhedral family that simulates NL3" and "2026-12-22 partition
selection on unseen seeds").  On NL3 neither the last-30 % nor the
both-ends product score predicted which family simulates the test input
best: they picked it on 2 and on 1 of the 5 unseen seeds.

``holdout="both-ends"`` (2026-12-22) scores every case twice, fitted on
the first 1 - ``val_fraction`` of the record and scored on the rest, and
fitted on the last 1 - ``val_fraction`` and scored on the first part, and
ranks by the means of the two splits' scores (a diverging free run in either
split makes the mean ``-inf``).  It costs two fits per case.  It would halve
the variance of a held-out score if the two splits' errors were independent,
but with ``val_fraction=0.3`` the two fits share 40 % of the record.
Only the two ends, since a PWARX model is fitted on one contiguous record.
It was written for NL3, where one held-out record separated the partition
families by less than moving its start by 200 samples changed them, and it
did not help there.  On seeds 5-9 it picked the family that simulates the
test input best on 1 of 5 seeds, against 2 of 5 for the last 30 %.  On NL2
both chose the best family on all 5 (docs/investigations.md, "2026-12-22
partition selection on unseen seeds").

Protocol history: the product criterion was chosen on 2026-12-21 after
seeing, for NL2 and NL3 (seeds 0-4), the held-out free-run and one-step
Fits of both partition families and their free-run Fits on the thesis test
input: the held-out free-run Fit alone preferred the defaults on NL3,
whose uniform-input records neither family can follow in free run (held-out
free-run Fit 1.5-19 %), while the MLP simulated the test input better; the
product is the rule the project had already fixed for refine_hard.  The
third family was added the same day after its test-input Fits on NL2 and
NL3 (seeds 0-4) had been seen, and checked on the polyhedral systems of
``pwa-regions`` (docs/investigations.md).
"""

from __future__ import annotations

import itertools
import logging
import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pwaopt._validation import (
    as_generator,
    as_signal,
    check_choice,
    check_int,
    check_real,
)
from pwaopt.exceptions import ConvergenceWarning, DataError, SolverError
from pwaopt.progress import progress
from pwaopt.pwarx.estimator import DEFAULT_CLASSIFIER, PWARX, SCORE_KINDS
from pwaopt.pwarx.layout import regressor_layout

__all__ = ["CRITERIA", "HOLDOUTS", "PARTITION_GRID", "OrderSelection", "product_fit", "select_order"]

#: Selection criteria of :func:`select_order` (module docstring).
CRITERIA: tuple[str, ...] = (*SCORE_KINDS, "product")
#: The table column each criterion chooses by.
_COLUMNS = {"one-step": "fit_one_step", "simulation": "fit_simulation", "product": "fit_product"}
#: The score columns of a row, each the mean over the splits.
_SCORE_KEYS = ("fit_estimation", "fit_one_step", "fit_simulation", "fit_product")
#: Held-out parts of the estimation record when no validation record is given (module docstring).
HOLDOUTS: tuple[str, ...] = ("last", "both-ends")
#: The library's partition families, as a ``pwarx_grid`` (module docstring): the defaults'
#: polyhedral regions with the joint refinement, the thesis's MLP regions in two steps, and three
#: convex pieces per mode with the joint refinement (non-convex modes, still polyhedral).
PARTITION_GRID: tuple[dict[str, Any], ...] = (
    {}, {"classifier": "mlp", "refinement": "none"}, {"classifier": "pairwise", "classifier_options": {"pieces": 3}},
)

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class OrderSelection:
    """Result of :func:`select_order`.

    Attributes
    ----------
    table : list of dict
        One row per case: ``n_models``, ``na``, ``nb``, ``classifier_options``
        (when swept), ``settings`` (the ``pwarx_grid`` entry, when swept),
        ``n_params`` (N times the length of phi),
        ``fit_estimation`` (one-step Fit on the estimation data),
        ``fit_one_step``, ``fit_simulation`` and ``fit_product`` (validation
        Fit, %, and the product criterion of the module docstring; with
        ``holdout="both-ends"`` each the mean over the two splits, whose own
        scores are under ``splits``), ``seconds`` and ``error`` (the message
        when the fit failed, else ``None``).
    best : dict
        The chosen row.
    model : PWARX
        The chosen model, fitted on the estimation data (refitted with the
        same seed, so it is the model that was scored); with
        ``holdout="both-ends"`` fitted on the whole record (each split
        scored a model fitted on part of it).
    kind : str
        The criterion: ``"one-step"``, ``"simulation"`` or ``"product"``
        (the ``criterion`` argument of :func:`select_order`).
    tolerance : float
        Parsimony tolerance used, in percentage points.
    seconds : float
        Wall time of the whole selection.
    """

    table: list[dict[str, Any]]
    best: dict[str, Any]
    model: PWARX
    kind: str
    tolerance: float = 0.0
    seconds: float = 0.0
    notes: list[str] = field(default_factory=list)

    @property
    def criterion(self) -> str:
        """Name of the table column used for the choice."""
        return _COLUMNS[self.kind]


def _as_int_list(values: int | Iterable[int], name: str, minimum: int) -> list[int]:
    if isinstance(values, np.ndarray) and values.ndim == 0:
        values = values.item()
    if isinstance(values, (int, np.integer)):
        items = [values]
    elif isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise TypeError(f"{name} must be an int or an iterable of ints, got {type(values).__name__}")
    else:
        items = list(values)
    if not items:
        raise ValueError(f"{name} must hold at least one value")
    return [check_int(v, name, minimum=minimum) for v in items]


def _check_classifier_options(probe: PWARX, params: Mapping[str, Any]) -> None:
    """Fit ``probe``'s classifier on four points, so that options only its fit checks (scikit-learn's)
    fail before any case is fitted, as a ValueError or TypeError naming them."""
    clf = probe._make_classifier(0)
    Z = np.repeat(np.arange(4.0)[:, None], 2, axis=1)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            clf.fit(Z, np.array([0, 0, 1, 1]), 2)
    except (TypeError, ValueError) as exc:
        kind = ValueError if isinstance(exc, ValueError) else TypeError
        raise kind(f"classifier {params.get('classifier')!r} with options {params.get('classifier_options')!r}: "
                   f"{exc}") from None


def product_fit(one_step: float, simulation: float) -> float:
    """The product criterion (module docstring): ``100 - sqrt((100 - one_step) (100 - simulation))``.

    Parameters
    ----------
    one_step, simulation : float
        Held-out one-step and free-run Fit (3.27), %; ``-inf`` for a
        diverging free run.

    Returns
    -------
    float
        A Fit-like score in %: ``-inf`` when either Fit is ``-inf``, NaN when
        either is NaN, and equal to both Fits when they are equal.
    """
    if np.isnan(one_step) or np.isnan(simulation):
        return float("nan")
    if -np.inf in (one_step, simulation):
        return -np.inf
    return float(100.0 - np.sqrt((100.0 - one_step) * (100.0 - simulation)))


def _grid_entries(pwarx_grid: Sequence[Mapping[str, Any]] | None) -> list[dict[str, Any] | None]:
    """The ``pwarx_grid`` entries as dicts (``[None]`` without a grid), checked."""
    if pwarx_grid is None:
        return [None]
    if isinstance(pwarx_grid, Mapping) or isinstance(pwarx_grid, str):
        raise TypeError(f"pwarx_grid must be a sequence of mappings (one per setting), got {type(pwarx_grid).__name__}")
    entries = list(pwarx_grid)
    if not entries:
        raise ValueError("pwarx_grid must hold at least one entry")
    for i, entry in enumerate(entries):
        if not isinstance(entry, Mapping):
            raise TypeError(f"pwarx_grid[{i}] must be a mapping of PWARX parameters, got {entry!r}")
        reserved = sorted(set(entry) & {"n_models", "na", "nb", "random_state"})
        if reserved:
            raise ValueError(f"pwarx_grid entries may not set {', '.join(reserved)}: sweep them with the "
                             "arguments of the same names (random_state is shared)")
    return [dict(e) for e in entries]


def _scores(model: PWARX, u: np.ndarray, y: np.ndarray, u_val: np.ndarray, y_val: np.ndarray) -> dict[str, float]:
    """One split's scores of a fitted model: estimation and held-out Fits and the product criterion."""
    one_step = model.score(u_val, y_val, kind="one-step")
    simulation = model.score(u_val, y_val, kind="simulation")
    return {"fit_estimation": model.score(u, y, kind="one-step"), "fit_one_step": one_step,
            "fit_simulation": simulation, "fit_product": product_fit(one_step, simulation)}


def _fit_case(case: dict[str, Any], u: np.ndarray, y: np.ndarray) -> PWARX:
    """The case's PWARX model fitted on ``(u, y)`` with the shared seed."""
    with warnings.catch_warnings():
        if case["quiet"]:
            warnings.simplefilter("ignore", ConvergenceWarning)
        return PWARX(
            n_models=case["n_models"], na=case["na"], nb=case["nb"], random_state=case["seed"], **case["params"],
        ).fit(u, y)


def _same(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    """Whether two cases' PWARX parameters are equal (False where a value cannot say, e.g. an array)."""
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False


def _run_case(case: dict[str, Any]) -> dict[str, Any]:
    """Fit and score one configuration on every split (a top-level function, so joblib can send it)."""
    row = {k: case[k] for k in ("n_models", "na", "nb")}
    if case["sweep_classifier"]:
        row["classifier_options"] = dict(case["params"]["classifier_options"] or {})
    if case["settings"] is not None:
        row["settings"] = dict(case["settings"])
    start = time.perf_counter()
    where = ""  # which split failed, when there are two
    try:
        layout = regressor_layout(case["na"], case["nb"], case["n_u"], case["params"]["regressor"])
        row["n_params"] = case["n_models"] * layout.n_phi
        per_split = []
        for i, (u, y, uv, yv) in enumerate(case["splits"]):
            if len(case["splits"]) > 1:
                where = f"split {i + 1} of {len(case['splits'])} (scored on its {'last' if i == 0 else 'first'} samples): "
            per_split.append(_scores(_fit_case(case, u, y), u, y, uv, yv))
        row.update({k: float(np.mean([s[k] for s in per_split])) for k in _SCORE_KEYS})
        if len(per_split) > 1:
            row["splits"] = per_split
        row["error"] = None
    except (ValueError, np.linalg.LinAlgError, SolverError) as exc:  # DataError, RankDeficientError, a failed LP, ...
        row.setdefault("n_params", None)
        row.update(dict.fromkeys(_SCORE_KEYS, np.nan), error=f"{type(exc).__name__}: {where}{exc}")
    row["seconds"] = time.perf_counter() - start
    return row


def _splits(U: np.ndarray, Y: np.ndarray, u_val: Any, y_val: Any, val_fraction: float, holdout: str,
            notes: list[str]) -> tuple[list[tuple[np.ndarray, ...]], tuple[np.ndarray, np.ndarray]]:
    """The (fit u, fit y, held-out u, held-out y) splits and the record the chosen model is fitted on (y 1-D)."""
    if (u_val is None) != (y_val is None):
        raise ValueError("give both u_val and y_val, or neither")
    if u_val is not None:
        if holdout != "last":
            raise ValueError(f"holdout={holdout!r} splits the estimation record: it cannot be used with u_val, y_val")
        Uv = as_signal(u_val, "u_val")
        Yv = as_signal(y_val, "y_val")
        if Uv.shape[0] != Yv.shape[0] or Uv.shape[1] != U.shape[1] or Yv.shape[1] != 1:
            raise DataError(
                f"u_val and y_val must match u and y in columns and each other in rows, got "
                f"{Uv.shape} and {Yv.shape}"
            )
        return [(U, Y[:, 0], Uv, Yv[:, 0])], (U, Y[:, 0])
    Y = Y[:, 0]
    val_fraction = check_real(val_fraction, "val_fraction", minimum=0.0, strict=True)
    if val_fraction >= 1.0:
        raise ValueError(f"val_fraction must be < 1, got {val_fraction}")
    T = U.shape[0]
    n_val = int(round(val_fraction * T))
    if n_val < 2 or T - n_val < 2:
        raise DataError(f"a record of {T} samples is too short to hold out {val_fraction:.0%}")
    last = (U[:-n_val], Y[:-n_val], U[-n_val:], Y[-n_val:])
    if holdout == "last":
        notes.append(f"validation: the last {n_val} of {T} samples")
        return [last], (last[0], last[1])
    first = (U[n_val:], Y[n_val:], U[:n_val], Y[:n_val])
    notes.append(f"validation: the last and the first {n_val} of {T} samples, each held out from a fit on the "
                 f"rest, scores averaged; the chosen model fitted on all {T}")
    return [last, first], (U, Y)


def select_order(
    u: Any,
    y: Any,
    u_val: Any = None,
    y_val: Any = None,
    *,
    n_models: int | Iterable[int] = (1, 2, 4),
    na: int | Iterable[int] = (1, 2, 3),
    nb: int | Iterable[int] = (1, 2, 3),
    classifier_grid: Sequence[Mapping[str, Any]] | None = None,
    pwarx_grid: Sequence[Mapping[str, Any]] | None = None,
    criterion: str = "one-step",
    tolerance: float = 0.0,
    val_fraction: float = 0.3,
    holdout: str = "last",
    method: str = "lhm",
    classifier: str = DEFAULT_CLASSIFIER,
    regressor: str = "standard",
    method_options: Mapping[str, Any] | None = None,
    classifier_options: Mapping[str, Any] | None = None,
    output_limits: tuple[float | None, float | None] | None = None,
    refinement: str = "joint",
    refinement_options: Mapping[str, Any] | None = None,
    quiet: bool = True,
    random_state: Any = None,
    n_jobs: int | None = None,
    kind: str | None = None,
) -> OrderSelection:
    """Choose N, na, nb (and classifier sizes, and whole PWARX settings) of a PWARX model by validation Fit.

    Parameters
    ----------
    u, y : array_like
        Estimation record (input ``(T,)`` or ``(T, n_u)``, single output).
    u_val, y_val : array_like, optional
        Validation record.  If omitted, the last ``val_fraction`` of the
        estimation record is held out for validation (and not used to fit).
    n_models, na, nb : int or iterable of int
        Values to sweep (all combinations).  ``na``/``nb`` count terms
        (pwaopt's convention, the thesis's n_a + 1, n_b + 1).
    classifier_grid : sequence of dict, optional
        Classifier hyperparameters to sweep as well, each merged over
        ``classifier_options`` (e.g. ``[{"hidden_layer_sizes": (10,)},
        {"hidden_layer_sizes": (30,)}]``).
    pwarx_grid : sequence of dict, optional
        Whole PWARX settings to sweep as well, each a mapping of
        :class:`PWARX` parameters (other than ``n_models``, ``na``, ``nb``,
        ``random_state``) that override the shared ones for that case, e.g.
        :data:`PARTITION_GRID` (``{}`` is the shared settings themselves).  An
        entry that sets ``classifier`` or ``classifier_options`` uses its own
        options only (``None`` if it gives none), not ``classifier_options``
        nor ``classifier_grid``, which belong to the shared classifier.
    criterion : {"one-step", "simulation", "product"}, default "one-step"
        Validation criterion: one-step-ahead Fit, free-run Fit of the hard
        model on the held-out record, which rewards models that simulate
        well (on Cascaded Tanks the plain two steps do not: the ``tanks`` study), or the product of both errors
        (module docstring).
    tolerance : float, default 0.0
        Parsimony: among the cases whose criterion is within ``tolerance``
        percentage points of the best, the one with the fewest parameters
        (then the best criterion) is chosen.  0 keeps the best.
    val_fraction : float, default 0.3
        Share of the record held out when no validation record is given.
    holdout : {"last", "both-ends"}, default "last"
        Without a validation record: hold out the last ``val_fraction`` of
        the record, or (``"both-ends"``) the last and, in a second fit of
        every case on the rest, the first ``val_fraction``, each row's
        scores being the means over the two splits (module docstring).
        Not with ``u_val``, ``y_val``.
    method, classifier, regressor, method_options, classifier_options, output_limits, refinement, refinement_options
        Passed to every :class:`PWARX` (defaults: those of :class:`PWARX`).
    quiet : bool, default True
        Silence ``ConvergenceWarning`` inside the sweep (approximations of
        nonlinear systems rarely converge exactly; the table shows the Fit).
    random_state : int, Generator or None
        One seed, drawn once and shared by every case (common random
        numbers make the comparison fairer, and the result does not depend
        on ``n_jobs``).
    n_jobs : int, optional
        Number of joblib processes for the cases; ``None`` or 1 runs them in turn.
    kind : {"one-step", "simulation", "product"}, optional
        Deprecated name of ``criterion`` (pwaopt 0.1); a ``DeprecationWarning``.

    Returns
    -------
    OrderSelection

    Raises
    ------
    DataError
        On bad data, or when no case could be fitted.
    ValueError, TypeError
        On bad option values, before any case is fitted (also those of a
        ``pwarx_grid`` entry and its classifier's options).
    """
    start = time.perf_counter()
    if kind is not None:
        warnings.warn("select_order(kind=...) is deprecated: use criterion=...", DeprecationWarning, stacklevel=2)
        criterion = kind
    kind = check_choice(criterion, "criterion", CRITERIA)
    tolerance = check_real(tolerance, "tolerance", minimum=0.0)
    U = as_signal(u, "u")
    Y = as_signal(y, "y")
    if U.shape[0] != Y.shape[0]:
        raise DataError(f"u and y must have the same number of rows: u has {U.shape[0]}, y has {Y.shape[0]}")
    if Y.shape[1] != 1:
        raise DataError(f"y must have one output column, got shape {Y.shape}")
    notes: list[str] = []
    holdout = check_choice(holdout, "holdout", HOLDOUTS)
    splits, (U_final, Y_final) = _splits(U, Y, u_val, y_val, val_fraction, holdout, notes)
    Ns = _as_int_list(n_models, "n_models", 1)
    nas = _as_int_list(na, "na", 0)
    nbs = _as_int_list(nb, "nb", 0)
    base_clf = dict(classifier_options or {})
    if classifier_grid is not None and not all(isinstance(g, Mapping) for g in classifier_grid):
        raise TypeError("classifier_grid must be a sequence of dicts of classifier options")
    grid = [dict(base_clf)] if classifier_grid is None else [{**base_clf, **dict(g)} for g in classifier_grid]
    if not grid:
        raise ValueError("classifier_grid must hold at least one entry")
    seed = int(as_generator(random_state).integers(0, 2**31 - 1))
    params = {"method": method, "classifier": classifier, "regressor": regressor,
              "method_options": None if method_options is None else dict(method_options),
              "output_limits": output_limits, "refinement": refinement,
              "refinement_options": None if refinement_options is None else dict(refinement_options)}
    variants = []  # (pwarx_grid entry, its PWARX parameters, classifier options swept?)
    for entry in _grid_entries(pwarx_grid):
        # an entry that names its own classifier or options does not take the shared ones, nor the grid's
        own = entry is not None and ("classifier" in entry or "classifier_options" in entry)
        for g in [entry.get("classifier_options")] if own else grid:
            case_params = {**params, **(entry or {}), "classifier_options": g or None}
            probe = PWARX(**case_params)
            probe._check_params()  # fail early, before any fit, on bad parameters or classifier options
            _check_classifier_options(probe, case_params)
            if any(_same(case_params, kept) for _, kept, _ in variants):
                what = (f"classifier options {g!r} (a classifier_grid entry over classifier_options)" if entry is None
                        else f"pwarx_grid entry {entry!r}")
                notes.append(f"{what} gives the same PWARX settings as an earlier one: fitted once")
                continue
            variants.append((entry, case_params, classifier_grid is not None and not own))
    cases = [
        {
            "n_models": N, "na": a, "nb": b, "sweep_classifier": swept, "settings": entry, "params": case_params,
            "seed": seed, "splits": splits, "n_u": U.shape[1], "quiet": quiet,
        }
        for N, a, b, (entry, case_params, swept) in itertools.product(Ns, nas, nbs, variants)
        if a + b >= 1
    ]
    if not cases:
        raise ValueError("no case to run: na + nb must be at least 1")
    if n_jobs is None or n_jobs == 1 or len(cases) == 1:
        rows = [_run_case(c) for c in progress(cases, "order selection", unit="case")]
    else:
        from joblib import Parallel, delayed

        rows = Parallel(n_jobs=n_jobs)(delayed(_run_case)(c) for c in cases)
    crit = _COLUMNS[kind]
    ok = [i for i, r in enumerate(rows) if r["error"] is None and np.isfinite(r[crit])]
    if not ok:
        errors = "; ".join(sorted({str(r["error"]) for r in rows if r["error"]}))
        raise DataError(f"no case could be fitted and scored ({errors or 'all free runs diverged'})")
    best_score = max(rows[i][crit] for i in ok)
    near = [i for i in ok if rows[i][crit] >= best_score - tolerance]
    chosen = min(near, key=lambda i: (rows[i]["n_params"], -rows[i][crit]))
    model = _fit_case(cases[chosen], U_final, Y_final)
    failed = sum(r["error"] is not None for r in rows)
    if failed:
        notes.append(f"{failed} of {len(rows)} cases could not be fitted (see the 'error' column)")
    logger.info("select_order: %d cases, chose %s", len(rows), rows[chosen])
    return OrderSelection(
        table=rows, best=dict(rows[chosen]), model=model, kind=kind, tolerance=tolerance,
        seconds=time.perf_counter() - start, notes=notes,
    )
