"""Sans-IO behaviour of MockVehicle in virtual time (no sockets, no sleeping)."""

from __future__ import annotations

import math

import pytest
from pymavlink import mavutil

from companion.dialect import mavlink as M
from sitl_mock.modes import FlightMode
from sitl_mock.testing import VehicleHarness

NAN = float("nan")


def arm_and_takeoff(h: VehicleHarness, alt_wait: float = 15.0) -> None:
    acks = h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, NAN, NAN, NAN, NAN, NAN, NAN)
    assert acks and acks[-1].result == M.MAV_RESULT_ACCEPTED
    acks = h.command(M.MAV_CMD_NAV_TAKEOFF, *([NAN] * 7))
    assert acks[-1].result == M.MAV_RESULT_ACCEPTED
    assert h.advance(alt_wait, until=lambda: h.v.mode == FlightMode.HOLD and h.v.in_air)


def test_boot_heartbeat_is_px4_hold_standby():
    h = VehicleHarness()
    h.advance(1.1)
    hb = h.messages("HEARTBEAT")[-1]
    assert (hb.type, hb.autopilot, hb.base_mode, hb.custom_mode, hb.system_status) == (
        M.MAV_TYPE_QUADROTOR,
        M.MAV_AUTOPILOT_PX4,
        29,
        0x03040000,
        M.MAV_STATE_STANDBY,
    )
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert mavutil.interpret_px4_mode(hb.base_mode, hb.custom_mode) == "LOITER"


def test_onboard_default_rates_in_virtual_time():
    h = VehicleHarness()
    h.advance(0.5)
    h.clear()
    h.advance(4.0)
    counts: dict[str, int] = {}
    for m in h.inbox["onboard"]:
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    expected = {
        "ATTITUDE": 100,
        "ATTITUDE_QUATERNION": 50,
        "GLOBAL_POSITION_INT": 50,
        "LOCAL_POSITION_NED": 30,
        "VFR_HUD": 10,
        "ALTITUDE": 10,
        "SYS_STATUS": 5,
        "EXTENDED_SYS_STATE": 5,
        "HEARTBEAT": 1,
        "BATTERY_STATUS": 0.5,
        "HOME_POSITION": 0.5,
    }
    for name, hz in expected.items():
        assert counts.get(name, 0) / 4.0 == pytest.approx(hz, rel=0.15, abs=0.5), name
    gcs: dict[str, int] = {}
    for m in h.inbox["gcs"]:
        gcs[m.get_type()] = gcs.get(m.get_type(), 0) + 1
    assert gcs["VFR_HUD"] / 4.0 == pytest.approx(4, abs=0.5)
    assert gcs["GLOBAL_POSITION_INT"] / 4.0 == pytest.approx(50, rel=0.1)  # SITL's -r 50
    assert "TIMESYNC" not in gcs


def test_arm_takeoff_hold_land_disarm_with_px4_texts():
    h = VehicleHarness(params={"MIS_TAKEOFF_ALT": 2.5})
    arm_and_takeoff(h)
    assert h.v.altitude == pytest.approx(2.5, abs=0.35)
    hb = h.messages("HEARTBEAT")[-1]
    h.advance(1.1)
    hb = h.messages("HEARTBEAT")[-1]
    assert hb.base_mode == 157 and hb.system_status == M.MAV_STATE_ACTIVE
    ess = h.messages("EXTENDED_SYS_STATE")[-1]
    assert ess.landed_state == M.MAV_LANDED_STATE_IN_AIR
    acks = h.command(M.MAV_CMD_NAV_LAND, *([NAN] * 7))
    assert acks[-1].result == M.MAV_RESULT_ACCEPTED
    assert h.advance(20, until=lambda: h.v.landed)
    t_landed = h.now
    assert h.advance(5, until=lambda: not h.v.armed)
    assert h.now - t_landed == pytest.approx(2.0, abs=0.2)  # COM_DISARM_LAND
    texts = h.statustexts()
    assert "Takeoff detected" in texts and "Landing detected" in texts
    assert "Disarmed by landing" in texts
    raw = [m.text for m in h.inbox["onboard"] if m.get_type() == "STATUSTEXT"]
    assert all(t.endswith("\t") for t in raw)


def test_preflight_auto_disarm_after_com_disarm_prflt():
    h = VehicleHarness(params={"COM_DISARM_PRFLT": 3.0})
    h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert h.v.armed
    assert h.advance(6, until=lambda: not h.v.armed)
    assert h.now == pytest.approx(3.05, abs=0.15)


