"""The study registry, the context a study runs in, and the writer of its outputs.

A study is a function ``run(ctx: StudyContext) -> StudyResult`` registered
with :func:`study`.  Modules of this package whose names do not start with an
underscore are imported by :func:`discover`, so adding a study is adding a
module: there is no hand-kept list.

Outputs (DESIGN.md): ``DIR/NAME.json`` with keys ``study, title, table,
reference, figures, seconds`` (plus ``notes``, ``quick``, ``seed``, ``verdicts``,
and ``keys`` / ``compare`` where the study declares them), ``DIR/NAME.md`` and
the PNG figures.

Verdicts
--------
Every statement a study makes about the thesis ("reproduces", "better than",
"fails more often", an ordering) is a :class:`Verdict` computed from the
run's numbers by one of :func:`check`, :func:`compare`, :func:`ordering` or
:func:`combine`, never a sentence written in advance.  The rules, in one place:

* ``check`` compares a value of ours (the mean over seeds) with a fixed
  number (the thesis's, or a bound): it holds when the value is on the
  claimed side of the number or misses it by no more than the tolerance; when
  the spread over seeds exceeds the tolerance, a mean within the spread of the
  number is a tie (``"=="`` claims -- "matches the thesis's value" -- hold
  within ``max(tolerance, spread)``).
* ``compare`` compares two of our series, paired by seed (A better than B):
  the claim holds when the mean difference in the claimed direction exceeds
  the margin, fails when it is below minus the margin, and is a **tie**
  otherwise -- a difference smaller than the spread decides nothing.
* The margin is ``max(tolerance, spread)``.  The spread is the sample
  standard deviation over seeds (``"std"``: what one more run could give, the
  yardstick for the thesis's single runs) or the standard error of the mean
  (``"sem"``: for rates and for means over runs, as the thesis's tables of
  means over ten runs).  With one seed the spread is 0 and the tolerance alone
  decides.
* ``ordering`` is a chain of ``compare`` s, ``combine`` an "all of": they hold
  when every part holds, fail when any part fails, and are ties otherwise.
"""

from __future__ import annotations

import atexit
import importlib
import io
import json
import logging
import math
import numbers
import pkgutil
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from pwaopt.studies.report import format_float, table_columns

from pwaopt.output import write_bytes, write_text
from pwaopt.progress import progress

__all__ = [
    "BACKENDS",
    "Verdict",
    "check",
    "combine",
    "compare",
    "ordering",
    "StudyContext",
    "StudyOutput",
    "StudyResult",
    "close_dask",
    "dask_client",
    "discover",
    "execute_study",
    "get",
    "markdown_table",
    "names",
    "parallel_map",
    "run_studies",
    "run_study",
    "study",
    "write_study",
]

logger = logging.getLogger(__name__)


@dataclass
class StudyResult:
    """What a study reports.

    Attributes
    ----------
    table : list of dict
        Our numbers, one dict per row (column -> value).
    reference : list of dict
        The thesis's numbers, same columns, where the thesis gives them.
    figures : dict of str to matplotlib Figure
        File name (``.png``) -> figure.
    notes : list of str
        Remarks printed under the tables: settings, what did not reproduce.
    keys : list of str
        Columns that identify a row (e.g. ``["method", "noise std"]``), by
        which the report matches the thesis's rows to ours; by default every
        text or integer column of both tables (:func:`pwaopt.studies.report.compare`).
        Written as ``"keys"`` in the JSON document when given.
    compare : list of str
        The result columns the report compares with the thesis's columns of
        the same names: numbers this run computed, never constants (true
        parameters, settings) or keys.  Nothing is compared without it.
        Written as ``"compare"`` in the JSON document.
    compare_rows : dict of str to list
        Restricts the comparison to the thesis's rows whose column ``c``
        takes one of the listed values (e.g. ``{"iteration": ["final"]}``
        where the thesis's intermediate iterations come from its own random
        start and only the converged estimates are comparable); every row by
        default.  Written as ``"compare_rows"``.
    verdicts : list of Verdict
        The study's claims, computed from this run's numbers (module notes).
        Written as ``"verdicts"`` (a list of dicts, :meth:`Verdict.to_dict`).
    """

    table: list[dict[str, Any]]
    reference: list[dict[str, Any]] = field(default_factory=list)
    figures: dict[str, Figure] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    keys: list[str] = field(default_factory=list)
    compare: list[str] = field(default_factory=list)
    compare_rows: dict[str, list[Any]] = field(default_factory=dict)
    verdicts: list[Verdict] = field(default_factory=list)

    def __post_init__(self) -> None:
        bad = sorted(set(self.compare) & set(self.keys))
        if bad:
            raise ValueError(f"columns {bad} are declared both as keys and as compared results")
        names = [v.name for v in self.verdicts]
        if len(set(names)) != len(names):
            raise ValueError(f"verdict names must be unique in a study, got {names}")


