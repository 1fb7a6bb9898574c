"""One module per thesis table/figure and per benchmark, run by ``pwaopt study NAME``.

See :mod:`pwaopt.studies._framework` for the registry and the output format,
:mod:`pwaopt.studies.report` for the report, and :func:`run_demo` for the
``pwaopt demo`` walk-through (imported on first use: it loads the controllers).
"""

from __future__ import annotations

from typing import Any

from pwaopt.studies._framework import (
    StudyContext,
    StudyResult,
    close_dask,
    get,
    names,
    run_studies,
    run_study,
    study,
)

__all__ = ["StudyContext", "StudyResult", "close_dask", "get", "names", "run_demo", "run_studies", "run_study",
           "study"]


def __getattr__(name: str) -> Any:
    if name == "run_demo":
        from pwaopt.studies._demo import run_demo

        return run_demo
    raise AttributeError(f"module 'pwaopt.studies' has no attribute {name!r}")
