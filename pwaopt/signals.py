"""Excitation and reference signals of the thesis.

Every function returns a new float ``numpy`` array with time along axis 0.
Deterministic signals are sampled at ``t = start, start + 1, ...``: in
sample units for the simulation examples, and in seconds ``t = k * ts`` for
the laboratory plants (arm: 10 Hz, motor: 50 Hz), where the thesis writes
frequencies in Hz.  Random signals take ``random_state`` (same seed, same
signal).

===========================  =================================  ================
function                     use in the thesis                  equation
===========================  =================================  ================
:func:`uniform`              random training inputs             sections 2-5
:func:`motor_chirp`          motor training input               section 3.7.1
:func:`motor_stairs`         motor test input 1                 section 3.7.1
:func:`motor_sine_stairs`    motor test input 2                 section 3.7.1
:func:`input_3_23`           PWA system 2 test input            (3.23)
:func:`input_3_26`           NL1-NL3 test input                 (3.26), (3.33), (3.38)
:func:`reference_3_49`       arm training reference             (3.49)
:func:`reference_3_51`       arm test reference                 (3.51)
:func:`reference_4_15`       NL1 tracking reference             (4.15)
:func:`reference_4_21`       NL2 tracking reference             (4.21)
:func:`reference_4_27`       NL3 tracking reference             (4.27)
:func:`reference_4_28`       arm tracking reference 1           (4.28)
:func:`reference_4_29`       arm tracking reference 2           (4.29)
:func:`square_wave`          switched-system reference          section 5.5.1
===========================  =================================  ================

:func:`parse_reference` turns a text specification (an equation number of
the table above, ``square:AMP:PERIOD``, ``sine:AMP:PERIOD``, ``const:VALUE``
or ``FILE.csv:COLUMN``) into a reference, as ``pwaopt control --reference`` does.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pwaopt._validation import as_array, check_int, check_real
from pwaopt.exceptions import DataError
from pwaopt.limits import MAX_ABS_VALUE

__all__ = [
    "NAMED_REFERENCES",
    "input_3_23",
    "input_3_26",
    "motor_chirp",
    "motor_sine_stairs",
    "motor_stairs",
    "parse_reference",
    "reference_3_49",
    "reference_3_51",
    "reference_4_15",
    "reference_4_21",
    "reference_4_27",
    "reference_4_28",
    "reference_4_29",
    "reference_file",
    "square_wave",
    "uniform",
]

#: Sampling time of the robotic arm of section 3.7.2 [s].
ARM_TS = 0.1
#: Sampling time of the motor of section 3.7.1 [s].
MOTOR_TS = 0.02
#: Frequencies of the motor's chirp-like training input, in order [Hz].
MOTOR_CHIRP_FREQUENCIES = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0)


def _time(n: int, start: int, ts: float = 1.0) -> np.ndarray:
    n = check_int(n, "n", minimum=0)
    start = check_int(start, "start")
    ts = check_real(ts, "ts", minimum=0.0, strict=True)
    return (start + np.arange(n)) * ts


def uniform(
    n: int,
    low: float,
    high: float,
    *,
    n_inputs: int | None = None,
    random_state: Any = None,
) -> np.ndarray:
    """Uniform random input in ``[low, high)``, the training input of most examples.

    Used with [0, 10] for (2.54) and (5.71), [0, 1] for (2.68) and (5.77),
    [-13, 13] for (3.22), [-2, 2] for (3.24), [-2.2, 2.2] for (3.28) and
    [-2.5, 2.5] for (3.35) (see each plant's ``default_input_range``).

    Parameters
    ----------
    n : int
        Number of samples.
    low, high : float
        Range, ``low <= high``.
    n_inputs : int, optional
        Number of input channels: shape ``(n, n_inputs)``; default shape ``(n,)``.
    random_state : None, int or numpy.random.Generator

    Returns
    -------
    ndarray of shape (n,) or (n, n_inputs)
    """
    n = check_int(n, "n", minimum=0)
    low = check_real(low, "low")
    high = check_real(high, "high")
    if high < low:
        raise ValueError(f"high must be >= low, got low={low}, high={high}")
    shape: tuple[int, ...] = (n,)
    if n_inputs is not None:
        shape = (n, check_int(n_inputs, "n_inputs", minimum=1))
    return np.random.default_rng(random_state).uniform(low, high, size=shape)


def motor_chirp(
    *,
    amplitude: float = 5.0,
    frequencies: Sequence[float] = MOTOR_CHIRP_FREQUENCIES,
    seconds_per_frequency: float = 10.0,
    ts: float = MOTOR_TS,
) -> np.ndarray:
    """Chirp-like training input of the motor, section 3.7.1 (identification of (3.40)).

    Sine waves of amplitude 5 V at 0.1, 0.2, 0.5, 1, 2, 5, 10 and 20 Hz "one
    after another", sampled at 50 Hz.  The thesis does not say how long each
    frequency lasts: we hold each for ``seconds_per_frequency`` = 10 s (one
    period of the slowest), giving 4000 samples, the size of the thesis's
    other training sets.  Each segment starts at phase zero.

    Returns
    -------
    ndarray of shape (len(frequencies) * round(seconds_per_frequency / ts),)
    """
    amplitude = check_real(amplitude, "amplitude")
    ts = check_real(ts, "ts", minimum=0.0, strict=True)
    n_seg = int(round(check_real(seconds_per_frequency, "seconds_per_frequency", minimum=0.0) / ts))
    t = _time(n_seg, 0, ts)
    freqs = as_array(frequencies, "frequencies", ndim=1)
    if freqs.size == 0:
        raise DataError("frequencies needs at least one frequency, got none")
    return np.concatenate([amplitude * np.sin(2 * np.pi * f * t) for f in freqs])


def motor_stairs(
    *,
    levels: Sequence[float] | None = None,
    seconds_per_level: float = 4.0,
    ts: float = MOTOR_TS,
) -> np.ndarray:
    """Stair input of the motor's first test set, section 3.7.1.

    Steps from 0.5 V to 5 V in increments of 0.5 V (ascending).  The hold
    time is not given in the thesis: we hold each level ``seconds_per_level``
    = 4 s, about ten mechanical time constants, at 50 Hz (2000 samples).
    """
    lv = np.arange(1, 11) * 0.5 if levels is None else as_array(levels, "levels", ndim=1)
    if lv.size == 0:
        raise DataError("levels needs at least one level, got none")
    ts = check_real(ts, "ts", minimum=0.0, strict=True)
    n_seg = int(round(check_real(seconds_per_level, "seconds_per_level", minimum=0.0) / ts))
    return np.repeat(lv, n_seg)


def motor_sine_stairs(
    *,
    levels: Sequence[float] = (0.0, 2.0, 4.0),
    amplitude: float = 1.0,
    frequency: float = 1.0,
    seconds_per_level: float = 10.0,
    ts: float = MOTOR_TS,
) -> np.ndarray:
    """Input of the motor's second test set, section 3.7.1.

    A 1 V, 1 Hz sine superimposed on a stair with levels 0, 2 and 4 V.  The
    hold time is not given in the thesis: ``seconds_per_level`` = 10 s at
    50 Hz (1500 samples); the sine runs continuously from phase zero.
    """
    stair = motor_stairs(levels=levels, seconds_per_level=seconds_per_level, ts=ts)
    t = _time(stair.shape[0], 0, ts)
    amplitude = check_real(amplitude, "amplitude")
    frequency = check_real(frequency, "frequency")
    return stair + amplitude * np.sin(2 * np.pi * frequency * t)


def input_3_23(n: int, *, start: int = 0) -> np.ndarray:
    """Test input of PWA system 2, (3.23): ``u(t) = 7 (sin(pi t / 10) + sin(pi t / 20))``."""
    t = _time(n, start)
    return 7.0 * (np.sin(np.pi * t / 10) + np.sin(np.pi * t / 20))


def input_3_26(n: int, *, start: int = 0) -> np.ndarray:
    """Test input of the nonlinear systems, (3.26) = (3.33) = (3.38).

    ``u(t) = sin(2 pi t / 10) + sin(2 pi t / 25)``.
    """
    t = _time(n, start)
    return np.sin(2 * np.pi * t / 10) + np.sin(2 * np.pi * t / 25)


def reference_3_49(
    n: int, *, ts: float = ARM_TS, start: int = 0, random_state: Any = None
) -> np.ndarray:
    """Training reference of the robotic arm, (3.49).

    ``r(t) = 0.6 sin(2 pi 0.01 t) + 0.5 sin(2 pi 0.1 t)
    + 0.3 sin(2 pi 0.4 t + pi/3) + pi + eps(t)``, eps uniform in [-0.4, 0.4],
    with t in seconds (t = k ts, 10 Hz): read as samples, 0.4 cycles per
    sample would sit next to the Nyquist frequency.  The thesis used 4000 samples.
    """
    t = _time(n, start, ts)
    eps = np.random.default_rng(random_state).uniform(-0.4, 0.4, size=t.shape[0])
    return (
        0.6 * np.sin(2 * np.pi * 0.01 * t)
        + 0.5 * np.sin(2 * np.pi * 0.1 * t)
        + 0.3 * np.sin(2 * np.pi * 0.4 * t + np.pi / 3)
        + np.pi
        + eps
    )


def reference_3_51(n: int, *, ts: float = ARM_TS, start: int = 0) -> np.ndarray:
    """Test reference of the robotic arm, (3.51), t in seconds (1000 samples in the thesis).

    ``r(t) = 0.7 sin(2 pi 0.02 t) + 0.8 sin(2 pi 0.2 t) + pi``.
    """
    t = _time(n, start, ts)
    return 0.7 * np.sin(2 * np.pi * 0.02 * t) + 0.8 * np.sin(2 * np.pi * 0.2 * t) + np.pi


def reference_4_15(n: int, *, start: int = 0) -> np.ndarray:
    """Tracking reference of nonlinear system 1, (4.15): ``4 sin(2 pi t/10) + 4 sin(2 pi t/25)``."""
    t = _time(n, start)
    return 4.0 * np.sin(2 * np.pi * t / 10) + 4.0 * np.sin(2 * np.pi * t / 25)


def reference_4_21(n: int, *, start: int = 0) -> np.ndarray:
    """Tracking reference of nonlinear system 2, (4.21): ``sin(2 pi t/10) + sin(2 pi t/50)``."""
    t = _time(n, start)
    return np.sin(2 * np.pi * t / 10) + np.sin(2 * np.pi * t / 50)


def reference_4_27(n: int, *, start: int = 0) -> np.ndarray:
    """Tracking reference of nonlinear system 3, (4.27): ``sin(2 pi t/20) + sin(2 pi t/100)``."""
    t = _time(n, start)
    return np.sin(2 * np.pi * t / 20) + np.sin(2 * np.pi * t / 100)


def reference_4_28(n: int, *, ts: float = ARM_TS, start: int = 0) -> np.ndarray:
    """Arm tracking reference 1, (4.28): ``1.5 sin(2 pi 0.05 t) + pi``, t in seconds."""
    t = _time(n, start, ts)
    return 1.5 * np.sin(2 * np.pi * 0.05 * t) + np.pi


def reference_4_29(n: int, *, ts: float = ARM_TS, start: int = 0) -> np.ndarray:
    """Arm tracking reference 2, (4.29), t in seconds.

    ``r(t) = sin(2 pi 0.03 t) + 0.8 sin(2 pi 0.1 t + pi/3) + pi``.
    """
    t = _time(n, start, ts)
    return np.sin(2 * np.pi * 0.03 * t) + 0.8 * np.sin(2 * np.pi * 0.1 * t + np.pi / 3) + np.pi


def square_wave(
    n: int,
    *,
    period: int = 20,
    low: float = -1.0,
    high: float = 1.0,
    start: int = 0,
) -> np.ndarray:
    """Square-wave desired output y*(t) of section 5.5.1 (controllers (5.67)-(5.70)).

    The thesis gives neither period nor levels: we take ``high`` for the
    first half of each period of ``period`` = 20 samples and ``low`` for the
    second, with levels -1 and 1.
    """
    t = _time(n, start).astype(int)
    period = check_int(period, "period", minimum=2)
    low = check_real(low, "low")
    high = check_real(high, "high")
    return np.where((t % period) < period // 2, high, low).astype(float)


_NAMED = {
    "3.49": reference_3_49,
    "3.51": reference_3_51,
    "4.15": reference_4_15,
    "4.21": reference_4_21,
    "4.27": reference_4_27,
    "4.28": reference_4_28,
    "4.29": reference_4_29,
}
#: Equation numbers of the thesis references :func:`parse_reference` accepts by name.
NAMED_REFERENCES = tuple(_NAMED)


def reference_file(spec: str) -> Path | None:
    """The CSV file a ``FILE.csv:COLUMN`` reference specification reads, else None.

    Parameters
    ----------
    spec : str
        A specification of :func:`parse_reference`.
    """
    kind = spec.strip().partition(":")[0]
    return Path(kind) if kind.lower().endswith(".csv") else None


def parse_reference(spec: str, steps: int) -> np.ndarray:
    """The reference (desired output) described by the text ``spec``.

    Parameters
    ----------
    spec : str
        One of

        * an equation number of :data:`NAMED_REFERENCES`, e.g. ``"4.21"``:
          the thesis's reference (``reference_4_21(steps)``, ...);
        * ``"square:AMP:PERIOD"``: :func:`square_wave` with levels +-AMP and
          an integer PERIOD >= 2 (``AMP`` for the first half of each period);
        * ``"sine:AMP:PERIOD"``: ``AMP sin(2 pi t / PERIOD)``, PERIOD >= 2;
        * ``"const:VALUE"``: VALUE at every sample;
        * ``"FILE.csv:COLUMN"``: a column of a CSV file with a header row
          (:func:`pwaopt.io.read_csv`); its length, not ``steps``, sets the
          reference's length.

        Numbers are parsed strictly, as data cells are
        (:func:`pwaopt.io.parse_number`).
    steps : int
        Length of a generated reference, at least 2.

    Returns
    -------
    ndarray of shape (steps,), or (n_rows,) for a CSV column

    Raises
    ------
    ValueError
        On an unknown or malformed ``spec``, or ``steps`` below 2
        (a :class:`~pwaopt.exceptions.DataError` for a bad CSV file).
    TypeError
        If ``steps`` is not an integer.
    FileNotFoundError
        If the CSV file of ``FILE.csv:COLUMN`` does not exist.
    """
    from pwaopt.exceptions import DataError
    from pwaopt.io import parse_number, read_csv

    steps = check_int(steps, "steps", minimum=2)
    spec = spec.strip()
    if spec in _NAMED:
        return _NAMED[spec](steps)
    kind, _, rest = spec.partition(":")
    if kind.lower().endswith(".csv"):
        if not rest:
            raise ValueError(f"reference {spec!r}: give the column as FILE.csv:COLUMN")
        return read_csv(kind, min_rows=2).column(rest)
    parts = rest.split(":") if rest else []
    try:
        nums = [parse_number(p, f"reference {spec!r}") for p in parts]
    except DataError:
        nums = None
    if nums is not None and any(abs(v) > MAX_ABS_VALUE for v in nums):
        raise ValueError(f"reference {spec!r}: its numbers must be at most {MAX_ABS_VALUE:g} in magnitude (as data "
                         "cells)")
    if kind in ("square", "sine") and nums is not None and len(nums) == 2 and nums[1] >= 2:
        amp, period = nums
        if kind == "square":
            if period != int(period):
                raise ValueError(f"reference {spec!r}: the square wave's PERIOD must be an integer")
            return square_wave(steps, period=int(period), low=-amp, high=amp)
        return amp * np.sin(2 * np.pi * np.arange(steps) / period)
    if kind == "const" and nums is not None and len(nums) == 1:
        return np.full(steps, nums[0])
    raise ValueError(
        f"unknown reference {spec!r}: use one of {', '.join(NAMED_REFERENCES)}, square:AMP:PERIOD, "
        "sine:AMP:PERIOD, const:VALUE or FILE.csv:COLUMN"
    )
