"""Conversion-and-check helpers, one per kind of array argument.

Each helper converts its argument to a float ``numpy`` array (never modifying
the caller's object), checks it and raises :class:`pwaopt.exceptions.DataError`
with a message naming the argument, the expected and the received shape.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pwaopt.exceptions import DataError
from pwaopt.limits import DIVERGENCE_FACTOR, MAX_ABS_VALUE


def as_array(
    value: Any,
    name: str,
    *,
    ndim: int | tuple[int, ...] | None = None,
    allow_nonfinite: bool = False,
    min_rows: int = 0,
    max_abs: float | None = None,
) -> np.ndarray:
    """Return ``value`` as a new float64 array after checking it.

    Parameters
    ----------
    value : array_like
        The argument to convert.
    name : str
        The argument's name, used in error messages.
    ndim : int or tuple of int, optional
        Allowed numbers of dimensions.
    allow_nonfinite : bool, default False
        Whether NaN and inf are allowed.
    min_rows : int, default 0
        Minimum length along axis 0.
    max_abs : float, optional
        Largest magnitude accepted (data records: :data:`pwaopt.limits.MAX_ABS_VALUE`,
        beyond which the fits' squares and sums overflow).

    Returns
    -------
    numpy.ndarray
        A float64 copy of ``value``.

    Raises
    ------
    DataError
        If the value is not numeric (complex numbers with a non-zero imaginary
        part included: it would be dropped), has the wrong number of dimensions, holds
        non-finite values or has too few rows.
    """
    if isinstance(value, (str, bytes)):
        raise DataError(f"{name} must be numeric, got a {type(value).__name__}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise DataError(f"{name} must be a numeric array: {exc}") from None
    if raw.dtype.kind == "c":
        if np.any(np.imag(raw) != 0):
            raise DataError(f"{name} must be real, got complex values")
        raw = np.real(raw)  # a zero imaginary part loses nothing
    try:
        arr = np.array(raw, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:  # non-numeric objects
        raise DataError(f"{name} must be a numeric array: {exc}") from None
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
        if arr.ndim not in allowed:
            want = " or ".join(f"{d}-D" for d in allowed)
            raise DataError(f"{name} must be {want}, got shape {arr.shape}")
    if not allow_nonfinite and not np.all(np.isfinite(arr)):
        bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise DataError(f"{name} holds {bad} NaN or infinite value(s)")
    if arr.ndim and arr.shape[0] < min_rows:
        raise DataError(f"{name} needs at least {min_rows} rows, got {arr.shape[0]}")
    if max_abs is not None:
        finite = np.abs(arr[np.isfinite(arr)])  # NaN and inf are the allow_nonfinite rule's
        if finite.size and float(finite.max()) > max_abs:
            raise DataError(f"{name} holds values beyond {max_abs:g} in magnitude (largest "
                            f"{float(finite.max()):.3g}): rescale the data")
    return arr


def as_signal(value: Any, name: str, *, allow_nonfinite: bool = False) -> np.ndarray:
    """Return a signal as a 2-D ``(T, n)`` float array (time along axis 0).

    A 1-D input of length ``T`` becomes ``(T, 1)``.  Unless ``allow_nonfinite``,
    values beyond :data:`pwaopt.limits.MAX_ABS_VALUE` in magnitude are refused
    (a DataError, as the CSV reader refuses such cells): the fits square and sum
    the data, which would overflow.
    """
    arr = as_array(value, name, ndim=(1, 2), allow_nonfinite=allow_nonfinite,
                   max_abs=None if allow_nonfinite else MAX_ABS_VALUE)
    return arr.reshape(-1, 1) if arr.ndim == 1 else arr


def check_same_length(**arrays: np.ndarray) -> int:
    """Check that arrays share their length along axis 0 and return it."""
    lengths = {k: int(np.shape(v)[0]) for k, v in arrays.items()}
    if len(set(lengths.values())) > 1:
        desc = ", ".join(f"{k} has {n}" for k, n in lengths.items())
        raise DataError(f"arrays must have the same number of rows: {desc}")
    return next(iter(lengths.values()))


def check_int(value: Any, name: str, *, minimum: int | None = None) -> int:
    """Return ``value`` as an ``int`` after checking its kind and lower bound.

    Raises
    ------
    TypeError
        If ``value`` is not an integer (``bool`` is rejected).
    ValueError
        If ``value`` is below ``minimum``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def check_real(
    value: Any, name: str, *, minimum: float | None = None, strict: bool = False
) -> float:
    """Return ``value`` as a finite ``float`` after checking its lower bound (a 0-d real array counts as its value)."""
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    if minimum is not None and (value <= minimum if strict else value < minimum):
        op = ">" if strict else ">="
        raise ValueError(f"{name} must be {op} {minimum}, got {value}")
    return value


def check_choice(value: Any, name: str, choices: tuple[str, ...]) -> str:
    """Check that ``value`` is one of the strings in ``choices``."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return str(value)


RandomStateLike = "int | numpy.random.Generator | numpy.random.RandomState | None"


def check_seed(random_state: Any) -> None:
    """Refuse a bool or a negative int ``random_state`` (other kinds are checked by :func:`as_generator`)."""
    if isinstance(random_state, bool):
        raise TypeError("random_state must be None, an int or a numpy Generator, got bool")
    if isinstance(random_state, numbers.Integral) and random_state < 0:
        raise ValueError(f"random_state must be a non-negative int seed, got {random_state}")


def as_generator(random_state: Any) -> np.random.Generator:
    """Return a :class:`numpy.random.Generator` for ``random_state``.

    ``None`` gives fresh entropy; an int seeds a new generator (same seed,
    same stream); a ``Generator`` is used as is; a legacy ``RandomState`` is
    used to seed a new generator.
    """
    if random_state is None or isinstance(random_state, (numbers.Integral, np.random.SeedSequence)):
        check_seed(random_state)
        return np.random.default_rng(random_state)
    if isinstance(random_state, np.random.Generator):
        return random_state
    if isinstance(random_state, np.random.RandomState):
        return np.random.default_rng(random_state.randint(0, 2**63 - 1, dtype=np.int64))
    raise TypeError(
        f"random_state must be None, an int or a numpy Generator, got {type(random_state).__name__}"
    )


def mode_sequence(
    modes: Any, length: int, n_modes: int, rng: np.random.Generator, *, like: str = "u"
) -> np.ndarray:
    """Return a switching sequence of ``length`` modes in ``0..n_modes-1``.

    ``None`` draws equiprobable random modes from ``rng``; otherwise ``modes``
    must be a 1-D array of integers of that length (the same time axis as
    the argument named ``like``).
    """
    if modes is None:
        return rng.integers(0, n_modes, size=length)
    mv = as_array(modes, "modes", ndim=1)
    if mv.shape != (length,):
        raise DataError(f"modes must have shape ({length},) like {like}, got shape {mv.shape}")
    if np.any(mv != np.round(mv)):
        raise DataError("modes must hold integers")
    if mv.min() < 0 or mv.max() >= n_modes:
        raise ValueError(
            f"modes must be in 0..{n_modes - 1}, got values in {int(mv.min())}..{int(mv.max())}"
        )
    return mv.astype(int)


def check_limits(value: Any, name: str) -> tuple[float, float]:
    """A ``(lo, hi)`` pair of limits as floats (``None`` sides become -inf / inf).

    ``value`` is ``None`` (no limit) or a pair whose entries are finite real
    numbers or ``None`` (also ``-inf`` for ``lo`` and ``inf`` for ``hi``: no
    limit on that side); ``lo < hi`` is required.
    """
    if value is None:
        return -np.inf, np.inf
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise TypeError(f"{name} must be a (lo, hi) pair or None, got {value!r}")
    lo = -np.inf if value[0] is None or _is_inf(value[0], -1) else check_real(value[0], f"{name}[0]")
    hi = np.inf if value[1] is None or _is_inf(value[1], 1) else check_real(value[1], f"{name}[1]")
    if not lo < hi:
        raise ValueError(f"{name} needs lo < hi, got ({lo}, {hi})")
    return lo, hi


def _is_inf(value: Any, sign: int) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and value == sign * np.inf


# --------------------------------------------------------------------------- size guards
def check_samples_per_model(
    n_samples: int, n_models: int, n_params: int, *, what: str = "the data", startup: int = 0
) -> None:
    """Refuse a fit with more parameters per model than samples per model.

    N models of ``n_params`` parameters each need ``n_samples >= n_models *
    n_params``: with fewer, at least one model has fewer samples than
    parameters (on average ``n_samples / n_models`` each), so its least-squares
    problem has no unique solution and the fit returns arbitrary parameters.
    Called before any allocation that grows with ``n_models``.

    Parameters
    ----------
    n_samples : int
        Regressor rows (targets) available to the fit.
    n_models : int
        Number of local models N.
    n_params : int
        Parameters per model (the length of phi).
    what : str
        What holds the samples, for the message (e.g. ``"Phi"``).
    startup : int, default 0
        Samples of the record that give no regressor row (``max(na, nb)`` for
        an ARX record): with ``startup > 0`` the message counts regressor rows
        and names the record length they need, ``n_models * n_params + startup``.

    Raises
    ------
    DataError
        Naming the numbers: samples (or rows and record length), models,
        parameters, samples per model, and the largest N the data allow.
    """
    if n_samples < n_models * n_params:
        most = n_samples // n_params if n_params else 0
        unit = "regressor rows" if startup else "samples"
        need = f"need at least {n_models * n_params} {unit}"
        if startup:
            first = "the first sample starts" if startup == 1 else f"the first {startup} start"
            need += f" from at least {n_models * n_params + startup} samples ({first} the regressors)"
        fewest = f"or at most {most} model(s) on these data" if most else "more than these data hold for one model"
        raise DataError(
            f"{what} {'give' if startup else 'has'} {n_samples} {unit} for n_models={n_models} models of "
            f"{n_params} parameters each: {n_samples / n_models:.3g} {unit} per model, fewer than its {n_params} "
            f"parameters; {need}; {fewest}"
        )


def format_bytes(n_bytes: float) -> str:
    """``n_bytes`` as a short text in B, kB, MB, GB or TB (powers of 1000)."""
    value = float(n_bytes)
    for unit in ("B", "kB", "MB", "GB"):
        if abs(value) < 1000:
            return f"{value:.3g} {unit}"
        value /= 1000
    return f"{value:.3g} TB"


def check_limit(value: float, limit: float, what: str, how_to_raise: str, *, unit: str = "") -> None:
    """Refuse ``value > limit`` with a :class:`~pwaopt.exceptions.SizeLimitError` naming both.

    Parameters
    ----------
    value, limit : float
        The size about to be used and the stated limit.
    what : str
        What the size is (e.g. ``"closed_loop: 1000000000 steps"``).
    how_to_raise : str
        The option or argument that raises the limit (e.g. ``"max_steps"``).
    unit : {"", "bytes"}
        ``"bytes"`` formats both numbers with :func:`format_bytes`.
    """
    from pwaopt.exceptions import SizeLimitError

    if value > limit:
        show = format_bytes if unit == "bytes" else _format_count
        raise SizeLimitError(
            f"{what}: {show(value)} exceeds the limit of {show(limit)}; raise it with {how_to_raise} "
            "if the machine has the time and memory for it"
        )


def _format_count(value: float) -> str:
    """A size with thousands separators; in powers of ten beyond 1e15 (an int of N**p can pass any float)."""
    if isinstance(value, numbers.Integral):
        digits = str(abs(int(value)))
        return f"{int(value):,}" if len(digits) <= 15 else f"{digits[0]}.{digits[1:3]}e+{len(digits) - 1}"
    return f"{value:,.0f}" if abs(value) < 1e15 else f"{value:.3g}"


# --------------------------------------------------------------------------- divergence


def divergence_bound(*signals: Any) -> float:
    """The bound of the divergence rule: ``DIVERGENCE_FACTOR`` times the largest ``|value|`` of ``signals``.

    The one rule of pwaopt for "this run has diverged": an output whose
    magnitude exceeds 1e3 times the largest magnitude seen in the data the
    run is compared with (the measured output of a free run, the reference
    and the first measured output of a closed loop).  A healthy model or loop
    stays within a few times that scale; a run that leaves it has left the
    region the model was identified on and grows without bound in practice.
    When every value is 0 the scale is taken as 1 (the bound is 1e3).
    Non-finite values are ignored.

    Returns
    -------
    float
        The bound, a positive finite number.
    """
    scale = 0.0
    for s in signals:
        a = np.abs(np.asarray(s, dtype=float).reshape(-1))
        a = a[np.isfinite(a)]
        if a.size:
            scale = max(scale, float(a.max()))
    return DIVERGENCE_FACTOR * (scale if scale > 0 else 1.0)


def first_divergence(y: Any, bound: float) -> int | None:
    """Index of the first entry of ``y`` that is not within ``[-bound, bound]`` (NaN counts), or None."""
    a = np.asarray(y, dtype=float)
    if a.size == 0:
        return None
    with np.errstate(invalid="ignore"):
        bad = ~(np.abs(a) <= bound)
    if a.ndim > 1:
        bad = bad.reshape(a.shape[0], -1).any(axis=1)
    idx = np.flatnonzero(bad)
    return int(idx[0]) if idx.size else None


# --------------------------------------------------------------------------- declared constraints
@dataclass(frozen=True)
class Constraint:
    """What one parameter must be: its kind, its lower bound, its choices.

    Attributes
    ----------
    kind : {"int", "real", "choice", "reals"}
        An integer, a finite real, one of ``choices``, or a sequence of reals.
    minimum : float, optional
        Lower bound of an ``"int"``, ``"real"`` or of every entry of ``"reals"``.
    strict : bool, default False
        ``value > minimum`` instead of ``value >= minimum`` (reals).
    choices : tuple of str
        The allowed values of a ``"choice"``.
    """

    kind: str
    minimum: float | None = None
    strict: bool = False
    choices: tuple[str, ...] = ()

    def check(self, value: Any, name: str) -> Any:
        """``value`` checked (and converted: int, float, tuple of floats); errors name ``name``.

        Raises
        ------
        TypeError
            If ``value`` is of the wrong kind.
        ValueError
            If it is below the minimum or not one of the choices.
        """
        if self.kind == "int":
            return check_int(value, name, minimum=None if self.minimum is None else int(self.minimum))
        if self.kind == "real":
            return check_real(value, name, minimum=self.minimum, strict=self.strict)
        if self.kind == "choice":
            return check_choice(value, name, self.choices)
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple, np.ndarray)):
            raise TypeError(f"{name} must be a sequence of real numbers, got {type(value).__name__}")
        return tuple(check_real(v, name, minimum=self.minimum, strict=self.strict) for v in value)


def check_params(params: Mapping[str, Any], table: Mapping[str, Constraint], where: str) -> None:
    """Check the entries of ``params`` that ``table`` declares (messages name ``where[key]``)."""
    for key, constraint in table.items():
        if key in params:
            constraint.check(params[key], f"{where}[{key!r}]")


def check_declared(table: Mapping[str, Constraint], **values: Any) -> tuple[Any, ...]:
    """``values`` checked by their constraints in ``table`` and converted, in the order given (errors name each key).

    ``n_init, tol = check_declared(METHOD_OPTIONS, n_init=n_init, tol=tol)`` is how a function checks options whose
    constraints are declared once in a table.
    """
    return tuple(table[key].check(value, key) for key, value in values.items())
