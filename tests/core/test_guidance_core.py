"""Neighbour search, formation geometry, obstacles, law registry and mission runtime."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.guidance import (
    LAW_REGISTRY,
    GuidanceError,
    GuidanceLaw,
    GuidanceOutput,
    Obstacles,
    law_class,
    make_law,
)
from companion.guidance.base import rows
from companion.guidance.formation import (
    body_to_world,
    laplacian,
    min_slot_separation,
    shape_offsets,
    topology,
    world_to_body,
)
from companion.guidance.neighbours import pairs_naive, pairs_within
from companion.mission.runtime import MissionRuntime
from companion.mission.schema import Mission


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 300), st.floats(1.0, 30.0), st.integers(0, 2**31 - 1))
def test_pairs_within_matches_naive(n, radius, seed):
    pos = np.random.default_rng(seed).uniform(0, 100, (n, 3))
    fast = pairs_within(pos, radius)
    slow = pairs_naive(pos, radius)
    assert set(zip(fast.i.tolist(), fast.j.tolist(), strict=True)) == set(
        zip(slow.i.tolist(), slow.j.tolist(), strict=True)
    )
    assert np.allclose(np.linalg.norm(fast.diff, axis=1), fast.dist)


def test_pairs_for_subset_and_sum_into():
    pos = np.array([[0.0, 0, 0], [1, 0, 0], [0, 2, 0], [50, 0, 0]])
    p = pairs_within(pos, 3.0, who=np.array([0]))
    assert sorted(p.j.tolist()) == [1, 2] and set(p.i.tolist()) == {0}
    total = p.sum_into(p.diff, 1, row_index=np.zeros(4, dtype=int))
    assert np.allclose(total, [[-1.0, -2.0, 0.0]])


@settings(max_examples=40, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-100, 100), st.floats(-100, 100))
def test_body_world_round_trip(yaw, f, r):
    ref = np.array([10.0, -5.0, -20.0])
    off = np.array([[f, r, 3.0]])
    assert np.allclose(world_to_body(ref, yaw, body_to_world(ref, yaw, off)), off)


def test_slot_behind_leader_heading_east():
    # heading east (yaw = +90 deg): "10 m behind" is 10 m west, "5 m right" is 5 m south
    p = body_to_world(np.zeros(3), math.pi / 2, np.array([[-10.0, 5.0, 0.0]]))
    assert np.allclose(p, [[-5.0, -10.0, 0.0]], atol=1e-9)


@pytest.mark.parametrize(
    "shape", ["line_abreast", "line_astern", "wedge", "column", "circle", "grid"]
)
@pytest.mark.parametrize("leader", [True, False])
def test_shapes_respect_spacing(shape, leader):
    off = shape_offsets(shape, 7, 4.0, leader_in_formation=leader)
    d, i, j = min_slot_separation(off)
    assert off.shape == (7, 3)
    assert d >= 4.0 - 1e-9, (shape, d, i, j)
    if leader:
        assert np.allclose(off[0], 0.0)


def test_shape_errors_name_the_problem():
    with pytest.raises(GuidanceError, match="unknown shape 'blob'"):
        shape_offsets("blob", 3, 1.0)
    with pytest.raises(GuidanceError, match="spacing must be > 0"):
        shape_offsets("wedge", 3, 0.0)
    with pytest.raises(GuidanceError, match="custom offsets must be 3 rows"):
        shape_offsets("custom", 3, 1.0, offsets=[[0, 0, 0]])


def test_topologies_and_laplacian():
    a = topology("leader_follower", 4, leader=0)
    assert a[1, 0] == 1 and a[0, 1] == 0 and a.trace() == 0
    star = topology("bidirectional_leader_follower", 4, leader=1)  # the VVF paper's Table
    assert np.array_equal(star, star.T) and star[1].sum() == 3 and star[0, 2] == 0
    assert not np.array_equal(star, topology("all_to_all", 4))
    L = laplacian(topology("ring", 5))
    assert np.allclose(L.sum(axis=1), 0.0)
    assert np.linalg.eigvalsh(L)[1] > 0  # a ring is connected
    with pytest.raises(GuidanceError, match="outside 0..2"):
        topology("graph", 3, edges=[(0, 5)])


def test_obstacle_distances():
    obs = Obstacles(
        sphere_centers=np.array([[0.0, 0, -10]]),
        sphere_radii=np.array([2.0]),
        cyl_centers=np.array([[20.0, 0]]),
        cyl_radii=np.array([5.0]),
        cyl_top_down=np.array([-1e9]),
        prisms=[np.array([[0.0, 30], [10, 30], [10, 40], [0, 40]])],
        prism_top_down=[-1e9],
    )
    pos = np.array([[0.0, 0, -15], [20.0, 8, -3], [5.0, 35, -3], [5.0, 25, -3]])
    d, away, _ = obs.nearest(pos)
    assert d.shape == (4, 3)
    assert math.isclose(d[0, 0], 3.0)
    assert math.isclose(d[1, 1], 3.0)
    assert d[2, 2] < 0  # inside the prism
    assert math.isclose(d[3, 2], 5.0)
    assert np.allclose(away[0, 0], [0, 0, -1])


def test_unknown_law_lists_known_laws():
    with pytest.raises(GuidanceError, match="unknown guidance law 'nope'.*known laws"):
        law_class("nope")


class HoldLaw(GuidanceLaw):
    """Test law: commands zero velocity (the runtime, not the law, is under test)."""

    name = "hold_test"

    def compute(self, state, who=None):
        return GuidanceOutput(np.zeros((len(rows(state, who)), 3)))


@pytest.fixture
def hold_law(monkeypatch):
    monkeypatch.setitem(LAW_REGISTRY, "hold_test", f"{__name__}:HoldLaw")


def _mission(**over) -> Mission:
    data = {
        "name": "rt",
        "guidance": {"law": "hold_test"},
        "vehicles": [{"id": 1, "role": "leader"}, {"id": 2}, {"id": 3}],
        "formation": {
            "leader": 1,
            "shape": "line_abreast",
            "spacing": 10,
            "changes": [{"at_time": 5.0, "shape": "line_astern"}],
        },
        "route": {"speed": 5, "waypoints": [{"pos": [50, 0, 10]}, {"pos": [50, 50, 10]}]},
    }
    data.update(over)
    return Mission.model_validate(data)


def test_runtime_slots_follow_leader_and_change_on_time(hold_law):
    assert isinstance(make_law("hold_test"), HoldLaw)
    rt = MissionRuntime(_mission())
    pos = np.array([[0.0, 0, -10], [0, 10, -10], [0, -10, -10]])
    vel = np.array([[2.0, 0, 0]] * 3)
    s = rt.formation_state(0.0, 0.05, pos, vel)
    assert s.leader == 0 and np.allclose(s.slot_pos[0], pos[0])
    assert np.allclose(sorted(s.slot_pos[1:, 1]), [-10, 10])
    s = rt.formation_state(5.0, 0.05, pos, vel)
    assert np.allclose(sorted(s.slot_pos[1:, 0]), [-20, -10])
    assert rt.change_log == [(5.0, "line_astern")]
    # the leader reaching waypoint 0 advances the route
    s = rt.formation_state(6.0, 0.05, np.array([[49.0, 0, -10], [0, 0, -10], [0, 0, -10]]), vel)
    assert np.allclose(s.waypoint, [50, 50, -10])


def test_runtime_virtual_leader_moves_along_route(hold_law):
    m = _mission(
        formation={"leader": "virtual", "shape": "line_abreast", "spacing": 10},
        route={"speed": 5, "start": [0, 0, 10], "waypoints": [{"pos": [100, 0, 10]}]},
        vehicles=[{"id": 1}, {"id": 2}],
    )
    rt = MissionRuntime(m)
    pos = np.zeros((2, 3))
    for k in range(20):
        s = rt.formation_state(k * 0.1, 0.1, pos, pos)
    assert s.leader == -1
    assert np.allclose(s.ref_pos, [10.0, 0, -10])  # 2 s at 5 m/s
    assert np.allclose(s.ref_vel, [5.0, 0, 0])
    assert np.allclose(sorted(s.slot_pos[:, 1]), [-5, 5])
