"""The scalar helpers of VGR's one-row conflict path against their array forms, bit for bit.

``vgr_conflict_row`` decides an agent's live conflicts with ``fuzzy_priority_one``,
``manoeuvring_potential_one``, ``alignment_side_one`` and ``avoidance_side_one``; their
array forms decide the fleet's. Both must agree exactly, including at the membership
centres and triangle edges (where the pairwise sum's order and the clip matter) and at the
angle limits of the alignment rule.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.guidance.vgr_fuzzy import (
    RULE_TABLE,
    fuzzy_priority,
    fuzzy_priority_one,
    manoeuvring_potential,
    manoeuvring_potential_one,
    memberships,
)
from companion.guidance.vgr_risk import (
    alignment_side,
    alignment_side_one,
    avoidance_side,
    avoidance_side_one,
)


def _edges(rng: np.random.Generator, n: int) -> np.ndarray:
    """Inputs on and one ulp either side of the membership centres/edges, plus out of range."""
    grid = np.round(rng.uniform(-0.25, 1.25, n) * 8) / 8  # centres and triangle edges
    out = np.nextafter(grid, rng.choice([-np.inf, np.inf], n))
    return np.concatenate([grid, out, rng.uniform(-0.2, 1.2, n)])


def test_fuzzy_priority_one_is_the_array_form_bit_for_bit():
    rng = np.random.default_rng(11)
    h = _edges(rng, 20000)
    m = rng.permutation(_edges(rng, 20000))
    ref = fuzzy_priority(h, m)
    one = np.array([fuzzy_priority_one(a, b) for a, b in zip(h.tolist(), m.tolist(), strict=True)])
    assert np.array_equal(one, ref)
    # the 5x5 grid of centres, every combination (the table's own entries)
    c = np.linspace(0.0, 1.0, 5)
    hh, mm = np.meshgrid(c, c)
    ref = fuzzy_priority(hh.ravel(), mm.ravel())
    one = [
        fuzzy_priority_one(a, b)
        for a, b in zip(hh.ravel().tolist(), mm.ravel().tolist(), strict=True)
    ]
    assert np.array_equal(np.array(one), ref)


def test_fuzzy_priority_one_sums_in_numpys_order():
    # a plain left-to-right sum of the 25 rule strengths differs from numpy's pairwise sum in
    # the last bit for some inputs, so the order the helper reproduces matters
    rng = np.random.default_rng(2)
    h, m = rng.uniform(0, 1, 5000), rng.uniform(0, 1, 5000)
    ref = fuzzy_priority(h, m)
    out = np.linspace(0.0, 1.0, 5)[RULE_TABLE].ravel().tolist()  # output centre per rule
    naive = []
    for a, b in zip(memberships(h).tolist(), memberships(m).tolist(), strict=True):
        s = [min(x, y) for x in a for y in b]
        naive.append(sum(w * o for w, o in zip(s, out, strict=True)) / max(sum(s), 1e-12))
    assert np.count_nonzero(np.array(naive) != ref) > 0
    one = np.array([fuzzy_priority_one(a, b) for a, b in zip(h.tolist(), m.tolist(), strict=True)])
    assert np.array_equal(one, ref)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_fuzzy_priority_one_refuses_non_finite_inputs(bad):
    with pytest.raises(ValueError, match="finite"):
        fuzzy_priority_one(bad, 0.5)
    with pytest.raises(ValueError, match="finite"):
        fuzzy_priority_one(0.5, bad)


def test_manoeuvring_potential_one_is_the_array_form_bit_for_bit():
    rng = np.random.default_rng(4)
    n = 30000
    rate = np.concatenate([rng.normal(0, 0.2, n), rng.choice([-0.35, 0.0, 0.35], n)])
    side = rng.choice([-1.0, 1.0, 0.0, -2.5], 2 * n)
    speed = np.concatenate([rng.uniform(100, 270, n), rng.choice([120.0, 185.0, 250.0], n)])
    for v_min, v_max, tmax in ((120.0, 250.0, math.radians(10.0)), (10.0, 22.0, 1e-12)):
        ref = manoeuvring_potential(rate, side, speed, v_min, v_max, tmax)
        one = [
            manoeuvring_potential_one(r, s, v, v_min, v_max, tmax)
            for r, s, v in zip(rate.tolist(), side.tolist(), speed.tolist(), strict=True)
        ]
        assert np.array_equal(np.array(one), ref)


def test_side_helpers_are_the_array_forms_bit_for_bit():
    rng = np.random.default_rng(6)
    n = 20000
    v_self = rng.normal(0, 150, (n, 2))
    # other velocities at random angles and right at the 10 and 150 degree limits
    turn = np.concatenate(
        [rng.uniform(-math.pi, math.pi, n // 2), rng.choice([-1, 1], n // 2)
         * np.radians(rng.choice([10.0, 150.0], n // 2))]
    )  # fmt: skip
    h = np.arctan2(v_self[:, 1], v_self[:, 0]) + turn
    v_other = np.column_stack([np.cos(h), np.sin(h)]) * rng.uniform(50, 250, (n, 1))
    miss = rng.normal(0, 300, (n, 2))
    miss[::7] = 0.0  # dead ahead: the right-side rule
    trk_s = np.arctan2(v_self[:, 1], v_self[:, 0])  # the law's track array (all rows at once)
    trk_o = np.arctan2(v_other[:, 1], v_other[:, 0])
    ref = alignment_side(v_self, v_other, miss)
    one = [
        alignment_side_one(a, b, vx, vy, mx, my)
        for a, b, (vx, vy), (mx, my) in zip(
            trk_s.tolist(), trk_o.tolist(), v_self.tolist(), miss.tolist(), strict=True
        )
    ]
    assert np.array_equal(np.array(one), ref)
    assert 0 < np.count_nonzero(ref > 0) < n  # both sides occur
    ref = avoidance_side(v_self, miss)
    one = [
        avoidance_side_one(vx, vy, mx, my)
        for (vx, vy), (mx, my) in zip(v_self.tolist(), miss.tolist(), strict=True)
    ]
    assert np.array_equal(np.array(one), ref)