def test_failing_arm_check_is_denied_with_statustext_and_prearm_bit():
    h = VehicleHarness()
    h.v.fail_arming_check("Preflight Fail: Accel Sensor 0 missing")
    acks = h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196)  # force flag ignored on arming
    assert acks[-1].result == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert not h.v.armed
    assert "Preflight Fail: Accel Sensor 0 missing" in h.statustexts()
    h.advance(0.3)
    st = h.messages("SYS_STATUS")[-1]
    assert st.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK == 0
    h.v.fail_arming_check(None)
    assert h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)[-1].result == M.MAV_RESULT_ACCEPTED


def test_in_air_disarm_refused_but_kill_disarms():
    h = VehicleHarness()
    arm_and_takeoff(h)
    acks = h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, NAN)
    assert acks[-1].result == M.MAV_RESULT_TEMPORARILY_REJECTED and h.v.armed
    acks = h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196)
    assert acks[-1].result == M.MAV_RESULT_ACCEPTED and not h.v.armed
    assert h.advance(5, until=lambda: h.v.landed)  # it falls


def test_do_set_mode_acked_twice_and_offboard_gate():
    h = VehicleHarness()
    arm_and_takeoff(h)
    acks = h.command(M.MAV_CMD_DO_SET_MODE, 129, 6, 0)  # OFFBOARD, no setpoints
    assert [a.result for a in acks] == [
        M.MAV_RESULT_ACCEPTED,
        M.MAV_RESULT_TEMPORARILY_REJECTED,
    ]
    assert h.v.mode == FlightMode.HOLD
    acks = h.command(M.MAV_CMD_DO_SET_MODE, 129, 4, 5)  # RTL
    assert [a.result for a in acks] == [M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_ACCEPTED]
    assert h.v.mode == FlightMode.RTL


def test_disarmed_offboard_accepted_then_arming_refused():
    h = VehicleHarness()
    acks = h.command(M.MAV_CMD_DO_SET_MODE, 129, 6, 0)
    assert [a.result for a in acks] == [M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_ACCEPTED]
    assert h.v.mode == FlightMode.OFFBOARD
    acks = h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert acks[-1].result == M.MAV_RESULT_TEMPORARILY_REJECTED
    h.advance(3)
    assert not h.v.failsafe  # no failsafe while disarmed


def test_misaddressed_commands_are_ignored_and_acks_go_to_sender():
    h = VehicleHarness(sysid=3, client_sysid=200, client_compid=195)
    assert h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=4) == []
    assert h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=3, compid=2) == []
    assert not h.v.armed
    acks = h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=3, compid=0)
    assert acks[-1].target_system == 200 and acks[-1].target_component == 195
    # capabilities may be broadcast (target_system 0)
    start = len(h.inbox["onboard"])
    acks = h.command(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1, target=0)
    assert acks[-1].result == M.MAV_RESULT_ACCEPTED
    versions = [m for m in h.inbox["onboard"][start:] if m.get_type() == "AUTOPILOT_VERSION"]
    caps = versions[-1].capabilities
    for bit in (
        M.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
        M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
        M.MAV_PROTOCOL_CAPABILITY_MAVLINK2,
        M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
        M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY,
        M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED,
    ):
        assert caps & bit


def test_unknown_command_unsupported_and_nan_params_safe():
    h = VehicleHarness()
    assert h.command(31999)[-1].result == M.MAV_RESULT_UNSUPPORTED
    assert h.command(M.MAV_CMD_DO_SET_MODE, NAN, NAN, NAN)[-1].result == M.MAV_RESULT_DENIED
    assert h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, NAN)[-1].result == M.MAV_RESULT_DENIED
    assert h.command(M.MAV_CMD_DO_REPOSITION, -1, 0)[-1].result == M.MAV_RESULT_UNSUPPORTED
    assert h.command(M.MAV_CMD_MISSION_START, NAN, NAN)[-1].result == M.MAV_RESULT_DENIED
    assert h.command(M.MAV_CMD_REQUEST_MESSAGE, 9999)[-1].result == M.MAV_RESULT_DENIED


def _velocity_setpoint(h, vn, ve, vd, frame=M.MAV_FRAME_LOCAL_NED, mask=0x09C7, yaw=0.0):
    return M.MAVLink_set_position_target_local_ned_message(
        0, h.v.sysid, 1, frame, mask, 0, 0, 0, vn, ve, vd, 0, 0, 0, yaw, 0
    )


