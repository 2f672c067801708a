"""The mock vehicle's composition: its message handler table and its injected wall clock.

Every message id in the table reaches the part that owns it (checked by what that part does,
not by which function is registered); an id no part handles is ignored and counted. The
Unix time in SYSTEM_TIME/PING comes from ``VehicleConfig.wall_clock`` only, so two lockstep
vehicles given the same wall clock send identical SYSTEM_TIME.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from companion.dialect import mavlink as M
from sitl_mock.mission_glue import MISSION_MESSAGE_IDS
from sitl_mock.modes import FlightMode
from sitl_mock.streams import DEFAULT_RATES
from sitl_mock.testing import VehicleHarness

NAN = float("nan")
POS_ONLY = 0x0DF8  # type_mask: position only


def _new(h: VehicleHarness, mtype: str, since: float) -> list[Any]:
    return h.messages(mtype, since=since)


def _heartbeat_gcs(h: VehicleHarness) -> Any:
    return M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)


CASES: dict[
    int, tuple[Callable[[VehicleHarness], Any], Callable[[VehicleHarness, float], bool]]
] = {
    M.MAVLINK_MSG_ID_HEARTBEAT: (
        _heartbeat_gcs,
        lambda h, t: h.v.gcs_link.last_heartbeat == pytest.approx(t),
    ),
    M.MAVLINK_MSG_ID_REQUEST_EVENT: (
        lambda h: M.MAVLink_request_event_message(1, 1, 0, 0),
        lambda h, t: bool(_new(h, "EVENT", t) or _new(h, "RESPONSE_EVENT_ERROR", t)),
    ),
    M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: (
        lambda h: M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, M.MAV_FRAME_LOCAL_NED, POS_ONLY, 1.0, 2.0, -3.0, 0, 0, 0, 0, 0, 0, 0, 0
        ),
        lambda h, t: h.v.offboard_sp is not None and h.v.offboard_sp.pos == (1.0, 2.0, -3.0),
    ),
    M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT: (
        lambda h: M.MAVLink_set_position_target_global_int_message(
            0,
            1,
            1,
            M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            POS_ONLY,
            int(47.397742e7),
            int(8.545594e7),
            5.0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
        ),  # fmt: skip
        lambda h, t: h.v.offboard_sp is not None and h.v.offboard_sp.pos is not None,
    ),
    M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET: (
        lambda h: M.MAVLink_set_attitude_target_message(0, 1, 1, 0, [1, 0, 0, 0], 0, 0, 0, 0.5),
        lambda h, t: h.v.last_setpoint_time == pytest.approx(t),
    ),
    M.MAVLINK_MSG_ID_COMMAND_LONG: (
        lambda h: M.MAVLink_command_long_message(
            1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0
        ),
        lambda h, t: bool(_new(h, "AUTOPILOT_VERSION", t)),
    ),
    M.MAVLINK_MSG_ID_COMMAND_INT: (
        lambda h: M.MAVLink_command_int_message(
            1,
            1,
            0,
            M.MAV_CMD_REQUEST_MESSAGE,
            0,
            0,
            M.MAVLINK_MSG_ID_HOME_POSITION,
            0,
            0,
            0,
            0,
            0,
            0,
        ),  # fmt: skip
        lambda h, t: any(a.command == M.MAV_CMD_REQUEST_MESSAGE for a in _new(h, "COMMAND_ACK", t)),
    ),
    M.MAVLINK_MSG_ID_SET_MODE: (
        lambda h: M.MAVLink_set_mode_message(
            1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, FlightMode.POSCTL.custom_mode
        ),
        lambda h, t: h.v.mode == FlightMode.POSCTL,
    ),
    M.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL: (
        lambda h: M.MAVLink_file_transfer_protocol_message(0, 1, 1, [0, 0, 0, 4] + [0] * 247),
        lambda h, t: bool(_new(h, "FILE_TRANSFER_PROTOCOL", t)),
    ),
    M.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: (
        lambda h: M.MAVLink_param_request_list_message(1, 1),
        lambda h, t: len(_new(h, "PARAM_VALUE", t)) == len(h.v.params) + 1,  # + _HASH_CHECK
    ),
    M.MAVLINK_MSG_ID_PARAM_REQUEST_READ: (
        lambda h: M.MAVLink_param_request_read_message(1, 1, b"MPC_XY_CRUISE", -1),
        lambda h, t: [m.param_id for m in _new(h, "PARAM_VALUE", t)] == ["MPC_XY_CRUISE"],
    ),
    M.MAVLINK_MSG_ID_PARAM_SET: (
        lambda h: M.MAVLink_param_set_message(1, 1, b"MPC_XY_CRUISE", 7.5, 9),
        lambda h, t: h.v.p("MPC_XY_CRUISE") == pytest.approx(7.5),
    ),
    M.MAVLINK_MSG_ID_PING: (
        lambda h: M.MAVLink_ping_message(123456, 77, 0, 0),
        lambda h, t: any(m.seq == 77 and m.time_usec == 123456 for m in _new(h, "PING", t)),
    ),
    M.MAVLINK_MSG_ID_TIMESYNC: (
        lambda h: M.MAVLink_timesync_message(0, 987654321),
        lambda h, t: any(m.ts1 == 987654321 and m.tc1 > 0 for m in _new(h, "TIMESYNC", t)),
    ),
    M.MAVLINK_MSG_ID_SETUP_SIGNING: (
        lambda h: M.MAVLink_setup_signing_message(1, 1, list(range(1, 33)), 1),
        lambda h, t: all(lk.signing for lk in h.v.links.values()),
    ),
    M.MAVLINK_MSG_ID_MISSION_REQUEST_LIST: (
        lambda h: M.MAVLink_mission_request_list_message(1, 1, 0),
        lambda h, t: [m.count for m in _new(h, "MISSION_COUNT", t)] == [0],
    ),
    M.MAVLINK_MSG_ID_MISSION_CLEAR_ALL: (
        lambda h: M.MAVLink_mission_clear_all_message(1, 1, 0),
        lambda h, t: bool(_new(h, "MISSION_ACK", t)),
    ),
}


def test_the_table_holds_exactly_the_tested_ids_and_every_mission_message() -> None:
    table = VehicleHarness().v._handlers
    assert set(table) == set(CASES) | MISSION_MESSAGE_IDS
    mission_part = VehicleHarness().v.mission_glue
    for msgid in MISSION_MESSAGE_IDS:  # all MISSION_* go to the mission server, as before
        assert type(table[msgid].__self__) is type(mission_part)


@pytest.mark.parametrize("msgid", sorted(CASES), ids=lambda i: M.mavlink_map[i].msgname)
def test_each_known_message_reaches_its_part(msgid: int) -> None:
    build, reached = CASES[msgid]
    h = VehicleHarness()
    h.advance(1.0)
    assert not reached(h, h.now + 1e-6), "the effect must not be there before the message"
    t = h.now
    h.send(build(h))
    h.advance(0.04)
    assert reached(h, t)
    assert h.v.handler_errors == 0 and h.v.unhandled_messages == 0


def test_an_unknown_message_id_is_ignored_and_counted() -> None:
    h = VehicleHarness()
    h.advance(0.5)
    before = {name: len(box) for name, box in h.inbox.items()}
    h.send(M.MAVLink_vfr_hud_message(1.0, 2.0, 90, 50, 500.0, 0.0))  # a vehicle's own stream
    h.send(M.MAVLink_rc_channels_override_message(1, 1, *([1500] * 8)))  # no RC simulated
    assert h.v.unhandled_messages == 2
    assert h.v.handler_errors == 0
    assert all(len(box) == before[name] for name, box in h.inbox.items())  # no answer
    h.advance(1.0)  # and the vehicle goes on as before
    assert h.messages("HEARTBEAT", since=0.6)


def _system_times(wall: Callable[[], float], seconds: float = 3.0) -> list[tuple[int, int]]:
    h = VehicleHarness(wall_clock=wall, seed=3)
    h.advance(seconds)
    return [(m.time_unix_usec, m.time_boot_ms) for m in h.messages("SYSTEM_TIME")]


def test_two_vehicles_with_the_same_wall_clock_send_identical_system_time() -> None:
    epoch = 1_700_000_000.0
    a = _system_times(lambda: epoch)
    b = _system_times(lambda: epoch)
    assert len(a) >= 3 and a == b
    for unix_us, boot_ms in a:  # Unix time = the wall clock at boot + time since boot
        assert abs(unix_us - (epoch * 1e6 + boot_ms * 1e3)) <= 1e3
    later = _system_times(lambda: epoch + 10.0)
    assert [u for u, _ in later] != [u for u, _ in a]


def test_the_wall_clock_is_read_once_at_boot_only() -> None:
    reads: list[float] = []

    def wall() -> float:
        reads.append(1.0)
        return 1_600_000_000.0

    h = VehicleHarness(wall_clock=wall)
    h.advance(2.0)
    h.send(M.MAVLink_ping_message(1, 1, 0, 0))
    h.advance(1.0)
    assert len(reads) == 1
    assert h.messages("SYSTEM_TIME") and h.messages("PING")


def test_lockstep_mocks_take_no_wall_clock() -> None:
    """companion.launch.lockstep gives its mocks a fixed epoch, not the machine's clock: two
    fleets built at different moments encode the same SYSTEM_TIME."""
    from pathlib import Path

    from companion.launch.lockstep import LOCKSTEP_EPOCH_S, LockstepFleet
    from companion.mission.loader import load_mission

    mission = load_mission(Path(__file__).parents[1] / "agent" / "quick_line.yaml")
    payloads = []
    for _ in range(2):
        fleet = LockstepFleet(mission)
        mocks = [fleet.mock(vid) for vid in fleet.ids]
        assert all(m.time.unix_offset == LOCKSTEP_EPOCH_S for m in mocks)
        payloads.append(
            [m.telemetry.generate(M.MAVLINK_MSG_ID_SYSTEM_TIME, 2.5, force=True) for m in mocks]
        )
    assert payloads[0] == payloads[1]


def test_a_gcs_link_without_streams_still_answers_and_leaves_onboard_alone() -> None:
    """``gcs_streams=False`` (lockstep: no GCS listens) stops the GCS link's periodic
    streams only: commands there are still ACKed and the onboard link streams as before."""
    quiet, normal = VehicleHarness(gcs_streams=False), VehicleHarness()
    for h in (quiet, normal):
        h.advance(2.0)
    streamed = [m for m in quiet.inbox["gcs"] if m.get_msgId() in DEFAULT_RATES]
    assert streamed == [] and len(normal.inbox["gcs"]) > 100
    on = [m.get_type() for m in quiet.inbox["onboard"]]
    assert on == [m.get_type() for m in normal.inbox["onboard"]]
    acks = quiet.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION, link="gcs")
    assert [a.result for a in acks] == [M.MAV_RESULT_ACCEPTED]
    assert quiet.messages("HOME_POSITION", link="gcs")
