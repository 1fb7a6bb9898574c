"""The README's worked examples (and the chapter pages' examples) run as written and print what they should.

Each python block's printed numbers are checked, in order, against :data:`PRINTS` within the tolerances
stated there: exact results (a noiseless identification, the transition model (5.75)) to rounding
level, results of a fit (a Fit, a tracking-error variance) within a stated band around the value
measured when the example was written; timings only for being positive (never as wall time).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# chapter3.md's example trains an MLP classifier on 4000 samples (a minute): it is left out here
PAGES = ["README.md", "docs/chapter2.md", "docs/chapter4.md", "docs/chapter5.md"]
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")

#: Per page, per python block: the numbers it prints, in order, as (what, rule).  Rules:
#: ("abs", value, tol): |x - value| <= tol; ("factor", value, f): value / f <= x <= value * f;
#: ("range", lo, hi): lo <= x <= hi.  Values measured 2026-12-15 (python blocks run as written).
PRINTS: dict[str, list[list[tuple[str, tuple]]]] = {
    "README.md": [
        # LHM on noiseless (2.54): exact recovery; sweeps within max_iter
        [("sweeps", ("range", 1, 100)), ("largest parameter error", ("range", 0.0, 1e-9))],
        # NL2, N = 4, Classifier II: one-step Fit 88.0 %, tracking-error variance 0.045 under Method V
        [("one-step Fit (%)", ("abs", 88.0, 5.0)), ("tracking error variance", ("factor", 0.045, 3.0))],
    ],
    "docs/chapter2.md": [
        [("sweeps", ("range", 1, 100)), ("largest parameter error", ("range", 0.0, 1e-9))],
    ],
    "docs/chapter4.md": [
        # Method IV (exact) on a default PWARX model of NL2: variance 0.165; seconds per step only positive
        [("tracking error variance", ("factor", 0.165, 3.0)), ("seconds per step", ("range", 0.0, float("inf")))],
    ],
    "docs/chapter5.md": [
        # (5.75): alpha_1 = -0.7, alpha_0 = -0.9, exactly
        [("alpha[1]", ("abs", -0.7, 1e-12)), ("alpha[0]", ("abs", -0.9, 1e-12))],
    ],
}


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def _holds(x: float, rule: tuple) -> bool:
    kind, *args = rule
    if kind == "abs":
        return abs(x - args[0]) <= args[1]
    if kind == "factor":
        return args[0] / args[1] <= x <= args[0] * args[1]
    return args[0] <= x <= args[1]


def test_readme_has_a_python_example_and_the_set_up_commands():
    text = (ROOT / "README.md").read_text()
    assert python_blocks(text)
    assert 'pip install . && pwaopt demo' in text and 'pip install ".[test,dask]" && pytest -q' in text
    assert "## Command line" in text


def test_every_page_and_block_has_its_expected_prints():
    for page in PAGES:
        path = ROOT / page
        if path.exists():
            assert len(PRINTS[page]) == len(python_blocks(path.read_text())), f"{page}: a block without PRINTS"


@pytest.mark.slow
@pytest.mark.parametrize("page", PAGES)
def test_examples_print_their_results(page, capsys, monkeypatch, tmp_path):
    path = ROOT / page
    if not path.exists():
        pytest.skip(f"{page} not present")
    monkeypatch.chdir(tmp_path)
    blocks = python_blocks(path.read_text())
    assert blocks, f"{page} has no python example"
    namespace: dict = {"__name__": "__example__"}
    for k, (block, expected) in enumerate(zip(blocks, PRINTS[page])):
        exec(compile(block, f"{page}[python block {k}]", "exec"), namespace)  # noqa: S102
        out = capsys.readouterr().out
        numbers = [float(x) for x in NUMBER.findall(out)]
        assert len(numbers) == len(expected), f"{page} block {k} printed {out!r}, expected {len(expected)} numbers"
        bad = [f"{what} = {x:g}, expected {rule}" for x, (what, rule) in zip(numbers, expected) if not _holds(x, rule)]
        assert not bad, f"{page} block {k}: " + "; ".join(bad) + f" (printed {out!r})"
