"""Old module paths of pwaopt 0.1, kept importable for one release with a DeprecationWarning.

``import pwaopt.smooth`` (and the other paths below) imports the module at
its new place and warns once; remove this module, and its import in
``pwaopt/__init__.py``, in the next release.  ``pwaopt.refine`` is not
aliased: that name is the function :func:`pwaopt.refine`, and importing a
module under it would replace the function on the package.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from types import ModuleType

#: old module path -> new module path
MOVED: dict[str, str] = {
    "pwaopt.smooth": "pwaopt.pwarx.smooth",
    "pwaopt.selection": "pwaopt.pwarx.selection",
    "pwaopt.closed_loop": "pwaopt.control.closed_loop",
    "pwaopt.transition_control": "pwaopt.control.transition_control",
    "pwaopt.transition_nonlinear": "pwaopt.transition.nonlinear",
    "pwaopt.multiple_mlp": "pwaopt.identification.multiple_mlp",
    "pwaopt.report": "pwaopt.studies.report",
}


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        warnings.warn(
            f"{spec.name} moved to {self.new}; the old path goes in the next release",
            DeprecationWarning,
            stacklevel=2,
        )
        module = importlib.import_module(self.new)
        sys.modules[spec.name] = module
        return module

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run: the module at its new place is already executed."""


class _AliasFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname: str, path: object, target: object = None) -> importlib.machinery.ModuleSpec | None:
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _AliasLoader(new))


def install() -> None:
    """Put the alias finder on ``sys.meta_path`` once."""
    if not any(isinstance(f, _AliasFinder) for f in sys.meta_path):
        sys.meta_path.append(_AliasFinder())
