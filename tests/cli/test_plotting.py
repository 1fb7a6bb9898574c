"""Tests of pwaopt.plotting: figures built without pyplot, written through pwaopt.output."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from pwaopt import plotting
from pwaopt.output import save_figure

PNG = b"\x89PNG\r\n\x1a\n"


def _curves(y):
    return [(y + 0.1, "C0", "one step"), (y - 0.1, "C1--", "free run")]


def test_identification_figure_writes_a_png(tmp_path):
    y = np.sin(np.arange(500) / 7)
    modes = np.where(y > 0, 1.0, 0.0)
    modes[:2] = np.nan
    fig = plotting.identification_figure(y, _curves(y), modes, "PWARX N=2", dt=0.1)
    top, bottom = fig.axes
    assert top.get_title() == f"PWARX N=2, first {plotting.FIGURE_SAMPLES} of 500 samples"
    assert len(top.lines) == 3 and len(top.lines[0].get_xdata()) == plotting.FIGURE_SAMPLES
    assert bottom.get_xlabel() == "time (s)" and bottom.get_ylabel() == "mode (one step)"
    path = save_figure(fig, tmp_path / "id.png")
    assert path.read_bytes().startswith(PNG)


def test_plot_outputs_draws_short_records_whole():
    _, (ax,) = plotting.new_figure(1)
    y = np.arange(40.0)
    assert plotting.plot_outputs(ax, y, _curves(y), "short") == 40
    assert ax.get_title() == "short" and ax.get_legend() is not None


def test_refinement_response_and_closed_loop_figures(tmp_path):
    from pwaopt.control.closed_loop import ClosedLoopResult

    y = np.cos(np.arange(80) / 5)
    fig = plotting.refinement_figure([(y, _curves(y), "estimation"), (y, _curves(y), "validation")])
    assert len(fig.axes) == 2 and fig.axes[-1].get_xlabel() == "sample"
    save_figure(fig, tmp_path / "refine.svg")
    assert (tmp_path / "refine.svg").read_text().lstrip().startswith("<?xml")

    fig = plotting.response_figure(np.zeros((80, 2)), y, None, style="C1--", label="y simulated", title="sim")
    assert [len(ax.lines) for ax in fig.axes] == [1, 2]

    T = 30
    res = ClosedLoopResult(np.zeros(T), np.ones(T), np.zeros(T, int), None, np.ones(T, bool), np.zeros(T),
                           np.ones(T))
    fig = plotting.closed_loop_figure(res.reference, [("y, Method IV", res), ("y, Method V", res)], "control")
    assert [len(ax.lines) for ax in fig.axes] == [3, 2, 2] and fig.axes[0].get_title() == "control"
    assert save_figure(fig, tmp_path / "cl.png").read_bytes().startswith(PNG)


def test_time_axis():
    t, label = plotting.time_axis(3, 0.5)
    np.testing.assert_array_equal(t, [0.0, 0.5, 1.0])
    assert label == "time (s)" and plotting.time_axis(2)[1] == "sample"


@pytest.mark.parametrize("module", ["pwaopt", "pwaopt.plotting"])
def test_importing_does_not_load_matplotlib(module):
    code = f"import sys, {module}; print('matplotlib' in sys.modules)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0 and proc.stdout.strip() == "False", proc.stderr
