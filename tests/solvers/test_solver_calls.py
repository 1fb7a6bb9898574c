"""Every CasADi solver of pwaopt is built through pwaopt.solvers (no direct nlpsol/qpsol/conic elsewhere)."""

from __future__ import annotations

import ast
from pathlib import Path


#: The checkout these tests sit in (not the installed copy, which has no models/ or studies/ folders).
REPO = Path(__file__).resolve().parents[2]
#: The library's source folders: pwaopt/ and the subpackages installed from the repository's top
#: (pwaopt.models, pwaopt.studies); solvers/ (pwaopt.solvers) is where the solvers are built.
SOURCES = ("pwaopt", "models", "studies")
SOLVER_BUILDERS = frozenset({"nlpsol", "qpsol", "conic", "rootfinder"})


def direct_calls(source: str) -> list[int]:
    """Lines of ``casadi.nlpsol(...)``-style calls in ``source`` (any alias of casadi, or imported names)."""
    tree = ast.parse(source)
    aliases, names = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            aliases |= {a.asname or a.name for a in node.names if a.name == "casadi"}
        elif isinstance(node, ast.ImportFrom) and node.module == "casadi":
            names |= {a.asname or a.name for a in node.names if a.name in SOLVER_BUILDERS}
    lines = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        by_attribute = (isinstance(f, ast.Attribute) and f.attr in SOLVER_BUILDERS
                        and isinstance(f.value, ast.Name) and f.value.id in aliases)
        if by_attribute or (isinstance(f, ast.Name) and f.id in names):
            lines.append(node.lineno)
    return sorted(lines)


def test_no_direct_casadi_solver_calls_outside_solvers():
    files = [p for folder in SOURCES for p in sorted((REPO / folder).rglob("*.py"))]
    assert any(p.name == "refine_problem.py" for p in files)  # the scan sees the library
    calls = [f"{p.relative_to(REPO).as_posix()}:{line}" for p in files
             for line in direct_calls(p.read_text(encoding="utf-8"))]
    assert calls == [], f"build CasADi solvers with pwaopt.solvers.plugins, not directly: {calls}"


def test_the_scan_finds_direct_calls():
    source = ("import casadi as cs\nfrom casadi import conic as c\nimport numpy as np\n"
              "S = cs.nlpsol('a', 'ipopt', {})\nQ = c('q', 'highs', {})\nR = np.conic()\n")
    assert direct_calls(source) == [4, 5]
    assert direct_calls((REPO / "solvers" / "plugins.py").read_text(encoding="utf-8")) == []  # passes ca.nlpsol as a value

