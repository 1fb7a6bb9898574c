"""The command line loses nothing and hides nothing (issue 15), end to end.

Every category of the issue: outputs that are inputs (also through links),
outputs checked before any work, full and unwritable disks (inputs and old
outputs byte-identical afterwards, checked by SHA-256), size guards, the
divergence rule on stderr, strict numbers and options named in messages,
benchmark files (validation columns, RMS, --dt, --select's third split),
progress only on a terminal, ``--version`` and ``demo --help``.  Most cases
run :func:`pwaopt.cli.main` in-process (an escaping exception fails the
test); the ones where the process matters run as subprocesses.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

import pwaopt as po
from pwaopt.cli import main
from pwaopt.cli.console import busy
from pwaopt.pwarx import PWARX

ROOT = Path(__file__).resolve().parents[2]


def run(capsys, *args: object) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def run_cli(*args: object, cwd: Path | None = None) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory() as here:
        return subprocess.run([sys.executable, "-m", "pwaopt.cli", *map(str, args)], capture_output=True,
                              text=True, cwd=cwd or here, timeout=300)


def snapshot(folder: Path) -> dict[str, str]:
    """SHA-256 of every file below ``folder`` (the names are relative)."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and not p.is_symlink()}


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def one_line_error(code: int, err: str, message: str) -> None:
    assert code == 2, err
    assert message in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err


def _csv(path: Path, header: str, columns: list[np.ndarray]) -> None:
    rows = zip(*columns)
    path.write_text(header + "\n" + "".join(",".join(repr(float(v)) for v in r) + "\n" for r in rows))


@pytest.fixture(scope="module")
def d(tmp_path_factory):
    """data.csv (u, y of NL2), bench.csv (uEst, uVal, yEst, yVal, Ts side by side), model.json, sys.json,
    ref.csv and unstable.json (a model whose free run grows 1.5-fold per sample)."""
    d = tmp_path_factory.mktemp("safety")
    plant = po.models.get("nl2")
    u = po.signals.uniform(300, -2.2, 2.2, random_state=1)
    y = plant.simulate(u)
    _csv(d / "data.csv", "u,y", [u, y])
    uv = po.signals.uniform(200, -2.2, 2.2, random_state=2)
    yv = plant.simulate(uv)
    lines = ['"uEst","uVal","yEst","yVal","Ts",'] + [
        f"{float(u[k])!r},{float(uv[k])!r},{float(y[k])!r},{float(yv[k])!r},{'4' if k == 0 else ''},"
        for k in range(200)]
    (d / "bench.csv").write_text("\n".join(lines) + "\n")
    assert main(["-q", "identify", str(d / "data.csv"), "-N", "2", "--classifier", "logistic", "--regressor",
                 "standard", "-o", str(d / "model.json")]) == 0
    (d / "sys.json").write_text(json.dumps({"A": [[[-0.5, 1], [-0.9, 0]], [[-0.7, 1], [-0.3, 0]]],
                                            "B": [[0.8, 0.3], [0.2, 0.4]], "C": [1, 0]}))
    (d / "ref.csv").write_text("r\n" + "\n".join(str(v) for v in np.sin(np.arange(40) / 4)) + "\n")
    PWARX.from_parts(np.array([[1.5, 0.5, 0.0]]), (np.zeros((1, 2)), np.zeros(1)), 1, 1, "standard").save(
        d / "unstable.json")
    (d / "link.csv").symlink_to(d / "data.csv")
    (d / "link.json").symlink_to(d / "model.json")
    return d


# --------------------------------------------------------------------------- 1. outputs that are inputs
SAME_PATH = [
    (("identify", "{d}/data.csv", "-o", "{d}/data.csv"), "-o/--output {d}/data.csv is an input of this command"),
    (("identify", "{d}/data.csv", "-o", "{d}/link.csv"), "-o/--output {d}/link.csv is an input of this command"),
    (("identify", "{d}/data.csv", "--figure", "{d}/data.csv"), "--figure {d}/data.csv is an input"),
    (("identify", "{d}/data.csv", "--validation", "{d}/bench.csv", "--validation-u", "uVal", "--validation-y", "yVal",
      "-o", "{d}/bench.csv"), "(the validation file {d}/bench.csv)"),
    (("identify", "{d}/data.csv", "-o", "{d}/m.png"), "--figure {d}/m.png and -o/--output {d}/m.png are the same"),
    (("simulate", "{d}/model.json", "{d}/data.csv", "-o", "{d}/data.csv"), "is an input of this command (DATA.csv"),
    (("simulate", "{d}/model.json", "{d}/data.csv", "-o", "{d}/link.json"), "(MODEL.json {d}/model.json)"),
    (("simulate", "{d}/model.json", "{d}/data.csv", "--figure", "{d}/model.json"), "--figure {d}/model.json is an"),
    (("predict", "{d}/model.json", "{d}/data.csv", "-o", "{d}/model.json"), "(MODEL.json {d}/model.json)"),
    (("refine", "{d}/model.json", "{d}/data.csv", "-o", "{d}/link.json"), "(MODEL.json {d}/model.json)"),
    (("refine", "{d}/model.json", "{d}/data.csv", "--hard", "{d}/data.csv"), "--hard {d}/data.csv is an input"),
    (("refine", "{d}/model.json", "{d}/data.csv", "-o", "{d}/x.json", "--hard", "{d}/x.json"),
     "--hard {d}/x.json and -o/--output {d}/x.json are the same file"),
    (("control", "{d}/model.json", "--plant", "nl2", "--reference", "4.21", "-o", "{d}/model.json"),
     "(MODEL.json {d}/model.json)"),
    (("control", "{d}/model.json", "--plant", "nl2", "--reference", "{d}/ref.csv:r", "-o", "{d}/ref.csv"),
     "(the --reference file {d}/ref.csv)"),
    (("transition", "{d}/sys.json", "-o", "{d}/sys.json"), "(SPEC.json {d}/sys.json)"),
]


