"""Vehicle API against a tiny pymavlink PX4 peer over UDP."""

from __future__ import annotations

import asyncio
import math

import pytest

from companion.dialect import mavlink
from companion.link import MavLink
from companion.vehicle import CommandDenied, CommandTimeout, FlightMode, ParamError, Vehicle
from companion.vehicle.modes import decode_custom_mode, encode_custom_mode, parse_mode
from companion.vehicle.vehicle import COMMAND_RETRIES, int32_to_param_float, param_float_to_int32
from tests.agent.ports import free_port


def test_px4_mode_table() -> None:
    assert encode_custom_mode(FlightMode.HOLD) == 50593792
    assert encode_custom_mode(FlightMode.OFFBOARD) == 393216
    assert decode_custom_mode(84148224) is FlightMode.RTL
    assert decode_custom_mode(0x03040000) is FlightMode.HOLD
    assert parse_mode("auto.loiter") is FlightMode.HOLD
    with pytest.raises(ValueError, match="unknown flight mode 'fly'"):
        parse_mode("fly")


def test_int32_bytewise_roundtrip() -> None:
    for v in (0, 1, 2, -1, 21196, 2**31 - 1, -(2**31)):
        assert param_float_to_int32(int32_to_param_float(v)) == v
    assert int32_to_param_float(1) != 1.0  # bytes copied, not converted


async def test_telemetry_is_current(px4) -> None:
    fake, v = px4
    await v.wait_until(lambda t: t.health.global_position_ok and t.health.local_position_ok, 2.0)
    t = v.telemetry
    assert t.position_ned == pytest.approx((1.0, 2.0, -3.0))
    assert t.lat_deg == pytest.approx(47.397742) and t.relative_alt_m == pytest.approx(3.0)
    assert t.velocity_global_ned == pytest.approx((0.1, 0.2, 0.3))
    assert t.flight_mode is FlightMode.HOLD and not t.armed
    assert t.battery_remaining_pct == 80
    assert t.health.gyro_ok and t.health.prearm_ok
    await v.wait_ready(timeout=3.0)  # requests HOME_POSITION until it comes
    assert t.health.home_ok and t.home_alt_m == pytest.approx(488.0)


async def test_arm_set_mode_takeoff(px4) -> None:
    fake, v = px4
    await v.arm()
    assert fake.armed and v.telemetry.armed
    await v.takeoff(5.0)
    assert fake.params["MIS_TAKEOFF_ALT"][0] == pytest.approx(5.0)
    await v.wait_until(lambda t: t.flight_mode is FlightMode.TAKEOFF, 2.0)
    await v.set_mode("hold")
    assert v.telemetry.flight_mode is FlightMode.HOLD


async def test_offboard_needs_stream_last_ack_wins(px4) -> None:
    fake, v = px4
    await v.arm()
    # no stream: PX4 ACKs ACCEPTED then TEMPORARILY_REJECTED; we must take the last
    with pytest.raises(CommandDenied, match="TEMPORARILY_REJECTED"):
        await v.set_mode(FlightMode.OFFBOARD)
    t0 = asyncio.get_running_loop().time()
    await v.start_offboard(prestream_s=1.0, rate_hz=20.0)
    assert asyncio.get_running_loop().time() - t0 >= 1.0
    assert fake.setpoints >= 15
    assert v.telemetry.flight_mode is FlightMode.OFFBOARD
    v.set_velocity_ned(1.0, 0.0, 0.0)
    v.set_velocity_body(1.0, 0.5, 0.0, yaw_rate=0.1)
    v.set_position_ned(1.0, 2.0, -3.0)
    await asyncio.sleep(0.05)
    n = fake.setpoints
    await asyncio.sleep(0.2)
    assert fake.setpoints == n  # no keep-alive unless asked


async def test_denied_arm_carries_statustext(px4) -> None:
    fake, v = px4
    fake.deny_arm = True
    with pytest.raises(CommandDenied) as info:
        await v.arm()
    assert info.value.result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert "Preflight Fail" in str(info.value)


async def test_command_timeout_after_retries(px4) -> None:
    fake, v = px4
    fake.silent_commands.add(mavlink.MAV_CMD_NAV_LAND)
    v.command_timeout_s = 0.1
    with pytest.raises(CommandTimeout, match=f"{COMMAND_RETRIES + 1} attempts"):
        await v.land()
    assert fake.commands.count(mavlink.MAV_CMD_NAV_LAND) == COMMAND_RETRIES + 1


async def test_lost_acks_but_effect_seen_counts_as_success(px4) -> None:
    fake, v = px4
    v.command_timeout_s = 0.1
    fake.silent_commands.add(mavlink.MAV_CMD_COMPONENT_ARM_DISARM)
    fake.armed = True  # the vehicle armed, but every ACK was lost
    await v.arm()
    assert v.telemetry.armed


