"""Mission -> MAVLink items: each vehicle flies its slot, in the frames PX4 accepts."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from companion.core.mission_item import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY
from companion.guidance.formation import body_to_world
from companion.mission import load_mission
from companion.mission.items import (
    CMD_DO_CHANGE_SPEED,
    CMD_DO_JUMP,
    CMD_NAV_LAND,
    CMD_NAV_LOITER_TIME,
    CMD_NAV_LOITER_UNLIM,
    CMD_NAV_RALLY_POINT,
    CMD_NAV_RETURN_TO_LAUNCH,
    CMD_NAV_TAKEOFF,
    CMD_NAV_WAYPOINT,
    FRAME_MISSION,
    all_vehicle_items,
    fence_items,
    mission_items,
    rally_items,
)
from companion.mission.loader import load_mission_text
from sitl_mock.geofence import FenceChecker

from .conftest import MISSIONS


def ned_of(m, item) -> np.ndarray:
    p = m.origin.geo().from_int7(item.x, item.y, m.origin.alt + item.z)
    return p


def test_follower_waypoints_are_route_moved_by_slot_in_heading() -> None:
    m = load_mission(MISSIONS / "demo.yaml")
    route = [np.array([w.pos[0], w.pos[1], -w.pos[2]]) for w in m.route.waypoints]
    for vid in m.ids:
        wps = [i for i in mission_items(m, vid) if i.command == CMD_NAV_WAYPOINT]
        got = [ned_of(m, i) for i in wps]
        if vid == 1:  # the leader flies the route itself
            for g, r in zip(got, route, strict=True):
                assert np.allclose(g, r, atol=0.02)
    # vehicle 2: wedge slot (-s back, +s right) arriving north at waypoints 0 and 1; after the
    # change at waypoint 0 it takes the custom slot (-s, -s): at waypoint 2 the heading is east
    sp = m.formation.spacing
    v2 = [ned_of(m, i) for i in mission_items(m, 2) if i.command == CMD_NAV_WAYPOINT]
    assert np.allclose(v2[0], [30.0 - sp, sp, -10.0], atol=0.02)
    assert np.allclose(v2[1], [80.0 - sp, -sp, -10.0], atol=0.02)
    expect = body_to_world(route[2], math.pi / 2, np.array([[-sp, -sp, 0.0]]))[0]
    assert np.allclose(v2[2], expect, atol=0.02)
    assert np.allclose(v2[2], [80.0 + sp, 30.0 - sp, -10.0], atol=0.02)


def test_item_structure_and_frames() -> None:
    m = load_mission(MISSIONS / "demo.yaml")
    items = mission_items(m, 3)
    cmds = [i.command for i in items]
    assert cmds == [
        CMD_NAV_TAKEOFF,
        CMD_DO_CHANGE_SPEED,
        CMD_NAV_WAYPOINT,
        CMD_NAV_WAYPOINT,
        CMD_NAV_WAYPOINT,
        CMD_NAV_LAND,
    ]
    assert items[0].current == 1 and all(i.current == 0 for i in items[1:])
    assert items[0].z == pytest.approx(m.takeoff_altitude)
    assert items[1].frame == FRAME_MISSION and items[1].param2 == pytest.approx(4.0)
    assert items[4].param1 == pytest.approx(2.0)  # hold 2 s
    assert items[3].param2 == pytest.approx(2.0)  # acceptance radius
    assert items[-1].z == 0.0
    # the landing spot is under the last waypoint
    assert (items[-1].x, items[-1].y) == (items[4].x, items[4].y)


MORE = textwrap.dedent(
    """\
    name: more
    vehicles:
      - {id: 1, role: leader, start: [0, 0, 0]}
      - {id: 2, start: [-5, 0, 0]}
    formation: {leader: 1, shape: line_astern, spacing: 5}
    route:
      speed: 3
      loop: true
      waypoints:
        - {pos: [20, 0, 8], speed: 5}
        - {pos: [20, 20, 8], hold: 10, loiter_radius: 4}
        - {pos: [0, 20, 8], speed: 5}
    rally_points: [[0, 30, 15]]
    geofence:
      inclusion:
        - circle: {center: [10, 10], radius: 60}
      exclusion:
        - polygon: [[40, 40], [45, 40], [45, 45]]
    end_action: rtl
    """
)


def test_speed_changes_loiter_loop_rtl() -> None:
    m = load_mission_text(MORE, "more.yaml")
    items = mission_items(m, 2)
    cmds = [i.command for i in items]
    assert cmds == [22, 178, 178, 16, 19, 16, 177, 20]
    assert [i.param2 for i in items if i.command == 178] == [3.0, 5.0]  # cruise, then 5
    loiter = items[4]
    assert loiter.command == CMD_NAV_LOITER_TIME
    assert (loiter.param1, loiter.param3) == (10.0, 4.0)
    jump = items[6]
    assert jump.command == CMD_DO_JUMP and jump.frame == FRAME_MISSION
    assert int(jump.param1) == 3  # back to the first waypoint item
    rtl = items[-1]
    assert rtl.command == CMD_NAV_RETURN_TO_LAUNCH and rtl.frame == FRAME_MISSION


def test_hold_end_is_loiter_unlimited() -> None:
    m = load_mission_text(MORE.replace("end_action: rtl", "end_action: hold"), "m.yaml")
    last = mission_items(m, 1)[-1]
    assert last.command == CMD_NAV_LOITER_UNLIM and last.frame == 6
    assert last.z == pytest.approx(8.0)


def test_fence_and_rally_items_match_the_mission() -> None:
    m = load_mission_text(MORE, "more.yaml")
    fence = fence_items(m)
    assert [i.command for i in fence] == [5003, 5002, 5002, 5002]
    assert fence[0].param1 == pytest.approx(60.0)
    assert all(i.param1 == 3 for i in fence[1:])
    assert all(i.mission_type == MISSION_TYPE_FENCE and i.current == 0 for i in fence)
    checker = FenceChecker.from_items(fence, m.origin.geo())
    assert not checker.breached(np.array([10.0, 10.0, -8.0]))
    assert checker.breached(np.array([80.0, 10.0, -8.0]))  # outside the circle
    assert checker.breached(np.array([44.0, 41.0, -8.0]))  # in the exclusion triangle
    rally = rally_items(m)
    assert len(rally) == 1 and rally[0].command == CMD_NAV_RALLY_POINT
    assert rally[0].mission_type == MISSION_TYPE_RALLY
    assert np.allclose(ned_of(m, rally[0]), [0.0, 30.0, -15.0], atol=0.02)


def test_every_vehicle_gets_the_same_fence() -> None:
    m = load_mission(MISSIONS / "fixedwing_canyon.yaml")
    per = all_vehicle_items(m)
    fences = [tuple(v.fence) for v in per.values()]
    assert len(set(fences)) == 1 and fences[0]
    assert per[1].mission[0].param1 == pytest.approx(15.0)  # fixed-wing takeoff pitch
    assert all(i.param1 == 0.0 for i in per[1].mission if i.command == 178)  # airspeed
