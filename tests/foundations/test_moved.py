"""The module paths of pwaopt 0.1 still import, with a DeprecationWarning, for one release."""

import importlib

import pytest

import pwaopt as po
from pwaopt._moved import MOVED, MovedModule


@pytest.mark.parametrize("old", sorted(MOVED))
def test_old_path_gives_the_new_objects_and_warns(old, monkeypatch):
    new = importlib.import_module(MOVED[old])
    name = next(n for n in new.__all__ if not n.startswith("_"))
    stand_in = MovedModule(old, MOVED[old])  # a fresh one, so that it warns here
    monkeypatch.setitem(__import__("sys").modules, old, stand_in)
    with pytest.warns(DeprecationWarning, match=MOVED[old].replace(".", r"\.")):
        module = importlib.import_module(old)
        value = getattr(module, name)
    assert value is getattr(new, name)


@pytest.mark.parametrize("name", ["refine", "closed_loop"])
def test_importing_an_old_path_keeps_the_function_of_the_same_name(name, monkeypatch):
    old = f"pwaopt.{name}"
    monkeypatch.setitem(__import__("sys").modules, old, MovedModule(old, MOVED[old]))
    with pytest.warns(DeprecationWarning):
        exec(f"from pwaopt.{name} import {name} as f", {})  # noqa: S102
    importlib.import_module(f"pwaopt.{name}")
    assert callable(getattr(po, name)) and getattr(po, name).__name__ == name


@pytest.mark.parametrize("name", ["parse_reference", "NAMED_REFERENCES"])
def test_cli_names_moved_to_signals_warn_and_are_the_same(name):
    import pwaopt.cli
    import pwaopt.signals

    with pytest.warns(DeprecationWarning, match=f"pwaopt.signals.{name}"):
        old = getattr(pwaopt.cli, name)
    assert old is getattr(pwaopt.signals, name)
