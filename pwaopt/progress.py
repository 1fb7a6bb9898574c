"""Progress bars that show on a terminal and stay quiet everywhere else.

Library code reports through :mod:`logging`; loops that take long (studies,
sweeps, multi-start fits) may wrap their iterable in :func:`progress`, which
draws a `tqdm <https://tqdm.github.io>`_ bar on ``stderr`` only when

* the module switch allows it (:func:`set_enabled`; the command line turns
  it off with ``--quiet``), and
* ``stderr`` is attached to a terminal (so logs, pipes, CI and tests get no
  control characters).

>>> from pwaopt.progress import progress
>>> total = sum(x for x in progress(range(3), "adding"))   # no bar: not a terminal
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import Any, TypeVar

__all__ = ["is_enabled", "progress", "set_enabled"]

T = TypeVar("T")

#: ``None``: show bars when stderr is a terminal; ``True``/``False``: force.
_SWITCH: bool | None = None


def set_enabled(value: bool | None) -> bool | None:
    """Turn progress bars on (``True``), off (``False``) or back to automatic (``None``).

    Parameters
    ----------
    value : bool or None
        ``None`` shows bars exactly when ``sys.stderr`` is a terminal.

    Returns
    -------
    bool or None
        The setting before the call, to restore it with another ``set_enabled``.

    Raises
    ------
    TypeError
        If ``value`` is neither a bool nor None.
    """
    global _SWITCH
    if value is not None and not isinstance(value, bool):
        raise TypeError(f"value must be a bool or None, got {type(value).__name__}")
    previous, _SWITCH = _SWITCH, value
    return previous


def is_enabled(override: bool | None = None) -> bool:
    """Whether a bar would be drawn now.

    Parameters
    ----------
    override : bool or None
        A caller's own choice; ``None`` defers to the module switch, then to
        whether ``sys.stderr`` is a terminal.
    """
    if override is not None:
        return bool(override)
    if _SWITCH is not None:
        return _SWITCH
    isatty = getattr(sys.stderr, "isatty", None)
    try:
        return bool(isatty()) if callable(isatty) else False
    except (ValueError, OSError):  # closed or detached stream
        return False


def progress(
    iterable: Iterable[T],
    desc: str = "",
    *,
    total: int | None = None,
    enabled: bool | None = None,
    **tqdm_options: Any,
) -> Iterator[T]:
    """Iterate over ``iterable``, with a progress bar when one would be seen.

    Parameters
    ----------
    iterable : iterable
        What to iterate over; items are passed through unchanged.
    desc : str
        Label of the bar.
    total : int, optional
        Number of items, when ``len(iterable)`` is not available.
    enabled : bool, optional
        Force the bar on or off; default: see :func:`is_enabled`.
    **tqdm_options
        Extra options of ``tqdm.tqdm`` (e.g. ``unit="case"``).

    Yields
    ------
    object
        The items of ``iterable``.
    """
    if not is_enabled(enabled):
        yield from iterable
        return
    from tqdm.auto import tqdm

    if total is None:
        try:
            total = len(iterable)  # type: ignore[arg-type]
        except TypeError:
            total = None
    with tqdm(iterable, desc=desc, total=total, file=sys.stderr, leave=False, dynamic_ncols=True,
              **tqdm_options) as bar:
        yield from bar