@pytest.mark.parametrize(("args", "message"), SAME_PATH)
def test_an_output_that_is_an_input_is_refused_and_nothing_changes(capsys, d, args, message):
    before = snapshot(d)
    code, out, err = run(capsys, *(a.format(d=d) for a in args))
    one_line_error(code, err, message.format(d=d))
    assert out == "" and snapshot(d) == before


def test_same_path_as_a_subprocess_is_one_line(d):
    before = snapshot(d)
    proc = run_cli("identify", d / "data.csv", "-o", d / "link.csv")
    one_line_error(proc.returncode, proc.stderr, "is an input of this command")
    assert snapshot(d) == before


# --------------------------------------------------------------------------- 2. checked before the work
BEFORE_WORK = [
    (("--figure", "{t}/fig.csv"), "--figure {t}/fig.csv: '.csv' is not a figure format"),
    (("--figure", "/dev/full"), "--figure /dev/full: has no suffix naming a figure format"),
    (("-o", "/dev/full"), "-o/--output /dev/full is not a regular file"),
    (("-o", "{t}/ro/m.json"), "the folder {t}/ro is read-only"),
    (("-o", "{t}/m.json", "--figure", "{t}/ro/f.png"), "the folder {t}/ro is read-only"),
    (("-o", "{t}/file.txt/m.json"), "{t}/file.txt is not a folder"),
    (("-o", "{t}"), "is a folder: give a file name"),
    (("-o", "."), "-o/--output . is a folder: give a file name"),  # no default figure beside a nameless path
    (("-o", ""), "-o/--output . is a folder: give a file name"),
]


@pytest.mark.parametrize(("extra", "message"), BEFORE_WORK)
def test_every_output_is_checked_before_the_work_starts(capsys, d, tmp_path, monkeypatch, extra, message):
    (tmp_path / "ro").mkdir(mode=0o555)
    (tmp_path / "file.txt").write_text("x")
    fits = []
    monkeypatch.setattr(PWARX, "fit", lambda self, u, y: fits.append(1))  # the work must not start
    before, before_t = snapshot(d), snapshot(tmp_path)
    code, _, err = run(capsys, "identify", d / "data.csv", "--classifier", "logistic",
                       *(a.format(t=tmp_path) for a in extra))
    one_line_error(code, err, message.format(t=tmp_path))
    assert fits == [] and snapshot(d) == before and snapshot(tmp_path) == before_t
    (tmp_path / "ro").chmod(0o755)


@pytest.mark.parametrize("command", [("demo",), ("study", "fig-3-2", "--quick"), ("study", "fig-3-2", "fig-3-3",
                                                                                "--quick")])
@pytest.mark.parametrize("target, message", [("file.txt", "out {t}/file.txt exists and is not a folder"),
                                             ("file.txt/sub", "{t}/file.txt is not a folder")])
def test_a_study_or_demo_folder_is_checked_before_the_work_starts(capsys, tmp_path, monkeypatch, command, target,
                                                                   message):
    import pwaopt.studies._framework as framework

    (tmp_path / "file.txt").write_text("x")
    monkeypatch.setattr(framework, "execute_study", lambda *a, **k: pytest.fail("the study ran"))
    monkeypatch.setattr(framework, "parallel_map", lambda *a, **k: pytest.fail("the studies ran"))
    monkeypatch.setattr(po.models, "get", lambda *a, **k: pytest.fail("the demo ran"))
    code, _, err = run(capsys, *command, "--out", tmp_path / target)
    one_line_error(code, err, message.format(t=tmp_path))
    assert (tmp_path / "file.txt").read_text() == "x"


def test_constant_data_is_refused_before_a_model_is_written(capsys, tmp_path):
    _csv(tmp_path / "c.csv", "u,y", [np.arange(30.0), np.full(30, 5.0)])
    code, _, err = run(capsys, "identify", tmp_path / "c.csv", "-o", tmp_path / "m.json")
    one_line_error(code, err, "the output is constant (5 in every sample): there is nothing to identify")
    assert not (tmp_path / "m.json").exists()


# --------------------------------------------------------------------------- 3. full and unwritable disks
@pytest.fixture()
def full_disk(tmp_path):
    mnt = tmp_path / "full"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here (needs privileges)")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], check=False)


