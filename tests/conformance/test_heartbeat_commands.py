"""HEARTBEAT per mode, command addressing and PX4's ACK semantics, over real UDP.

Reference: px4-mavlink-behaviour.md sections 2, 3, 5 (AUTOPILOT_VERSION) and 9.
"""

from __future__ import annotations

import socket
import time

import pytest
from pymavlink import mavutil

from companion.dialect import mavlink as M
from sitl_mock.testing import fleet_in_thread

from .probe import NAN, Probe, float_bits, int_of

pytestmark = [pytest.mark.timeout(60), pytest.mark.px4("§2, §3")]

ACC, TMP, DEN, UNS = (
    M.MAV_RESULT_ACCEPTED,
    M.MAV_RESULT_TEMPORARILY_REJECTED,
    M.MAV_RESULT_DENIED,
    M.MAV_RESULT_UNSUPPORTED,
)

# mode: (main, sub, custom_mode, disarmed base_mode or None if undocumented, pymavlink name)
MODES = {
    "MANUAL": (1, 0, 65536, None, "MANUAL"),
    "ALTCTL": (2, 0, 131072, None, "ALTCTL"),
    "POSCTL": (3, 0, 196608, 81, "POSCTL"),
    "OFFBOARD": (6, 0, 393216, 17, "OFFBOARD"),
    "TAKEOFF": (4, 2, 33816576, 29, "TAKEOFF"),
    "HOLD": (4, 3, 50593792, 29, "LOITER"),
    "MISSION": (4, 4, 67371008, 29, "MISSION"),
    "RTL": (4, 5, 84148224, 29, "RTL"),
    "LAND": (4, 6, 100925440, 29, "LAND"),
}

CAPS = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | M.MAV_PROTOCOL_CAPABILITY_FTP
    | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)


@pytest.fixture
def vehicle(port_block):
    """One vehicle and a probe on its onboard peer port (heartbeat already heard)."""
    base = port_block(1)
    with fleet_in_thread(1, base) as ft, Probe(ft.config.offboard_peer_base) as p:
        p.heartbeat()
        yield ft, p


def _next_heartbeat(p: Probe):
    return p.heartbeat(since=time.monotonic(), timeout=2.5)


def _requested_heartbeat(p: Probe):
    """A HEARTBEAT at once via REQUEST_MESSAGE (PX4 can send any stream on request)."""
    t0 = time.monotonic()
    assert [a.result for a in p.command(M.MAV_CMD_REQUEST_MESSAGE, 0)] == [ACC]
    got = p.wait("HEARTBEAT", lambda m: m.get_srcSystem() == 1, 0.5, t0)
    assert got is not None
    return got[1]


def test_boot_heartbeat_matches_measured_px4(vehicle):
    _, p = vehicle
    hb = _next_heartbeat(p)
    got = (hb.type, hb.autopilot, hb.base_mode, hb.custom_mode, hb.system_status)
    assert got == (2, 12, 29, 0x03040000, M.MAV_STATE_STANDBY)
    assert hb.get_srcComponent() == 1


@pytest.mark.parametrize("mode", sorted(MODES))
def test_every_mode_accepted_while_disarmed_and_encoded_like_px4(vehicle, mode):
    main, sub, custom, base, name = MODES[mode]
    _, p = vehicle
    acks = p.set_mode(main, sub)
    assert [a.result for a in acks] == [ACC, ACC], f"{mode}: DO_SET_MODE ACKs"
    hb = _requested_heartbeat(p)
    assert hb.custom_mode == custom
    assert mavutil.interpret_px4_mode(hb.base_mode, hb.custom_mode) == name
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    if base is not None:
        assert hb.base_mode == base, f"{mode}: base_mode"


