"""Argument conversions shared by the classifier kinds: seeds for scikit-learn, sample weights."""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

from pwaopt._validation import as_array
from pwaopt.exceptions import DataError

__all__ = ["check_sample_weight", "sklearn_seed"]


def sklearn_seed(random_state: Any) -> int | np.random.RandomState | None:
    """Convert pwaopt's ``random_state`` into one scikit-learn accepts.

    ``None``, an int and a legacy ``RandomState`` pass through; a numpy
    ``Generator`` (which scikit-learn does not accept) is used to draw an int
    seed.
    """
    if random_state is None or isinstance(random_state, np.random.RandomState):
        return random_state
    if isinstance(random_state, numbers.Integral) and not isinstance(random_state, bool):
        return int(random_state)
    if isinstance(random_state, np.random.Generator):
        return int(random_state.integers(0, 2**31 - 1))
    raise TypeError(
        "random_state must be None, an int, a numpy Generator or a RandomState, "
        f"got {type(random_state).__name__}"
    )


def check_sample_weight(sample_weight: Any, n: int) -> np.ndarray | None:
    """``sample_weight`` as a checked float array of length ``n`` (or ``None``)."""
    if sample_weight is None:
        return None
    w = as_array(sample_weight, "sample_weight", ndim=1)
    if w.shape[0] != n:
        raise DataError(
            f"sample_weight must have one entry per sample ({n},), got shape {w.shape}"
        )
    if np.any(w < 0):
        raise DataError(
            f"sample_weight must be non-negative (a misclassification cost), got minimum {w.min():g}"
        )
    if not np.any(w > 0):
        raise DataError("sample_weight must have at least one positive entry")
    return w