# --------------------------------------------------------------------------- verdicts
#: Spread kinds of :func:`check` and :func:`compare` (module notes).
SPREADS: tuple[str, ...] = ("std", "sem")


@dataclass(frozen=True)
class Verdict:
    """One claim, decided by this run's numbers (module notes give the rules).

    Attributes
    ----------
    name : str
        Short identifier, unique in the study (the tests pin verdicts by it).
    claim : str
        The claim in words: the thesis's statement (``source="thesis"``) or
        the study's own (``source="study"``).
    how : str
        How ``value`` is computed, in words.
    value : float
        The computed number the verdict rests on (a mean over seeds, a mean
        difference, a count of parts that hold).
    spread : float
        Its spread over seeds (0 for one seed, or for a count).
    spread_kind : str
        ``"std"``, ``"sem"`` or ``""`` (no spread).
    tolerance : float
        The stated tolerance; the margin is ``max(tolerance, spread)``.
    holds : bool or None
        True (holds), False (does not), None (a tie: within the margin).
    seeds : int
        Independent runs behind ``value``.
    detail : str
        The numbers behind the verdict (each part of an ordering, ...).
    source : {"thesis", "study"}
    timing : bool
        The verdict rests on wall-clock times (of this machine, under its
        load): the tests do not pin it.
    """

    name: str
    claim: str
    how: str
    value: float
    spread: float
    spread_kind: str
    tolerance: float
    holds: bool | None
    seeds: int
    detail: str = ""
    source: str = "thesis"
    timing: bool = False

    def __post_init__(self) -> None:
        if self.source not in ("thesis", "study"):
            raise ValueError(f"source must be 'thesis' or 'study', got {self.source!r}")
        if self.spread_kind not in ("", *SPREADS):
            raise ValueError(f"spread_kind must be one of '', {', '.join(SPREADS)}; got {self.spread_kind!r}")

    @property
    def outcome(self) -> str:
        """``"reproduced"`` / ``"not reproduced"`` (thesis claims), ``"holds"`` / ``"fails"``, or ``"tie"``."""
        if self.holds is None:
            return "tie"
        if self.source == "thesis":
            return "reproduced" if self.holds else "not reproduced"
        return "holds" if self.holds else "fails"

    def sentence(self) -> str:
        """The verdict as one line of text (the study's notes and the report use it)."""
        spread = f" +/- {self.spread:.3g} ({self.spread_kind})" if self.spread_kind else ""
        lead = "Thesis" if self.source == "thesis" else "Check"
        text = (f"{lead}: {self.claim} -- {self.outcome.upper()}: {self.value:.4g}{spread}, "
                f"tolerance {self.tolerance:.3g}, {self.seeds} seed(s); {self.how}")
        return text + (f" [{self.detail}]" if self.detail else "")

    def to_dict(self) -> dict[str, Any]:
        """The JSON record: every field, plus ``outcome`` and ``sentence``."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["outcome"] = self.outcome
        out["sentence"] = self.sentence()
        return _jsonable(out)


def _values(values: float | Sequence[float] | np.ndarray, what: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(values, dtype=float)).ravel()
    if arr.size == 0:
        raise ValueError(f"{what} needs at least one value, got none")
    return arr


def _spread(arr: np.ndarray, kind: str) -> float:
    if kind not in SPREADS:
        raise ValueError(f"spread must be one of {', '.join(SPREADS)}, got {kind!r}")
    finite = arr[np.isfinite(arr)]
    if finite.size < 2:
        return 0.0
    std = float(np.std(finite, ddof=1))
    return std if kind == "std" else std / math.sqrt(finite.size)


def check(
    name: str,
    claim: str,
    values: float | Sequence[float] | np.ndarray,
    *,
    bound: float,
    sense: str,
    tolerance: float,
    how: str,
    spread: str = "std",
    source: str = "thesis",
    detail: str = "",
    timing: bool = False,
    seeds: int | None = None,
) -> Verdict:
    """Is the mean of ``values`` on the claimed side of ``bound``?

    Parameters
    ----------
    name, claim, how, source, detail, timing
        See :class:`Verdict`.
    values : float or sequence of float
        One value per seed; their mean is compared.
    bound : float
        The fixed number (the thesis's value, or a stated bound).
    sense : {"<=", ">=", "=="}
        The claimed side of ``bound``.  ``"=="`` holds when
        ``|mean - bound| <= max(tolerance, spread)`` and fails otherwise.  For
        ``"<="`` and ``">="``, with ``d`` the distance of the mean from the
        bound on the claimed side (negative on the wrong side): when the
        spread is at most the tolerance, the claim holds when
        ``d >= -tolerance`` (the tolerance is the allowed miss) and fails
        otherwise; when the spread is larger, it holds when ``d > spread``,
        fails when ``d < -spread``, and is a tie in between.
    tolerance : float
        Non-negative.
    spread : {"std", "sem"}
        Kind of spread of ``values`` (module notes).
    seeds : int, optional
        Seeds behind ``values`` when they are not one value per seed (a single
        worst case over several seeds); default ``len(values)``.

    A NaN or infinite mean (a failed run) does not hold.
    """
    if sense not in ("<=", ">=", "=="):
        raise ValueError(f"sense must be '<=', '>=' or '==', got {sense!r}")
    if not tolerance >= 0:
        raise ValueError(f"tolerance must be non-negative, got {tolerance!r}")
    arr = _values(values, f"verdict {name!r}")
    value, sp = float(np.mean(arr)), _spread(arr, spread)  # NaN if a run failed
    margin = max(tolerance, sp)
    d = {"<=": bound - value, ">=": value - bound, "==": margin - abs(value - bound)}[sense]
    holds: bool | None
    if not math.isfinite(value):
        holds = False
    elif sense == "==" or sp <= tolerance:
        holds = d >= (0.0 if sense == "==" else -tolerance)
    else:
        holds = True if d > sp else False if d < -sp else None
    how = f"{how}; claimed {sense} {bound:.4g}"
    return Verdict(name, claim, how, value, sp, spread if arr.size > 1 else "", float(tolerance), holds,
                   int(arr.size if seeds is None else seeds), detail, source, timing)


def compare(
    name: str,
    claim: str,
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    *,
    better: str,
    tolerance: float,
    how: str,
    spread: str = "std",
    source: str = "thesis",
    labels: tuple[str, str] = ("A", "B"),
    timing: bool = False,
) -> Verdict:
    """Is series ``a`` better than series ``b`` (paired by seed)?

    ``value`` is the mean of the per-seed differences, signed so that a
    positive value favours ``a`` (``a - b`` when higher is better, ``b - a``
    when lower is).  Holds when ``value > margin``, fails when
    ``value < -margin``, tie otherwise; margin = ``max(tolerance, spread of
    the differences)``.  A NaN difference (a failed run) counts against the
    side that failed: the claim fails if ``a`` failed, holds if only ``b`` did.
    """
    if better not in ("higher", "lower"):
        raise ValueError(f"better must be 'higher' or 'lower', got {better!r}")
    if not tolerance >= 0:
        raise ValueError(f"tolerance must be non-negative, got {tolerance!r}")
    xa, xb = _values(a, f"verdict {name!r}"), _values(b, f"verdict {name!r}")
    if xa.shape != xb.shape:
        raise ValueError(f"verdict {name!r}: a and b must be paired by seed, got {xa.size} and {xb.size} values")
    d = (xa - xb) if better == "higher" else (xb - xa)
    value, sp = float(np.mean(d)), _spread(d, spread)
    margin = max(tolerance, sp)
    if not math.isfinite(value):
        holds: bool | None = bool(np.all(np.isfinite(xa)))
    elif value > margin:
        holds = True
    elif value < -margin:
        holds = False
    else:
        holds = None
    detail = f"{labels[0]} {float(np.mean(xa)):.4g}, {labels[1]} {float(np.mean(xb)):.4g} (means; {better} is better)"
    return Verdict(name, claim, how, value, sp, spread if d.size > 1 else "", float(tolerance), holds,
                   int(d.size), detail, source, timing)


def combine(name: str, claim: str, parts: Sequence[Verdict], *, how: str, source: str = "thesis") -> Verdict:
    """All of ``parts``: holds when every part holds, fails when any fails, a tie otherwise.

    ``value`` counts the parts that hold; the parts' sentences go to ``detail``.
    """
    parts = list(parts)
    if not parts:
        raise ValueError(f"verdict {name!r} combines no parts")
    states = [p.holds for p in parts]
    holds: bool | None = False if False in states else (True if all(states) else None)
    detail = "; ".join(f"{p.name}: {p.outcome}, {p.value:.4g}"
                       + (f" +/- {p.spread:.3g}" if p.spread_kind else "")
                       + (f" ({p.detail})" if p.detail else "") for p in parts)
    return Verdict(name, claim, f"{how} ({len(parts)} parts; value = parts that hold)", float(sum(s is True for s in states)),
                   0.0, "", max(p.tolerance for p in parts), holds, min(p.seeds for p in parts), detail, source,
                   any(p.timing for p in parts))


def ordering(
    name: str,
    claim: str,
    series: dict[Any, Sequence[float] | np.ndarray],
    *,
    better: str,
    tolerance: float,
    how: str,
    spread: str = "std",
    source: str = "thesis",
) -> Verdict:
    """Each series (in the claimed order, best last) better than the one before it, paired by seed.

    A chain of :func:`compare` s of consecutive series, combined by :func:`combine`.
    """
    keys = list(series)
    if len(keys) < 2:
        raise ValueError(f"verdict {name!r}: an ordering needs at least two series, got {keys}")
    parts = [compare(f"{hi} vs {lo}", f"{hi} better than {lo}", series[hi], series[lo], better=better,
                     tolerance=tolerance, how=how, spread=spread, source=source, labels=(str(hi), str(lo)))
             for lo, hi in zip(keys, keys[1:])]
    return combine(name, claim, parts, how=f"{how}; each consecutive pair by a paired comparison", source=source)


#: Back ends of :meth:`StudyContext.map`: local joblib processes or a Dask cluster.
BACKENDS: tuple[str, ...] = ("loky", "dask")


@dataclass(frozen=True)
class StudyContext:
    """Settings of one study run.

    Attributes
    ----------
    quick : bool
        Run the small, seconds-long version (used by the tests).
    seed : int
        Base seed; a study derives every random stream from it.
    jobs : int
        Number of local processes for independent cases (``loky``), or of
        workers of the local Dask cluster (``dask`` without ``scheduler``).
    data_dir : Path or None
        Folder of the real benchmark data (``cascaded_tanks.csv``), if known.
    backend : {"loky", "dask"}, default "loky"
        Where :meth:`map` runs cases: joblib processes on this machine, or a
        Dask cluster (needs the optional ``dask[distributed]``).
    scheduler : str or None
        Address of a running Dask scheduler (``tcp://host:8786``); ``None``
        starts a local cluster of ``jobs`` single-threaded workers.
    """

    quick: bool = False
    seed: int = 0
    jobs: int = 1
    data_dir: Path | None = None
    backend: str = "loky"
    scheduler: str | None = None

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {self.backend!r}")
        if isinstance(self.jobs, bool) or not isinstance(self.jobs, numbers.Integral) or self.jobs < 1:
            raise ValueError(f"jobs must be an integer of at least 1, got {self.jobs!r}")

    def map(self, func: Callable[..., Any], cases: Iterable[Any], desc: str = "cases") -> list[Any]:
        """Apply ``func`` to every case, locally or on a cluster.

        With ``backend="loky"`` the cases run in ``jobs`` joblib processes
        when ``jobs > 1`` (in turn otherwise); with ``backend="dask"`` they
        are submitted to the Dask cluster of :func:`dask_client`.  Results
        come back in the order of ``cases`` and do not depend on ``jobs``
        or the back end: each case must carry its own seed.  ``func`` and
        the cases must be picklable (a module-level function, or a closure
        cloudpickle can send).  A progress bar counts finished cases on a
        terminal (:mod:`pwaopt.progress`).
        """
        cases = list(cases)
        return parallel_map(func, cases, jobs=self.jobs, backend=self.backend, scheduler=self.scheduler, desc=desc)


def parallel_map(
    func: Callable[..., Any],
    cases: Sequence[Any],
    *,
    jobs: int = 1,
    backend: str = "loky",
    scheduler: str | None = None,
    desc: str = "cases",
) -> list[Any]:
    """``[func(c) for c in cases]``, in parallel as :meth:`StudyContext.map` describes."""
    cases = list(cases)
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "dask" and cases:
        from dask.distributed import as_completed

        client = dask_client(scheduler, jobs)
        futures = client.map(func, cases, pure=False)
        for _ in progress(as_completed(futures), desc, total=len(futures), unit="case"):
            pass
        return client.gather(futures)
    if jobs <= 1 or len(cases) <= 1:
        return [func(c) for c in progress(cases, desc, unit="case")]
    from joblib import Parallel, delayed

    out = Parallel(n_jobs=jobs, return_as="generator")(delayed(func)(c) for c in cases)
    return list(progress(out, desc, total=len(cases), unit="case"))


_DASK_CLIENTS: dict[str, Any] = {}


def dask_client(scheduler: str | None = None, n_workers: int = 1, *, timeout: float = 10.0) -> Any:
    """A ``dask.distributed.Client`` of ``scheduler``, or of a local cluster (cached).

    Parameters
    ----------
    scheduler : str or None
        Address of a running scheduler; ``None`` starts a local cluster of
        ``n_workers`` single-threaded worker processes on first use (closed
        at exit or by :func:`close_dask`).
    n_workers : int
        Workers of a local cluster.
    timeout : float, default 10
        Seconds to wait for a remote scheduler.

    Raises
    ------
    ImportError
        If ``dask[distributed]`` is not installed (install ``pwaopt[dask]``).
    OSError
        If the scheduler cannot be reached.
    """
    key = scheduler or f"local:{n_workers}"
    client = _DASK_CLIENTS.get(key)
    if client is not None and client.status == "running":
        return client
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ImportError(
            "the dask backend needs dask[distributed]: pip install 'pwaopt[dask]' (or 'dask[distributed]')"
        ) from None
    if scheduler:
        try:
            client = Client(scheduler, timeout=f"{timeout}s")
        except (OSError, TimeoutError) as exc:
            raise OSError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    else:
        cluster = LocalCluster(n_workers=max(1, n_workers), threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    _DASK_CLIENTS[key] = client
    if len(_DASK_CLIENTS) == 1:
        atexit.register(close_dask)
    logger.info("dask: %s", client)
    return client


def close_dask() -> None:
    """Close every Dask client (and local cluster) opened by :func:`dask_client`."""
    while _DASK_CLIENTS:
        _, client = _DASK_CLIENTS.popitem()
        cluster = getattr(client, "cluster", None)
        client.close()
        if cluster is not None:
            cluster.close()


@dataclass(frozen=True)
class _Study:
    name: str
    title: str
    run: Callable[[StudyContext], StudyResult]
    module: str


_REGISTRY: dict[str, _Study] = {}


def study(name: str, title: str) -> Callable[[Callable[[StudyContext], StudyResult]], Callable[[StudyContext], StudyResult]]:
    """Register ``func`` as the study ``name`` (decorator)."""

    def decorate(func: Callable[[StudyContext], StudyResult]) -> Callable[[StudyContext], StudyResult]:
        if name in _REGISTRY and _REGISTRY[name].module != func.__module__:
            raise ValueError(f"study {name!r} is registered twice")
        _REGISTRY[name] = _Study(name, title, func, func.__module__)
        return func

    return decorate


def discover() -> None:
    """Import every study module of this package (each registers its studies)."""
    package = importlib.import_module(__name__.rpartition(".")[0])
    for info in pkgutil.iter_modules(package.__path__):
        if not info.name.startswith("_"):
            importlib.import_module(f"{package.__name__}.{info.name}")


def names() -> list[str]:
    """Names of all studies, sorted."""
    discover()
    return sorted(_REGISTRY)


def get(name: str) -> _Study:
    """The registered study ``name``; ValueError listing the known names otherwise."""
    discover()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown study {name!r}; `pwaopt study --list` lists them") from None


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def _cell(value: Any) -> str:
    if isinstance(value, (float, np.floating)):
        return format_float(value)
    return str(value)


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """Render rows (dicts sharing most keys) as a GitHub markdown table."""
    if not rows:
        return "_(no rows)_\n"
    cols = table_columns(rows)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(_cell(r.get(c, "")) for c in cols) + " |" for r in rows]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class StudyOutput:
    """A finished study, ready to be written anywhere (it may come from another machine).

    Attributes
    ----------
    doc : dict
        The JSON document (``study, title, table, reference, figures,
        seconds, notes, quick, seed``; plus ``error`` when the study failed).
    markdown : str
        The page ``NAME.md``.
    figures : dict of str to bytes
        PNG file name -> PNG bytes.
    """

    doc: dict[str, Any]
    markdown: str
    figures: dict[str, bytes]


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    return buf.getvalue()


def execute_study(
    name: str,
    *,
    quick: bool = False,
    seed: int = 0,
    jobs: int = 1,
    data_dir: Path | str | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
) -> StudyOutput:
    """Run study ``name`` and return its outputs without writing files.

    This is what :func:`run_study` and :func:`run_studies` run, possibly on
    a remote worker; see :func:`run_study` for the parameters.
    """
    entry = get(name)
    ctx = StudyContext(quick=quick, seed=seed, jobs=jobs, data_dir=None if data_dir is None else Path(data_dir),
                       backend=backend, scheduler=scheduler)
    start = time.perf_counter()
    result = entry.run(ctx)
    seconds = time.perf_counter() - start
    figures: dict[str, bytes] = {}
    for fname, fig in result.figures.items():
        fname = fname if fname.endswith(".png") else f"{fname}.png"
        figures[fname] = _png(fig)
    fig_names = list(figures)
    doc = {
        "study": name,
        "title": entry.title,
        "table": _jsonable(result.table),
        "reference": _jsonable(result.reference),
        "figures": fig_names,
        "seconds": seconds,
        "notes": list(result.notes),
        "verdicts": [v.to_dict() for v in result.verdicts],
        "quick": quick,
        "seed": seed,
    }
    if result.keys:
        doc["keys"] = list(result.keys)
    if result.compare:
        doc["compare"] = list(result.compare)
    if result.compare_rows:
        doc["compare_rows"] = _jsonable(result.compare_rows)
    md = [f"# {name}: {entry.title}\n", f"Run with seed {seed}{', quick version' if quick else ''}, {seconds:.1f} s.\n",
          "## pwaopt\n", markdown_table(result.table)]
    if result.reference:
        md += ["## Thesis\n", markdown_table(result.reference)]
    if result.verdicts:
        md += ["## Verdicts\n"] + [f"- {v.sentence()}" for v in result.verdicts] + [""]
    if result.notes:
        md += ["## Notes\n"] + [f"- {n}" for n in result.notes] + [""]
    md += [f"![{f}]({f})\n" for f in fig_names]
    logger.info("study %s done in %.1f s", name, seconds)
    return StudyOutput(doc=doc, markdown="\n".join(md), figures=figures)


def write_study(output: StudyOutput, out: Path | str) -> dict[str, Any]:
    """Write ``out/NAME.json``, ``out/NAME.md`` and the figures of ``output``; return the document."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = output.doc["study"]
    for fname, png in output.figures.items():
        write_bytes(out / fname, png)
    write_text(out / f"{name}.json", json.dumps(output.doc, indent=1) + "\n")
    write_text(out / f"{name}.md", output.markdown)
    return output.doc


def run_study(
    name: str,
    out: Path | str = "out",
    *,
    quick: bool = False,
    seed: int = 0,
    jobs: int = 1,
    data_dir: Path | str | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
) -> dict[str, Any]:
    """Run study ``name`` and write ``out/NAME.json``, ``out/NAME.md`` and its figures.

    Parameters
    ----------
    name : str
        A name from :func:`names`.
    out : path-like
        Output folder (created).
    quick, seed, jobs, data_dir, backend, scheduler
        The :class:`StudyContext` of the run.

    Returns
    -------
    dict
        The JSON document written.
    """
    output = execute_study(name, quick=quick, seed=seed, jobs=jobs, data_dir=data_dir, backend=backend,
                           scheduler=scheduler)
    return write_study(output, out)


#: Errors a study may raise that :func:`run_studies` records instead of stopping the batch.
_STUDY_ERRORS = (ArithmeticError, LookupError, RuntimeError, TypeError, ValueError, OSError)


def _execute_recording(task: tuple[str, bool, int, str | None]) -> StudyOutput:
    """Run one study of a batch (top level, so workers can import it); record a failure."""
    name, quick, seed, data_dir = task
    start = time.perf_counter()
    try:
        return execute_study(name, quick=quick, seed=seed, jobs=1, data_dir=data_dir)
    except _STUDY_ERRORS as exc:
        title = _REGISTRY[name].title if name in _REGISTRY else ""
        doc = {"study": name, "title": title, "table": [], "reference": [], "figures": [],
               "seconds": time.perf_counter() - start, "notes": [], "verdicts": [], "quick": quick, "seed": seed,
               "error": f"{type(exc).__name__}: {exc}"}
        md = f"# {name}: {title}\n\n**failed**: {doc['error']}\n"
        return StudyOutput(doc=doc, markdown=md, figures={})


def run_studies(
    study_names: Sequence[str] | None,
    out: Path | str = "out",
    *,
    quick: bool = False,
    seed: int = 0,
    jobs: int = 1,
    data_dir: Path | str | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
) -> list[dict[str, Any]]:
    """Run several studies (all by default) and write each one's outputs under ``out``.

    The studies are the independent cases here: with ``jobs > 1`` or the
    Dask back end they run side by side (each one's own cases in turn), and
    the results equal those of :func:`run_study` one by one, whatever the
    back end.  A study that fails does not stop the others: its document
    carries an ``"error"`` entry.  The report is written by
    :func:`pwaopt.studies.report.write_report`.

    Returns
    -------
    list of dict
        The documents, in the order of ``study_names``.
    """
    study_names = names() if study_names is None else list(dict.fromkeys(study_names))
    for n in study_names:
        get(n)  # unknown names fail before anything runs
    tasks = [(n, quick, seed, None if data_dir is None else str(data_dir)) for n in study_names]
    # longest first (by the seconds of an earlier run in ``out``, unknown ones first): better balance
    previous = {n: _previous_seconds(Path(out) / f"{n}.json", quick) for n in study_names}
    order = sorted(range(len(tasks)), key=lambda i: -previous[tasks[i][0]])
    outputs = parallel_map(_execute_recording, [tasks[i] for i in order], jobs=jobs, backend=backend,
                           scheduler=scheduler, desc="studies")
    by_name = {o.doc["study"]: o for o in outputs}
    return [write_study(by_name[n], out) for n in study_names]


def _previous_seconds(path: Path, quick: bool) -> float:
    """Seconds of an earlier run of the same kind written at ``path``; infinity if unknown."""
    try:
        doc = json.loads(path.read_text())
        if bool(doc.get("quick")) == quick and isinstance(doc.get("seconds"), (int, float)):
            return float(doc["seconds"])
    except (OSError, ValueError):
        pass
    return math.inf
