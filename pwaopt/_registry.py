"""One registry for every pluggable part: first-step methods, classifiers, plants, studies.

A :class:`Registry` maps names to objects (functions or classes), refuses a
second, different object under a taken name, and answers an unknown name with
a :class:`ValueError` that lists the known ones.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Generic, TypeVar

__all__ = ["Registry"]

T = TypeVar("T")


class Registry(Generic[T]):
    """Named objects of one kind.

    Parameters
    ----------
    what : str
        What the objects are, for messages ("identification method", "plant", ...).
    """

    def __init__(self, what: str) -> None:
        self.what = what
        self._items: dict[str, T] = {}

    def add(self, name: str, item: T) -> T:
        """Register ``item`` under ``name`` and return it.

        Raises
        ------
        TypeError
            If ``name`` is not a non-empty string.
        ValueError
            If another object is registered under ``name`` already (the same
            object again, or an equal one, is accepted and kept, so that
            reloading a module is harmless).
        """
        if not isinstance(name, str) or not name:
            raise TypeError(f"a {self.what} needs a non-empty name, got {name!r}")
        if name in self._items and not (self._items[name] is item or self._items[name] == item):
            raise ValueError(f"a {self.what} is registered as {name!r} already")
        self._items[name] = item
        return item

    def decorator(self, name: str) -> Callable[[T], T]:
        """``@registry.decorator(name)``: register the decorated object under ``name``."""
        return lambda item: self.add(name, item)

    def remove(self, name: str) -> None:
        """Forget ``name`` (a no-op when it is not registered): for tests and plug-ins that register temporarily."""
        self._items.pop(name, None)

    def get(self, name: str) -> T:
        """The object registered under ``name``.

        Raises
        ------
        ValueError
            If ``name`` is unknown; the message lists the known names.
        """
        if isinstance(name, str) and name in self._items:
            return self._items[name]
        raise ValueError(f"unknown {self.what} {name!r}; known: {', '.join(self.names())}")

    def names(self) -> list[str]:
        """The registered names, sorted."""
        return sorted(self._items)

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self._items)
