"""Figures of identification, refinement, simulation and closed-loop runs (those ``pwaopt`` writes).

Every function returns a :class:`matplotlib.figure.Figure` built without
``pyplot`` (no global state, no display: it draws on the Agg canvas when
saved); write it with :func:`pwaopt.output.save_figure` or
:meth:`pwaopt.output.OutputSet.stage_figure`.  matplotlib is imported inside
the functions, so ``import pwaopt`` does not load it.

Time axes are in samples, or in seconds when a sampling time ``dt`` is
given.  A *curve* is a tuple ``(series, style, label)`` of a model output
drawn over the measured one, ``style`` a matplotlib format string such as
``"C1--"``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "FIGURE_SAMPLES",
    "closed_loop_figure",
    "identification_figure",
    "new_figure",
    "plot_outputs",
    "refinement_figure",
    "response_figure",
    "time_axis",
]

#: Samples drawn by :func:`plot_outputs` (the scores printed beside cover all of them).
FIGURE_SAMPLES = 300

Curve = tuple[np.ndarray, str, str]


def new_figure(rows: int = 2) -> tuple[Any, list[Any]]:
    """A figure 8 inches wide with ``rows`` stacked axes.

    Parameters
    ----------
    rows : int, default 2

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : list of matplotlib.axes.Axes, top to bottom
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 2.4 * rows + 0.6))
    axes = [fig.add_subplot(rows, 1, i + 1) for i in range(rows)]
    return fig, axes


def time_axis(n: int, dt: float | None = None) -> tuple[np.ndarray, str]:
    """The time axis of ``n`` samples and its label: seconds ``k dt`` with ``dt``, else sample numbers ``k``."""
    return (np.arange(n) * dt, "time (s)") if dt else (np.arange(n), "sample")


def plot_outputs(ax: Any, y: np.ndarray, curves: Sequence[Curve], title: str, dt: float | None = None, *,
                 max_samples: int = FIGURE_SAMPLES) -> int:
    """Draw the measured ``y`` and model ``curves`` over the first ``max_samples`` samples.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    y : ndarray of shape (T,)
        Measured output, drawn in black.
    curves : sequence of (series, style, label)
        Model outputs of ``y``'s length (NaN where there is none).
    title : str
        The axes' title; ", first n of T samples" is added when cut.
    dt : float, optional
        Sampling time in seconds.
    max_samples : int, default FIGURE_SAMPLES

    Returns
    -------
    int
        The number of samples drawn.
    """
    n_show = min(len(y), max_samples)
    t, _ = time_axis(n_show, dt)
    ax.plot(t, y[:n_show], "k", lw=1, label="measured")
    for series, style, label in curves:
        ax.plot(t, series[:n_show], style, lw=1, label=label)
    ax.set_ylabel("y")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title + (f", first {n_show} of {len(y)} samples" if n_show < len(y) else ""))
    return n_show


def identification_figure(y: np.ndarray, curves: Sequence[Curve], modes: np.ndarray, title: str,
                          dt: float | None = None) -> Any:
    """An identified model on its data: outputs (top) and the one-step mode sequence (bottom).

    Parameters
    ----------
    y : ndarray of shape (T,)
        Measured output.
    curves : sequence of (series, style, label)
        E.g. the one-step prediction and the free run.
    modes : ndarray of shape (T,)
        Mode sigma(t) the classifier gives the regressor predicting y(t)
        (NaN where there is no regressor).
    title : str
    dt : float, optional
        Sampling time in seconds.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (ax, axm) = new_figure(2)
    n_show = plot_outputs(ax, y, curves, title, dt)
    t, xlabel = time_axis(n_show, dt)
    axm.step(t, modes[:n_show], "C2", where="post", lw=0.8)
    axm.set_ylabel("mode (one step)")
    axm.set_xlabel(xlabel)
    return fig


def refinement_figure(panels: Sequence[tuple[np.ndarray, Sequence[Curve], str]], dt: float | None = None) -> Any:
    """One panel per record (estimation, then validation) of free runs before and after refinement.

    Parameters
    ----------
    panels : sequence of (y, curves, title)
        Each drawn by :func:`plot_outputs`.
    dt : float, optional
        Sampling time in seconds.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = new_figure(len(panels))
    for ax, (y, curves, title) in zip(axes, panels):
        plot_outputs(ax, y, curves, title, dt)
    axes[-1].set_xlabel(time_axis(1, dt)[1])
    fig.tight_layout()
    return fig


def response_figure(u: np.ndarray, y_model: np.ndarray, y: np.ndarray | None, *, style: str, label: str,
                    title: str, dt: float | None = None) -> Any:
    """A model's output (one-step prediction or free run) over the whole record (top), the input(s) below.

    Parameters
    ----------
    u : ndarray of shape (T,) or (T, n_u)
    y_model : ndarray of shape (T,)
    y : ndarray of shape (T,), optional
        Measured output, drawn in black when given.
    style, label : str
        Format string and legend label of ``y_model``.
    title : str
    dt : float, optional
        Sampling time in seconds.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (ax, axu) = new_figure(2)
    t, xlabel = time_axis(len(y_model), dt)
    if y is not None:
        ax.plot(t, y, "k", lw=1, label="measured")
    ax.plot(t, y_model, style, lw=1, label=label)
    ax.set_ylabel("y")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)
    axu.plot(t, u, lw=0.8)
    axu.set_ylabel("u")
    axu.set_xlabel(xlabel)
    return fig


def closed_loop_figure(reference: np.ndarray, runs: Sequence[tuple[str, Any]], title: str,
                       dt: float | None = None) -> Any:
    """Closed-loop runs: reference and outputs, inputs, and modes, one colour per run.

    Parameters
    ----------
    reference : ndarray of shape (T,)
    runs : sequence of (label, result)
        Legend label of each run's output and its
        :class:`~pwaopt.control.closed_loop.ClosedLoopResult` (``y``, ``u``,
        ``mode`` of the reference's length).
    title : str
    dt : float, optional
        Sampling time in seconds.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (ax, axu, axm) = new_figure(3)
    t, xlabel = time_axis(len(reference), dt)
    ax.plot(t, reference, "k", lw=1.2, label="reference")
    for k, (label, res) in enumerate(runs):
        ax.plot(t, res.y, f"C{k}", lw=1, label=label)
        axu.plot(t, res.u, f"C{k}", lw=0.8)
        axm.step(t, res.mode, f"C{k}", where="post", lw=0.8)
    ax.set_ylabel("y")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)
    axu.set_ylabel("u")
    axm.set_ylabel("mode")
    axm.set_xlabel(xlabel)
    return fig
