"""Obstacle-driven formation morphing: lateral d_avoid, conflict check, longitudinal d_long."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.guidance.base import Obstacles
from companion.guidance.formation import shape_offsets
from companion.guidance.vgr_morph import MorphSettings, lane_clear, morph_formation

S = MorphSettings(lookahead=3000.0, lateral_range=1500.0, sample_step=100.0)
ABREAST = shape_offsets("line_abreast", 4, 300.0)  # 0, +300, -300, +600 (forward, right, down)
REF = np.array([0.0, 0.0, -3000.0])


def canyon(half_width: float, start: float = 1000.0, length: float = 3000.0) -> Obstacles:
    west = np.array([[start, -half_width], [start + length, -half_width],
                     [start + length, -5000], [start, -5000]])  # fmt: skip
    east = np.array([[start, half_width], [start, 5000],
                     [start + length, 5000], [start + length, half_width]])  # fmt: skip
    return Obstacles(prisms=[west, east], prism_top_down=[-1e9, -1e9])


def test_no_obstacles_leaves_offsets_unchanged():
    res = morph_formation(REF, 0.0, ABREAST, Obstacles(), settings=S)
    assert np.array_equal(res.offsets, ABREAST)
    assert not res.morphed and res.feasible.all()


def test_far_obstacle_leaves_offsets_unchanged():
    far = Obstacles(cyl_centers=np.array([[50000.0, 0.0]]), cyl_radii=np.array([100.0]),
                    cyl_top_down=np.array([-1e9]))  # fmt: skip
    res = morph_formation(REF, 0.0, ABREAST, far, settings=S)
    assert not res.morphed


def test_lane_clear_by_hand():
    obs = canyon(200.0)
    lanes = lane_clear(REF, 0.0, np.array([0.0, 50.0, 80.0, 90.0, 300.0]), 0.0, 0.0, 4000.0,
                       obs, 120.0, 50.0)  # fmt: skip
    # walls at +-200 m, 120 m clearance: lanes within +-80 m are clear
    assert list(lanes) == [True, True, True, False, False]


def test_narrow_canyon_turns_line_abreast_into_line_astern():
    fixed = np.array([True, False, False, False])
    res = morph_formation(REF, 0.0, ABREAST, canyon(200.0), order=np.arange(4), fixed=fixed,
                          settings=S)  # fmt: skip
    off = res.offsets
    assert res.feasible.all()
    assert off[0] == pytest.approx([0.0, 0.0, 0.0])  # the fixed leader keeps its slot
    assert np.all(np.abs(off[:, 1]) <= 80.0 + 1e-9)  # every lane inside the clear band
    # single file: distinct longitudinal stations, each a whole step behind another
    fwd = np.sort(off[:, 0])
    assert np.all(np.diff(fwd) >= S.long_step - 1e-9)
    assert np.all(res.d_long[1:] < 0)  # the wingmen dropped back
    assert res.blocked[1:].all() and not res.blocked[0]


def test_wide_corridor_needs_only_lateral_offsets():
    # 1400 m wide: 4 slots at >= 250 m fit side by side after squeezing in laterally
    res = morph_formation(REF, 0.0, ABREAST, canyon(700.0), order=np.arange(4),
                          fixed=np.array([True, False, False, False]), settings=S)  # fmt: skip
    assert res.feasible.all()
    assert np.all(res.d_long == 0.0)
    assert res.d_avoid[3] < 0  # the 600 m slot moved in
    assert np.all(np.abs(res.offsets[:, 1]) <= 580.0 + 1e-9)


@settings(max_examples=25, deadline=None)
@given(st.floats(180.0, 900.0), st.floats(-300.0, 300.0))
def test_morphed_slots_are_clear_and_conflict_free(half_width, centre_shift):
    obs = canyon(half_width)
    obs.prisms[0][:, 1] += centre_shift
    obs.prisms[1][:, 1] += centre_shift
    res = morph_formation(REF, 0.0, ABREAST, obs, order=np.arange(4), settings=S)
    ok = np.flatnonzero(res.feasible)
    assert len(ok) == 4
    off = res.offsets[ok]
    d = np.linalg.norm(off[:, None, :] - off[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    assert d.min() >= S.min_separation - 1e-6
    # side-by-side slots keep their original lateral order: nobody crosses a lane
    for a in range(4):
        for b in range(4):
            if a != b and abs(off[a, 0] - off[b, 0]) < S.min_separation:
                assert np.sign(off[a, 1] - off[b, 1]) == np.sign(ABREAST[a, 1] - ABREAST[b, 1])
    x_lo = ABREAST[:, 0].min() - S.behind - S.long_step * S.max_long_steps
    x_hi = ABREAST[:, 0].max() + S.lookahead
    lanes = lane_clear(REF, 0.0, off[:, 1], 0.0, x_lo, x_hi, obs, S.clearance, S.sample_step)
    assert lanes.all()


def test_blocked_everywhere_is_reported_infeasible_not_invented():
    res = morph_formation(REF, 0.0, ABREAST, canyon(100.0), order=np.arange(4), settings=S)
    assert not res.feasible.any()
    assert np.array_equal(res.offsets, ABREAST)  # nothing half-applied