def _fill(folder: Path) -> None:
    with (folder / "filler").open("wb", buffering=0) as fh:
        try:
            while True:
                fh.write(b"\0" * 4096)
        except OSError:
            pass


@pytest.mark.parametrize("command", ["identify", "simulate", "predict", "control", "transition", "refine"])
def test_a_full_disk_leaves_inputs_and_the_old_output_untouched(d, full_disk, command):
    old = full_disk / ("old.json" if command in ("identify", "transition", "refine") else "old.csv")
    old.write_text("a good file from an earlier run\n")
    args = {
        "identify": ("identify", d / "data.csv", "--classifier", "logistic", "-N", "2"),
        "simulate": ("simulate", d / "model.json", d / "data.csv"),
        "predict": ("predict", d / "model.json", d / "data.csv"),
        "control": ("control", d / "model.json", "--plant", "nl2", "--reference", "4.21", "--steps", "30"),
        "transition": ("transition", d / "sys.json"),
        "refine": ("refine", d / "model.json", d / "data.csv", "--max-iter", "2"),
    }[command]
    _fill(full_disk)
    before, before_full = snapshot(d), snapshot(full_disk)
    proc = run_cli("-q", *args, "-o", old)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert f"error: could not write {old}: No space left on device; nothing was written and the existing " \
           f"{old.name} is unchanged" in proc.stderr
    assert snapshot(d) == before and snapshot(full_disk) == before_full
    assert sorted(p.name for p in full_disk.iterdir()) == ["filler", old.name]


def test_an_output_set_on_a_real_full_disk(full_disk, tmp_path):
    from pwaopt.output import OutputSet

    tmpfs = full_disk
    data = tmp_path / "data.csv"
    data.write_text("u,y\n1,2\n")
    old = tmpfs / "m.json"
    old.write_text('{"good": true}')
    _fill(tmpfs)
    sums = {p: _digest(p) for p in (data, old)}
    with pytest.raises(OSError, match=f"could not write {old}: No space left on device"):
        with OutputSet({"-o": old, "--log": tmpfs / "log.txt"}, {"DATA.csv": data}) as out:
            out.stage_bytes("--log", b"")  # an empty file still fits
            out.stage_bytes("-o", b"x" * 100_000)
    assert {p: _digest(p) for p in (data, old)} == sums
    assert sorted(p.name for p in tmpfs.iterdir()) == ["filler", "m.json"]  # nothing left behind


def test_an_fsync_failure_in_process_is_reported_the_same_way(capsys, d, tmp_path, monkeypatch):
    import errno

    from pwaopt import output

    old = tmp_path / "m.json"
    old.write_text("{}")

    def no_space(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(output.os, "fsync", no_space)
    before = snapshot(d)
    code, _, err = run(capsys, "-q", "identify", d / "data.csv", "--classifier", "logistic", "-o", old)
    assert code == 2 and "Traceback" not in err
    assert re.search(rf"error: could not write {tmp_path}/m\.(json|png): No space left on device; nothing was "
                     "written", err.splitlines()[-1]), err
    assert old.read_text() == "{}" and snapshot(d) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]


def test_a_read_only_data_folder_is_never_written(capsys, d, tmp_path):
    ro = tmp_path / "data"
    ro.mkdir()
    (ro / "data.csv").write_bytes((d / "data.csv").read_bytes())
    ro.chmod(0o555)
    try:
        before = snapshot(ro)
        code, _, err = run(capsys, "simulate", d / "model.json", ro / "data.csv")  # default output beside DATA
        one_line_error(code, err, f"-o/--output {ro / 'data-simulate.csv'}: the folder {ro} is read-only")
        assert snapshot(ro) == before
    finally:
        ro.chmod(0o755)


# --------------------------------------------------------------------------- 4. size guards
def _spec(tmp_path: Path, n_modes: int, p: int) -> Path:
    A = (np.diag(np.ones(p - 1), 1) + 0.01 * np.eye(p)).tolist()
    spec = {"A": [A] * n_modes, "B": [[[1.0]] * p] * n_modes, "C": [1.0] + [0.0] * (p - 1)}
    (tmp_path / "big.json").write_text(json.dumps(spec))
    return tmp_path / "big.json"


