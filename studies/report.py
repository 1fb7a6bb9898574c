"""The study report: ``index.md`` and a self-contained ``index.html``.

:func:`write_report` reads the documents ``NAME.json`` that ``pwaopt study``
writes (keys ``study, title, table, reference, figures, seconds, notes``,
``verdicts``) from a folder and writes

* ``index.md``: a summary table of thesis vs pwaopt, then per study our
  table, the thesis's table, the matched values side by side, the verdicts,
  the notes and the figures (linked);
* ``index.html``: the same page with every figure embedded as a base64 PNG,
  so the one file can be mailed or archived.

What is compared (:func:`differences`): only the result columns a study
declares (``StudyResult(compare=[...])``, the document's ``"compare"``),
each with the thesis's column of the same name -- numbers the run computed
against the thesis's, never a constant (true parameters, settings) or a key
with itself.  A document without the declaration has nothing compared.
``"compare_rows"`` (``{column: [values]}``) restricts the comparison to the
thesis's rows with those values (e.g. the converged estimates, not the
iterations of the thesis's own random start).

Matching rows: the thesis's rows are matched to ours by the document's
``keys`` (``StudyResult(keys=[...])``), else by every label column (text
or integer values in both tables, e.g. ``method``, ``N``, ``iteration``),
all of which must agree; a thesis row with no such row of ours (e.g. a case
the ``--quick`` version skips) is shown unmatched.  With no label column,
rows are matched by position when both tables have the same length.  The
summary gives, per study, the number of values compared, the median and
largest symmetric relative difference ``|a - b| / max(|a|, |b|)`` (0 for two
zeros), the largest differences by name, and the count of verdicts by
outcome.

This module reads JSON only; it does not import the studies.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import math
import numbers
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pwaopt.exceptions import DataError
from pwaopt.output import OutputSet

__all__ = [
    "compare",
    "differences",
    "format_cell",
    "markdown_table",
    "format_float",
    "load_documents",
    "summary_row",
    "table_columns",
    "write_report",
]

_REQUIRED = ("study", "title", "table", "reference", "figures", "seconds")


def format_cell(value: Any) -> str:
    """Text of one table cell: floats with 4 decimals (or 3 significant digits in e-notation)."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return format_float(value)
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return str(value)


def format_float(value: float) -> str:
    """Text of a float cell: 4 decimals, or 3 significant digits in e-notation when tiny or huge."""
    v = float(value)
    if not math.isfinite(v):
        return str(v)
    if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e6):
        return f"{v:.3e}"
    return f"{v:.4f}"