def test_armed_hold_heartbeat_and_single_acks(vehicle):
    _, p = vehicle
    acks = p.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, *([NAN] * 6), wait=0.5, count=2)
    assert [a.result for a in acks] == [ACC], "ARM is ACKed once"
    hb = _requested_heartbeat(p)
    assert (hb.base_mode, hb.custom_mode, hb.system_status) == (157, 50593792, 4)
    # arming again while armed is ACCEPTED (PX4)
    assert [a.result for a in p.arm()] == [ACC]
    # disarm on the ground: accepted at once
    acks = p.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, NAN, wait=0.5, count=2)
    assert [a.result for a in acks] == [ACC]
    hb = _requested_heartbeat(p)
    assert hb.base_mode == 29 and hb.system_status == M.MAV_STATE_STANDBY


def test_do_set_mode_double_ack_timing_and_verdict(vehicle):
    _, p = vehicle
    p.arm()
    t0 = time.monotonic()
    acks = p.command(M.MAV_CMD_DO_SET_MODE, 129, 6, 0, count=2, wait=0.6)
    times = [t for t, m in p.messages("COMMAND_ACK", t0) if m.command == M.MAV_CMD_DO_SET_MODE]
    assert [a.result for a in acks] == [ACC, TMP]  # armed, no setpoint stream
    assert 0.0 <= times[1] - times[0] < 0.2
    assert _requested_heartbeat(p).custom_mode == MODES["HOLD"][2]


def test_disarmed_offboard_accepted_then_arming_refused_until_mode_change(vehicle):
    ft, p = vehicle
    assert [a.result for a in p.set_mode(6, 0)] == [ACC, ACC]
    assert [a.result for a in p.arm()] == [TMP]
    time.sleep(1.2)
    hb = _next_heartbeat(p)
    # section 10.1: in OFFBOARD without setpoints PX4's checks refuse arming: status UNINIT
    assert hb.custom_mode == MODES["OFFBOARD"][2] and hb.system_status == M.MAV_STATE_UNINIT
    assert not any("Failsafe" in t for _, t in p.texts())
    assert [a.result for a in p.set_mode(4, 3)] == [ACC, ACC]
    assert [a.result for a in p.arm()] == [ACC]


@pytest.mark.parametrize(
    "target", [(0, 1), (2, 1), (1, 42), (0, 0)], ids=["sys0", "othersys", "othercomp", "bcast"]
)
def test_misaddressed_commands_get_no_ack_and_no_effect(vehicle, target):
    ft, p = vehicle
    acks = p.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, NAN, target=target, first_within=0.6)
    assert acks == []
    assert not ft.call(lambda: ft.fleet.vehicles[0].armed)


def test_component_zero_is_accepted(vehicle):
    ft, p = vehicle
    acks = p.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, NAN, target=(1, 0))
    assert [a.result for a in acks] == [ACC]


def test_companion_with_vehicle_sysid_and_compid_195_is_accepted(port_block):
    base = port_block(1)
    with fleet_in_thread(1, base) as ft, Probe(ft.config.offboard_peer_base, 1, 195) as p:
        p.heartbeat()
        acks = p.arm()
        assert [a.result for a in acks] == [ACC]
        assert (acks[0].target_system, acks[0].target_component) == (1, 195)
        assert ft.call(lambda: ft.fleet.vehicles[0].armed)


def test_ack_addressed_to_sender(vehicle):
    _, p = vehicle
    ack = p.arm()[0]
    assert (ack.target_system, ack.target_component) == (255, 190)
    assert (ack.get_srcSystem(), ack.get_srcComponent()) == (1, 1)


def test_autopilot_version_capabilities_and_request_paths(vehicle):
    _, p = vehicle
    t0 = time.monotonic()
    acks = p.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert [a.result for a in acks] == [ACC]
    av = p.wait("AUTOPILOT_VERSION", since=t0, timeout=1.0)
    assert av is not None
    assert av[1].capabilities & CAPS == CAPS, f"missing bits {CAPS & ~av[1].capabilities:#x}"
    # REQUEST_AUTOPILOT_CAPABILITIES addressed to system 0 is answered too
    t0 = time.monotonic()
    acks = p.command(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1, target=(0, 0))
    assert [a.result for a in acks] == [ACC]
    assert p.wait("AUTOPILOT_VERSION", since=t0, timeout=1.0) is not None


