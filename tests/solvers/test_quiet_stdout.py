"""quiet_stdout: C-level output inside the block is dropped, everything else survives it."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from pwaopt.solvers import plugins

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="C stdio through ctypes on Linux")

_SCRIPT = textwrap.dedent(
    """
    import ctypes
    from pwaopt.solvers.plugins import quiet_stdout
    libc = ctypes.CDLL(None)
    libc.printf(b"before|")          # buffered: stdout is a pipe
    with quiet_stdout():
        libc.printf(b"inside|")
        print("python-inside|")
    libc.printf(b"after|")
    libc.fflush(None)
    print("end")
    """
)


def test_output_before_and_after_the_block_survives_and_inside_is_dropped():
    out = subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONUNBUFFERED": ""}).stdout
    assert "before|" in out and "after|" in out and out.rstrip().endswith("end")
    assert "inside|" not in out and "python-inside|" not in out


def test_descriptor_restored_when_the_final_flush_raises(monkeypatch):
    before = os.readlink("/proc/self/fd/1") if os.path.exists("/proc/self/fd/1") else None
    calls = []

    def flush() -> None:
        calls.append(1)
        if len(calls) == 2:  # the flush after the block
            raise KeyboardInterrupt

    monkeypatch.setattr(plugins, "_flush_c_stdio", flush)
    with pytest.raises(KeyboardInterrupt), plugins.quiet_stdout():
        pass
    if before is not None:
        assert os.readlink("/proc/self/fd/1") == before