def stream_until(h: VehicleHarness, seconds: float, make, until=None) -> bool:
    """Send a setpoint every 50 ms (20 Hz, as MAVSDK) while advancing virtual time."""
    end = h.now + seconds
    while h.now < end:
        h.send(make())
        h.advance(0.05)
        if until is not None and until():
            return True
    return until() if until is not None else True


def test_offboard_velocity_tracking_and_speed_limits():
    h = VehicleHarness(params={"MPC_XY_VEL_MAX": 4.0})
    arm_and_takeoff(h)
    h.send(_velocity_setpoint(h, 2.0, 0.0, 0.0))
    acks = h.command(M.MAV_CMD_DO_SET_MODE, 129, 6, 0)
    assert acks[-1].result == M.MAV_RESULT_ACCEPTED and h.v.mode == FlightMode.OFFBOARD
    stream_until(h, 3.0, lambda: _velocity_setpoint(h, 2.0, 0.0, 0.0))
    assert h.v.velocity_ned[0] == pytest.approx(2.0, abs=0.1)
    stream_until(h, 4.0, lambda: _velocity_setpoint(h, 10.0, 0.0, -10.0))
    vn, _, vd = h.v.velocity_ned
    assert vn == pytest.approx(4.0, abs=0.1)  # MPC_XY_VEL_MAX
    assert vd == pytest.approx(-3.0, abs=0.1)  # MPC_Z_VEL_MAX_UP


def test_offboard_body_frame_rotates_by_yaw():
    h = VehicleHarness()
    arm_and_takeoff(h)
    yaw_east = math.pi / 2
    pos_mask = 0x09F8
    sp = M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, M.MAV_FRAME_LOCAL_NED, pos_mask, 0, 0, -2.5, 0, 0, 0, 0, 0, 0, yaw_east, 0
    )
    h.send(sp)
    h.command(M.MAV_CMD_DO_SET_MODE, 129, 6, 0)
    stream_until(h, 3.0, lambda: sp)
    assert h.v.yaw == pytest.approx(yaw_east, abs=0.05)
    body = lambda: _velocity_setpoint(h, 1.5, 0, 0, frame=M.MAV_FRAME_BODY_NED, mask=1479)  # noqa: E731
    stream_until(h, 3.0, body)
    vn, ve, _ = h.v.velocity_ned
    assert ve == pytest.approx(1.5, abs=0.15) and abs(vn) < 0.2


def test_unsupported_setpoint_frame_is_not_proof_of_life():
    h = VehicleHarness()
    arm_and_takeoff(h)
    h.send(_velocity_setpoint(h, 1, 0, 0, frame=M.MAV_FRAME_LOCAL_ENU))
    acks = h.command(M.MAV_CMD_DO_SET_MODE, 129, 6, 0)
    assert acks[-1].result == M.MAV_RESULT_TEMPORARILY_REJECTED


def test_offboard_loss_failsafe_timing_and_rtl():
    # ~1.5 m from home: no cone (RTL_MIN_DIST 0) and outside NAV_ACC_RAD, so PX4 returns
    # at RTL_RETURN_ALT (rtl.py); with the defaults it would stay near its altitude
    h = VehicleHarness(params={"RTL_RETURN_ALT": 6.0, "RTL_MIN_DIST": 0.0, "NAV_ACC_RAD": 0.5})
    arm_and_takeoff(h)
    h.send(_velocity_setpoint(h, 0, 0, 0))
    h.command(M.MAV_CMD_DO_SET_MODE, 129, 6, 0)
    stream_until(h, 1.0, lambda: _velocity_setpoint(h, 1.0, 0, 0))
    last = h.now
    assert h.advance(3.0, until=lambda: h.v.mode == FlightMode.RTL)
    assert h.now - last == pytest.approx(1.0, abs=0.1)  # COM_OF_LOSS_T
    assert "Failsafe activated" in h.statustexts()
    assert any(t.startswith("RTL: start return") for t in h.statustexts())
    h.advance(1.1)
    assert h.messages("HEARTBEAT")[-1].system_status == M.MAV_STATE_CRITICAL
    assert h.advance(10, until=lambda: h.v.altitude >= 5.5)  # climbs to RTL_RETURN_ALT


@pytest.mark.parametrize(("action", "mode"), [(4, FlightMode.LAND), (5, FlightMode.HOLD)])
def test_offboard_loss_action_param(action, mode):
    h = VehicleHarness(params={"COM_OBL_RC_ACT": action, "COM_OF_LOSS_T": 0.5})
    arm_and_takeoff(h)
    h.send(_velocity_setpoint(h, 0, 0, 0))
    h.command(M.MAV_CMD_DO_SET_MODE, 129, 6, 0)
    last = h.now
    assert h.advance(2.0, until=lambda: h.v.mode == mode)
    assert h.now - last == pytest.approx(0.5, abs=0.12)


