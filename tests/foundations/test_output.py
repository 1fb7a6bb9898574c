"""pwaopt.output: outputs checked up front, never over an input, written atomically, all or nothing."""

from __future__ import annotations

import errno
import hashlib
import os
import stat
import uuid
from pathlib import Path

import numpy as np
import pytest

from pwaopt import output
from pwaopt.exceptions import OutputPathError
from pwaopt.io import write_csv
from pwaopt.output import OutputSet, check_output, save_figure, write_bytes, write_text


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# --------------------------------------------------------------------------- the path checks
def test_path_type_refuses_a_file_descriptor(tmp_path):
    with pytest.raises(TypeError, match="str or os.PathLike"):
        write_text(3, "x")
    with pytest.raises(TypeError, match="str or os.PathLike"):
        check_output(b"bytes.txt")
    with pytest.raises(OutputPathError, match="empty path"):
        check_output("")


@pytest.mark.parametrize("device", ["/dev/full", "/dev/null"])
def test_devices_are_refused(device):
    with pytest.raises(OutputPathError, match="not a regular file"):
        write_bytes(device, b"x")


def test_folders_and_unwritable_places_are_refused(tmp_path):
    with pytest.raises(OutputPathError, match="is a folder"):
        check_output(tmp_path)
    (tmp_path / "file.csv").write_text("a\n")
    with pytest.raises(OutputPathError, match="is not a folder"):
        check_output(tmp_path / "file.csv" / "m.json")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(OutputPathError, match="read-only"):
            check_output(ro / "m.json")
        with pytest.raises(OutputPathError, match="read-only"):
            check_output(ro / "new" / "deeper" / "m.json")  # the nearest existing folder decides
    finally:
        ro.chmod(0o755)
    locked = tmp_path / "locked.json"
    locked.write_text("{}")
    locked.chmod(0o444)
    with pytest.raises(OutputPathError, match="read-only"):
        write_text(locked, "new")
    assert locked.read_text() == "{}"


def test_figure_suffix_is_checked():
    with pytest.raises(OutputPathError, match="'.csv' is not a figure format"):
        check_output("fig.csv", "--figure", figure=True)
    with pytest.raises(OutputPathError, match="has no suffix"):
        check_output("fig", "--figure", figure=True)
    for ok in ("f.png", "f.PDF", "f.svg"):
        check_output(ok, "--figure", figure=True)



def test_pgf_is_a_figure_format_only_where_its_tex_engine_is(monkeypatch):
    import shutil

    import matplotlib

    from pwaopt import output

    engine = matplotlib.rcParams["pgf.texsystem"]
    monkeypatch.setattr(shutil, "which", lambda name: None)  # no TeX: matplotlib failed after the work
    with pytest.raises(OutputPathError, match="'.pgf' is not a figure format"):
        check_output("f.pgf", "--figure", figure=True)
    monkeypatch.setattr(shutil, "which", lambda name: f"/usr/bin/{name}" if name == engine else None)
    assert "pgf" in output.figure_formats()


def test_a_failing_probe_is_reported(tmp_path, monkeypatch):
    real_open = os.open

    def deny(path, flags, mode=0o777, **kw):
        if ".pwaopt-probe-" in str(path):
            raise PermissionError(errno.EACCES, "Permission denied")
        return real_open(path, flags, mode, **kw)

    monkeypatch.setattr(output.os, "open", deny)
    with pytest.raises(OutputPathError, match="cannot create a file in .*Permission denied"):
        check_output(tmp_path / "m.json", "-o/--output")


# --------------------------------------------------------------------------- same file
def test_an_output_that_is_an_input_is_refused_also_through_links(tmp_path):
    data = tmp_path / "data.csv"
    data.write_text("u,y\n1,2\n")
    (tmp_path / "link.csv").symlink_to(data)
    os.link(data, tmp_path / "hard.csv")
    before = digest(data)
    for out in (data, tmp_path / "link.csv", tmp_path / "hard.csv", tmp_path / "sub" / ".." / "data.csv"):
        with pytest.raises(OutputPathError, match=r"is an input of this command \(DATA.csv"):
            OutputSet({"-o": out}, {"DATA.csv": data})
    assert digest(data) == before


def test_two_outputs_on_one_file_are_refused(tmp_path):
    with pytest.raises(OutputPathError, match="--figure .*m.png and -o .*m.png are the same file"):
        OutputSet({"-o": tmp_path / "m.png", "--figure": tmp_path / "m.png"}, figures=["--figure"])


# --------------------------------------------------------------------------- atomic writes
def test_write_replaces_atomically_and_keeps_permissions(tmp_path):
    target = tmp_path / "m.json"
    target.write_text("old")
    target.chmod(0o640)
    write_text(target, "new")
    assert target.read_text() == "new"
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]


