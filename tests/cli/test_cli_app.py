"""The command line's set-up and follow-ups: error handling of main, python -m pwaopt, identify's options.

In-process runs of :func:`pwaopt.cli.main` on a small NL2 record (fast
classifiers, ``--refinement none`` where the refinement is not the point).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

import pwaopt as po
from pwaopt.cli import app, main
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.params import DEFAULT_CLASSIFIER


def run(capsys, *args: object) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def record(tmp_path_factory) -> tuple[Path, np.ndarray, np.ndarray]:
    d = tmp_path_factory.mktemp("app")
    u = po.signals.uniform(300, -2.2, 2.2, random_state=3)
    y = po.models.get("nl2").simulate(u)
    path = d / "nl2.csv"
    path.write_text("u,y\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(u, y)))
    return path, u, y


# --------------------------------------------------------------------------- main's errors
def test_user_errors_are_one_line_with_exit_code_2(capsys, monkeypatch):
    def bad(args):
        raise FileNotFoundError("x.csv: no such file")

    monkeypatch.setitem(app.COMMANDS, "report", bad)
    code, _, err = run(capsys, "report", "somewhere")
    assert code == 2 and err == "pwaopt report: error: x.csv: no such file\n"


@pytest.mark.parametrize("exc", [TypeError("a bug"), ImportError("a missing module")])
def test_library_bugs_keep_their_traceback(capsys, monkeypatch, exc):
    def bug(args):
        raise exc

    monkeypatch.setitem(app.COMMANDS, "report", bug)
    with pytest.raises(type(exc)):
        main(["report", "somewhere"])


def test_the_dask_backend_without_dask_is_a_user_error(capsys, monkeypatch, tmp_path):
    from pwaopt.cli import studies as study_cmd

    monkeypatch.setattr(study_cmd.importlib.util, "find_spec", lambda name: None)
    code, _, err = run(capsys, "study", "table-2-1", "--quick", "--backend", "dask", "--out", tmp_path)
    assert code == 2 and "pip install 'pwaopt[dask]'" in err and len(err.splitlines()) == 1


def test_python_dash_m_pwaopt_runs_the_command_line():
    with tempfile.TemporaryDirectory() as here:
        for module in ("pwaopt", "pwaopt.cli"):
            proc = subprocess.run([sys.executable, "-m", module, "--version"], capture_output=True, text=True,
                                  cwd=here, timeout=300, check=False)
            assert proc.returncode == 0 and proc.stdout.startswith("pwaopt "), proc.stderr


# --------------------------------------------------------------------------- identify's options
def test_identify_offers_every_registered_classifier(capsys):
    with pytest.raises(SystemExit):
        main(["identify", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for kind in po.classifiers.names():
        assert kind in text
    assert "--refinement {none,cost-sensitive,joint}" in text and "--regressor {standard,modified}" in text


def test_an_unknown_classifier_is_refused_with_the_choices(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["identify", "data.csv", "--classifier", "forest"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "invalid choice: 'forest'" in err and "pairwise" in err and "rlp" in err


def test_building_the_parser_does_not_import_the_classifiers():
    code = ("import sys; from pwaopt.cli.parser import build_parser; build_parser(); "
            "print('pwaopt.classifiers' in sys.modules, 'sklearn.neural_network' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0 and proc.stdout.split() == ["False", "False"], proc.stderr


@pytest.mark.parametrize("refinement", ["none", "cost-sensitive"])
def test_the_two_step_refinements_are_the_estimators(capsys, record, tmp_path, refinement):
    """--refinement none (the thesis's two steps alone) and cost-sensitive give PWARX's own model."""
    path, u, y = record
    code, out, err = run(capsys, "-q", "identify", path, "-N", "2", "--classifier", "logistic", "--refinement",
                         refinement, "-o", tmp_path / "m.json", "--no-figure")
    assert code == 0, err
    assert f"classifier=logistic, regressor=standard, refinement={refinement}" in out
    saved = PWARX.load(tmp_path / "m.json")
    direct = PWARX(n_models=2, classifier="logistic", refinement=refinement, random_state=0).fit(u, y)
    assert saved.refinement == refinement
    np.testing.assert_allclose(saved.theta_, direct.theta_)
    np.testing.assert_array_equal(saved.simulate(u, y[:2]), direct.simulate(u, y[:2]))


def test_classifier_pairwise_and_the_default(capsys, record, tmp_path):
    path, _, _ = record
    code, out, err = run(capsys, "-q", "identify", path, "-N", "2", "--classifier", "pairwise", "--refinement",
                         "none", "-o", tmp_path / "p.json", "--no-figure")
    assert code == 0, err
    assert "classifier=pairwise" in out and PWARX.load(tmp_path / "p.json").classifier == "pairwise"
    code, out, err = run(capsys, "-q", "identify", path, "-N", "2", "--refinement", "none",
                         "-o", tmp_path / "d.json", "--no-figure")
    assert code == 0, err
    assert f"classifier={DEFAULT_CLASSIFIER}, regressor=standard" in out