def test_size_guards(capsys, d, tmp_path):
    code, _, err = run(capsys, "identify", d / "data.csv", "-N", "1000000", "-o", tmp_path / "m.json")
    one_line_error(code, err, "-N 1000000 with --na 2 --nb 2: data.csv (u -> y) (300 samples) give 298 regressor rows "
                   "for n_models=1000000 models of 5 parameters each")
    assert "need at least 5000000 regressor rows from at least 5000002 samples" in err
    code, _, err = run(capsys, "control", d / "model.json", "--plant", "nl2", "--reference", "4.21",
                       "--steps", "1000000000", "-o", tmp_path / "c.csv")
    one_line_error(code, err, "--steps 1000000000 (a run of about 120 GB): 1,000,000,000 exceeds the limit of "
                   "1,000,000; raise it with --max-steps N")
    code, _, err = run(capsys, "control", d / "model.json", "--plant", "nl2", "--reference", f"{d}/ref.csv:r",
                       "--max-steps", "39", "-o", tmp_path / "c.csv")
    one_line_error(code, err, "a reference of 40 steps (about 4.8 kB): 40 exceeds the limit of 39")
    code, _, err = run(capsys, "transition", _spec(tmp_path, 10, 7), "-o", tmp_path / "t.json")
    one_line_error(code, err, "10 modes and switching sequences of length 7 give 10**7 transition models: "
                   "10,000,000 exceeds the limit of 100,000; raise it with max_sequences (pwaopt transition "
                   "--max-sequences)")
    code, _, err = run(capsys, "transition", _spec(tmp_path, 2, 3), "--max-sequences", "4", "-o", tmp_path / "t.json")
    one_line_error(code, err, "give 2**3 transition models: 8 exceeds the limit of 4")
    code, _, err = run(capsys, "identify", d / "data.csv", "--method", "lgm", "--max-memory", "1e-6",
                       "-o", tmp_path / "m.json")
    one_line_error(code, err, "exceeds the limit of 1 kB; raise it with max_memory (bytes; pwaopt identify "
                   "--max-memory GB)")
    code, _, err = run(capsys, "identify", d / "data.csv", "--method", "klinreg", "--max-memory", "1")
    one_line_error(code, err, "--max-memory bounds the LGM/LHM fit: it does not apply to --method klinreg")
    code, _, err = run(capsys, "identify", d / "data.csv", "--method", "klinreg", "--sweeps", "5")
    one_line_error(code, err, "--sweeps bounds the LGM/LHM fit: it does not apply to --method klinreg")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.json"]  # only the spec written by the test


def test_a_first_step_at_its_sweep_limit_names_the_flag_that_raises_it(capsys, d, tmp_path):
    code, _, err = run(capsys, "identify", d / "data.csv", "-N", "2", "--refinement", "none", "--sweeps", "1",
                       "-o", tmp_path / "m.json")
    assert code == 0, err
    warned = [line for line in err.splitlines() if "LHM did not converge in max_iter=1 sweeps" in line]
    assert len(warned) == 1 and "pwaopt identify --sweeps S" in warned[0]


def test_raising_a_limit_lets_the_work_run(capsys, d, tmp_path):
    code, out, err = run(capsys, "-q", "transition", _spec(tmp_path, 2, 3), "--max-sequences", "8",
                         "-o", tmp_path / "t.json")
    assert code == 0, err
    assert "8 transition models" in out


# --------------------------------------------------------------------------- 5. divergence on stderr
def test_simulate_reports_a_diverging_free_run(capsys, d, tmp_path):
    code, out, err = run(capsys, "simulate", d / "unstable.json", d / "data.csv", "-o", tmp_path / "s.csv",
                         "--no-figure")
    assert code == 0, err
    assert re.search(r"pwaopt: warning: DivergenceWarning: the free run of unstable\.json on data\.csv \(u -> y\)"
                     r".* diverged at sample t=\d+", err), err
    assert "n/a (diverged)" in out and not (tmp_path / "s.png").exists()


def test_identify_reports_a_diverging_free_run(capsys, d, tmp_path, monkeypatch):
    unstable = PWARX.load(d / "unstable.json")
    monkeypatch.setattr(PWARX, "fit", lambda self, u, y: unstable)
    code, out, err = run(capsys, "identify", d / "data.csv", "-N", "1", "--na", "1", "--nb", "1",
                         "-o", tmp_path / "m.json", "--no-figure")
    assert code == 0, err
    assert "DivergenceWarning: the free run of the identified model on data.csv (u -> y)" in err
    assert "free run n/a (diverged) (RMS diverged)" in out


def test_refine_says_when_its_hard_model_diverges(capsys, d, tmp_path, monkeypatch):
    refine_module = sys.modules["pwaopt.pwarx.refine"]
    real = refine_module.refine
    unstable = PWARX.load(d / "unstable.json")
    start = PWARX.from_parts(np.array([[0.5, 0.5, 0.0]]), (np.zeros((1, 2)), np.zeros(1)), 1, 1, "standard")
    start.save(tmp_path / "start.json")
    from pwaopt.pwarx.smooth import SmoothPWARX

    diverging = SmoothPWARX.from_pwarx(unstable, 1.0)  # its hard limit is the unstable model
    monkeypatch.setattr(refine_module, "refine",
                        lambda *a, **k: dataclasses.replace(real(*a, **k), model=diverging))
    code, out, err = run(capsys, "-q", "refine", tmp_path / "start.json", d / "data.csv", "--max-iter", "2",
                         "--hard", tmp_path / "hard.json", "--no-figure")
    assert code == 0, err
    assert "DivergenceWarning: the free run of the refined model's hard limit (--hard) on data.csv" in err
    assert "its hard limit on data.csv (u -> y): one-step" in out and "free run n/a (diverged)" in out


