"""Old module paths of pwaopt 0.1, kept importable for one release with a DeprecationWarning.

``from pwaopt.smooth import SmoothPWARX`` (and the other paths below) gives
the object at its new place and warns once per old path.  Each old path is a
small stand-in module put into ``sys.modules`` by :func:`install`, so that
importing it never rebinds the package attribute of the same name: after
``import pwaopt.refine``, ``pwaopt.refine`` is still the function.  Remove
this module, and its call in ``pwaopt/__init__.py``, in the next release.
"""

from __future__ import annotations

import importlib
import sys
import warnings
from types import ModuleType
from typing import Any

#: old module path -> new module path
MOVED: dict[str, str] = {
    "pwaopt.smooth": "pwaopt.pwarx.smooth",
    "pwaopt.refine": "pwaopt.pwarx.refine",
    "pwaopt.selection": "pwaopt.pwarx.selection",
    "pwaopt.closed_loop": "pwaopt.control.closed_loop",
    "pwaopt.transition_control": "pwaopt.control.transition_control",
    "pwaopt.transition_nonlinear": "pwaopt.transition.nonlinear",
    "pwaopt.multiple_mlp": "pwaopt.identification.multiple_mlp",
    "pwaopt.report": "pwaopt.studies.report",
}


class MovedModule(ModuleType):
    """Stand-in for a moved module: attribute look-ups go to the new module, with a warning."""

    def __init__(self, old: str, new: str) -> None:
        super().__init__(old, f"Moved to {new}; this path goes in the next release.")
        self.__dict__["_new"] = new
        self.__dict__["_warned"] = False

    def _target(self) -> ModuleType:
        if not self.__dict__["_warned"]:
            self.__dict__["_warned"] = True
            warnings.warn(
                f"{self.__name__} moved to {self._new}; the old path goes in the next release",
                DeprecationWarning,
                stacklevel=3,
            )
        return importlib.import_module(self._new)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self._target(), name)

    def __dir__(self) -> list[str]:
        return dir(self._target())


def install() -> None:
    """Put a stand-in for every old path into ``sys.modules`` (once; nothing is imported)."""
    for old, new in MOVED.items():
        sys.modules.setdefault(old, MovedModule(old, new))
