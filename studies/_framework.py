"""The study registry, the context a study runs in, and the writer of its outputs.

A study is a function ``run(ctx: StudyContext) -> StudyResult`` registered
with :func:`study`.  Modules of this package whose names do not start with an
underscore are imported by :func:`discover`, so adding a study is adding a
module: there is no hand-kept list.

Outputs (the contract studies, tests and outside checks read): ``DIR/NAME.json`` with keys ``study, title, table,
reference, figures, seconds`` (plus ``notes``, ``quick``, ``seed``, ``verdicts``,
and ``keys`` / ``compare`` where the study declares them), ``DIR/NAME.md`` and
the PNG figures.

Verdicts (:mod:`pwaopt.studies._verdicts`) and the back ends of a study's
cases (:mod:`pwaopt.studies._parallel`) live in modules of their own; this
module re-exports their names, so a study imports everything it needs from
here.
"""

from __future__ import annotations

import importlib
import io
import json
import logging
import math
import pkgutil
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure
from pwaopt.studies._parallel import BACKENDS, StudyContext, close_dask, dask_client, parallel_map
from pwaopt.studies._verdicts import Verdict, check, combine, compare, jsonable, ordering
from pwaopt.studies.report import markdown_table

from pwaopt._registry import Registry
from pwaopt.output import OutputSet, check_output_folder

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

@dataclass(frozen=True)
class _Study:
    name: str
    title: str
    run: Callable[[StudyContext], StudyResult] = field(compare=False)
    module: str


#: The studies; a record equals another of the same name, title and module, so reloading a module is harmless.
_REGISTRY: Registry[_Study] = Registry("study")


def study(name: str, title: str) -> Callable[[Callable[[StudyContext], StudyResult]], Callable[[StudyContext], StudyResult]]:
    """Register ``func`` as the study ``name`` (decorator); a second module using the name is a ValueError."""

    def decorate(func: Callable[[StudyContext], StudyResult]) -> Callable[[StudyContext], StudyResult]:
        _REGISTRY.add(name, _Study(name, title, func, func.__module__))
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
    return _REGISTRY.names()


def get(name: str) -> _Study:
    """The registered study ``name``; ValueError listing the known names otherwise."""
    discover()
    if name not in _REGISTRY:
        raise ValueError(f"unknown study {name!r}; `pwaopt study --list` lists them")
    return _REGISTRY.get(name)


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
        "table": jsonable(result.table),
        "reference": jsonable(result.reference),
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
        doc["compare_rows"] = jsonable(result.compare_rows)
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


def _documents(name: str, out: Path | str) -> dict[str, Path]:
    """The two documents a study writes, by label (checked before it runs, :func:`check_targets`)."""
    return {f"{name}.json": Path(out) / f"{name}.json", f"{name}.md": Path(out) / f"{name}.md"}


def check_targets(study_names: Sequence[str], out: Path | str) -> None:
    """Refuse, before any study runs, an ``out`` folder or a document target that cannot be written."""
    check_output_folder(out, "out")
    for n in study_names:
        OutputSet(_documents(n, out))  # checks each target (e.g. an existing folder or read-only file)


def write_study(output: StudyOutput, out: Path | str) -> dict[str, Any]:
    """Write ``out/NAME.json``, ``out/NAME.md`` and the figures of ``output`` as one set; return the document.

    Every file is staged first and renamed into place only when all are written, so a
    failure leaves the earlier files of the study as they were (no new JSON beside an old MD).
    """
    name = output.doc["study"]
    targets = {**{f: Path(out) / f for f in output.figures}, **_documents(name, out)}
    with OutputSet(targets) as files:
        for fname, png in output.figures.items():
            files.stage_bytes(fname, png)
        files.stage_text(f"{name}.json", json.dumps(output.doc, indent=1) + "\n")
        files.stage_text(f"{name}.md", output.markdown)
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

    Raises
    ------
    OutputPathError
        Before the study runs, if ``out`` cannot be a folder of new files.
    """
    check_targets([name], out)
    output = execute_study(name, quick=quick, seed=seed, jobs=jobs, data_dir=data_dir, backend=backend,
                           scheduler=scheduler)
    return write_study(output, out)




def _execute_recording(task: tuple[str, bool, int, str | None]) -> StudyOutput:
    """Run one study of a batch (top level, so workers can import it); record a failure."""
    name, quick, seed, data_dir = task
    start = time.perf_counter()
    try:
        return execute_study(name, quick=quick, seed=seed, jobs=1, data_dir=data_dir)
    except Exception as exc:  # any error of one study is recorded in its document; the batch goes on
        title = _REGISTRY.get(name).title if name in _REGISTRY else ""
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
        get(n)  # unknown names and a bad output folder or target fail before anything runs
    check_targets(study_names, out)
    tasks = [(n, quick, seed, None if data_dir is None else str(data_dir)) for n in study_names]
    # longest first (by the seconds of an earlier run in ``out``, unknown ones first): better balance
    previous = {n: _previous_seconds(Path(out) / f"{n}.json", quick) for n in study_names}
    order = sorted(range(len(tasks)), key=lambda i: -previous[tasks[i][0]])
    docs: dict[str, dict[str, Any]] = {}

    def keep(output: StudyOutput) -> None:  # each study is written as it finishes: an interrupt keeps them
        docs[output.doc["study"]] = write_study(output, out)

    parallel_map(_execute_recording, [tasks[i] for i in order], jobs=jobs, backend=backend, scheduler=scheduler,
                 desc="studies", on_result=keep)
    return [docs[n] for n in study_names]


def _previous_seconds(path: Path, quick: bool) -> float:
    """Seconds of an earlier run of the same kind written at ``path``; infinity if unknown."""
    try:
        doc = json.loads(path.read_text())
        if bool(doc.get("quick")) == quick and isinstance(doc.get("seconds"), (int, float)):
            return float(doc["seconds"])
    except (OSError, ValueError):
        pass
    return math.inf