def test_rtl_climbs_returns_lands_and_disarms():
    h = VehicleHarness(
        params={
            "RTL_RETURN_ALT": 8.0,
            "RTL_DESCEND_ALT": 4.0,
            "MPC_Z_VEL_MAX_DN": 3.0,
            "MPC_Z_V_AUTO_DN": 3.0,
        }
    )
    arm_and_takeoff(h)
    h.send(
        M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, 1, 0x09F8, 20, 10, -3, 0, 0, 0, 0, 0, 0, 0, 0
        )
    )
    h.command(M.MAV_CMD_DO_SET_MODE, 129, 6, 0)
    stream_until(
        h,
        15,
        lambda: M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, 1, 0x09F8, 20, 10, -3, 0, 0, 0, 0, 0, 0, 0, 0
        ),
        until=lambda: math.dist(h.v.local_position_ned, (20, 10, -3)) < 0.5,
    )
    assert h.command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH)[-1].result == M.MAV_RESULT_ACCEPTED
    max_alt = 0.0

    def track():
        nonlocal max_alt
        max_alt = max(max_alt, h.v.altitude)
        return not h.v.armed

    assert h.advance(60, until=track)
    assert max_alt == pytest.approx(8.0, abs=0.6)
    assert math.hypot(*h.v.local_position_ned[:2]) < 1.0
    assert "Disarmed by landing" in h.statustexts()


def test_datalink_loss_triggers_nav_dll_act_only_after_gcs_seen():
    h = VehicleHarness(params={"NAV_DLL_ACT": 2, "COM_DL_LOSS_T": 2})
    arm_and_takeoff(h)
    h.advance(3)
    assert h.v.mode == FlightMode.HOLD  # never heard a GCS: nothing to lose
    hb = M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)
    h.send(hb, "gcs")
    t = h.now
    assert h.advance(4, until=lambda: h.v.mode == FlightMode.RTL)
    assert h.now - t == pytest.approx(2.0, abs=0.1)
    assert "Connection to ground station lost" in h.statustexts()


def test_do_reposition_flies_to_global_point():
    h = VehicleHarness()
    arm_and_takeoff(h)
    lat, lon, alt = h.v.frame_origin.to_int7((15.0, -5.0, -4.0))
    msg = M.MAVLink_command_int_message(
        1, 1, M.MAV_FRAME_GLOBAL_INT, M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, NAN, lat, lon, alt
    )
    h.send(msg)
    h.advance(0.05)
    assert h.messages("COMMAND_ACK")[-1].result == M.MAV_RESULT_ACCEPTED
    assert h.advance(20, until=lambda: math.dist(h.v.position_ned, (15, -5, -4)) < 0.3)
    assert h.v.mode == FlightMode.HOLD


def test_geofence_max_distance_triggers_gf_action_rtl():
    h = VehicleHarness(params={"GF_MAX_HOR_DIST": 8.0, "GF_ACTION": 3})
    arm_and_takeoff(h)
    stream = lambda: _velocity_setpoint(h, 3.0, 0, 0)  # noqa: E731
    h.send(stream())
    h.command(M.MAV_CMD_DO_SET_MODE, 129, 6, 0)
    assert stream_until(h, 10, stream, until=lambda: h.v.mode == FlightMode.RTL)
    assert h.v.local_position_ned[0] == pytest.approx(8.0, abs=0.5)
    assert any("Geofence" in t for t in h.statustexts())


def test_garbage_bytes_are_counted_not_raised():
    h = VehicleHarness()
    h.send_bytes(b"\xfd\x09\x00\x00garbage" + bytes(range(256)))
    h.send_bytes(b"")
    h.send_bytes(bytes([0xFD, 50]) + b"\x00" * 5)  # truncated frame
    good = M.MAVLink_command_long_message(
        1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0
    )
    data = bytearray(h.pack(good))
    data[-1] ^= 0xFF  # bad CRC
    h.send_bytes(bytes(data))
    assert h.v.links["onboard"].stats.rx_bad >= 2
    assert not h.v.armed
    h.send(good)  # the parser recovers
    assert h.v.armed


