"""Missions uploaded over MAVLink bytes and flown by the whole mock vehicle, in virtual time.

Complements the closed-loop executor tests: here the vehicle's own multicopter control, land
detector and MISSION_* messages are in the loop.
"""

from __future__ import annotations

import math

from companion.core.mission_item import MissionItem
from companion.dialect import mavlink as M
from sitl_mock.modes import FlightMode
from sitl_mock.testing import VehicleHarness

NAN = float("nan")
FAST_MC = {"MPC_Z_VEL_MAX_DN": 3.0, "MPC_Z_V_AUTO_DN": 3.0, "MPC_LAND_SPEED": 2.0}


def upload(h: VehicleHarness, items: list[MissionItem], mission_type: int = 0) -> int:
    """Upload through the vehicle's MAVLink input, answering its requests; returns the ACK."""
    sysid = h.v.sysid
    start = len(h.inbox["onboard"])
    h.send(M.MAVLink_mission_count_message(sysid, 1, len(items), mission_type))
    for _ in range(len(items) + 2):
        new = [
            m
            for m in h.inbox["onboard"][start:]
            if m.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK")
        ]
        start = len(h.inbox["onboard"])
        for m in new:
            if m.get_type() == "MISSION_ACK":
                return m.type
            it = items[m.seq]
            h.send(
                M.MAVLink_mission_item_int_message(
                    sysid, 1, it.seq, it.frame, it.command, it.current, it.autocontinue,
                    it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, mission_type,
                )
            )  # fmt: skip
    raise AssertionError("upload did not finish")


def at(h: VehicleHarness, n: float, e: float) -> tuple[int, int]:
    lat, lon, _ = h.v.frame_origin.to_int7((n, e, 0.0))
    return lat, lon


def test_multicopter_mission_with_speed_jump_and_rtl_item():
    h = VehicleHarness(params={**FAST_MC, "RTL_RETURN_ALT": 8.0})
    items = [
        MissionItem(0, 6, 22, 1, 1, 0, 0, 0, NAN, *at(h, 0, 0), 4.0),
        MissionItem(1, 2, 178, 0, 1, 1.0, 3.0, -1.0, 0.0),
        MissionItem(2, 6, 16, 0, 1, 0.0, 1.0, 0, NAN, *at(h, 15, 0), 4.0),
        MissionItem(3, 6, 16, 0, 1, 0.0, 1.0, 0, NAN, *at(h, 15, 15), 4.0),
        MissionItem(4, 2, 177, 0, 1, 2.0, 1.0, 0, 0),  # back to item 2 once
        MissionItem(5, 2, 20, 0, 1, 0, 0, 0, 0),
    ]
    assert upload(h, items) == M.MAV_MISSION_ACCEPTED
    acks = h.command(M.MAV_CMD_MISSION_START, 0, 5)
    assert acks[-1].result == M.MAV_RESULT_ACCEPTED
    peak_speed = 0.0
    peak_alt = 0.0

    def done() -> bool:
        nonlocal peak_speed, peak_alt
        if h.v.mission_executor is not None and h.v.mission_executor.current_seq in (2, 3):
            peak_speed = max(peak_speed, math.hypot(h.v.vel[0], h.v.vel[1]))
        peak_alt = max(peak_alt, -h.v.pos[2])
        return not h.v.armed

    assert h.advance(150, until=done)
    reached = [m.seq for m in h.messages("MISSION_ITEM_REACHED")]
    first = list(dict.fromkeys(reached))  # order of first appearance
    assert first == [0, 1, 2, 3, 4, 5]
    visits_2 = sum(1 for a, b in zip([None] + reached, reached, strict=False) if b == 2 and a != 2)
    assert visits_2 == 2  # DO_JUMP repeat 1: item 2 flown twice
    assert peak_speed <= 3.0 + 0.3  # DO_CHANGE_SPEED 3 m/s held on the legs
    assert peak_alt >= 8.0 - 0.8  # the RTL item climbed to RTL_RETURN_ALT
    assert math.hypot(h.v.pos[0], h.v.pos[1]) < 1.5  # and landed at home
    states = [m.mission_state for m in h.messages("MISSION_CURRENT")]
    assert 3 in states and states[-1] == 5


def test_fixed_wing_mission_flies_and_loiters_over_home_after_rtl():
    h = VehicleHarness(airframe="fixed_wing", params={"RTL_RETURN_ALT": 40.0})
    items = [
        MissionItem(0, 6, 22, 1, 1, 0, 0, 0, NAN, *at(h, 300, 0), 30.0),
        MissionItem(1, 6, 16, 0, 1, 0, 0, 0, NAN, *at(h, 500, 300), 40.0),
        MissionItem(2, 6, 16, 0, 1, 0, 0, 0, NAN, *at(h, 100, 400), 40.0),
        MissionItem(3, 2, 20, 0, 1, 0, 0, 0, 0),
    ]
    assert upload(h, items) == M.MAV_MISSION_ACCEPTED
    acks = h.command(M.MAV_CMD_MISSION_START, 0, 3)
    assert acks[-1].result == M.MAV_RESULT_ACCEPTED
    ex = lambda: h.v.mission_executor  # noqa: E731
    assert h.advance(400, until=lambda: ex() is not None and ex().state == 5)
    reached = list(dict.fromkeys(m.seq for m in h.messages("MISSION_ITEM_REACHED")))
    assert reached == [0, 1, 2, 3]
    assert h.v.armed and not h.v.landed and h.v.mode == FlightMode.MISSION
    # it keeps circling home: stays within a few loiter radii and airborne
    h.advance(30)
    assert math.hypot(h.v.pos[0], h.v.pos[1]) < 3 * 80.0
    assert -h.v.pos[2] > 20.0