def test_get_home_position_and_request_message_home(vehicle):
    _, p = vehicle
    for cmd, params in (
        (M.MAV_CMD_GET_HOME_POSITION, ()),
        (M.MAV_CMD_REQUEST_MESSAGE, (M.MAVLINK_MSG_ID_HOME_POSITION,)),
    ):
        t0 = time.monotonic()
        assert [a.result for a in p.command(cmd, *params)] == [ACC]
        home = p.wait("HOME_POSITION", since=t0, timeout=0.5)
        assert home is not None and home[0] - t0 < 0.5
        assert home[1].latitude == pytest.approx(473977420, abs=20)


def test_request_message_unknown_id_denied(vehicle):
    _, p = vehicle
    assert [a.result for a in p.command(M.MAV_CMD_REQUEST_MESSAGE, 12345)] == [DEN]


def test_unknown_command_unsupported_and_reposition_without_bit_unsupported(vehicle):
    _, p = vehicle
    assert [a.result for a in p.command(31999, 1, 2, 3)] == [UNS]
    acks = p.command(M.MAV_CMD_DO_REPOSITION, -1, 0, NAN, NAN, 47.398, 8.546, 500)
    assert [a.result for a in acks] == [UNS]


def test_mission_start_without_mission_denied(vehicle):
    ft, p = vehicle
    assert [a.result for a in p.command(M.MAV_CMD_MISSION_START, 0, 0)] == [DEN]
    assert not ft.call(lambda: ft.fleet.vehicles[0].armed)


def test_sys_status_health_bits_mavsdk_reads(vehicle):
    _, p = vehicle
    got = p.wait("SYS_STATUS", since=time.monotonic(), timeout=1.0)
    assert got is not None
    st = got[1]
    bits = (
        M.MAV_SYS_STATUS_SENSOR_3D_GYRO
        | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | M.MAV_SYS_STATUS_SENSOR_3D_MAG
        | M.MAV_SYS_STATUS_SENSOR_GPS
        | M.MAV_SYS_STATUS_PREARM_CHECK
    )
    for field in (
        "onboard_control_sensors_present",
        "onboard_control_sensors_enabled",
        "onboard_control_sensors_health",
    ):
        assert getattr(st, field) & bits == bits, field


def test_extended_sys_state_on_ground(vehicle):
    _, p = vehicle
    got = p.wait("EXTENDED_SYS_STATE", since=time.monotonic(), timeout=1.0)
    assert got is not None and got[1].landed_state == M.MAV_LANDED_STATE_ON_GROUND


def test_set_message_interval_stop_default_and_custom(vehicle):
    _, p = vehicle
    vfr = M.MAVLINK_MSG_ID_VFR_HUD

    def rate(seconds: float = 1.5) -> float:
        """The stream's rate from the median gap between its messages: a mock process the
        loaded machine starved for a while sends late, not slower (a count over a 1 s window
        read 7 Hz for 10 in .ci/run)."""
        time.sleep(0.15)  # let the change take effect
        t0 = time.monotonic()
        time.sleep(seconds)
        times = [t for t, _ in p.messages("VFR_HUD", t0, t0 + seconds, src=(1, 1))]
        if len(times) < 3:
            return 0.0 if not times else 1.0 / seconds
        gaps = sorted(b - a for a, b in zip(times, times[1:], strict=False))
        return 1.0 / gaps[len(gaps) // 2]

    assert [a.result for a in p.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, vfr, -1)] == [ACC]
    assert rate() == 0.0
    assert [a.result for a in p.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, vfr, 200000)] == [ACC]
    assert rate() == pytest.approx(5.0, rel=0.25)
    assert [a.result for a in p.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, vfr, 0)] == [ACC]
    assert rate() == pytest.approx(10.0, rel=0.2)  # back to the onboard default


