"""Option values of the command line: strict integers and numbers, integer lists, two-sided limits.

Parsed as data cells are (:func:`pwaopt.io.parse_number`): no ``1_000``, no
``0x10``, no NaN; every error is a :class:`ValueError` (an
:class:`argparse.ArgumentTypeError` inside argparse) that names the option.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable, Sequence

__all__ = [
    "POSITIVE_INT",
    "SEED",
    "float_type",
    "int_list",
    "int_text",
    "int_type",
    "limits_text",
    "number_text",
    "parse_limits",
]

_INT = re.compile(r"[+-]?[0-9]+", re.ASCII)


def int_text(text: str, what: str, minimum: int | None = None, maximum: int | None = None) -> int:
    """A strictly decimal integer (no '1_000', no '0x10'), with bounds; ValueError naming ``what``."""
    s = str(text).strip()
    if not _INT.fullmatch(s):
        raise ValueError(f"{what} must be an integer, got {text!r}")
    v = int(s)
    if minimum is not None and v < minimum:
        raise ValueError(f"{what} must be at least {minimum}, got {v}")
    if maximum is not None and v > maximum:
        raise ValueError(f"{what} must be at most {maximum}, got {v}")
    return v


def number_text(text: str, what: str, *, minimum: float | None = None, strict: bool = False) -> float:
    """A finite decimal number parsed as data cells are (:func:`pwaopt.io.parse_number`), with a lower bound."""
    from pwaopt.io import parse_number
    from pwaopt.limits import MAX_ABS_VALUE

    v = parse_number(text, what, max_abs=MAX_ABS_VALUE)  # as data cells: 1e300 is no usable value
    if minimum is not None and (v <= minimum if strict else v < minimum):
        raise ValueError(f"{what} must be {'>' if strict else '>='} {minimum:g}, got {text}")
    return v


def int_type(minimum: int | None = None, maximum: int | None = None) -> Callable[[str], int]:
    """An argparse ``type`` of :func:`int_text` with these bounds."""

    def parse(text: str) -> int:
        try:
            return int_text(text, "the value", minimum, maximum)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc).replace("the value ", "")) from None

    parse.__name__ = "integer"
    return parse


def float_type(minimum: float | None = None, strict: bool = False) -> Callable[[str], float]:
    """An argparse ``type`` of :func:`number_text` with this lower bound (``strict``: excluded)."""

    def parse(text: str) -> float:
        try:
            return number_text(text, "the value", minimum=minimum, strict=strict)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc).replace("the value: ", "").replace("the value ", "")) from None

    parse.__name__ = "number"
    return parse


#: A random seed of numpy (0 .. 2**32 - 1).
SEED = int_type(0, 2**32 - 1)
#: A count of at least 1.
POSITIVE_INT = int_type(1)


def int_list(text: str, name: str, minimum: int) -> list[int]:
    """The integers of a comma-separated list such as ``1,2,4``, each at least ``minimum``."""
    items = [s.strip() for s in str(text).split(",") if s.strip()]
    if not items:
        raise ValueError(f"{name} needs at least one value")
    out = []
    for s in items:
        if not _INT.fullmatch(s):
            raise ValueError(f"{name} must be integers (e.g. 1,2,4), got {s!r}")
        out.append(int_text(s, name, minimum))
    return out


def parse_limits(values: Sequence[str] | None, option: str) -> tuple[float | None, float | None] | None:
    """The ``(lo, hi)`` of a two-value option such as ``--output-limits none 10`` (None: no limits)."""
    from pwaopt.exceptions import DataError
    from pwaopt.io import parse_number

    if values is None:
        return None
    out: list[float | None] = []
    for v in values:
        text = str(v).strip()
        if text.lower() == "none":
            out.append(None)
            continue
        try:
            out.append(parse_number(text, option))
        except DataError as exc:
            raise ValueError(f"{option} takes two numbers LO HI ('none' for no limit on a side): {exc}") from None
    lo, hi = out
    if lo is None and hi is None:
        return None
    if lo is not None and hi is not None and not lo < hi:
        raise ValueError(f"{option} needs LO < HI, got {values[0]} {values[1]}")
    return lo, hi


def limits_text(limits: tuple[float | None, float | None]) -> str:
    """``[lo, hi]`` with ``-inf``/``inf`` for a missing side."""
    lo, hi = limits
    return f"[{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}]"
