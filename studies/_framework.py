"""The study registry, the context a study runs in, and the writer of its outputs.

A study is a function ``run(ctx: StudyContext) -> StudyResult`` registered
with :func:`study`.  Modules of this package whose names do not start with an
underscore are imported by :func:`discover`, so adding a study is adding a
module: there is no hand-kept list.

Outputs (DESIGN.md): ``DIR/NAME.json`` with keys ``study, title, table,
reference, figures, seconds`` (plus ``notes``, ``quick``, ``seed``), ``DIR/NAME.md``
and the PNG figures.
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

from pwaopt.progress import progress
from pwaopt.studies.report import format_float, table_columns

__all__ = [
    "BACKENDS",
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
    """

    table: list[dict[str, Any]]
    reference: list[dict[str, Any]] = field(default_factory=list)
    figures: dict[str, Figure] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    keys: list[str] = field(default_factory=list)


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
        "quick": quick,
        "seed": seed,
    }
    if result.keys:
        doc["keys"] = list(result.keys)
    md = [f"# {name}: {entry.title}\n", f"Run with seed {seed}{', quick version' if quick else ''}, {seconds:.1f} s.\n",
          "## pwaopt\n", markdown_table(result.table)]
    if result.reference:
        md += ["## Thesis\n", markdown_table(result.reference)]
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
        (out / fname).write_bytes(png)
    (out / f"{name}.json").write_text(json.dumps(output.doc, indent=1) + "\n")
    (out / f"{name}.md").write_text(output.markdown)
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
               "seconds": time.perf_counter() - start, "notes": [], "quick": quick, "seed": seed,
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