def test_control_reports_a_diverging_loop(capsys, d, tmp_path):
    wrong = PWARX.from_parts(np.array([[0.5, -1.0, 0.0]]), (np.zeros((1, 2)), np.zeros(1)), 1, 1, "standard")
    wrong.save(tmp_path / "wrong.json")
    code, out, err = run(capsys, "control", tmp_path / "wrong.json", "--plant", "nl1", "--reference", "4.21",
                         "--method", "I", "--steps", "60", "-o", tmp_path / "c.csv", "--no-figure")
    assert code == 0, err
    m = re.search(r"DivergenceWarning: closed loop diverged at sample t=(\d+)", err)
    assert m, err
    row = next(line for line in out.splitlines() if line.startswith("| I |"))
    assert row.split("|")[9].strip() == m.group(1)  # the 'diverged at' column


# --------------------------------------------------------------------------- 6. strict numbers, options named
BAD_OPTIONS = [
    (("identify", "{d}/data.csv", "--seed", "-1"), "argument --seed: must be at least 0, got -1"),
    (("identify", "{d}/data.csv", "--seed", "0x10"), "argument --seed: must be an integer, got '0x10'"),
    (("identify", "{d}/data.csv", "-N", "1_000"), "-N/--models must be integers (e.g. 1,2,4), got '1_000'"),
    (("identify", "{d}/data.csv", "--na", "2.5"), "--na must be integers"),
    (("identify", "{d}/data.csv", "--jobs", "0"), "argument --jobs: must be at least 1, got 0"),
    (("identify", "{d}/data.csv", "--output-limits", "1_0", "20"), "--output-limits takes two numbers"),
    (("identify", "{d}/data.csv", "--dt", "0"), "argument --dt: must be > 0, got 0"),
    (("identify", "{d}/data.csv", "--u", "y", "--y", "y"), "column 'y' is chosen twice (--u and --y both name it)"),
    (("identify", "{d}/data.csv", "--u", "1"), "column 'y' is chosen twice"),
    (("control", "{d}/model.json", "--plant", "nl2", "--reference", "4.21", "--lam", "1_0"),
     "argument --lam: '1_0' is not a number (digit separators"),
    (("control", "{d}/model.json", "--plant", "nl2", "--reference", "const:1_000"), "unknown reference 'const:1_000'"),
    (("control", "{d}/model.json", "--plant", "nl2", "--reference", "4.21", "--steps", "1"),
     "argument --steps: must be at least 2, got 1"),
    (("control", "{d}/model.json", "--plant", "nl2", "--reference", "4.21", "--u-bounds", "2", "1"),
     "--u-bounds needs LO < HI"),
    (("control", "{d}/model.json", "--plant", "nl2", "--reference", "4.21", "--noise", "nan"),
     "argument --noise: nan is not finite"),
    (("refine", "{d}/model.json", "{d}/data.csv", "--segments", "0"), "argument --segments: must be at least 1"),
    (("simulate", "{d}/model.json", "{d}/data.csv", "--y-init", "0"), "--y-init is for data without an output column"),
    (("identify",), "the following arguments are required: DATA.csv (see 'pwaopt identify --help')"),
    (("identify", "{d}/data.csv", "--classifier", "tree"), "argument --classifier: invalid choice: 'tree'"),
]


@pytest.mark.parametrize(("args", "message"), BAD_OPTIONS)
def test_every_message_names_the_option(capsys, d, args, message):
    with pytest.raises(SystemExit) as exc:
        if main([a.format(d=d) for a in args]) == 2:
            raise SystemExit(2)
    err = capsys.readouterr().err
    one_line_error(exc.value.code, err, message)


BAD_DATA = {
    "underscore.csv": ("u,y\n1,2\n1_000,3\n" + "1,1\n" * 10, "line 3, column 'u': '1_000' is not a number (digit"),
    "hex.csv": ("u,y\n1,2\n0x10,3\n" + "1,1\n" * 10, "line 3, column 'u': '0x10' is not a number (only decimal"),
    "overflow.csv": ("u,y\n1,2\n1e308,3\n" + "1,1\n" * 10, "line 3, column 'u': 1e308 is too large (numeric overflow"),
    "inf.csv": ("u,y\n1,2\n1e999,3\n" + "1,1\n" * 10, "line 3, column 'u': 1e999 overflows a 64-bit float"),
    "dup.csv": ("u,y,u\n1,2,3\n" + "1,1,1\n" * 10, "columns 0 and 2 (0-based) are both named 'u'"),
    "same.csv": ("u,y\n" + "".join(f"{k},{k}\n" for k in range(12)), "columns 'u' (--u) and 'y' (--y) hold the same"),
}


@pytest.mark.parametrize("name", sorted(BAD_DATA))
def test_bad_numbers_and_columns_in_data(capsys, tmp_path, name):
    text, message = BAD_DATA[name]
    (tmp_path / name).write_text(text)
    code, _, err = run(capsys, "identify", tmp_path / name, "-o", tmp_path / "m.json")
    one_line_error(code, err, message)
    assert not (tmp_path / "m.json").exists()


