"""Fuzzy avoidance priority: the paper's 5x5 rule table, inference and its properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.guidance.vgr_fuzzy import (
    HEALTH_LABELS,
    INPUT_CENTRES,
    LEVELS,
    MP_LABELS,
    RULE_TABLE,
    fuzzy_priority,
    manoeuvring_potential,
    memberships,
    priority_label,
)

# the paper's table, verbatim: rows health, columns manoeuvring potential
PAPER = {
    "Excellent": ["Very Low", "Very Low", "Low", "Medium", "High"],
    "Good": ["Very Low", "Low", "Medium", "High", "Very High"],
    "Fair": ["Low", "Medium", "High", "Very High", "Very High"],
    "Poor": ["Medium", "High", "Very High", "Very High", "Very High"],
    "Critical": ["High", "Very High", "Very High", "Very High", "Very High"],
}


def test_rule_table_is_the_papers():
    for r, health in enumerate(HEALTH_LABELS):
        assert [LEVELS[k] for k in RULE_TABLE[r]] == PAPER[health]
    assert MP_LABELS == ("Very High", "High", "Medium", "Low", "Very Low")


@pytest.mark.parametrize("r", range(5))
@pytest.mark.parametrize("c", range(5))
def test_every_rule_at_its_centres(r, c):
    value = float(fuzzy_priority(INPUT_CENTRES[r], INPUT_CENTRES[c]))
    assert priority_label(value) == PAPER[HEALTH_LABELS[r]][c]
    assert value == pytest.approx(LEVELS.index(PAPER[HEALTH_LABELS[r]][c]) / 4.0)


def test_interpolation_between_rules_by_hand():
    # health Excellent (1.0), MP halfway High/Medium (0.625): rules Very Low (0) and Low
    # (0.25) fire with strength 0.5 each -> 0.125
    assert float(fuzzy_priority(1.0, 0.625)) == pytest.approx(0.125)
    # health halfway Fair/Poor (0.375), MP Very High (1.0): Low (0.25) and Medium (0.5)
    assert float(fuzzy_priority(0.375, 1.0)) == pytest.approx(0.375)


@settings(max_examples=100, deadline=None)
@given(st.floats(0, 1), st.floats(0, 1), st.floats(0, 1), st.floats(0, 1))
def test_priority_value_monotone_in_both_inputs(h1, h2, m1, m2):
    lo_h, hi_h = sorted((h1, h2))
    lo_m, hi_m = sorted((m1, m2))
    # worse health or less potential never gives a lower value (= never more right of way)
    assert fuzzy_priority(lo_h, hi_m) >= fuzzy_priority(hi_h, hi_m) - 1e-12
    assert fuzzy_priority(hi_h, lo_m) >= fuzzy_priority(hi_h, hi_m) - 1e-12
    v = float(fuzzy_priority(h1, m1))
    assert 0.0 <= v <= 1.0


@settings(max_examples=60, deadline=None)
@given(st.floats(-1, 2))
def test_memberships_partition_of_unity(x):
    mu = memberships(x)
    assert mu.sum() == pytest.approx(1.0)
    assert (mu >= 0).all() and np.count_nonzero(mu) <= 2


def test_vectorised_and_bad_input():
    v = fuzzy_priority(np.array([1.0, 0.0]), np.array([1.0, 0.0]))
    assert v == pytest.approx([0.0, 1.0])
    with pytest.raises(ValueError, match="finite"):
        fuzzy_priority(np.nan, 0.5)


def test_manoeuvring_potential():
    straight = manoeuvring_potential(0.0, 1.0, 185.0, 120.0, 250.0, 0.17)
    assert straight == pytest.approx(0.5)
    same_way = manoeuvring_potential(0.17, 1.0, 185.0, 120.0, 250.0, 0.17)
    other_way = manoeuvring_potential(0.17, -1.0, 185.0, 120.0, 250.0, 0.17)
    assert same_way == pytest.approx(1.0) and other_way == pytest.approx(0.0)
    pinned = manoeuvring_potential(0.0, 1.0, 250.0, 120.0, 250.0, 0.17)
    assert pinned < straight  # at v_max there is less to work with
