"""Import ``pwaopt.models``, ``pwaopt.solvers`` and ``pwaopt.studies`` from a source checkout.

The repository keeps ``models/``, ``solvers/`` and ``studies/`` at its top
level (the project's layout), and ``pyproject.toml`` maps them to subpackages of
``pwaopt`` when the distribution is installed (``[tool.setuptools.package-dir]``).
A Python started in the checkout finds the checkout's ``pwaopt/`` first (the
current folder leads ``sys.path``), whether or not a copy is installed, and
``pwaopt/`` alone holds no ``models`` folder.  :func:`install` then adds a
finder that maps exactly these three names (and nothing else) to the folders
beside ``pwaopt/``, so ``python -c "import pwaopt.models"`` works in the
checkout without installing anything.  An installed copy (whose ``pwaopt/``
holds the three subpackages) is left alone.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

__all__ = ["SUBPACKAGES", "install"]

#: Subpackage name -> its folder at the top of the repository (as in pyproject.toml's package-dir).
SUBPACKAGES = {"pwaopt.models": "models", "pwaopt.solvers": "solvers", "pwaopt.studies": "studies"}


class _SourceTreeFinder(importlib.abc.MetaPathFinder):
    """Finds the three top-level subpackages of one checkout ``root``."""

    def __init__(self, root: Path) -> None:
        self.root = root

    def find_spec(self, fullname: str, path: Any = None, target: ModuleType | None = None
                  ) -> importlib.machinery.ModuleSpec | None:
        folder = SUBPACKAGES.get(fullname)
        if folder is None:
            return None
        init = self.root / folder / "__init__.py"
        return importlib.util.spec_from_file_location(fullname, init, submodule_search_locations=[str(init.parent)])


def install(package_dir: str) -> bool:
    """Map the three subpackages to the checkout holding ``package_dir`` (pwaopt's own folder).

    Does nothing (returns False) when ``package_dir`` is an installed copy
    (it holds ``models/``), when its parent is not a pwaopt checkout (no
    ``pyproject.toml`` beside the three folders), or when the finder is
    already in place.

    Returns
    -------
    bool
        Whether a finder was added (first in ``sys.meta_path``, so the
        subpackages come from the same checkout as ``pwaopt`` itself).
    """
    pkg = Path(package_dir).resolve()
    root = pkg.parent
    if (pkg / "models").exists() or not (root / "pyproject.toml").is_file():
        return False
    if not all((root / folder / "__init__.py").is_file() for folder in SUBPACKAGES.values()):
        return False
    if any(isinstance(f, _SourceTreeFinder) for f in sys.meta_path):
        return False
    sys.meta_path.insert(0, _SourceTreeFinder(root))
    return True
