"""Predicates over the few-element arrays of one control tick.

numpy's reductions (``.all()``, ``.any()``, ``np.isfinite(a).all()``) cost the same whatever
the size, more than the arithmetic of a tick's handful of rows; converting the
boolean array to a list and using Python's ``all``/``any`` is several times cheaper up to
hundreds of elements. The agent's tick makes dozens of such tests (the separation filter, the
setpoint limits), so they share these.
"""

from __future__ import annotations

import math

import numpy as np

_SMALL = 32  # elements: above this the list costs more than numpy's reduction


def every(mask: np.ndarray) -> bool:
    """``mask.all()``, cheaper for small arrays (any shape: flattened first)."""
    return all(mask.ravel().tolist())


def some(mask: np.ndarray) -> bool:
    """``mask.any()``, cheaper for small arrays (any shape: flattened first)."""
    return any(mask.ravel().tolist())


def all_finite(arr: np.ndarray) -> bool:
    """``np.isfinite(arr).all()``. For a few elements: a finite sum means every element is
    finite (NaN and inf carry through a sum), so the element test runs only when the sum is
    not (or overflowed). Python floats, not numpy's: an overflow raises no RuntimeWarning."""
    if arr.size <= _SMALL:
        return math.isfinite(sum(arr.ravel().tolist())) or bool(np.isfinite(arr).all())
    return bool(np.isfinite(arr).all())
