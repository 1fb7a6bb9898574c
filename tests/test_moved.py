"""The module paths of pwaopt 0.1 still import, with a DeprecationWarning, for one release."""

import importlib
import sys

import pytest

import pwaopt as po
from pwaopt._moved import MOVED


@pytest.mark.parametrize("old", sorted(MOVED))
def test_old_path_imports_the_new_module_and_warns(old):
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=MOVED[old].replace(".", r"\.")):
        module = importlib.import_module(old)
    assert module is importlib.import_module(MOVED[old])


def test_refine_stays_the_function():
    importlib.import_module("pwaopt.pwarx.refine")
    assert callable(po.refine) and po.refine.__name__ == "refine"
