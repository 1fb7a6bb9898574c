"""Checked reading of the numbers in a classifier's JSON form (:meth:`Classifier.from_dict`)."""

from __future__ import annotations

import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from pwaopt.classifiers._pieces import piece_pairs
from pwaopt.exceptions import ModelFileError

__all__ = ["decode_array", "decode_fitted", "decode_int", "decode_pieces", "decode_real"]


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

def decode_pieces(
    d: Mapping[str, Any], n_features: int, kind: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, list[np.ndarray]]]:
    """The entries of a pairwise/polyhedral classifier, checked: piece modes, normals, offsets, leaves.

    Returns ``(piece_modes, normals, offsets, (leaf_modes, leaf_conditions))``
    (see :class:`pwaopt.classifiers.PairwiseClassifier`).

    Raises
    ------
    ModelFileError
        On a missing entry, piece modes that are not exactly the present
        classes in order, hyperplanes of the wrong shape, or leaves whose
        mode or condition rows are out of range.
    """
    if "pieces" not in d:
        raise ModelFileError(f"{kind!r} classifier dict lacks the entry 'pieces'")
    modes = decode_array(d, "pieces", (None,))
    present = decode_array(d, "present_classes", (None,))
    if not np.all(modes == np.round(modes)) or np.any(np.diff(modes) < 0):
        raise ModelFileError("'pieces' must be non-decreasing mode indices")
    modes = modes.astype(np.int64)
    if modes.size == 0:
        if present.size != 1:
            raise ModelFileError("'pieces' may be empty only for a one-mode classifier")
    elif not np.array_equal(np.unique(modes), present) or present.size < 2:
        raise ModelFileError("the modes of 'pieces' must be exactly 'present_classes' (two or more)")
    pairs = piece_pairs(modes)
    normals = decode_array(d, "normals", (pairs.shape[0], n_features))
    offsets = decode_array(d, "offsets", (pairs.shape[0],))
    leaves = d.get("leaves")
    if not isinstance(leaves, list):
        raise ModelFileError(f"{kind!r} classifier dict needs a list 'leaves'")
    if modes.size and not leaves:
        raise ModelFileError("'leaves' must not be empty for a classifier of two or more modes")
    if not modes.size and leaves:
        raise ModelFileError("a one-mode classifier has no 'leaves'")
    leaf_modes, leaf_conds = [], []
    for i, leaf in enumerate(leaves):
        if not isinstance(leaf, Mapping) or set(leaf) != {"mode", "conditions"}:
            raise ModelFileError(f"'leaves'[{i}] must be a mapping with 'mode' and 'conditions'")
        m = leaf["mode"]
        if isinstance(m, bool) or not isinstance(m, numbers.Integral) or m not in set(modes.tolist()):
            raise ModelFileError(f"'leaves'[{i}] has mode {m!r}, not a mode of 'pieces'")
        cond = decode_array(leaf, "conditions", (None, 2))
        if (
            cond.shape[0] == 0
            or not np.all(cond == np.round(cond))
            or np.any(cond[:, 0] < 0)
            or np.any(cond[:, 0] >= pairs.shape[0])
            or not np.all(np.isin(cond[:, 1], (-1, 1)))
        ):
            raise ModelFileError(
                f"'leaves'[{i}] conditions must be rows [pair index < {pairs.shape[0]}, +1 or -1]"
            )
        leaf_modes.append(int(m))
        leaf_conds.append(cond.astype(np.int64))
    return modes, normals, offsets, (np.asarray(leaf_modes, dtype=np.int64), leaf_conds)
