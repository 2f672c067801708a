"""The small-array predicates agree with numpy's own reductions, edge cases included."""

import warnings

import numpy as np
import pytest

from companion.core.arrays import all_finite, every, some


@pytest.mark.parametrize(
    "values",
    [[], [True], [False], [True, False, True], [True] * 300, [False] * 299 + [True]],
)
def test_every_and_some_match_numpy(values):
    mask = np.array(values, dtype=bool)
    assert every(mask) is bool(mask.all())
    assert some(mask) is bool(mask.any())


@pytest.mark.parametrize(
    "mask",
    [
        np.array(True),
        np.array(False),
        np.array([[True, True, False]]),  # a nested list is truthy: the flattening matters
        np.array([[False, False], [False, True]]),
        np.ones((4, 3), dtype=bool),
        np.zeros((0, 3), dtype=bool),
    ],
)
def test_every_and_some_match_numpy_for_any_shape(mask):
    assert every(mask) is bool(mask.all())
    assert some(mask) is bool(mask.any())


@pytest.mark.parametrize(
    "values, finite",
    [
        ([1.0, 2.0, 3.0], True),
        ([], True),
        ([1e308, 1e308, -1e308], True),  # the sum overflows; every element is finite
        ([1.0, np.nan, 3.0], False),
        ([np.inf, -np.inf], False),  # the sum is NaN
        ([[0.0, 1.0, 2.0], [3.0, -np.inf, 5.0]], False),
    ],
)
def test_all_finite_matches_isfinite(values, finite):
    arr = np.array(values, dtype=float)
    assert all_finite(arr) is finite
    assert finite is bool(np.isfinite(arr).all())


def test_all_finite_on_many_elements_and_without_warnings():
    big = np.ones((100, 3))
    assert all_finite(big)
    big[57, 1] = np.nan
    assert not all_finite(big)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflowing sum must not warn
        assert all_finite(np.array([1e308, 1e308, -1e308]))
        assert not all_finite(np.array([np.inf, -np.inf]))
