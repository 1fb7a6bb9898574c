"""A new user's session on the command line: identify, simulate, predict, control, transition, study.

Runs :func:`pwaopt.cli.main` in-process (an escaping exception would fail
the test, so "no traceback" is checked by every error case), with a fast
classifier so that the whole file stays well under a minute.
"""

from __future__ import annotations

import base64
import csv
import json
from pathlib import Path

import numpy as np
import pytest

import pwaopt as po
from pwaopt.cli import main

SUBCOMMANDS = ("demo", "identify", "simulate", "predict", "control", "transition", "study", "report")


def run(capsys, *args: str) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """A CSV of the plant NL2 (3.28), a test record, and a model identified from them by the CLI."""
    d = tmp_path_factory.mktemp("session")
    plant = po.models.get("nl2")
    u = po.signals.uniform(600, -2.2, 2.2, random_state=1)
    y = plant.simulate(u)
    with (d / "nl2.csv").open("w") as fh:
        fh.write("time,u,y\n" + "".join(f"{k},{float(a)!r},{float(b)!r}\n" for k, (a, b) in enumerate(zip(u, y))))
    ut = po.signals.input_3_26(200)
    yt = plant.simulate(ut)
    with (d / "test.csv").open("w") as fh:
        fh.write("u;y\n" + "".join(f"{float(a)!r};{float(b)!r}\n" for a, b in zip(ut, yt)))  # ';' is sniffed
    code = main(["--quiet", "identify", str(d / "nl2.csv"), "--u", "u", "--y", "y", "-N", "4", "--na", "2",
                 "--nb", "2", "--classifier", "logistic", "--regressor", "standard", "--validation",
                 str(d / "test.csv"), "-o", str(d / "model.json")])
    assert code == 0
    return d


# ----------------------------------------------------------------------------- help
def test_top_level_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for cmd in SUBCOMMANDS:
        assert cmd in out
    assert "--quiet" in out


@pytest.mark.parametrize(
    ("cmd", "options"),
    [
        ("identify", ("--u", "--y", "-N", "--na", "--nb", "--method", "--classifier", "--regressor", "--select",
                      "--figure", "--validation", "-o")),
        ("simulate", ("--u", "--y", "--y-init", "-o", "--figure")),
        ("predict", ("--u", "--y", "-o", "--figure")),
        ("control", ("--plant", "--reference", "--method", "--solver", "--lam", "--u-bounds", "--steps",
                     "square:AMP:PERIOD", "4.21", "FILE.csv:COLUMN")),
        ("transition", ("--symbolic", "-o", '"A"')),
        ("study", ("--list", "--out", "--quick", "--seed", "--jobs", "--data", "--backend", "--scheduler", "all")),
        ("report", ("DIR",)),
        ("demo", ("--out", "--seed")),
    ],
)
def test_subcommand_help(capsys, cmd, options):
    with pytest.raises(SystemExit) as exc:
        main([cmd, "--help"])
    assert exc.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    for opt in options:
        assert opt in out, f"{cmd} --help lacks {opt}"


def test_no_command_prints_help(capsys):
    code, out, _ = run(capsys)
    assert code == 2 and "identify" in out


# ----------------------------------------------------------------------------- the workflow
def test_identify_writes_model_and_figure(session):
    from pwaopt.pwarx import PWARX

    model = PWARX.load(session / "model.json")
    assert model.n_models == 4 and model.regressor == "standard"
    assert (session / "model.png").stat().st_size > 1000


def test_identify_prints_fits(capsys, session, tmp_path):
    code, out, err = run(capsys, "-q", "identify", session / "nl2.csv", "--u", "u", "--y", "y", "-N", "2",
                         "--classifier", "logistic", "-o", tmp_path / "m.json", "--figure", tmp_path / "f.png")
    assert code == 0, err
    assert "one-step" in out and "free run" in out and "Fit on the estimation data" in out
    assert (tmp_path / "m.json").exists() and (tmp_path / "f.png").exists()


@pytest.mark.slow
def test_identify_select(capsys, session, tmp_path):
    code, out, err = run(capsys, "-q", "identify", session / "nl2.csv", "--select", "-N", "1,2", "--na", "2",
                         "--nb", "1,2", "--classifier", "logistic", "-o", tmp_path / "sel.json")
    assert code == 0, err
    assert "order selection" in out and out.count("\n| ") >= 4  # header + 4 cases
    assert (tmp_path / "sel.json").exists()


