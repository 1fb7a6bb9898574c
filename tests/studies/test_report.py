"""The study report: declared columns only, matching thesis rows, the summary line, index.md and index.html."""

from __future__ import annotations

import base64
import json
import re

import pytest
from matplotlib.figure import Figure

from pwaopt.exceptions import DataError
from pwaopt.studies._framework import check
from pwaopt.studies.report import compare, differences, format_cell, load_documents, summary_row, write_report


def doc(name="s", table=None, reference=None, figures=(), **extra):
    return {"study": name, "title": f"title of {name}", "table": table or [], "reference": reference or [],
            "figures": list(figures), "seconds": 1.5, "notes": ["a note"], "quick": True, "seed": 0, **extra}


def test_compare_matches_by_label_columns():
    d = doc(table=[{"method": "LGM", "N": 2, "fit": 80.0, "extra": 1.0}, {"method": "LHM", "N": 2, "fit": 90.0}],
            reference=[{"method": "LHM", "N": 2, "fit": 92.0}, {"method": "LGM", "N": 2, "fit": 80.0}],
            compare=["fit"])
    rows, diffs = compare(d)
    assert rows == [{"method": "LHM", "N": 2, "fit": 90.0, "fit (thesis)": 92.0},
                    {"method": "LGM", "N": 2, "fit": 80.0, "fit (thesis)": 80.0}]
    assert diffs == pytest.approx([2 / 92, 0.0])


def test_compare_by_position_without_labels_and_relaxed_labels():
    rows, diffs = compare(doc(table=[{"a": 1.0}, {"a": 2.0}], reference=[{"a": 1.0}, {"a": 4.0}], compare=["a"]))
    assert [r["a"] for r in rows] == [1.0, 2.0] and diffs == pytest.approx([0.0, 0.5])
    # a label the table spells differently is dropped from the match, the others still match
    rows, _ = compare(doc(table=[{"m": "LGM", "tol": 1e-6, "k": 3.0}, {"m": "LHM", "tol": 1e-6, "k": 4.0}],
                          reference=[{"m": "LHM", "tol": "acceptable", "k": 5.0}], compare=["k"]))
    assert rows[0]["k"] == 4.0 and rows[0]["k (thesis)"] == 5.0


def test_compare_unmatched_row_and_no_reference():
    rows, diffs = compare(doc(table=[{"m": "A", "v": 1.0}], reference=[{"m": "Z", "v": 2.0}], compare=["v"]))
    assert rows == [{"m": "Z", "v": None, "v (thesis)": 2.0}] and diffs == []
    assert compare(doc(table=[{"v": 1.0}])) == ([], [])


def test_summary_row():
    d = doc(table=[{"k": 1, "a": 1.0}, {"k": 2, "a": 2.0}, {"k": 3, "a": 3.0}],
            reference=[{"k": 1, "a": 1.0}, {"k": 2, "a": 4.0}, {"k": 3, "a": 3.0}], compare=["a"])
    row = summary_row(d)
    assert row["values compared"] == 3 and row["median rel. diff"] == 0.0 and row["max rel. diff"] == 0.5
    # the largest differences are named by column and row, largest first
    assert row["largest differences"].startswith("a [k=2]: 2.0000 vs 4.0000 (0.50)")
    assert row["status"] == "ok" and summary_row(doc(error="ValueError: x"))["status"] == "failed"
    assert summary_row(doc())["median rel. diff"] is None


def test_format_cell():
    assert format_cell(1.23456789) == "1.2346" and format_cell(1e-5) == "1.000e-05"
    assert format_cell(None) == "" and format_cell(3) == "3" and format_cell(True) == "True"
    assert format_cell(float("nan")) == "nan" and format_cell("x") == "x"


def _png(path):
    fig = Figure(figsize=(2, 1))
    fig.add_subplot().plot([0, 1], [1, 0])
    fig.savefig(path)


def test_write_report_is_self_contained(tmp_path):
    _png(tmp_path / "f1.png")
    verdict = check("v small", "v is small", [0.5], bound=1.0, sense="<=", tolerance=0.0, how="v").to_dict()
    docs = [doc("b", table=[{"k": 1, "v": 0.5}], reference=[{"k": 1, "v": 0.6}], figures=["f1.png"], compare=["v"],
                verdicts=[verdict]),
            doc("a", table=[{"v": 1.0}], error="RuntimeError: broke")]
    for d in docs:
        (tmp_path / f"{d['study']}.json").write_text(json.dumps(d))
    (tmp_path / "model.json").write_text(json.dumps({"format": "pwaopt.PWARX"}))  # not a study: skipped
    md, html = write_report(tmp_path, wall_seconds=3.0)
    text = html.read_text()
    assert text.startswith("<!DOCTYPE html>") and "3.0 s wall time" in text
    srcs = re.findall(r'src="([^"]*)"', text)
    assert len(srcs) == 1 and srcs[0].startswith("data:image/png;base64,")
    assert base64.b64decode(srcs[0].split(",", 1)[1]) == (tmp_path / "f1.png").read_bytes()
    assert "<link" not in text and "<script" not in text  # nothing fetched from elsewhere
    assert 'id="study-a"' in text and 'href="#study-b"' in text and "failed: RuntimeError: broke" in text
    mdt = md.read_text()
    assert mdt.index("## a:") < mdt.index("## b:")  # sorted by name
    assert "### Side by side" in mdt and "v (thesis)" in mdt and "![f1.png](f1.png)" in mdt
    assert "1 failed (a)" in mdt
    assert "### Verdicts" in mdt and "v is small" in mdt and "1 reproduced" in mdt
    assert "<h3>Verdicts</h3>" in text and '<td class="ok">reproduced</td>' in text