def table_columns(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Column names of rows that share most keys: every key, in order of first appearance."""
    cols: list[str] = []
    for r in rows:
        cols.extend(k for k in r if k not in cols)
    return cols


def _is_number(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(float(v))


def _is_label(v: Any) -> bool:
    return isinstance(v, str) or (isinstance(v, numbers.Integral) and not isinstance(v, bool))


def _same(a: Any, b: Any) -> bool:
    if _is_number(a) and _is_number(b):
        return float(a) == float(b)
    return str(a).strip() == str(b).strip()


def _rel(a: float, b: float) -> float:
    m = max(abs(a), abs(b))
    return 0.0 if m == 0 else abs(a - b) / m


def _match(doc: dict[str, Any]) -> tuple[list[str], list[str], list[tuple[dict[str, Any], dict[str, Any] | None]]]:
    """Label columns, compared columns, and each thesis row with its matched row of ours (or None)."""
    table = list(doc.get("table") or [])
    reference = list(doc.get("reference") or [])
    ref_cols = table_columns(reference)
    tab_cols = set().union(*table) if table else set()
    declared = [c for c in (doc.get("keys") or []) if c in ref_cols and c in tab_cols]
    if declared:
        labels = declared
    else:
        labels = [
            c for c in ref_cols
            if c in tab_cols
            and all(_is_label(r[c]) for r in reference if c in r)
            and all(_is_label(t[c]) for t in table if t.get(c) is not None)
        ]
    values = [c for c in (doc.get("compare") or []) if c in ref_cols and c in tab_cols and c not in labels]
    only = doc.get("compare_rows") or {}
    reference = [r for r in reference if all(any(_same(r.get(c), v) for v in vs) for c, vs in only.items())]
    pairs: list[tuple[dict[str, Any], dict[str, Any] | None]] = []
    used: set[int] = set()
    for i, ref in enumerate(reference):
        match = None
        if labels:
            keys = [c for c in labels if c in ref]
            candidates = [j for j, t in enumerate(table) if all(_same(t.get(c), ref[c]) for c in keys)]
            free = [j for j in candidates if j not in used]
            match = (free or candidates or [None])[0]
        elif len(table) == len(reference):
            match = i
        if match is not None:
            used.add(match)
        pairs.append((ref, table[match] if match is not None else None))
    return labels, values, pairs


def differences(doc: dict[str, Any]) -> list[dict[str, Any]]:
    """Every compared pair of numbers of ``doc``: its column, row, both values and relative difference.

    Returns
    -------
    list of dict
        ``{"column", "row", "pwaopt", "thesis", "rel. diff"}`` per pair,
        ``row`` naming the thesis row by its label columns (or its index);
        only the declared ``compare`` columns, only matched rows, only finite
        numbers on both sides.
    """
    labels, values, pairs = _match(doc)
    out: list[dict[str, Any]] = []
    for i, (ref, ours) in enumerate(pairs):
        if ours is None:
            continue
        row = ", ".join(f"{c}={format_cell(ref.get(c))}" for c in labels if c in ref) or f"row {i}"
        for c in values:
            a, b = ours.get(c), ref.get(c)
            if _is_number(a) and _is_number(b):
                out.append({"column": c, "row": row, "pwaopt": float(a), "thesis": float(b),
                            "rel. diff": _rel(float(a), float(b))})
    return out


def compare(doc: dict[str, Any]) -> tuple[list[dict[str, Any]], list[float]]:
    """Match the thesis's rows of ``doc`` with ours.

    Parameters
    ----------
    doc : dict
        A study document (``table``, ``reference``, and the declared
        ``keys`` and ``compare`` columns).

    Returns
    -------
    rows : list of dict
        One row per thesis row: its label columns, then for every declared
        result column ``col`` the thesis has, the entries ``"col"`` (ours,
        ``None`` when no row matched) and ``"col (thesis)"``.
    differences : list of float
        Symmetric relative differences of every matched pair of numbers
        (those of :func:`differences`, in the same order).
    """
    if not doc.get("reference"):
        return [], []
    labels, values, pairs = _match(doc)
    rows: list[dict[str, Any]] = []
    for ref, ours in pairs:
        row: dict[str, Any] = {c: ref.get(c) for c in labels}
        for c in values:
            if c in ref:
                row[c] = (ours or {}).get(c)
                row[f"{c} (thesis)"] = ref[c]
        rows.append(row)
    return rows, [d["rel. diff"] for d in differences(doc)]


#: Largest differences listed per study in the summary.
N_LARGEST = 3


def _verdict_counts(doc: dict[str, Any]) -> str:
    counts: dict[str, int] = {}
    for v in doc.get("verdicts") or []:
        counts[v.get("outcome", "?")] = counts.get(v.get("outcome", "?"), 0) + 1
    order = ["reproduced", "not reproduced", "holds", "fails", "tie"]
    return ", ".join(f"{counts[k]} {k}" for k in sorted(counts, key=lambda k: (order.index(k) if k in order else 9, k)))


def summary_row(doc: dict[str, Any]) -> dict[str, Any]:
    """The line of ``doc`` in the report's thesis-vs-pwaopt summary table."""
    found = differences(doc) if doc.get("reference") else []
    diffs = sorted(d["rel. diff"] for d in found)
    median = None
    if diffs:
        n = len(diffs)
        median = diffs[n // 2] if n % 2 else 0.5 * (diffs[n // 2 - 1] + diffs[n // 2])
    largest = sorted(found, key=lambda d: -d["rel. diff"])[:N_LARGEST]
    if doc.get("reference") and not doc.get("compare"):
        compared = "no result columns declared"
    else:
        compared = "; ".join(f"{d['column']} [{d['row']}]: {format_float(d['pwaopt'])} vs "
                             f"{format_float(d['thesis'])} ({d['rel. diff']:.2f})" for d in largest)
    return {
        "study": doc["study"],
        "title": doc.get("title", ""),
        "pwaopt rows": len(doc.get("table") or []),
        "thesis rows": len(doc.get("reference") or []),
        "values compared": len(diffs),
        "median rel. diff": median,
        "max rel. diff": max(diffs) if diffs else None,
        "largest differences": compared,
        "verdicts": _verdict_counts(doc),
        "seconds": doc.get("seconds"),
        "status": "failed" if doc.get("error") else "ok",
    }


def _verdict_rows(doc: dict[str, Any]) -> list[dict[str, Any]]:
    return [{"verdict": v.get("name"), "claim": v.get("claim"), "outcome": v.get("outcome"), "value": v.get("value"),
             "spread": v.get("spread") if v.get("spread_kind") else None, "spread kind": v.get("spread_kind"),
             "tolerance": v.get("tolerance"), "seeds": v.get("seeds"), "how": v.get("how"), "detail": v.get("detail")}
            for v in doc.get("verdicts") or []]


def load_documents(folder: str | os.PathLike[str], names: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Read the study documents ``NAME.json`` of ``folder`` (all, sorted, or ``names`` in order).

    Raises
    ------
    FileNotFoundError
        If the folder, or a named document, does not exist.
    DataError
        If a document is not valid JSON or lacks the study keys.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such folder")
    paths = [folder / f"{n}.json" for n in names] if names is not None else sorted(folder.glob("*.json"))
    docs = []
    for p in paths:
        if not p.exists():
            raise FileNotFoundError(f"{p}: no such file")
        try:
            doc = json.loads(p.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise DataError(f"{p} is not a valid study document: {exc}") from None
        if not isinstance(doc, dict) or any(k not in doc for k in _REQUIRED):
            if names is None and not (isinstance(doc, dict) and "study" in doc):
                continue  # another JSON file in the folder (e.g. a model)
            raise DataError(f"{p} is not a study document: it needs the keys {list(_REQUIRED)}")
        _check_document(doc, p)
        docs.append(doc)
    return docs


def _check_document(doc: dict[str, Any], path: Path) -> None:
    """The types the report relies on, a :class:`DataError` naming the file and the field otherwise.

    Figure names must be plain file names of the folder: the HTML report embeds the files they name.
    """
    def need(ok: bool, what: str) -> None:
        if not ok:
            raise DataError(f"{path} is not a valid study document: {what}")

    def rows(key: str) -> bool:
        return isinstance(doc.get(key), list) and all(isinstance(r, dict) for r in doc[key])

    need(isinstance(doc["study"], str) and isinstance(doc["title"], str), "'study' and 'title' must be strings")
    need(rows("table") and rows("reference"), "'table' and 'reference' must be lists of rows (objects)")
    need("verdicts" not in doc or rows("verdicts"), "'verdicts' must be a list of objects")
    need(isinstance(doc.get("notes", []), list) and all(isinstance(n, str) for n in doc.get("notes", [])),
         "'notes' must be a list of strings")
    figures = doc["figures"]
    need(isinstance(figures, list) and all(isinstance(f, str) and f and Path(f).name == f and f not in (".", "..")
                                           for f in figures), "'figures' must be file names in its folder")
    need(isinstance(doc["seconds"], (int, float)) and not isinstance(doc["seconds"], bool),
         "'seconds' must be a number")


# --------------------------------------------------------------------------- markdown
def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """Rows (dicts sharing most keys) as a GitHub markdown table: cells by :func:`format_cell`, ``|`` escaped."""
    if not rows:
        return "_(no rows)_\n"
    cols = table_columns(rows)

    def esc(s: str) -> str:
        return s.replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(esc(c) for c in cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(esc(format_cell(r.get(c))) for c in cols) + " |" for r in rows]
    return "\n".join(lines) + "\n"



def _anchor(name: str) -> str:
    return "study-" + "".join(ch if ch.isalnum() else "-" for ch in name.lower())


def _markdown(docs: Sequence[dict[str, Any]], header: list[str]) -> str:
    parts = ["# pwaopt studies: thesis vs pwaopt\n", *header, "",
             "## Summary\n", markdown_table([summary_row(d) for d in docs]), ""]
    for d in docs:
        parts.append(f"## {d['study']}: {d.get('title', '')}\n")
        parts.append(f"{format_cell(d.get('seconds'))} s, seed {d.get('seed', '')}"
                     f"{', quick version' if d.get('quick') else ''}.\n")
        if d.get("error"):
            parts.append(f"**failed**: {d['error']}\n")
        parts += ["### pwaopt\n", markdown_table(d.get("table") or [])]
        if d.get("reference"):
            parts += ["### Thesis\n", markdown_table(d["reference"])]
            rows, _ = compare(d)
            parts += ["### Side by side\n", markdown_table(rows)]
        if d.get("verdicts"):
            parts += ["### Verdicts\n", markdown_table(_verdict_rows(d))]
        if d.get("notes"):
            parts += ["### Notes\n"] + [f"- {n}" for n in d["notes"]] + [""]
        parts += [f"![{f}]({f})\n" for f in d.get("figures", [])]
    return "\n".join(parts)


# --------------------------------------------------------------------------- html
_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:2em auto;max-width:1400px;
padding:0 1em;color:#222}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}h3{font-size:1.05em}
table{border-collapse:collapse;font-size:.82em;margin:.5em 0}
th,td{border:1px solid #ccc;padding:.2em .5em;text-align:right;white-space:nowrap}
th{background:#f0f0f0}td.text{text-align:left;white-space:normal}
.pair{display:flex;flex-wrap:wrap;gap:2em;align-items:flex-start}.pair>div{overflow-x:auto;max-width:100%}
.failed{color:#b00;font-weight:bold}.ok{color:#070}
img{max-width:100%;border:1px solid #ddd;margin:.5em 0}
.note{color:#555;font-size:.9em}
"""


def _html_table(rows: Sequence[dict[str, Any]], link_first: bool = False) -> str:
    if not rows:
        return "<p><em>(no rows)</em></p>"
    cols = table_columns(rows)
    out = ["<table><thead><tr>", *(f"<th>{html.escape(str(c))}</th>" for c in cols), "</tr></thead><tbody>"]
    for r in rows:
        out.append("<tr>")
        for k, c in enumerate(cols):
            v = r.get(c)
            text = html.escape(format_cell(v))
            cls = ' class="text"' if isinstance(v, str) else ""
            if c == "status":
                cls = f' class="{"failed" if v == "failed" else "ok"}"'
            elif c == "outcome":
                cls = {"reproduced": ' class="ok"', "holds": ' class="ok"', "not reproduced": ' class="failed"',
                       "fails": ' class="failed"'}.get(str(v), "")
            if link_first and k == 0:
                text = f'<a href="#{_anchor(str(v))}">{text}</a>'
            out.append(f"<td{cls}>{text}</td>")
        out.append("</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def _html(docs: Sequence[dict[str, Any]], folder: Path, header: list[str]) -> str:
    body = ["<h1>pwaopt studies: thesis vs pwaopt</h1>"]
    body += [f"<p>{html.escape(h)}</p>" for h in header]
    body += ["<h2>Summary</h2>", _html_table([summary_row(d) for d in docs], link_first=True)]
    for d in docs:
        body.append(f'<h2 id="{_anchor(d["study"])}">{html.escape(d["study"])}: {html.escape(d.get("title", ""))}</h2>')
        body.append(f'<p class="note">{format_cell(d.get("seconds"))} s, seed {d.get("seed", "")}'
                    f'{", quick version" if d.get("quick") else ""}.</p>')
        if d.get("error"):
            body.append(f'<p class="failed">failed: {html.escape(d["error"])}</p>')
        body.append('<div class="pair"><div><h3>pwaopt</h3>' + _html_table(d.get("table") or []) + "</div>")
        if d.get("reference"):
            body.append("<div><h3>Thesis</h3>" + _html_table(d["reference"]) + "</div>")
        body.append("</div>")
        if d.get("reference"):
            rows, _ = compare(d)
            body.append("<details><summary>Side by side (matched rows)</summary>" + _html_table(rows) + "</details>")
        if d.get("verdicts"):
            body.append("<h3>Verdicts</h3>" + _html_table(_verdict_rows(d)))
        if d.get("notes"):
            body.append("<ul>" + "".join(f'<li class="note">{html.escape(n)}</li>' for n in d["notes"]) + "</ul>")
        for f in d.get("figures", []):
            p = folder / f
            if p.exists():
                data = base64.b64encode(p.read_bytes()).decode("ascii")
                body.append(f'<figure><img alt="{html.escape(f)}" src="data:image/png;base64,{data}">'
                            f"<figcaption class=\"note\">{html.escape(f)}</figcaption></figure>")
            else:
                body.append(f'<p class="failed">missing figure {html.escape(f)}</p>')
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<title>pwaopt studies</title><style>" + _CSS + "</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")


def write_report(
    folder: str | os.PathLike[str],
    docs: Sequence[dict[str, Any]] | None = None,
    *,
    wall_seconds: float | None = None,
) -> tuple[Path, Path]:
    """Write ``folder/index.md`` and the self-contained ``folder/index.html``.

    Parameters
    ----------
    folder : path-like
        Where the study documents and figures are (and the report goes).
    docs : sequence of dict, optional
        The documents to report, in order; default: every study document
        in ``folder`` (:func:`load_documents`).
    wall_seconds : float, optional
        Wall time of the whole run, shown in the header.

    Returns
    -------
    (Path, Path)
        The markdown and HTML files.
    """
    folder = Path(folder)
    docs = load_documents(folder) if docs is None else list(docs)
    from pwaopt import __version__

    failed = [d["study"] for d in docs if d.get("error")]
    total = sum(float(d.get("seconds") or 0.0) for d in docs)
    header = [
        f"pwaopt {__version__}, {_dt.datetime.now().strftime('%Y-%m-%d %H:%M')}: {len(docs)} studies"
        + (f", {len(failed)} failed ({', '.join(failed)})" if failed else "")
        + f"; {total:.1f} s of study time" + (f", {wall_seconds:.1f} s wall time" if wall_seconds else "") + ".",
        "Thesis: Lai Chow Yin, Identification and Control of Nonlinear Systems using Multiple Models, NUS 2011. "
        "Relative differences are |a - b| / max(|a|, |b|) over each study's declared result columns and the "
        "thesis's columns of the same names; verdicts are computed from each run's numbers (see each study).",
    ]
    md_path = folder / "index.md"
    html_path = folder / "index.html"
    markdown, page = _markdown(docs, header), _html(docs, folder, header)
    with OutputSet({"index.md": md_path, "index.html": html_path}) as files:  # both or neither
        files.stage_text("index.md", markdown)
        files.stage_text("index.html", page)
    return md_path, html_path