def test_select_on_too_few_rows_says_so(capsys, tmp_path):
    _csv(tmp_path / "short.csv", "u,y", [np.arange(20.0), np.sin(np.arange(20.0))])
    code, _, err = run(capsys, "identify", tmp_path / "short.csv", "--select", "-o", tmp_path / "m.json")
    one_line_error(code, err, "--select: short.csv (u -> y) has 20 samples, too few to split 60/20/20 % for "
                   "fitting, choosing and testing: the choosing part has 4 samples")


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"pwaopt {po.__version__}"


# --------------------------------------------------------------------------- 7. benchmark files
def test_validation_columns_of_the_same_file_and_rms(capsys, d, tmp_path):
    code, out, err = run(capsys, "-q", "identify", d / "bench.csv", "--u", "uEst", "--y", "yEst",
                         "--validation-u", "uVal", "--validation-y", "yVal", "-N", "2", "--classifier", "logistic",
                         "-o", tmp_path / "b.json", "--no-figure")
    assert code == 0, err
    est = re.search(r"Fit on the estimation data bench\.csv \(uEst -> yEst\): one-step (\S+) % \(RMS (\S+)\), "
                    r"free run (\S+) % \(RMS (\S+)\)", out)
    val = re.search(r"Fit on the validation data bench\.csv \(uVal -> yVal\): one-step (\S+) % \(RMS (\S+)\), "
                    r"free run (\S+) % \(RMS (\S+)\)", out)
    assert est and val, out
    table = po.io.read_csv(d / "bench.csv")
    uv, yv = table.column("uVal"), table.column("yVal")
    model = PWARX.load(tmp_path / "b.json")
    n0 = model.n_start
    sim = model.simulate(uv, yv[:n0])
    assert float(val.group(4)) == pytest.approx(np.sqrt(np.mean((sim[n0:] - yv[n0:]) ** 2)), rel=1e-5)
    assert float(val.group(3)) == pytest.approx(model.score(uv, yv, kind="simulation"), abs=0.01)
    assert float(val.group(1)) == pytest.approx(model.score(uv, yv, kind="one-step"), abs=0.01)


def test_the_same_file_without_validation_columns_is_refused(capsys, d, tmp_path):
    code, _, err = run(capsys, "identify", d / "bench.csv", "--u", "uEst", "--y", "yEst", "--validation",
                       d / "bench.csv", "-o", tmp_path / "b.json")
    one_line_error(code, err, "the validation record is bench.csv's estimation columns again: give the validation "
                   "columns with --validation-u COL --validation-y COL")
    code, _, err = run(capsys, "refine", d / "model.json", d / "data.csv", "--validation", d / "link.csv",
                       "-o", tmp_path / "r.json")
    one_line_error(code, err, "the validation record is data.csv's estimation columns again")


def test_dt_sets_the_time_axes(capsys, d, tmp_path, monkeypatch):
    from pwaopt.output import OutputSet

    figures = []
    real = OutputSet.stage_figure
    monkeypatch.setattr(OutputSet, "stage_figure", lambda self, label, fig: (figures.append(fig),
                                                                            real(self, label, fig)))
    code, _, err = run(capsys, "-q", "simulate", d / "model.json", d / "bench.csv", "--u", "uVal", "--y", "yVal",
                       "--dt", "4", "-o", tmp_path / "s.csv")
    assert code == 0, err
    ax = figures[0].axes[0]
    assert figures[0].axes[-1].get_xlabel() == "time (s)"
    assert ax.lines[0].get_xdata()[-1] == pytest.approx(4.0 * 199)
    code, _, err = run(capsys, "-q", "simulate", d / "model.json", d / "bench.csv", "--u", "uVal", "--y", "yVal",
                       "-o", tmp_path / "s2.csv")
    assert figures[1].axes[-1].get_xlabel() == "sample"


def test_select_tests_on_a_third_split_and_refits_on_all_data(capsys, d, tmp_path):
    code, out, err = run(capsys, "-q", "identify", d / "data.csv", "--select", "-N", "1,2", "--na", "1",
                         "--nb", "1,2", "--classifier", "logistic", "--criterion", "simulation",
                         "-o", tmp_path / "s.json", "--no-figure")
    assert code == 0, err
    assert "candidates fitted on samples 0..179 of data.csv, scored on samples 180..239 (simulation Fit chooses" in out
    assert "these scores are the selection scores" in out
    assert re.search(r"Fit on the test part, samples 240\.\.299 \(not used to fit or to choose; .*\): one-step", out)
    assert "the saved model is the chosen orders refitted on all 300 samples of data.csv" in out
    code, out, err = run(capsys, "-q", "identify", d / "bench.csv", "--u", "uEst", "--y", "yEst", "--select",
                         "-N", "1", "--na", "1", "--nb", "1,2", "--classifier", "logistic", "--validation-u", "uVal",
                         "--validation-y", "yVal", "-o", tmp_path / "b.json", "--no-figure")
    assert code == 0, err
    assert "scored on samples 140..199" in out and "the validation record played no part in the choice" in out
    assert "Fit on the validation data bench.csv (uVal -> yVal)" in out