def test_missing_figure_is_reported(tmp_path):
    write_report(tmp_path, [doc("x", table=[{"v": 1.0}], figures=["gone.png"])])
    assert "missing figure gone.png" in (tmp_path / "index.html").read_text()


def test_report_is_written_as_a_set(tmp_path):
    from pwaopt.exceptions import OutputPathError

    (tmp_path / "index.md").write_text("old report\n")
    (tmp_path / "index.html").mkdir()  # the HTML target cannot be written
    with pytest.raises(OutputPathError, match="index.html"):
        write_report(tmp_path, [doc("x", table=[{"v": 1.0}])])
    assert (tmp_path / "index.md").read_text() == "old report\n"  # no new markdown beside no HTML
    assert sorted(p.name for p in tmp_path.iterdir()) == ["index.html", "index.md"]  # nothing staged left


def test_load_documents_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such folder"):
        load_documents(tmp_path / "nowhere")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(DataError, match="not a valid study document"):
        load_documents(tmp_path)
    (tmp_path / "bad.json").write_text('{"study": "bad"}')
    with pytest.raises(DataError, match="is not a study document"):
        load_documents(tmp_path, ["bad"])
    with pytest.raises(FileNotFoundError):
        load_documents(tmp_path, ["other"])



@pytest.mark.parametrize(
    ("change", "message"),
    [({"table": [1, 2]}, "'table' and 'reference' must be lists of rows"),  # each a traceback before
     ({"table": {"a": 1}}, "'table' and 'reference' must be lists of rows"),
     ({"verdicts": ["x"]}, "'verdicts' must be a list of objects"),
     ({"study": 5}, "'study' and 'title' must be strings"),
     ({"figures": ["/etc/hostname"]}, "'figures' must be file names in its folder"),  # was embedded in the HTML
     ({"figures": ["../f.png"]}, "'figures' must be file names in its folder"),
     ({"seconds": "1"}, "'seconds' must be a number")],
)
def test_a_document_of_the_wrong_shape_is_refused_naming_the_field(tmp_path, change, message):
    (tmp_path / "s.json").write_text(json.dumps({**doc("s", table=[{"v": 1.0}]), **change}))
    with pytest.raises(DataError, match=f"s.json is not a valid study document: {re.escape(message)}"):
        load_documents(tmp_path)


def test_a_damaged_study_document_is_not_skipped_as_another_file(tmp_path):
    (tmp_path / "s.json").write_text('{"study": "s", "title": "t"}')  # it vanished from the report before
    with pytest.raises(DataError, match="is not a study document: it needs the keys"):
        load_documents(tmp_path)


def test_compare_is_strict_and_honours_declared_keys():
    # the quick run lacks N=8: no match rather than a wrong one
    rows, diffs = compare(doc(table=[{"method": "IV", "N": 2, "s": 0.1}], reference=[{"method": "IV", "N": 8, "s": 120.0}],
                              compare=["s"]))
    assert rows[0]["s"] is None and diffs == []
    # integer results (successes) would block a match: the study declares its keys
    d = doc(table=[{"method": "LGM", "noise": 0.0, "successes": 4}, {"method": "LGM", "noise": 0.2, "successes": 9}],
            reference=[{"method": "LGM", "noise": 0.2, "successes": 10}], keys=["method", "noise"],
            compare=["successes"])
    rows, _ = compare(d)
    assert rows == [{"method": "LGM", "noise": 0.2, "successes": 9, "successes (thesis)": 10}]


def test_only_declared_result_columns_are_compared():
    # the constant "true" column and the thesis's own numbers repeated in our table are never compared
    table = [{"parameter": "a1", "true": 2.0, "estimate": 1.9, "thesis": 2.0003},
             {"parameter": "a2", "true": 0.0, "estimate": 0.4, "thesis": 0.0216}]
    reference = [{"parameter": "a1", "true": 2.0, "estimate": 2.0003}, {"parameter": "a2", "true": 0.0, "estimate": 0.0216}]
    d = doc(table=table, reference=reference, keys=["parameter"], compare=["estimate"])
    rows, diffs = compare(d)
    assert [list(r) for r in rows] == [["parameter", "estimate", "estimate (thesis)"]] * 2
    assert diffs == pytest.approx([0.1003 / 2.0003, (0.4 - 0.0216) / 0.4])
    assert [x["row"] for x in differences(d)] == ["parameter=a1", "parameter=a2"]
    # without the declaration nothing is compared, and the summary says why
    undeclared = doc(table=table, reference=reference, keys=["parameter"])
    assert compare(undeclared)[1] == [] and summary_row(undeclared)["values compared"] == 0
    assert summary_row(undeclared)["largest differences"] == "no result columns declared"


def test_compare_rows_restricts_the_thesis_rows():
    table = [{"iteration": 0, "a": 0.3}, {"iteration": "final", "a": 2.0}]
    reference = [{"iteration": 0, "a": 0.9}, {"iteration": "final", "a": 2.0001}]
    d = doc(table=table, reference=reference, keys=["iteration"], compare=["a"], compare_rows={"iteration": ["final"]})
    rows, diffs = compare(d)
    assert rows == [{"iteration": "final", "a": 2.0, "a (thesis)": 2.0001}] and len(diffs) == 1


def test_summary_counts_verdicts_by_outcome():
    v = [check("x", "x", [1.0], bound=0.0, sense=">=", tolerance=0.0, how="h").to_dict(),
         check("y", "y", [-1.0], bound=0.0, sense=">=", tolerance=0.0, how="h").to_dict(),
         check("z", "z", [0.0, 2.0], bound=0.5, sense=">=", tolerance=0.0, how="h").to_dict()]
    assert summary_row(doc(table=[{"a": 1.0}], verdicts=v))["verdicts"] == "1 reproduced, 1 not reproduced, 1 tie"
