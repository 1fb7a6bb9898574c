"""``pwaopt refine`` and ``pwaopt identify --output-limits`` end to end, as subprocesses.

The session: a CSV of a two-mode PWA system (the one of tests/pwarx/test_refine.py,
with a little output noise), a PWARX identified from it by the CLI (logistic
classifier, so it takes a fraction of a second), refined with a small
``--max-iter``; the files written are loaded back and the printed report is
checked against the models in them.
"""

from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

import pwaopt as po
from pwaopt.pwarx import PWARX
from pwaopt.pwarx.smooth import SmoothPWARX

# true system: two affine ARX modes (na = nb = 1) switched by the sign of y(t)
THETA = np.array([[0.6, 1.0, 0.3], [0.3, 0.7, -0.3]])
GATE = (np.array([[-3.0], [3.0]]), np.array([0.0, 0.0]))
MAX_ITER = "30"


def run_cli(*args: object) -> subprocess.CompletedProcess:
    """Run ``python -m pwaopt.cli`` outside the checkout, so the installed package is the one tested."""
    with tempfile.TemporaryDirectory() as here:
        return subprocess.run(
            [sys.executable, "-m", "pwaopt.cli", *map(str, args)], check=False, capture_output=True, text=True,
            cwd=here, timeout=300,
        )


