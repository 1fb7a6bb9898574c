"""pwaopt._registry.Registry: the one registry of methods, classifiers, plants and studies."""

import pytest

from pwaopt._registry import Registry


def test_add_get_names_and_errors():
    reg = Registry("widget")
    f = reg.decorator("b")(len)
    assert f is len and reg.get("b") is len
    reg.add("a", max)
    assert reg.names() == ["a", "b"] and list(reg) == ["a", "b"] and len(reg) == 2 and "a" in reg
    reg.add("a", max)  # the same object again is harmless
    with pytest.raises(ValueError, match="widget is registered as 'a' already"):
        reg.add("a", min)
    with pytest.raises(ValueError, match=r"unknown widget 'c'; known: a, b"):
        reg.get("c")
    with pytest.raises(ValueError, match="unknown widget"):
        reg.get(["a"])
    with pytest.raises(TypeError, match="non-empty name"):
        reg.add("", min)