def test_ping_is_answered_to_the_sender(vehicle):
    _, p = vehicle
    t0 = time.monotonic()
    p.conn.mav.ping_send(int(time.time() * 1e6), 77, 0, 0)
    got = p.wait("PING", lambda m: m.seq == 77 and m.target_system == 255, 1.0, t0)
    assert got is not None and got[1].target_component == 190


def test_garbage_on_gcs_link_does_not_stop_the_vehicle(port_block):
    base = port_block(1)
    with fleet_in_thread(1, base) as ft, Probe(ft.config.gcs_peer_port) as p:
        p.heartbeat()
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            for junk in (b"\xfd" * 600, b"\xfe\x09" + bytes(20), bytes(1400), b"\xfd\x01\x00"):
                s.sendto(junk, ("127.0.0.1", ft.config.gcs_bind_base))
            # a valid frame with a broken CRC
            frame = bytearray(
                p.conn.mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(p.conn.mav)
            )
            frame[-1] ^= 0xFF
            s.sendto(bytes(frame), ("127.0.0.1", ft.config.gcs_bind_base))
        finally:
            s.close()
        time.sleep(0.2)
        assert not ft.call(lambda: ft.fleet.vehicles[0].armed)
        assert [a.result for a in p.arm()] == [ACC]
        assert p.heartbeat(since=time.monotonic()) is not None


def test_fixed_wing_heartbeat_type(port_block):
    base = port_block(1)
    with (
        fleet_in_thread(1, base, airframe="fixed_wing") as ft,
        Probe(ft.config.offboard_peer_base) as p,
    ):
        hb = p.heartbeat()
        assert (hb.type, hb.autopilot, hb.base_mode, hb.custom_mode) == (1, 12, 29, 50593792)


def test_reboot_is_acked_before_the_vehicle_goes_silent(vehicle):
    """PX4 ACKs PREFLIGHT_REBOOT_SHUTDOWN (ACCEPTED) before it reboots."""
    _, p = vehicle
    acks = p.command(M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1, 0, wait=1.0)
    assert [a.result for a in acks] == [ACC], "reboot not ACKed"


def test_parameters_persist_across_a_reboot(vehicle):
    """A parameter set persists across the restart (section 9)."""
    _, p = vehicle
    t_set = time.monotonic()  # before the send: the echo may arrive before wait() is called
    p.conn.mav.param_set_send(1, 1, b"NAV_DLL_ACT", float_bits(2), M.MAV_PARAM_TYPE_INT32)
    assert p.wait("PARAM_VALUE", lambda m: m.param_id == "NAV_DLL_ACT", 1.0, t_set) is not None
    p.command(M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1, 0, wait=0.3)
    t0 = time.monotonic()
    time.sleep(0.5)
    assert p.heartbeat(since=t0 + 0.5, timeout=6.0) is not None, "vehicle did not come back"
    t1 = time.monotonic()
    p.conn.mav.param_request_read_send(1, 1, b"NAV_DLL_ACT", -1)
    got = p.wait("PARAM_VALUE", lambda m: m.param_id == "NAV_DLL_ACT", 1.0, t1)
    assert got is not None and int_of(got[1].param_value) == 2


@pytest.mark.parametrize("mode", ["MISSION", "POSCTL", "ALTCTL", "MANUAL"])
def test_armed_mode_gate_rejects_modes_that_cannot_run(vehicle, mode):
    """Section 3 mode gate: while armed only a mode that can run is taken. MISSION needs a
    mission; the manual modes need RC/manual control, which the mock has not (it refuses
    to *arm* in them for that reason, so it must not switch into them armed either)."""
    _, p = vehicle
    assert [a.result for a in p.arm()] == [ACC]
    main, sub = MODES[mode][:2]
    acks = p.set_mode(main, sub)
    assert [a.result for a in acks] == [ACC, TMP], f"armed switch to {mode}"
    assert _requested_heartbeat(p).custom_mode == MODES["HOLD"][2]
