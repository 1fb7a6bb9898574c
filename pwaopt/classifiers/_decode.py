"""Checked reading of the numbers in a classifier's JSON form (:meth:`Classifier.from_dict`)."""

from __future__ import annotations

import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from pwaopt.exceptions import ModelFileError

__all__ = ["decode_array", "decode_fitted", "decode_int", "decode_real"]


def _check_numeric_tree(value: Any, key: str) -> None:
    if isinstance(value, (list, tuple)):
        for item in value:
            _check_numeric_tree(item, key)
    elif isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ModelFileError(
            f"{key!r} must hold only numbers, found a {type(value).__name__}"
        )


def decode_array(
    d: Mapping[str, Any], key: str, shape: Sequence[int | None]
) -> np.ndarray:
    """Read ``d[key]`` as a finite float array of the given shape.

    ``None`` in ``shape`` accepts any length along that axis; an empty list
    stands for an array with zero rows.

    Raises
    ------
    ModelFileError
        If the entry is missing, not a (nested) list of numbers, ragged,
        non-finite or of the wrong shape.
    """
    if key not in d:
        raise ModelFileError(f"classifier dict lacks the entry {key!r}")
    value = d[key]
    if not isinstance(value, (list, tuple)):
        raise ModelFileError(f"{key!r} must be a list, got {type(value).__name__}")
    _check_numeric_tree(value, key)
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ModelFileError(f"{key!r} is not a rectangular numeric array") from None
    want = tuple(shape)
    if arr.size == 0 and arr.ndim < len(want) and arr.shape[0] == 0:
        arr = arr.reshape(tuple(0 if s is None else s for s in want))
    if arr.ndim != len(want) or any(s is not None and s != a for s, a in zip(want, arr.shape)):
        shown = tuple("any" if s is None else s for s in want)
        raise ModelFileError(f"{key!r} must have shape {shown}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelFileError(f"{key!r} holds NaN or infinite values")
    return arr


def decode_int(d: Mapping[str, Any], key: str, *, minimum: int = 0) -> int:
    """Read ``d[key]`` as an int >= ``minimum``, or raise :class:`ModelFileError`."""
    if key not in d:
        raise ModelFileError(f"classifier dict lacks the entry {key!r}")
    value = d[key]
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ModelFileError(f"{key!r} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def decode_real(d: Mapping[str, Any], key: str, *, positive: bool = False) -> float:
    """Read ``d[key]`` as a finite float (optionally > 0), or raise :class:`ModelFileError`."""
    if key not in d:
        raise ModelFileError(f"classifier dict lacks the entry {key!r}")
    value = d[key]
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(value):
        raise ModelFileError(f"{key!r} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise ModelFileError(f"{key!r} must be positive, got {value!r}")
    return float(value)


def decode_fitted(
    d: Mapping[str, Any], n_phi_of: Callable[[int], int]
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The numbers every fitted classifier has, checked: ``(n_classes, present, mean, scale, W, b)``.

    ``n_phi_of(n_features)`` reads the kind's own entries and returns the
    number of features of its map ``phi`` (the rows of ``W``).

    Raises
    ------
    ModelFileError
        On a missing entry, wrong shapes, non-finite numbers, classes out of
        range, a non-positive scale, or score weights of an untrained mode.
    """
    n_classes = decode_int(d, "n_classes", minimum=1)
    n_features = decode_int(d, "n_features", minimum=1)
    present = decode_array(d, "present_classes", (None,))
    if (
        present.size == 0
        or not np.all(present == np.round(present))
        or np.any(np.diff(present) <= 0)
        or present[0] < 0
        or present[-1] >= n_classes
    ):
        raise ModelFileError(
            f"'present_classes' must be increasing mode indices in 0..{n_classes - 1}"
        )
    mean = decode_array(d, "mean", (n_features,))
    scale = decode_array(d, "scale", (n_features,))
    if np.any(scale <= 0):
        raise ModelFileError("'scale' must be positive")
    n_phi = n_phi_of(n_features)
    weights = decode_array(d, "score_weights", (n_phi, n_classes))
    bias = decode_array(d, "score_bias", (n_classes,))
    present = present.astype(np.int64)
    empty = np.setdiff1d(np.arange(n_classes), present)
    if np.any(weights[:, empty] != 0):
        raise ModelFileError("modes without training samples must have zero score weights")
    return n_classes, present, mean, scale, weights, bias