def _write_record(path: Path, n: int, seed: int) -> None:
    true = PWARX.from_parts(THETA, GATE, 1, 1, "modified")
    u = po.signals.uniform(n, -1.0, 1.0, random_state=seed)
    y = true.simulate(u, [0.0]) + 0.02 * np.random.default_rng(seed).standard_normal(n)
    path.write_text("u,y\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(u, y)))


def _read(path: Path) -> tuple[np.ndarray, np.ndarray]:
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    return np.array([float(r["u"]) for r in rows]), np.array([float(r["y"]) for r in rows])


def _rms(model, u: np.ndarray, y: np.ndarray) -> float:
    n0 = model.n_start
    sim = model.simulate(u, y[:n0])
    return float(np.sqrt(np.mean((sim[n0:] - y[n0:]) ** 2)))


def _one_line_error(proc: subprocess.CompletedProcess, message: str) -> None:
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert message in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """data.csv, val.csv, model.json (identified by the CLI) and its refinement (default output names)."""
    d = tmp_path_factory.mktemp("refine_session")
    _write_record(d / "data.csv", 300, 3)
    _write_record(d / "val.csv", 200, 4)
    ide = run_cli("-q", "identify", d / "data.csv", "-N", "2", "--na", "1", "--nb", "1", "--classifier",
                  "logistic", "--output-limits", "none", "10", "-o", d / "model.json")
    assert ide.returncode == 0, ide.stderr
    ref = run_cli("-q", "refine", d / "model.json", d / "data.csv", "--validation", d / "val.csv",
                  "--max-iter", MAX_ITER, "--hard", d / "hard.json")
    assert ref.returncode == 0, ref.stderr
    return d, ide, ref


def test_identify_output_limits_are_saved(session):
    d, ide, _ = session
    assert "output limits [-inf, 10]" in ide.stdout
    doc = json.loads((d / "model.json").read_text())
    assert doc["params"]["output_limits"] == [None, 10.0]
    assert PWARX.load(d / "model.json").output_limits == (None, 10.0)


def test_refine_writes_loadable_files(session):
    d, _, ref = session
    refined = SmoothPWARX.load(d / "model-refined.json")  # the default output, beside MODEL
    hard = PWARX.load(d / "hard.json")
    assert refined.temperature == 1.0 and refined.n_models == 2 and (refined.na, refined.nb) == (1, 1)
    np.testing.assert_allclose(hard.theta_, refined.theta_)
    assert hard.output_limits == (None, 10.0)  # the model's limits survive the refinement
    assert (d / "model-refined.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {d / 'model-refined.json'}, {d / 'hard.json'}, {d / 'model-refined.png'}" in ref.stdout


def test_refine_report_matches_the_files(session):
    d, _, ref = session
    out = ref.stdout
    m = re.search(r"IPOPT: (\w+), (\d+) iterations, [\d.]+ s", out)
    assert m, out
    assert 1 <= int(m.group(2)) <= int(MAX_ITER)
    c = re.search(r"cost J: (\S+) -> (\S+)", out)
    assert c and float(c.group(2)) <= float(c.group(1))
    start = SmoothPWARX.from_pwarx(PWARX.load(d / "model.json"), 1.0)
    refined = SmoothPWARX.load(d / "model-refined.json")
    for name in ("data.csv", "val.csv"):
        r = re.search(rf"free-run RMS on {re.escape(name)}: (\S+) -> (\S+) \(hard limit: (\S+) -> (\S+)\)", out)
        assert r, out
        u, y = _read(d / name)
        assert float(r.group(1)) == pytest.approx(_rms(start, u, y), rel=1e-5)
        assert float(r.group(2)) == pytest.approx(_rms(refined, u, y), rel=1e-5)
        assert float(r.group(4)) == pytest.approx(_rms(PWARX.load(d / "hard.json"), u, y), rel=1e-5)
    # validation early stopping never makes the held-out run worse
    r = re.search(r"free-run RMS on val\.csv: (\S+) -> (\S+)", out)
    assert float(r.group(2)) <= float(r.group(1)) * (1 + 1e-9)


def test_simulate_and_predict_a_refined_model(session, tmp_path):
    d, _, _ = session
    sim = run_cli("-q", "simulate", d / "model-refined.json", d / "val.csv", "-o", tmp_path / "sim.csv")
    assert sim.returncode == 0, sim.stderr
    assert "Fit (simulation, 3.27)" in sim.stdout
    with (tmp_path / "sim.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 200 and set(rows[0]) == {"t", "u", "y", "y_simulated"}
    u, _ = _read(d / "val.csv")
    y0 = float(rows[0]["y"])
    np.testing.assert_allclose([float(r["y_simulated"]) for r in rows],
                               SmoothPWARX.load(d / "model-refined.json").simulate(u, [y0]), rtol=1e-12)
    pred = run_cli("-q", "predict", d / "model-refined.json", d / "val.csv", "-o", tmp_path / "pred.csv")
    assert pred.returncode == 0, pred.stderr
    assert "Fit (one-step, 3.27)" in pred.stdout and (tmp_path / "pred.png").exists()


def test_refine_a_smooth_file_with_options(session, tmp_path):
    d, _, _ = session
    proc = run_cli("-q", "refine", d / "model-refined.json", d / "data.csv", "--temperature", "0.5",
                   "--segments", "2", "--max-iter", "5", "--reg", "1e-3", "--hessian", "exact",
                   "--output-bounds", "none", "10", "-o", tmp_path / "again.json", "--figure", tmp_path / "f.png")
    assert proc.returncode == 0, proc.stderr
    assert "refined SmoothPWARX model-refined.json" in proc.stdout
    assert "temperature 0.5, 2 segment(s)" in proc.stdout and "output bounds [-inf, 10]" in proc.stdout
    assert "val.csv" not in proc.stdout  # no validation line without --validation
    assert SmoothPWARX.load(tmp_path / "again.json").temperature == 0.5
    assert (tmp_path / "f.png").exists() and not (tmp_path / "again.png").exists()


def test_refine_help_lists_its_options():
    proc = run_cli("refine", "--help")
    assert proc.returncode == 0
    text = " ".join(proc.stdout.split())
    for opt in ("--u", "--y", "--validation", "--temperature", "--reg", "--segments", "--max-iter", "--hessian",
                "--output-bounds", "--patience", "--max-work", "-o", "--hard", "--figure", "refined.json"):
        assert opt in text, opt


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("refine", "{d}/nope.json", "{d}/data.csv"), "nope.json: no such file"),
        (("refine", "{d}/model.json", "{d}/nope.csv"), "nope.csv: no such file"),
        (("refine", "{d}/data.csv", "{d}/data.csv"), "data.csv is not valid JSON"),  # not JSON
        (("refine", "{d}/model.json", "{d}/data.csv", "--temperature", "0"), "argument --temperature: must be > 0"),
        (("refine", "{d}/model.json", "{d}/data.csv", "--temperature", "-2"), "argument --temperature: must be > 0"),
        (("refine", "{d}/model.json", "{d}/data.csv", "--y", "out"), "no column 'out'"),
        (("refine", "{d}/model.json", "{d}/data.csv", "--patience", "3"), "--patience needs a validation record"),
        (("refine", "{d}/model.json", "{d}/data.csv", "--output-bounds", "2", "1"), "needs LO < HI"),
        (("identify", "{d}/data.csv", "--output-limits", "5", "1"), "--output-limits needs LO < HI, got 5 1"),
        (("identify", "{d}/data.csv", "--output-limits", "low", "1"), "--output-limits takes two numbers"),
        (("control", "{d}/model-refined.json", "--plant", "nl2", "--reference", "4.21"), "refine --hard"),
        (("refine", "{d}/model.json", "{d}/data.csv", "-o", "{d}/model.json"), "is an input of this command (MODEL.json"),
        (("refine", "{d}/model.json", "{d}/data.csv", "--hard", "{d}/model.json"), "is an input of this command (MODEL.json"),
        (("refine", "{d}/model.json", "{d}/data.csv", "--max-iter", "0"), "argument --max-iter: must be at least 1"),
        (("refine", "{d}/model.json", "{d}/data.csv", "--reg", "-1"), "reg"),
        (("identify", "{d}/data.csv", "--output-limits", "nan", "1"), "--output-limits"),
        (("refine", "{d}/model.json", "{d}/data.csv", "--max-work", "0"), "argument --max-work: must be > 0"),
        (("refine", "{d}/model.json", "{d}/data.csv", "--max-work", "100"),
         "exceeds the limit of 100; raise it with refine(..., max_work=W) or 'pwaopt refine --max-work W'"),
    ],
)
def test_bad_input_is_one_line(session, args, message):
    d, _, _ = session
    _one_line_error(run_cli(*(a.format(d=d) for a in args)), message)