def test_simulate_and_predict(capsys, session, tmp_path):
    code, out, err = run(capsys, "simulate", session / "model.json", session / "test.csv", "-o", tmp_path / "sim.csv")
    assert code == 0, err
    assert "Fit (simulation" in out
    rows = read_rows(tmp_path / "sim.csv")
    assert len(rows) == 200 and set(rows[0]) == {"t", "u", "y", "y_simulated"}
    assert (tmp_path / "sim.png").exists()
    code, out, err = run(capsys, "predict", session / "model.json", session / "test.csv")
    assert code == 0, err
    rows = read_rows(session / "test-predict.csv")
    assert rows[0]["y_predicted"] == "" and float(rows[-1]["y_predicted"]) == pytest.approx(
        float(rows[-1]["y"]), abs=1.0)
    assert (session / "test-predict.png").exists()


def test_simulate_without_output_column(capsys, session, tmp_path):
    (tmp_path / "u_only.csv").write_text("u\n" + "\n".join(str(v) for v in np.sin(np.arange(30) / 3)) + "\n")
    code, out, err = run(capsys, "simulate", session / "model.json", tmp_path / "u_only.csv", "--y-init", "0,0")
    assert code == 0, err
    assert set(read_rows(tmp_path / "u_only-simulate.csv")[0]) == {"t", "u", "y_simulated"}


@pytest.mark.parametrize(
    ("command", "u_col", "y_col", "header", "u_out", "y_out"),
    [("simulate", "t", "y", ["t_", "t", "y", "y_simulated"], "t", "y"),  # the time index overwrote input 't'
     ("predict", "y", "out", ["t", "y", "y_", "y_predicted"], "y", "y_")],  # the measured y overwrote input 'y'
)
def test_input_columns_keep_their_names_and_the_written_columns_step_aside(capsys, session, tmp_path, command,
                                                                          u_col, y_col, header, u_out, y_out):
    t = np.arange(40)
    u, y = np.sin(t / 3), np.cos(t / 5)
    (tmp_path / "clash.csv").write_text(f"{u_col},{y_col}\n" + "\n".join(f"{a},{b}" for a, b in zip(u, y)) + "\n")
    code, out, err = run(capsys, command, session / "model.json", tmp_path / "clash.csv", "--u", u_col, "--y", y_col,
                         "-o", tmp_path / "out.csv")
    assert code == 0, err
    rows = read_rows(tmp_path / "out.csv")
    assert list(rows[0]) == header
    np.testing.assert_allclose([float(r[u_out]) for r in rows], u, rtol=1e-12)
    np.testing.assert_allclose([float(r[y_out]) for r in rows], y, rtol=1e-12)


def test_control_tracks_reference(capsys, session, tmp_path):
    code, out, err = run(capsys, "control", session / "model.json", "--plant", "nl2", "--reference", "4.21",
                         "--method", "IV", "--solver", "exact", "--steps", "80", "-o", tmp_path / "cl.csv")
    assert code == 0, err
    assert "error variance" in out and "IV (exact)" in out
    rows = read_rows(tmp_path / "cl.csv")
    assert len(rows) == 80 and {"reference", "y", "u", "mode"} <= set(rows[0])
    err_var = np.var([float(r["reference"]) - float(r["y"]) for r in rows[1:]])
    assert err_var < np.var([float(r["reference"]) for r in rows])  # it tracks
    assert (tmp_path / "cl.png").exists()


def test_control_several_methods_and_csv_reference(capsys, session, tmp_path):
    (tmp_path / "ref.csv").write_text("r\n" + "\n".join(str(v) for v in po.signals.square_wave(40, period=20)) + "\n")
    code, out, err = run(capsys, "control", session / "model.json", "--plant", "nl2", "--reference",
                         f"{tmp_path / 'ref.csv'}:r", "--method", "I,IV", "-o", tmp_path / "two.csv")
    assert code == 0, err
    assert "| I |" in out and "| IV (exact) |" in out
    assert {"y_I", "y_IV", "u_I", "u_IV"} <= set(read_rows(tmp_path / "two.csv")[0])


def test_transition_numeric_matches_thesis(capsys, tmp_path):
    spec = {"A": [[[-0.5, 1], [-0.9, 0]], [[-0.7, 1], [-0.3, 0]]], "B": [[0.8, 0.3], [0.2, 0.4]], "C": [1, 0]}
    (tmp_path / "sys.json").write_text(json.dumps(spec))
    code, out, err = run(capsys, "transition", tmp_path / "sys.json")
    assert code == 0, err
    assert "4 transition models" in out and "sigma=(0, 1): y(t+2) = (-0.7) y(t+1) + (-0.9) y(t)" in out  # (5.75)
    doc = json.loads((tmp_path / "sys-transition.json").read_text())
    assert doc["n_modes"] == 2 and doc["order"] == 2 and len(doc["models"]) == 4
    m01 = next(m for m in doc["models"] if m["sequence"] == [0, 1])
    assert m01["alpha"] == [[[-0.9]], [[-0.7]]] and m01["beta"] == [[[0.3]], [[0.2]]]