def test_statustext_chunks_long_text_with_one_id():
    h = VehicleHarness()
    text = "x" * 120
    h.v.statustext(text, 4)
    h.collect()
    chunks = h.messages("STATUSTEXT")
    assert len(chunks) == 3
    assert {c.id for c in chunks} == {chunks[0].id} and chunks[0].id != 0
    assert [c.chunk_seq for c in chunks] == [0, 1, 2]
    assert "".join(c.text for c in chunks) == text + "\t"


def test_ping_and_timesync_are_answered():
    h = VehicleHarness()
    h.send(M.MAVLink_ping_message(123456, 7, 0, 0))
    pongs = [m for m in h.messages("PING") if m.target_system == 255]
    assert pongs and pongs[-1].seq == 7 and pongs[-1].time_usec == 123456
    h.advance(0.5)
    h.send(M.MAVLink_timesync_message(0, 987654321))
    replies = [m for m in h.messages("TIMESYNC") if m.ts1 == 987654321]
    assert replies and replies[-1].tc1 != 0


def test_set_message_interval_changes_rate_and_get_reports_it():
    h = VehicleHarness()
    assert (
        h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ALTITUDE, 20000)[-1].result == 0
    )
    since = h.now
    h.advance(2.0)
    n = len(h.messages("ALTITUDE", since=since))
    assert n / 2.0 == pytest.approx(50, rel=0.1)
    h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ALTITUDE, -1)
    since = h.now
    h.advance(1.0)
    assert h.messages("ALTITUDE", since=since) == []
    assert h.messages("ALTITUDE", link="gcs", since=since)  # other link untouched
    h.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE)
    mi = h.messages("MESSAGE_INTERVAL")[-1]
    assert mi.message_id == M.MAVLINK_MSG_ID_ATTITUDE and mi.interval_us == 10000


def test_fixed_wing_takeoff_climbs_out_and_loiters():
    h = VehicleHarness(dt=0.05, airframe="fixed_wing", params={"MIS_TAKEOFF_ALT": 20.0})
    h.advance(1.1)
    assert h.messages("HEARTBEAT")[-1].type == M.MAV_TYPE_FIXED_WING
    h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    h.command(M.MAV_CMD_NAV_TAKEOFF, *([NAN] * 7))
    assert h.advance(30, until=lambda: h.v.mode == FlightMode.HOLD)
    assert h.v.altitude >= 19.0
    h.advance(40)
    speed = math.hypot(*h.v.velocity_ned[:2])
    assert speed >= float(h.v.params["FW_AIRSPD_MIN"]) - 0.5  # never hovers
    center = h.v.hold_target
    r = math.hypot(h.v.pos[0] - center[0], h.v.pos[1] - center[1])
    assert r == pytest.approx(float(h.v.params["NAV_LOITER_RAD"]), rel=0.25)


def test_spawn_origin_is_per_vehicle_like_px4_sitl():
    h = VehicleHarness(sysid=2, start_ned=(0.0, 10.0, 0.0))
    h.advance(1.1)
    lp = h.messages("LOCAL_POSITION_NED")[-1]
    assert (lp.x, lp.y, lp.z) == pytest.approx((0.0, 0.0, 0.0), abs=1e-3)
    assert h.v.position_ned == pytest.approx((0.0, 10.0, 0.0))
    gp = h.messages("GLOBAL_POSITION_INT")[-1]
    lat, lon, _ = h.v.frame_origin.to_geodetic((0.0, 10.0, 0.0))
    assert gp.lat == round(float(lat) * 1e7) and gp.lon == round(float(lon) * 1e7)
    assert gp.relative_alt == 0


def test_battery_drains_like_px4_sitl_and_low_battery_failsafe():
    h = VehicleHarness(params={"SIM_BAT_DRAIN": 10.0, "SIM_BAT_MIN_PCT": 5.0, "COM_LOW_BAT_ACT": 3})
    h.advance(3)
    assert h.v.battery.remaining == 1.0  # no drain while disarmed
    arm_and_takeoff(h)
    assert h.advance(15, until=lambda: h.v.mode == FlightMode.RTL)
    assert h.v.battery.remaining < float(h.v.params["BAT_CRIT_THR"])
    assert "Low battery level" in h.statustexts() and "Critical battery level" in h.statustexts()
    h.advance(5)
    assert h.v.battery.remaining == pytest.approx(0.05)  # SIM_BAT_MIN_PCT floor
    bs = h.messages("BATTERY_STATUS")[-1]
    assert bs.battery_remaining == 5 and bs.charge_state >= M.MAV_BATTERY_CHARGE_STATE_CRITICAL
