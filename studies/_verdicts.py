"""Verdicts: every claim a study makes, computed from the run's numbers.

Every statement a study makes about the thesis ("reproduces", "better than",
"fails more often", an ordering) is a :class:`Verdict` computed from the
run's numbers by one of :func:`check`, :func:`compare`, :func:`ordering` or
:func:`combine`, never a sentence written in advance.  The rules, in one place:

* ``check`` compares a value of ours (the mean over seeds) with a fixed
  number (the thesis's, or a bound): it holds when the value is on the
  claimed side of the number or misses it by no more than the tolerance; when
  the spread over seeds exceeds the tolerance, a mean within the spread of the
  number is a tie (``"=="`` claims -- "matches the thesis's value" -- hold
  within ``max(tolerance, spread)``).
* ``compare`` compares two of our series, paired by seed (A better than B):
  the claim holds when the mean difference in the claimed direction exceeds
  the margin, fails when it is below minus the margin, and is a **tie**
  otherwise -- a difference smaller than the spread decides nothing.
* The margin is ``max(tolerance, spread)``.  The spread is the sample
  standard deviation over seeds (``"std"``: what one more run could give, the
  yardstick for the thesis's single runs) or the standard error of the mean
  (``"sem"``: for rates and for means over runs, as the thesis's tables of
  means over ten runs).  With one seed the spread is 0 and the tolerance alone
  decides.
* ``ordering`` is a chain of ``compare`` s, ``combine`` an "all of": they hold
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["SPREADS", "Verdict", "check", "combine", "compare", "jsonable", "ordering"]

SPREADS: tuple[str, ...] = ("std", "sem")


@dataclass(frozen=True)
class Verdict:
    """One claim, decided by this run's numbers (module notes give the rules).

    Attributes
    ----------
    name : str
        Short identifier, unique in the study (the tests pin verdicts by it).
    claim : str
        The claim in words: the thesis's statement (``source="thesis"``) or
        the study's own (``source="study"``).
    how : str
        How ``value`` is computed, in words.
    value : float
        The computed number the verdict rests on (a mean over seeds, a mean
        difference, a count of parts that hold).
    spread : float
        Its spread over seeds (0 for one seed, or for a count).
    spread_kind : str
        ``"std"``, ``"sem"`` or ``""`` (no spread).
    tolerance : float
        The stated tolerance; the margin is ``max(tolerance, spread)``.
    holds : bool or None
        True (holds), False (does not), None (a tie: within the margin).
    seeds : int
        Independent runs behind ``value``.
    detail : str
        The numbers behind the verdict (each part of an ordering, ...).
    source : {"thesis", "study"}
    timing : bool
        The verdict rests on wall-clock times (of this machine, under its
        load): the tests do not pin it.
    """

    name: str
    claim: str
    how: str
    value: float
    spread: float
    spread_kind: str
    tolerance: float
    holds: bool | None
    seeds: int
    detail: str = ""
    source: str = "thesis"
    timing: bool = False

    def __post_init__(self) -> None:
        if self.source not in ("thesis", "study"):
            raise ValueError(f"source must be 'thesis' or 'study', got {self.source!r}")
        if self.spread_kind not in ("", *SPREADS):
            raise ValueError(f"spread_kind must be one of '', {', '.join(SPREADS)}; got {self.spread_kind!r}")

    @property
    def outcome(self) -> str:
        """``"reproduced"`` / ``"not reproduced"`` (thesis claims), ``"holds"`` / ``"fails"``, or ``"tie"``."""
        if self.holds is None:
            return "tie"
        if self.source == "thesis":
            return "reproduced" if self.holds else "not reproduced"
        return "holds" if self.holds else "fails"

    def sentence(self) -> str:
        """The verdict as one line of text (the study's notes and the report use it)."""
        spread = f" +/- {self.spread:.3g} ({self.spread_kind})" if self.spread_kind else ""
        lead = "Thesis" if self.source == "thesis" else "Check"
        text = (f"{lead}: {self.claim} -- {self.outcome.upper()}: {self.value:.4g}{spread}, "
                f"tolerance {self.tolerance:.3g}, {self.seeds} seed(s); {self.how}")
        return text + (f" [{self.detail}]" if self.detail else "")

    def to_dict(self) -> dict[str, Any]:
        """The JSON record: every field, plus ``outcome`` and ``sentence``."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["outcome"] = self.outcome
        out["sentence"] = self.sentence()
        return jsonable(out)


def _values(values: float | Sequence[float] | np.ndarray, what: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(values, dtype=float)).ravel()
    if arr.size == 0:
        raise ValueError(f"{what} needs at least one value, got none")
    return arr


def _spread(arr: np.ndarray, kind: str) -> float:
    if kind not in SPREADS:
        raise ValueError(f"spread must be one of {', '.join(SPREADS)}, got {kind!r}")
    finite = arr[np.isfinite(arr)]
    if finite.size < 2:
        return 0.0
    std = float(np.std(finite, ddof=1))
    return std if kind == "std" else std / math.sqrt(finite.size)


def check(
    name: str,
    claim: str,
    values: float | Sequence[float] | np.ndarray,
    *,
    bound: float,
    sense: str,
    tolerance: float,
    how: str,
    spread: str = "std",
    source: str = "thesis",
    detail: str = "",
    timing: bool = False,
    seeds: int | None = None,
) -> Verdict:
    """Is the mean of ``values`` on the claimed side of ``bound``?

    Parameters
    ----------
    name, claim, how, source, detail, timing
        See :class:`Verdict`.
    values : float or sequence of float
        One value per seed; their mean is compared.
    bound : float
        The fixed number (the thesis's value, or a stated bound).
    sense : {"<=", ">=", "=="}
        The claimed side of ``bound``.  ``"=="`` holds when
        ``|mean - bound| <= max(tolerance, spread)`` and fails otherwise.  For
        ``"<="`` and ``">="``, with ``d`` the distance of the mean from the
        bound on the claimed side (negative on the wrong side): when the
        spread is at most the tolerance, the claim holds when
        ``d >= -tolerance`` (the tolerance is the allowed miss) and fails
        otherwise; when the spread is larger, it holds when ``d > spread``,
        fails when ``d < -spread``, and is a tie in between.
    tolerance : float
        Non-negative.
    spread : {"std", "sem"}
        Kind of spread of ``values`` (module notes).
    seeds : int, optional
        Seeds behind ``values`` when they are not one value per seed (a single
        worst case over several seeds); default ``len(values)``.

    A NaN or infinite mean (a failed run) does not hold.
    """
    if sense not in ("<=", ">=", "=="):
        raise ValueError(f"sense must be '<=', '>=' or '==', got {sense!r}")
    if not tolerance >= 0:
        raise ValueError(f"tolerance must be non-negative, got {tolerance!r}")
    if not math.isfinite(bound):  # a claim against NaN gave a tie
        raise ValueError(f"verdict {name!r}: bound must be a finite number, got {bound!r}")
    arr = _values(values, f"verdict {name!r}")
    value, sp = float(np.mean(arr)), _spread(arr, spread)  # NaN if a run failed
    margin = max(tolerance, sp)
    d = {"<=": bound - value, ">=": value - bound, "==": margin - abs(value - bound)}[sense]
    holds: bool | None
    if not math.isfinite(value):
        holds = False
    elif sense == "==" or sp <= tolerance:
        holds = d >= (0.0 if sense == "==" else -tolerance)
    else:
        holds = True if d > sp else False if d < -sp else None
    how = f"{how}; claimed {sense} {bound:.4g}"
    return Verdict(name, claim, how, value, sp, spread if arr.size > 1 else "", float(tolerance), holds,
                   int(arr.size if seeds is None else seeds), detail, source, timing)


def compare(
    name: str,
    claim: str,
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    *,
    better: str,
    tolerance: float,
    how: str,
    spread: str = "std",
    source: str = "thesis",
    labels: tuple[str, str] = ("A", "B"),
    timing: bool = False,
) -> Verdict:
    """Is series ``a`` better than series ``b`` (paired by seed)?

    ``value`` is the mean of the per-seed differences, signed so that a
    positive value favours ``a`` (``a - b`` when higher is better, ``b - a``
    when lower is).  Holds when ``value > margin``, fails when
    ``value < -margin``, tie otherwise; margin = ``max(tolerance, spread of
    the differences)``.  A NaN difference (a failed run) counts against the
    side that failed: the claim fails if ``a`` failed, holds if only ``b`` did.
    """
    if better not in ("higher", "lower"):
        raise ValueError(f"better must be 'higher' or 'lower', got {better!r}")
    if not tolerance >= 0:
        raise ValueError(f"tolerance must be non-negative, got {tolerance!r}")
    xa, xb = _values(a, f"verdict {name!r}"), _values(b, f"verdict {name!r}")
    if xa.shape != xb.shape:
        raise ValueError(f"verdict {name!r}: a and b must be paired by seed, got {xa.size} and {xb.size} values")
    d = (xa - xb) if better == "higher" else (xb - xa)
    value, sp = float(np.mean(d)), _spread(d, spread)
    margin = max(tolerance, sp)
    if not math.isfinite(value):
        holds: bool | None = bool(np.all(np.isfinite(xa)))
    elif value > margin:
        holds = True
    elif value < -margin:
        holds = False
    else:
        holds = None
    detail = f"{labels[0]} {float(np.mean(xa)):.4g}, {labels[1]} {float(np.mean(xb)):.4g} (means; {better} is better)"
    return Verdict(name, claim, how, value, sp, spread if d.size > 1 else "", float(tolerance), holds,
                   int(d.size), detail, source, timing)


def combine(name: str, claim: str, parts: Sequence[Verdict], *, how: str, source: str = "thesis") -> Verdict:
    """All of ``parts``: holds when every part holds, fails when any fails, a tie otherwise.

    ``value`` counts the parts that hold; the parts' sentences go to ``detail``.
    """
    parts = list(parts)
    if not parts:
        raise ValueError(f"verdict {name!r} combines no parts")
    states = [p.holds for p in parts]
    holds: bool | None = False if False in states else (True if all(states) else None)
    detail = "; ".join(f"{p.name}: {p.outcome}, {p.value:.4g}"
                       + (f" +/- {p.spread:.3g}" if p.spread_kind else "")
                       + (f" ({p.detail})" if p.detail else "") for p in parts)
    return Verdict(name, claim, f"{how} ({len(parts)} parts; value = parts that hold)", float(sum(s is True for s in states)),
                   0.0, "", max(p.tolerance for p in parts), holds, min(p.seeds for p in parts), detail, source,
                   any(p.timing for p in parts))


def ordering(
    name: str,
    claim: str,
    series: dict[Any, Sequence[float] | np.ndarray],
    *,
    better: str,
    tolerance: float,
    how: str,
    spread: str = "std",
    source: str = "thesis",
) -> Verdict:
    """Each series (in the claimed order, best last) better than the one before it, paired by seed.

    A chain of :func:`compare` s of consecutive series, combined by :func:`combine`.
    """
    keys = list(series)
    if len(keys) < 2:
        raise ValueError(f"verdict {name!r}: an ordering needs at least two series, got {keys}")
    parts = [compare(f"{hi} vs {lo}", f"{hi} better than {lo}", series[hi], series[lo], better=better,
                     tolerance=tolerance, how=how, spread=spread, source=source, labels=(str(hi), str(lo)))
             for lo, hi in zip(keys, keys[1:])]
    return combine(name, claim, parts, how=f"{how}; each consecutive pair by a paired comparison", source=source)


def jsonable(value: Any) -> Any:
    """``value`` with numpy arrays and scalars as Python lists and numbers, non-finite floats as None/"inf"/"-inf"."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value