def test_transition_symbolic(capsys, tmp_path):
    spec = {"A": [[["a", 1], ["b", 0]], [["c", 1], [0.5, 0]]], "B": [[1, 0], ["d", 1]], "C": [[1, 0]]}
    (tmp_path / "s.json").write_text(json.dumps(spec))
    code, out, err = run(capsys, "transition", tmp_path / "s.json", "--symbolic", "-o", tmp_path / "o.json")
    assert code == 0, err
    doc = json.loads((tmp_path / "o.json").read_text())
    assert doc["symbolic"] and doc["symbols"] == ["a", "b", "c", "d"]
    text = json.dumps(doc["models"])
    assert "a" in text and "b" in text
    assert len(doc["models"]) == 4 and "y(t+2) = " in out
    # mode 0 then 1: the coefficient of u(t+1) is B_1's first entry, d (observable canonical form)
    m01 = next(m for m in doc["models"] if m["sequence"] == [0, 1])
    assert m01["beta"][1] == [["d"]]


# ----------------------------------------------------------------------------- studies and the report
def test_study_subset_writes_report(capsys, tmp_path):
    code, out, err = run(capsys, "-q", "study", "table-2-1", "fig-5-3", "--quick", "--out", tmp_path)
    assert code == 0, err
    assert "2 studies in" in out
    html = (tmp_path / "index.html").read_text()
    md = (tmp_path / "index.md").read_text()
    assert "Summary" in md and "table-2-1" in md and "### Thesis" in md
    imgs = html.count('src="data:image/png;base64,')
    assert imgs == len(json.loads((tmp_path / "table-2-1.json").read_text())["figures"]) + len(
        json.loads((tmp_path / "fig-5-3.json").read_text())["figures"])
    payload = html.split('src="data:image/png;base64,')[1].split('"')[0]
    assert base64.b64decode(payload)[:8] == b"\x89PNG\r\n\x1a\n"
    code, out, err = run(capsys, "report", tmp_path)
    assert code == 0 and "2 studies" in out


def test_study_single_keeps_old_output(capsys, tmp_path):
    code, out, err = run(capsys, "study", "fig-5-3", "--quick", "--out", tmp_path)
    assert code == 0, err
    assert out.startswith("fig-5-3:") and not (tmp_path / "index.html").exists()


def test_quiet_draws_no_bar(capsys, tmp_path):
    code, out, err = run(capsys, "--quiet", "study", "fig-5-3", "table-2-1", "--quick", "--out", tmp_path)
    assert code == 0 and "\r" not in err and "it/s" not in err


# ----------------------------------------------------------------------------- bad files
BAD_CSV = {
    "nonnumeric.csv": ("u,y\n1,2\n2,x\n" + "1,1\n" * 10, "line 3, column 'y': 'x' is not a number"),
    "nan.csv": ("u,y\n1,2\nnan,1\n" + "1,1\n" * 10, "line 3, column 'u': nan is not finite"),
    "empty_cell.csv": ("u,y\n1,2\n,1\n" + "1,1\n" * 10, "line 3, column 'u': empty cell"),
    "short.csv": ("u,y\n1,2\n2,3\n", "has 2 data row(s); at least 5 are needed"),
    "no_header.csv": ("1,2\n2,3\n" * 5, "the first line must name the columns"),
    "empty.csv": ("", "is empty"),
}


def _one_line_error(code: int, err: str, message: str) -> None:
    assert code == 2
    assert message in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err


