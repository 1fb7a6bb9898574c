"""Independent cases and whole studies run the same in turn, in joblib processes and on a Dask cluster."""

from __future__ import annotations

import io
import sys

import pytest

from pwaopt import progress
from pwaopt.exceptions import OutputPathError
from pwaopt.studies import _framework as fw
from pwaopt.studies import _parallel
from pwaopt.studies.table_2_1 import _single_start

CASES = [(seed, 0.0) for seed in range(4)]
STUDIES = ["table-2-1", "fig-5-3"]


def _tables(docs):
    """Tables without wall-clock columns (the only entries allowed to differ between runs), and the verdicts."""
    timing = ("second", "ms per", "peak")
    return {d["study"]: ([{k: v for k, v in r.items() if not any(t in k for t in timing)} for r in d["table"]],
                         [(v["name"], v["outcome"]) for v in d["verdicts"] if not v["timing"]])
            for d in docs}


@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    out = tmp_path_factory.mktemp("seq")
    return [_single_start(c) for c in CASES], fw.run_studies(STUDIES, out, quick=True, jobs=1)


def test_context_validates_backend_and_jobs():
    with pytest.raises(ValueError, match="backend must be one of loky, dask"):
        fw.StudyContext(backend="spark")
    with pytest.raises(ValueError, match="jobs must be an integer of at least 1"):
        fw.StudyContext(jobs=0)


def test_map_keeps_order_locally(sequential):
    expected, _ = sequential
    assert fw.StudyContext(jobs=1).map(_single_start, CASES) == expected
    assert fw.StudyContext(jobs=2).map(_single_start, CASES) == expected


def test_run_studies_side_by_side_equals_in_turn(sequential, tmp_path):
    _, docs1 = sequential
    docs2 = fw.run_studies(STUDIES, tmp_path, quick=True, jobs=2)
    assert [d["study"] for d in docs2] == STUDIES
    assert _tables(docs2) == _tables(docs1)
    for d in docs2:
        assert (tmp_path / f"{d['study']}.json").exists()
        for f in d["figures"]:
            assert (tmp_path / f).stat().st_size > 0


def test_failing_study_is_recorded_not_raised(tmp_path):
    def broken(ctx):
        raise ValueError("no data for this study")

    fw.study("zz-broken", "A study that fails")(broken)
    try:
        docs = fw.run_studies(["zz-broken"], tmp_path, quick=True)
    finally:
        fw._REGISTRY.remove("zz-broken")
    assert docs[0]["error"] == "ValueError: no data for this study" and docs[0]["table"] == []
    assert "failed" in (tmp_path / "zz-broken.md").read_text()


def test_a_batch_keeps_what_finished_before_an_interrupt_and_records_any_error(tmp_path):
    def asserting(ctx):
        raise AssertionError("an internal check")  # not one of the error kinds recorded before: it ended the batch

    def interrupted(ctx):
        raise KeyboardInterrupt

    fw.study("zz-assert", "A study whose own check fails")(asserting)
    fw.study("zz-interrupted", "A study interrupted")(interrupted)
    try:
        docs = fw.run_studies(["table-2-1", "zz-assert"], tmp_path / "a", quick=True)
        assert docs[1]["error"] == "AssertionError: an internal check" and "table" in docs[0]
        with pytest.raises(KeyboardInterrupt):  # in turn: table-2-1 runs first, then the interrupt
            fw.run_studies(["table-2-1", "zz-interrupted"], tmp_path / "b", quick=True, jobs=1)
    finally:
        fw._REGISTRY.remove("zz-assert")
        fw._REGISTRY.remove("zz-interrupted")
    assert (tmp_path / "b" / "table-2-1.json").exists() and (tmp_path / "b" / "table-2-1.md").exists()
    assert not (tmp_path / "b" / "zz-interrupted.json").exists()


def test_a_document_target_that_cannot_be_written_fails_before_running(tmp_path):
    (tmp_path / "table-2-1.md").mkdir()  # the study ran, then its JSON and PNG were written beside no MD
    with pytest.raises(OutputPathError, match="table-2-1.md .* is a folder"):
        fw.run_study("table-2-1", tmp_path, quick=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table-2-1.md"]


def test_unknown_study_fails_before_running(tmp_path):
    with pytest.raises(ValueError, match="unknown study"):
        fw.run_studies(["table-2-1", "nope"], tmp_path, quick=True)
    assert not any(tmp_path.iterdir())


@pytest.mark.slow
def test_dask_backend_gives_the_same_results(sequential, tmp_path):
    pytest.importorskip("dask.distributed")
    expected, docs1 = sequential
    try:
        ctx = fw.StudyContext(jobs=2, backend="dask")
        assert ctx.map(_single_start, CASES) == expected
        def slow_first(k):  # a local function: sent by value (workers cannot import a test module)
            import time

            time.sleep(0.3 * (3 - k))  # the first case waits longest: the cases finish out of order
            return k

        finished = []
        assert _parallel.parallel_map(slow_first, range(4), jobs=2, backend="dask",
                                      on_result=finished.append) == [0, 1, 2, 3]
        assert sorted(finished) == [0, 1, 2, 3]  # each result handed over once, as it came back
        docs = fw.run_studies(STUDIES, tmp_path, quick=True, jobs=2, backend="dask")
        assert _tables(docs) == _tables(docs1)
        # a single study whose own cases go to the cluster
        one = fw.run_study("table-2-1", tmp_path / "one", quick=True, jobs=2, backend="dask")
        assert _tables([one]) == _tables(docs1[:1])
    finally:
        fw.close_dask()
    assert not _parallel._DASK_CLIENTS


def test_dask_missing_scheduler_is_an_oserror():
    pytest.importorskip("dask.distributed")
    with pytest.raises(OSError, match="cannot reach the Dask scheduler"):
        fw.dask_client("tcp://127.0.0.1:9", 1, timeout=1.0)


# ----------------------------------------------------------------------------- progress
def test_progress_is_quiet_off_a_terminal(monkeypatch):
    buf = io.StringIO()
    monkeypatch.setattr(sys, "stderr", buf)
    assert not progress.is_enabled()
    assert list(progress.progress(range(3), "x")) == [0, 1, 2]
    assert buf.getvalue() == ""


def test_progress_on_a_terminal_and_switch(monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    buf = Tty()
    monkeypatch.setattr(sys, "stderr", buf)
    assert progress.is_enabled()
    assert list(progress.progress(range(3), "counting")) == [0, 1, 2]
    assert "counting" in buf.getvalue()
    try:
        progress.set_enabled(False)
        assert not progress.is_enabled() and progress.is_enabled(True)
        progress.set_enabled(True)
        assert progress.is_enabled()
    finally:
        progress.set_enabled(None)
    with pytest.raises(TypeError):
        progress.set_enabled(1)
