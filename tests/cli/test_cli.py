"""End-to-end tests of the ``pwaopt`` command line."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from pwaopt.cli import main


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run ``python -m pwaopt.cli`` outside the checkout, so the installed package is the one tested."""
    with tempfile.TemporaryDirectory() as here:
        return subprocess.run(
            [sys.executable, "-m", "pwaopt.cli", *args], capture_output=True, text=True,
            cwd=cwd or here, timeout=600,
        )


def test_study_list(capsys):
    assert main(["study", "--list"]) == 0
    out = capsys.readouterr().out
    for name in ("table-2-1", "table-2-4", "fig-2-1", "bench-switched-ls"):
        assert name in out


def test_study_runs_and_writes_outputs(tmp_path):
    proc = run_cli("study", "table-2-3", "--quick", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "table-2-3.json").read_text())
    assert doc["study"] == "table-2-3" and doc["table"] and doc["reference"]
    assert (tmp_path / "table-2-3.md").exists()
    assert "thesis" in proc.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("study", "no-such-study"), "unknown study"),
        (("study",), "give a study name"),
        (("study", "table-2-1", "--jobs", "0"), "argument --jobs: must be at least 1, got 0"),
    ],
)
def test_user_errors_are_one_line(args, message):
    proc = run_cli(*args)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_no_command_prints_help():
    proc = run_cli()
    assert proc.returncode == 2 and "study" in proc.stdout


@pytest.mark.slow
def test_demo(tmp_path):
    proc = run_cli("demo", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert "figure:" in proc.stdout
    assert any(tmp_path.glob("*.png"))


@pytest.mark.parametrize("flag", ["-N", "--na", "--nb"])
def test_an_empty_order_list_is_an_error_not_the_default(tmp_path, capsys, flag):
    rng = np.random.default_rng(0)
    u = rng.uniform(-1, 1, 100)
    csv = tmp_path / "data.csv"
    csv.write_text("u,y\n" + "".join(f"{a},{0.5 * a}\n" for a in u))
    code = main(["identify", str(csv), flag, "", "--refinement", "none", "-o", str(tmp_path / "m.json"),
                 "--no-figure"])
    err = capsys.readouterr().err
    assert code == 2 and "needs at least one value" in err and "Traceback" not in err
    assert not (tmp_path / "m.json").exists()
