"""The vehicle's wiring of the mission server/executor/fence (sans-IO, virtual time)."""

from __future__ import annotations

import math

import pytest

from companion.core.mission_item import MissionItem
from companion.dialect import mavlink as M
from sitl_mock.modes import FlightMode
from sitl_mock.testing import VehicleHarness

NAN = float("nan")


def _mission(h: VehicleHarness) -> list[MissionItem]:
    o = h.v.frame_origin
    x0, y0, _ = o.to_int7((0.0, 0.0, 0.0))
    x1, y1, _ = o.to_int7((10.0, 0.0, 0.0))
    x2, y2, _ = o.to_int7((10.0, 8.0, 0.0))
    return [
        MissionItem(0, 6, 22, 1, 1, 0, 0, 0, NAN, x0, y0, 3.0),
        MissionItem(1, 6, 16, 0, 1, 0, 1.0, 0, NAN, x1, y1, 3.0),
        MissionItem(2, 6, 16, 0, 1, 0, 1.0, 0, NAN, x2, y2, 3.0),
        MissionItem(3, 6, 21, 0, 1, 0, 0, 0, NAN, x2, y2, 0.0),
    ]


FAST = {"MPC_Z_VEL_MAX_DN": 3.0, "MPC_Z_V_AUTO_DN": 3.0, "MPC_LAND_SPEED": 2.0}


def test_mission_current_no_mission_form_then_states_progress():
    h = VehicleHarness(params=FAST)
    h.advance(2.1)
    # no mission: streamed at 1 Hz as PX4 does, seq 0 / total 65535 / state NO_MISSION
    none = h.messages("MISSION_CURRENT")
    assert len(none) >= 2
    assert all((m.seq, m.total, m.mission_state) == (0, 65535, 1) for m in none)
    h.v.mission.store(0, _mission(h))
    h.advance(1.1)
    mc = h.messages("MISSION_CURRENT")[-1]
    assert (mc.seq, mc.total, mc.mission_state) == (0, 4, 2)
    acks = h.command(M.MAV_CMD_MISSION_START, 0, 3)
    assert acks[-1].result == M.MAV_RESULT_ACCEPTED
    assert h.v.armed and h.v.mode == FlightMode.MISSION
    h.advance(1.5)
    assert h.messages("MISSION_CURRENT")[-1].mission_state == 3
    assert h.advance(60, until=lambda: not h.v.armed)
    assert math.dist(h.v.position_ned[:2], (10.0, 8.0)) < 1.0
    reached = [m.seq for m in h.messages("MISSION_ITEM_REACHED")]
    assert reached[:1] == [0] and set(reached) == {0, 1, 2, 3}
    h.advance(12)
    counts = {s: [m.seq for m in h.messages("MISSION_ITEM_REACHED")].count(s) for s in range(4)}
    assert counts[3] == 11  # once, then repeated 10 more times at ~1 Hz
    assert h.messages("MISSION_CURRENT")[-1].mission_state == 5


def test_set_current_jumps_the_executor():
    h = VehicleHarness(params=FAST)
    h.v.mission.store(0, _mission(h))
    h.command(M.MAV_CMD_MISSION_START, 0, 3)
    assert h.advance(20, until=lambda: h.v.mission.current_seq == 1)
    h.send(M.MAVLink_mission_set_current_message(1, 1, 2))
    h.advance(0.1)
    assert h.v.mission_executor.current_seq == 2
    assert h.advance(20, until=lambda: math.dist(h.v.position_ned[:2], (10.0, 8.0)) < 1.2)


def test_inclusion_fence_breach_triggers_gf_action():
    h = VehicleHarness(params={"GF_ACTION": 3, "RTL_RETURN_ALT": 4.0})
    o = h.v.frame_origin
    corners = [(-6.0, -6.0), (-6.0, 6.0), (6.0, 6.0), (6.0, -6.0)]
    fence = [
        MissionItem(i, 5, 5001, 0, 1, 4.0, 0, 0, 0, *o.to_int7((n, e, 0.0))[:2], 0.0, 1)
        for i, (n, e) in enumerate(corners)
    ]
    h.v.mission.store(1, fence)
    h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    h.command(M.MAV_CMD_NAV_TAKEOFF, *([NAN] * 7))
    assert h.advance(15, until=lambda: h.v.mode == FlightMode.HOLD and h.v.in_air)
    lat, lon, _ = o.to_int7((20.0, 0.0, -3.0))
    h.send(
        M.MAVLink_command_int_message(
            1, 1, 6, M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, NAN, lat, lon, 3.0
        )
    )
    assert h.advance(20, until=lambda: h.v.mode == FlightMode.RTL)
    assert h.v.position_ned[0] == pytest.approx(6.0, abs=1.0)
    assert h.v.failsafe
    assert any("Geofence" in t for t in h.statustexts())


def test_mission_mode_gate_while_armed():
    h = VehicleHarness()
    h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    acks = h.command(M.MAV_CMD_DO_SET_MODE, 129, 4, 4)
    assert [a.result for a in acks] == [M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_TEMPORARILY_REJECTED]
    h.v.mission.store(0, _mission(h))
    acks = h.command(M.MAV_CMD_DO_SET_MODE, 129, 4, 4)
    assert acks[-1].result == M.MAV_RESULT_ACCEPTED and h.v.mode == FlightMode.MISSION


def test_arming_outside_an_inclusion_fence_is_refused():
    h = VehicleHarness(start_ned=(50.0, 0.0, 0.0))
    o = h.v.frame_origin
    corners = [(-6.0, -6.0), (-6.0, 6.0), (6.0, 6.0), (6.0, -6.0)]
    fence = [
        MissionItem(i, 5, 5001, 0, 1, 4.0, 0, 0, 0, *o.to_int7((n, e, 0.0))[:2], 0.0, 1)
        for i, (n, e) in enumerate(corners)
    ]
    h.v.mission.store(1, fence)
    h.advance(0.1)
    acks = h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert acks[-1].result == M.MAV_RESULT_TEMPORARILY_REJECTED and not h.v.armed
    assert "Arming denied: vehicle outside geofence" in h.statustexts()
    h.v.set_position((0.0, 0.0, 0.0))
    assert h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)[-1].result == M.MAV_RESULT_ACCEPTED
