"""The ``pwaopt`` command line: identify, refine, simulate, predict, control, transition, study, report, demo.

This is the application on top of the library: the one place that imports
the plant catalogue and the studies, prints, and sets process-wide things
(logging, the progress switch, how warnings are shown).  Errors the user
can fix (a missing file or column, a cell that is not a number, too few
rows, malformed JSON, an unknown study or plant, a bad option, an output
that would overwrite an input, a size over its limit, a solver failure) are
reported as ONE line on stderr, ``pwaopt COMMAND: error: ...``, with exit
code 2, never as a traceback; a ``TypeError`` or ``ImportError`` is a bug
and keeps its traceback.  Warnings (a diverging free run or closed loop, a
fit that did not converge) are one line each, ``pwaopt: warning: ...``.

Every command checks all its output paths before it starts (none may be an
input or another output; folders must accept a new file; figure suffixes
must be formats matplotlib writes) and writes them all or nothing through
:class:`pwaopt.output.OutputSet`.  See ``docs/cli.md`` for a tour.

The package is argparse and calls into the library, one small module per job:

==================  ==============================================================
``app``             :func:`main`: set-up, dispatch, user errors -> exit code 2
``parser``          the argument parser (every option and help text)
``options``         option value types: strict integers and numbers, lists, limits
``records``         CSV records, the checked outputs
``scores``          Fit (3.27) / RMS texts, free runs with divergence reported once
``console``         one-line warnings, the busy indicator on a terminal
``identify``        ``pwaopt identify`` (and ``--select``)
``refine``          ``pwaopt refine``
``simulate``        ``pwaopt simulate`` and ``pwaopt predict``
``control``         ``pwaopt control``
``transition``      ``pwaopt transition``
``studies``         ``pwaopt study``, ``pwaopt report``, ``pwaopt demo``
==================  ==============================================================

Figures come from :mod:`pwaopt.plotting`, references from
:func:`pwaopt.signals.parse_reference`, tracking measures from
:class:`~pwaopt.control.closed_loop.ClosedLoopResult`, the transition files
from :mod:`pwaopt.transition.file_format`.
"""

from __future__ import annotations

import warnings
from typing import Any

from pwaopt.cli.app import main

__all__ = ["main"]

#: Public names of the pwaopt 0.2 module ``pwaopt/cli.py`` that moved into the library, kept for one release.
_MOVED = {"parse_reference": "pwaopt.signals", "NAMED_REFERENCES": "pwaopt.signals"}


def __getattr__(name: str) -> Any:
    if name in _MOVED:
        import importlib

        warnings.warn(f"pwaopt.cli.{name} moved to {_MOVED[name]}.{name}; the old name goes in the next release",
                      DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module(_MOVED[name]), name)
    raise AttributeError(f"module 'pwaopt.cli' has no attribute {name!r}")