def test_select_partitions_by_the_product_criterion(capsys, d, tmp_path):
    code, out, err = run(capsys, "-q", "identify", d / "data.csv", "--select", "--partitions", "-N", "2", "--na", "1",
                         "--nb", "1", "--criterion", "product", "-o", tmp_path / "p.json", "--no-figure")
    assert code == 0, err
    assert "(product Fit chooses" in out and "| settings |" in out and "fit_product" in out
    # the table names both partition families
    assert "| classifier=mlp, refinement=none |" in out and "| as given (--classifier, --refinement) |" in out
    assert "| classifier=pairwise, classifier_options={'pieces': 3} |" in out
    chosen = re.search(r"chosen: N=2, na=1, nb=1, classifier=([\w-]+), refinement=(\w+)", out)
    assert chosen and chosen.groups() in {("pairwise-select", "joint"), ("mlp", "none"), ("pairwise", "joint")}


def test_select_both_ends_holdout(capsys, d, tmp_path):
    code, out, err = run(capsys, "-q", "identify", d / "data.csv", "--select", "-N", "1,2", "--na", "1", "--nb", "1",
                         "--criterion", "product", "--holdout", "both-ends", "-o", tmp_path / "e.json", "--no-figure")
    assert code == 0, err
    # 300 samples, 60/20/20: fit on 0..179, choose on 180..239, test on 240..299
    assert "scored on samples 180..239, and fitted on 60..239, scored on 0..59 (scores averaged)" in out
    assert "Fit on the test part, samples 240..299" in out and "fitted on samples 0..239): " in out


# --------------------------------------------------------------------------- 8. progress, help, set-up
def test_progress_only_on_a_terminal(capsys, d, tmp_path):
    from pwaopt import progress

    code, _, err = run(capsys, "identify", d / "data.csv", "-N", "2", "--classifier", "logistic",
                       "-o", tmp_path / "m.json", "--no-figure")
    assert code == 0 and "\r" not in err and "elapsed" not in err  # stderr is not a terminal here
    previous = progress._SWITCH
    progress.set_enabled(True)
    try:
        with busy("order selection: 4 candidates"):
            pass
    finally:
        progress.set_enabled(previous)
    assert "order selection: 4 candidates" in capsys.readouterr().err


def test_demo_help_describes_the_demo(capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "nonlinear system 2" in text and "Methods I, IV (exact) and V" in text and "(4.21)" in text
    assert "(2.54)" not in text


@pytest.mark.slow
def test_readme_examples_are_self_contained_and_warning_free():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)
    assert len(blocks) >= 2
    for k, block in enumerate(blocks):
        with tempfile.TemporaryDirectory() as here:
            proc = subprocess.run([sys.executable, "-W", "error", "-c", block], capture_output=True, text=True,
                                  cwd=here, timeout=1200)  # generous: the machine is shared
        assert proc.returncode == 0 and proc.stdout.strip(), f"README python block {k}: {proc.stderr[-2000:]}"
        assert proc.stderr == "", f"README python block {k} wrote to stderr: {proc.stderr[-2000:]}"


def test_readme_links_stay_inside_the_repository():
    text = (ROOT / "README.md").read_text()
    for target in re.findall(r"\]\(([^)]+)\)", text):
        if target.startswith(("http://", "https://", "#")):
            continue
        assert (ROOT / target).resolve().is_relative_to(ROOT), target
        assert (ROOT / target).exists() or target == "docs/architecture.md", target
    assert "../" not in re.sub(r"https?://\S+", "", text)