@pytest.mark.parametrize("name", sorted(BAD_CSV))
def test_identify_bad_csv(capsys, tmp_path, name):
    text, message = BAD_CSV[name]
    (tmp_path / name).write_text(text)
    code, _, err = run(capsys, "identify", tmp_path / name, "--classifier", "logistic", "-o", tmp_path / "m.json")
    _one_line_error(code, err, message)
    assert not (tmp_path / "m.json").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("identify", "{d}/nope.csv"), "nope.csv: no such file"),
        (("identify", "{d}/nl2.csv", "--y", "out"), "no column 'out'; its columns are 'time', 'u', 'y'"),
        (("identify", "{d}/nl2.csv", "--u", "u,v"), "no column 'v'"),
        (("identify", "{d}/nl2.csv", "-N", "1,2"), "need --select"),
        (("identify", "{d}/nl2.csv", "--partitions"), "--partitions chooses the partition family and needs --select"),
        (("identify", "{d}/nl2.csv", "--holdout", "both-ends"), "--holdout sets how --select scores the candidates"),
        (("identify", "{d}/nl2.csv", "--na", "two"), "--na must be integers"),
        (("simulate", "{d}/nope.json", "{d}/test.csv"), "nope.json: no such file"),
        (("simulate", "{d}/nl2.csv", "{d}/test.csv"), "nl2.csv is not valid JSON"),  # not JSON
        (("simulate", "{d}/not_model.json", "{d}/test.csv"), "unknown model file format"),
        (("predict", "{d}/model.json", "{d}/test.csv", "--y", "z"), "no column 'z'"),
        (("simulate", "{d}/model.json", "{d}/nl2.csv", "--u", "time,u"),
         "2 input column(s) but model.json has 1 input(s): name them with --u"),
        (("control", "{d}/model.json", "--plant", "nope", "--reference", "4.21"), "unknown plant 'nope'"),
        (("control", "{d}/model.json", "--plant", "nl2", "--reference", "wave"), "unknown reference 'wave'"),
        (("control", "{d}/model.json", "--plant", "nl2", "--reference", "{d}/nl2.csv:r"), "no column 'r'"),
        (("control", "{d}/model.json", "--plant", "nl2", "--reference", "4.21", "--method", "V"), "Method V needs"),
        (("control", "{d}/model.json", "--plant", "nl2", "--reference", "4.21", "--horizon", "3", "--method", "IV"),
         "--method chooses the mode of one-step-ahead control"),
        (("control", "{d}/model.json", "--plant", "nl2", "--reference", "4.21", "--horizon", "3"),
         "--horizon with --solver enumerate (the default) needs --u-bounds LO HI"),
        (("control", "{d}/model.json", "--plant", "nl2", "--reference", "4.21", "--horizon", "5000"),
         "--horizon 5000 exceeds the limit 1000 (the problem grows with the horizon): raise it with --max-horizon"),
        (("control", "{d}/model.json", "--plant", "nl2", "--reference", "4.21", "--horizon", "3", "--max-horizon", "2"),
         "--horizon 3 exceeds the limit 2"),
        (("control", "{d}/model.json", "--plant", "nl2", "--reference", "4.21", "--horizon", "30", "--u-bounds", "-2",
          "2", "--max-memory", "1e-6"), "exceeds the limit of 1 kB; raise it with max_memory (bytes; pwaopt control "
         "--max-memory GB)"),
        (("control", "{d}/svm.json", "--plant", "nl2", "--reference", "4.21", "--horizon", "3", "--solver", "milp",
          "--u-bounds", "-2", "2"), "--solver milp needs a model whose classifier has polyhedral regions; svm.json's"),
        (("transition", "{d}/nope.json"), "nope.json: no such file"),
        (("transition", "{d}/bad.json"), "is not valid JSON"),
        (("transition", "{d}/no_b.json"), "lacks key(s) ['B']"),
        (("transition", "{d}/list.json"), "must be a JSON object"),
        (("transition", "{d}/ragged.json"), "is not a rectangular matrix"),
        (("transition", "{d}/shape.json"), "must have p=2 rows"),
        (("transition", "{d}/unobservable.json"), "violates uniform observability"),
        (("transition", "{d}/names.json"), "add --symbolic"),
        (("transition", "{d}/nan.json"), "non-finite constant NaN"),
        (("study", "no-such-study"), "unknown study"),
        (("study", "tanks", "--quick", "--data", "{d}/nowhere"), "does not exist: give the folder holding"),
        (("study", "tanks", "--quick", "--data", "{d}/nl2.csv"), "is not a folder"),
        (("study", "all", "table-2-1"), "give it alone"),
        (("report", "{d}/nowhere"), "no such folder"),
    ],
)
def test_bad_input_is_one_line(capsys, session, args, message):
    d = session
    (d / "not_model.json").write_text('{"format": "something else"}')
    (d / "bad.json").write_text('{"A": [[[1]]], "B": ')
    (d / "no_b.json").write_text('{"A": [[[0.5]]], "C": [1]}')
    (d / "list.json").write_text("[1, 2]")
    (d / "ragged.json").write_text('{"A": [[[0.5, 1], [0]]], "B": [[1, 2]], "C": [1, 0]}')
    (d / "shape.json").write_text('{"A": [[[0.5, 1], [0, 0.2]]], "B": [[1, 2, 3]], "C": [1, 0]}')
    (d / "unobservable.json").write_text('{"A": [[[0.5, 0], [0, 0.2]]], "B": [[1, 2]], "C": [1, 0]}')
    (d / "names.json").write_text('{"A": [[["a", 1], [0, 0.2]]], "B": [[1, 2]], "C": [1, 0]}')
    (d / "nan.json").write_text('{"A": [[[NaN]]], "B": [[1]], "C": [1]}')
    if "{d}/svm.json" in args and not (d / "svm.json").exists():  # a model whose regions are not polyhedra
        u = po.signals.uniform(200, -2.2, 2.2, random_state=0)
        po.PWARX(n_models=2, na=2, nb=2, classifier="svm", refinement="none", random_state=0).fit(
            u, po.models.get("nl2").simulate(u)).save(d / "svm.json")
    code, _, err = run(capsys, *(a.format(d=d) for a in args))
    _one_line_error(code, err, message)