def test_write_through_a_symlink_replaces_the_file_it_names(tmp_path):
    real = tmp_path / "real.json"
    real.write_text("old")
    (tmp_path / "link.json").symlink_to(real)
    write_text(tmp_path / "link.json", "new")
    assert (tmp_path / "link.json").is_symlink() and real.read_text() == "new"


def test_missing_folders_are_created_and_removed_again_on_failure(tmp_path, monkeypatch):
    write_text(tmp_path / "a" / "b" / "m.json", "x")
    assert (tmp_path / "a" / "b" / "m.json").read_text() == "x"

    def no_space(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(output.os, "fsync", no_space)
    with pytest.raises(OSError, match="could not write .*c.d.m.json: No space left on device; nothing was written"):
        write_text(tmp_path / "c" / "d" / "m.json", "x")
    assert not (tmp_path / "c").exists()


class _FullFile:
    """A file on a full disk: every write fails with ENOSPC."""

    def __init__(self, fd: int) -> None:
        self.fd = fd

    def __enter__(self) -> _FullFile:
        return self

    def __exit__(self, *exc: object) -> None:
        os.close(self.fd)

    def write(self, data: bytes) -> int:
        raise OSError(errno.ENOSPC, "No space left on device")

    def flush(self) -> None:
        pass

    def fileno(self) -> int:
        return self.fd


@pytest.mark.parametrize("where", ["write", "fsync"])
def test_enospc_leaves_an_existing_file_untouched(tmp_path, monkeypatch, where):
    target = tmp_path / "m.json"
    target.write_text("good model")
    before = digest(target)
    if where == "write":
        monkeypatch.setattr(output.os, "fdopen", lambda fd, mode: _FullFile(fd))
    else:
        def no_space(fd: int) -> None:
            raise OSError(errno.ENOSPC, "No space left on device")

        monkeypatch.setattr(output.os, "fsync", no_space)
    with pytest.raises(OSError) as info:
        write_bytes(target, b"new content")
    assert info.value.errno == errno.ENOSPC
    assert str(info.value) == (f"could not write {target}: No space left on device; nothing was written and the "
                               "existing m.json is unchanged")
    assert digest(target) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]
    monkeypatch.undo()
    write_bytes(target, b"new content")  # and a later write works
    assert target.read_bytes() == b"new content"


def test_outputset_is_all_or_nothing(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.png"
    a.write_text("old a")
    with pytest.raises(RuntimeError):
        with OutputSet({"-o": a, "--figure": b}, figures=["--figure"]) as out:
            out.stage_with("-o", lambda p: write_csv(p, {"x": [1.0, 2.0]}))
            raise RuntimeError("the figure failed")
    assert a.read_text() == "old a" and not b.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]
    with OutputSet({"-o": a, "--figure": b}, figures=["--figure"]) as out:
        out.stage_with("-o", lambda p: write_csv(p, {"x": [1.0, 2.0]}))
        from matplotlib.figure import Figure

        fig = Figure()
        fig.add_subplot().plot([0, 1])
        out.stage_figure("--figure", fig)
    assert a.read_text().splitlines() == ["x", "1.0", "2.0"]
    assert b.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_save_figure_writes_the_suffix_format(tmp_path):
    from matplotlib.figure import Figure

    fig = Figure()
    fig.add_subplot().plot(np.arange(3))
    assert save_figure(fig, tmp_path / "f.pdf").read_bytes()[:4] == b"%PDF"
    with pytest.raises(OutputPathError, match="not a figure format"):
        save_figure(fig, tmp_path / "f.csv")


def test_temporary_names_do_not_collide(tmp_path):
    for _ in range(20):
        write_text(tmp_path / "m.json", uuid.uuid4().hex)
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]


@pytest.mark.parametrize("name", ["m" * 250 + ".json", "é" * 122 + ".csv"])  # 255 and 248 bytes
def test_a_long_target_name_still_gets_a_temporary_file(tmp_path, name):
    write_text(tmp_path / name, "x")
    assert [p.name for p in tmp_path.iterdir()] == [name]
    assert (tmp_path / name).read_text() == "x"


@pytest.mark.parametrize("name", ["a\0b.json", "x" * 300 + ".json"])
def test_unusable_names_are_refused_naming_the_path(tmp_path, name):
    """A NUL character or a name longer than the file system allows: our error with the path, for reads and writes."""
    from pwaopt.exceptions import DataError
    from pwaopt.io import read_csv, read_json

    path = str(tmp_path / name)
    with pytest.raises(OutputPathError, match="NUL character|File name too long"):
        check_output(path, "-o/--output")
    error, match = (OutputPathError, "NUL character") if "\0" in name else (DataError, "File name too long")
    for read in (read_json, read_csv):
        with pytest.raises(error, match=match):
            read(path)
