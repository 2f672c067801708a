"""The mock refuses impossible mission items and commands, keeps NaN defaults, drops MAVLink 1."""

from __future__ import annotations

import math

from companion.dialect import mavlink as M
from sitl_mock.testing import VehicleHarness

NAN = math.nan


def upload_one(h: VehicleHarness, **item) -> int:
    """Upload a one-item mission; returns the MISSION_ACK type."""
    h.clear()
    h.send(h.mav.mission_count_encode(1, 1, 1, 0))
    h.advance(0.05)
    f = dict(seq=0, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command=M.MAV_CMD_NAV_WAYPOINT,
             current=0, autocontinue=1, param1=0.0, param2=2.0, param3=0.0, param4=NAN,
             x=473977420, y=85455940, z=10.0, mission_type=0)  # fmt: skip
    f.update(item)
    h.send(M.MAVLink_mission_item_int_message(1, 1, **f))
    h.advance(0.05)
    acks = h.messages("MISSION_ACK")
    assert acks, "no MISSION_ACK"
    return acks[-1].type


def test_mission_items_with_impossible_values_get_the_field_named() -> None:
    h = VehicleHarness()
    assert upload_one(h) == M.MAV_MISSION_ACCEPTED  # NaN yaw (param4): use default
    assert upload_one(h, z=NAN) == M.MAV_MISSION_INVALID_PARAM7
    assert upload_one(h, z=1e30) == M.MAV_MISSION_INVALID_PARAM7
    assert upload_one(h, x=2**31 - 1) == M.MAV_MISSION_INVALID_PARAM5_X
    assert upload_one(h, y=-(2**31)) == M.MAV_MISSION_INVALID_PARAM6_Y
    assert upload_one(h, param1=math.inf) == M.MAV_MISSION_INVALID_PARAM1
    # the float MISSION_ITEM: NaN latitude is not silently made 0
    h.clear()
    h.send(h.mav.mission_count_encode(1, 1, 1, 0))
    h.advance(0.05)
    h.send(M.MAVLink_mission_item_message(1, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, 16, 0, 1,
                                          0.0, 2.0, 0.0, NAN, NAN, 8.5, 10.0, 0))  # fmt: skip
    h.advance(0.05)
    assert h.messages("MISSION_ACK")[-1].type == M.MAV_MISSION_INVALID_PARAM5_X


def test_absurd_takeoff_denied_but_all_nan_takeoff_flies() -> None:
    h = VehicleHarness()
    assert h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)[-1].result == M.MAV_RESULT_ACCEPTED
    ack = h.command(M.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, 1e30)
    assert ack[-1].result == M.MAV_RESULT_DENIED
    assert any("denied: altitude" in t and "absurd" in t for t in h.statustexts())
    assert h.command(M.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, 91.0, NAN, NAN)[-1].result == (
        M.MAV_RESULT_DENIED
    )
    ack = h.command(M.MAV_CMD_NAV_TAKEOFF, *[NAN] * 7)
    assert ack[-1].result == M.MAV_RESULT_ACCEPTED
    h.advance(8.0)
    assert 1.5 < h.v.altitude < 3.5  # MIS_TAKEOFF_ALT 2.5
    ack = h.command(M.MAV_CMD_DO_REPOSITION, -1, 1, 0, NAN, math.inf, 8.5, 500.0)
    assert ack[-1].result == M.MAV_RESULT_DENIED
    assert h.command(M.MAV_CMD_DO_CHANGE_SPEED, 1, 1e9, -1)[-1].result == M.MAV_RESULT_DENIED


def test_mavlink1_frames_are_dropped_and_counted() -> None:
    h = VehicleHarness()
    bad0 = h.v.links["onboard"].stats.rx_bad
    msg = M.MAVLink_command_long_message(
        1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0
    )
    h.send_bytes(msg.pack(h.mav, force_mavlink1=True))
    h.advance(0.1)
    assert not h.messages("COMMAND_ACK") and not h.v.armed
    assert h.v.links["onboard"].stats.rx_bad == bad0 + 1
    h.send(msg)  # the same command as MAVLink 2 is obeyed
    h.advance(0.1)
    assert h.v.armed