def test_the_source_tree_imports_without_installation():
    site = [p for p in sys.path if p.endswith("site-packages")]
    code = ("import sys; sys.path.extend(%r); import pwaopt, pwaopt.models, pwaopt.solvers, pwaopt.studies; "
            "print(pwaopt.__file__, pwaopt.models.__file__)") % site
    hook = subprocess.run([sys.executable, "-S", "-c", "import sys; sys.path.extend(%r); import pwaopt; "
                           "print('pwaopt._source_tree' in sys.modules)" % site],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    if hook.stdout.strip() != "True":
        pytest.skip("pwaopt/__init__.py does not call pwaopt._source_tree.install yet")
    proc = subprocess.run([sys.executable, "-S", "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [str(ROOT / "pwaopt" / "__init__.py"), str(ROOT / "models" / "__init__.py")]


def test_source_tree_finder_maps_exactly_three_names(tmp_path):
    site = [p for p in sys.path if p.endswith("site-packages")]
    code = ("import sys; sys.path.extend(%r); import pwaopt, pwaopt._source_tree as s; s.install(pwaopt.__path__[0]); "
            "import pwaopt.models, pwaopt.solvers._errors, pwaopt.studies\n"
            "try:\n    import pwaopt.tests\nexcept ImportError:\n    print('no pwaopt.tests')\n"
            "print(pwaopt.solvers.__file__)") % site
    proc = subprocess.run([sys.executable, "-S", "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split("\n")[:2] == ["no pwaopt.tests", str(ROOT / "solvers" / "__init__.py")]


def test_criterion_choices_are_select_orders():
    """The parser lists its --criterion choices itself (it imports no numerics); they must be select_order's."""
    from pwaopt.cli.parser import build_parser
    from pwaopt.pwarx.selection import CRITERIA

    ide = next(a for a in build_parser()._subparsers._group_actions[0].choices["identify"]._actions
               if "--criterion" in a.option_strings)
    assert tuple(ide.choices) == CRITERIA


def test_holdout_choices_are_select_orders():
    """Likewise for --holdout."""
    from pwaopt.cli.parser import build_parser
    from pwaopt.pwarx.selection import HOLDOUTS

    ide = next(a for a in build_parser()._subparsers._group_actions[0].choices["identify"]._actions
               if "--holdout" in a.option_strings)
    assert tuple(ide.choices) == HOLDOUTS


def test_refinement_choices_are_pwarxs():
    """Likewise for --refinement (the parser does not import the estimator, so the tuple is written out)."""
    from pwaopt.cli.parser import build_parser
    from pwaopt.pwarx import REFINEMENTS

    ide = next(a for a in build_parser()._subparsers._group_actions[0].choices["identify"]._actions
               if "--refinement" in a.option_strings)
    assert tuple(ide.choices) == REFINEMENTS


@pytest.mark.parametrize("unbuffered", ["", "1"])
def test_a_reader_that_leaves_loses_no_output_file(d, tmp_path, unbuffered):
    # ``pwaopt simulate ... | true``: the pipe is closed before the command prints
    import os

    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if unbuffered:
        env["PYTHONUNBUFFERED"] = unbuffered
    out = tmp_path / "sim.csv"
    proc = subprocess.Popen([sys.executable, "-m", "pwaopt.cli", "simulate", str(d / "model.json"),
                             str(d / "data.csv"), "--no-figure", "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=tmp_path)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == 0, err
    assert out.is_file() and "Traceback" not in err and "BrokenPipe" not in err


AUDIT_ERRORS = [
    (("refine", "{d}/model.json", "{d}/data.csv", "--max-iter", "2", "--no-figure", "-o", "{t}/r.json",
      "--output-bounds", "50", "60"), "leave no room for outputs within the data's range"),
    (("control", "{d}/model.json", "--plant", "nl2", "--reference", "const:1e200", "--steps", "3", "--no-figure",
      "-o", "{t}/c.csv"), "its numbers must be at most 1e+100"),
    (("simulate", "{d}/model.json", "{t}/nou.csv", "--u", "y", "--y-init", "1e300", "--no-figure", "-o",
      "{t}/s.csv"), "--y-init"),
    (("control", "{t}/m2.json", "--plant", "nl2", "--reference", "const:1", "--steps", "5", "--no-figure", "-o",
      "{t}/c.csv"), "has 2 input(s) but the plant nl2 has 1"),
    (("simulate", "{d}/model.json", "{d}/data.csv", "-o", "{t}/s.csv", "--figure", "{t}/s.png", "--no-figure"),
     "--figure and --no-figure contradict each other"),
    (("predict", "{d}/model.json", "{d}/data.csv", "--y", "", "--no-figure", "-o", "{t}/p.csv"),
     "--y needs a column"),
    (("demo", "--out", "{t}/dm"), "figure {t}/dm/demo.png is a folder"),
]


@pytest.mark.parametrize(("args", "message"), AUDIT_ERRORS)
def test_audited_user_errors_are_one_line_before_the_work(d, tmp_path, capsys, args, message):
    (tmp_path / "nou.csv").write_text("y\n" + "".join(f"{v}\n" for v in np.linspace(-1, 1, 30)))
    (tmp_path / "dm" / "demo.png").mkdir(parents=True)
    PWARX.from_parts(np.array([[0.5, 0.1, 0.2, 0.0]]), None, 1, 1, "standard", n_u=2).save(tmp_path / "m2.json")
    before = snapshot(tmp_path)
    code, _, err = run(capsys, *[a.format(d=d, t=tmp_path) for a in args])
    one_line_error(code, err, message.format(t=tmp_path))
    assert snapshot(tmp_path) == before  # nothing written


def test_negative_exponents_are_values_and_y_is_not_taken_twice(d, tmp_path, capsys):
    code, out, err = run(capsys, "control", d / "model.json", "--plant", "nl2", "--reference", "4.21", "--steps", "6",
                         "--u-bounds", "-1e1", "1e1", "--no-figure", "-o", tmp_path / "c.csv")
    assert code == 0, err
    (tmp_path / "nou.csv").write_text("y\n" + "".join(f"{v}\n" for v in np.linspace(-1, 1, 30)))
    code, out, err = run(capsys, "simulate", d / "model.json", tmp_path / "nou.csv", "--u", "y",
                         "--y-init", "-1e-1,0.2", "--no-figure", "-o", tmp_path / "s.csv")  # a list from a minus
    assert code == 0, err  # the input column y is not also taken for the output (it was "chosen twice")
    assert (tmp_path / "s.csv").read_text().splitlines()[0].split(",")[-1] == "y_simulated"
