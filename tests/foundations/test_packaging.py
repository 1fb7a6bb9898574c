"""The installed package holds every subpackage of the source tree (a non-editable install is what CI and users get)."""

from __future__ import annotations

import tomllib
from pathlib import Path

#: The checkout these tests sit in.
ROOT = Path(__file__).resolve().parents[2]


def test_every_subpackage_is_listed_in_pyproject():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    listed = set(config["packages"])
    dirs = {name: ROOT / folder for name, folder in config["package-dir"].items()}
    found = set()
    for name, folder in dirs.items():
        for init in folder.rglob("__init__.py"):
            rel = init.parent.relative_to(folder)
            sub = ".".join((name, *rel.parts))
            if not any(part.startswith((".", "_")) for part in rel.parts):
                found.add(sub)
    assert found - listed == set(), f"add to [tool.setuptools] packages in pyproject.toml: {sorted(found - listed)}"
    assert listed - found == set(), f"listed in pyproject.toml but not a package folder: {sorted(listed - found)}"
