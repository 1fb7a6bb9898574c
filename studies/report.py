"""One report of many study results: ``index.md`` and a self-contained ``index.html``.

:func:`write_report` reads the documents ``NAME.json`` that ``pwaopt study``
writes (keys ``study, title, table, reference, figures, seconds, notes``)
from a folder and writes

* ``index.md``: a summary table of thesis vs pwaopt, then per study our
  table, the thesis's table, the matched values side by side, the notes and
  the figures (linked);
* ``index.html``: the same page with every figure embedded as a base64 PNG,
  so the one file can be mailed or archived.

Matching rows (:func:`compare`): the thesis's rows are matched to ours by
the document's ``keys`` (columns a study declares with
``StudyResult(keys=[...])``), else by every label column (text or integer
values in both tables, e.g. ``method``, ``N``, ``iteration``), all of
which must agree; a thesis row with no such row of ours (e.g. a case the
``--quick`` version skips) is shown unmatched.  With no label column, rows
are matched by position when both tables have the same length. Every numeric column
both tables have (except columns of ours named "thesis ...", which repeat
the thesis's numbers) is then shown as ``pwaopt`` beside ``thesis``, and the
summary gives the median and largest symmetric relative difference
``|a - b| / max(|a|, |b|)`` (0 for two zeros) of the matched values.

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

__all__ = [
    "compare",
    "format_cell",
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


def compare(doc: dict[str, Any]) -> tuple[list[dict[str, Any]], list[float]]:
    """Match the thesis's rows of ``doc`` with ours.

    Parameters
    ----------
    doc : dict
        A study document (``table``, ``reference``).

    Returns
    -------
    rows : list of dict
        One row per thesis row: its label columns, then for every shared
        numeric column ``col`` the entries ``"col"`` (ours, ``None`` when no
        row matched) and ``"col (thesis)"``.
    differences : list of float
        Symmetric relative differences of every matched pair of numbers.
    """
    table = list(doc.get("table") or [])
    reference = list(doc.get("reference") or [])
    if not reference:
        return [], []
    ref_cols: list[str] = []
    for r in reference:
        ref_cols.extend(k for k in r if k not in ref_cols)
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
    # columns of ours that merely repeat the thesis's numbers (e.g. "thesis Fit (%)") are not compared
    values = [c for c in ref_cols if c not in labels and c in tab_cols and "thesis" not in c.lower()]
    rows: list[dict[str, Any]] = []
    diffs: list[float] = []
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
        ours = table[match] if match is not None else {}
        row: dict[str, Any] = {c: ref.get(c) for c in labels}
        for c in values:
            if c not in ref:
                continue
            a, b = ours.get(c), ref[c]
            row[c] = a
            row[f"{c} (thesis)"] = b
            if _is_number(a) and _is_number(b):
                diffs.append(_rel(float(a), float(b)))
        rows.append(row)
    return rows, diffs


def summary_row(doc: dict[str, Any]) -> dict[str, Any]:
    """The line of ``doc`` in the report's thesis-vs-pwaopt summary table."""
    _, diffs = compare(doc)
    diffs = sorted(diffs)
    median = None
    if diffs:
        n = len(diffs)
        median = diffs[n // 2] if n % 2 else 0.5 * (diffs[n // 2 - 1] + diffs[n // 2])
    return {
        "study": doc["study"],
        "title": doc.get("title", ""),
        "pwaopt rows": len(doc.get("table") or []),
        "thesis rows": len(doc.get("reference") or []),
        "values compared": len(diffs),
        "median rel. diff": median,
        "max rel. diff": max(diffs) if diffs else None,
        "seconds": doc.get("seconds"),
        "status": "failed" if doc.get("error") else "ok",
    }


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
            if names is None:
                continue  # another JSON file in the folder (e.g. a model)
            raise DataError(f"{p} is not a study document: it needs the keys {list(_REQUIRED)}")
        docs.append(doc)
    return docs


# --------------------------------------------------------------------------- markdown
def _md_table(rows: Sequence[dict[str, Any]]) -> str:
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
             "## Summary\n", _md_table([summary_row(d) for d in docs]), ""]
    for d in docs:
        parts.append(f"## {d['study']}: {d.get('title', '')}\n")
        parts.append(f"{format_cell(d.get('seconds'))} s, seed {d.get('seed', '')}"
                     f"{', quick version' if d.get('quick') else ''}.\n")
        if d.get("error"):
            parts.append(f"**failed**: {d['error']}\n")
        parts += ["### pwaopt\n", _md_table(d.get("table") or [])]
        if d.get("reference"):
            parts += ["### Thesis\n", _md_table(d["reference"])]
            rows, _ = compare(d)
            parts += ["### Side by side\n", _md_table(rows)]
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
        "Relative differences are |a - b| / max(|a|, |b|) over the values both tables give.",
    ]
    md_path = folder / "index.md"
    html_path = folder / "index.html"
    md_path.write_text(_markdown(docs, header), encoding="utf-8")
    html_path.write_text(_html(docs, folder, header), encoding="utf-8")
    return md_path, html_path