async def test_unsupported_command_and_goto(px4) -> None:
    fake, v = px4
    with pytest.raises(CommandDenied, match="UNSUPPORTED"):
        await v.command(31000)
    await v.goto(47.3978, 8.5456, 500.0)
    assert mavlink.MAV_CMD_DO_REPOSITION in fake.commands


async def test_params_int_and_float(px4) -> None:
    fake, v = px4
    assert await v.get_param("MIS_TAKEOFF_ALT") == pytest.approx(2.5)
    assert await v.get_param("COM_OBL_RC_ACT") == 0
    await v.set_param("COM_OBL_RC_ACT", 5)
    assert param_float_to_int32(fake.params["COM_OBL_RC_ACT"][0]) == 5
    assert await v.get_param("COM_OBL_RC_ACT") == 5
    with pytest.raises(ParamError, match="not an integer"):
        await v.set_param("COM_OBL_RC_ACT", 1.5)
    with pytest.raises(ParamError, match="NO_SUCH"):
        await v.get_param("NO_SUCH", timeout_s=0.1, retries=1)


async def test_a_late_reply_to_an_earlier_read_is_not_the_echo_of_a_set(px4) -> None:
    """PARAM_VALUE has no request id: the old value arriving first (a read's late reply, as on
    a 300 ms link) must not fail the set; only the echo of the value set ends the wait."""
    fake, v = px4
    assert await v.get_param("MIS_TAKEOFF_ALT") == pytest.approx(2.5)
    fake.stale_before_echo = 2
    await v.set_param("MIS_TAKEOFF_ALT", 10.0)
    assert fake.params["MIS_TAKEOFF_ALT"][0] == pytest.approx(10.0)


async def test_a_refused_set_names_the_value_the_vehicle_keeps(px4) -> None:
    fake, v = px4
    await v.get_param("MIS_TAKEOFF_ALT")
    fake.refuse_params.add("MIS_TAKEOFF_ALT")
    with pytest.raises(ParamError, match=r"kept answering 2\.5 .* after 3 tries"):
        await v.set_param("MIS_TAKEOFF_ALT", 10.0, timeout_s=0.2, retries=2)
    assert fake.params["MIS_TAKEOFF_ALT"][0] == pytest.approx(2.5)


async def test_subscription_and_rates(px4) -> None:
    fake, v = px4
    with v.subscribe("HEARTBEAT", "EXTENDED_SYS_STATE") as sub:
        got = {(await sub.get(2.0)).get_type() for _ in range(6)}
    assert got == {"HEARTBEAT", "EXTENDED_SYS_STATE"}
    await v.set_message_rate("LOCAL_POSITION_NED", 50)
    assert mavlink.MAV_CMD_SET_MESSAGE_INTERVAL in fake.commands
    with pytest.raises(ValueError, match="NOPE"):
        v.subscribe("NOPE")
    assert math.isfinite(v.telemetry.yaw) is False  # no ATTITUDE from this peer


async def test_disarm_kill_rtl_hold_and_mission_start(px4) -> None:
    fake, v = px4
    await v.arm()
    await v.disarm()
    assert not fake.armed
    await v.arm()
    await v.kill()
    assert not fake.armed
    assert fake.last_params[mavlink.MAV_CMD_COMPONENT_ARM_DISARM][:2] == (0.0, 21196.0)
    await v.return_to_launch()
    await v.wait_until(lambda t: t.flight_mode is FlightMode.RTL, 2.0)
    await v.arm()  # PX4/MAVSDK: never arm into RTL/Mission -> Hold first
    assert fake.custom_mode == 3 << 24 | 4 << 16
    await v.start_mission()
    assert v.telemetry.flight_mode is FlightMode.MISSION
    await v.stop_offboard()  # hands over to Hold
    assert v.telemetry.flight_mode is FlightMode.HOLD


async def test_keep_alive_stream_until_stopped(px4) -> None:
    fake, v = px4
    await v.arm()
    await v.start_offboard(prestream_s=0.5, rate_hz=20.0, keep_alive=True)
    v.set_velocity_ned(0.5, 0.0, 0.0)
    n = fake.setpoints
    # the last setpoint keeps flowing: 4 more (0.2 s at 20 Hz), counted, not slept for, so a
    # loaded machine's stall cannot fail it; a stream that stopped never gets there
    loop = asyncio.get_running_loop()
    end = loop.time() + 10.0
    while fake.setpoints - n < 4 and loop.time() < end:
        await asyncio.sleep(0.01)
    assert fake.setpoints - n >= 4
    assert v.streaming_for > 0.5
    await v.stop_offboard()
    n = fake.setpoints
    await asyncio.sleep(0.2)
    assert fake.setpoints - n <= 1


async def test_wait_ready_names_what_is_missing() -> None:
    link = await MavLink(f"udpout://127.0.0.1:{free_port()}", sysid=1, heartbeat_hz=0).start()
    v = Vehicle(link, 1)
    try:
        with pytest.raises(TimeoutError, match="HEARTBEAT"):
            await v.wait_ready(timeout=0.3)
    finally:
        v.close()
        await link.close()
