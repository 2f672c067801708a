"""Arming from any state, retries with PX4's words, against the pymavlink PX4 peer over UDP."""

from __future__ import annotations

import logging
import struct

import pytest

from companion.dialect import mavlink
from companion.vehicle import ArmRefused, CommandDenied, FlightMode, arm_when_ready
from tests.vehicle import fake_px4

ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM


async def test_second_sortie_trap_old_way_refused_new_way_arms(px4) -> None:
    fake, v = px4
    # after sortie 1: LAND from OFFBOARD, disarm -> PX4 restores OFFBOARD (reference 10.1)
    await v.set_mode(FlightMode.HOLD)
    v._sp = None
    fake.custom_mode = fake.after_disarm = fake_px4.OFFBOARD
    await v.wait_until(lambda t: t.flight_mode is FlightMode.OFFBOARD, 3.0)
    with pytest.raises(CommandDenied) as info:  # the old way: arm straight away
        await v.command(ARM, 1.0)
    e = info.value
    assert e.result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    texts = [s.text for s in e.said]
    assert "Arming denied: Resolve system health failures first" in texts  # 2 chunks joined
    assert "No offboard signal" in texts  # EVENT check_modes_offboard_signal, after the ACK
    assert "in OFFBOARD without setpoints" in str(e)
    assert not fake.armed
    # the agent's way: Hold first, then arm (one try)
    assert await arm_when_ready(v, 5.0) == 1
    assert fake.armed and fake.custom_mode == fake_px4.HOLD
    assert v.telemetry.armed


async def test_mission_rtl_land_left_on_the_ground_go_to_hold(px4) -> None:
    fake, v = px4
    for mode in (fake_px4.MISSION, fake_px4.RTL, fake_px4.LAND):
        fake.armed = False
        fake.custom_mode = mode
        await v.wait_until(
            lambda t, m=mode: t.custom_mode == m and not t.armed and t.landed_state == 1, 3.0
        )
        await arm_when_ready(v, 5.0)
        assert fake.armed and fake.custom_mode == fake_px4.HOLD, mode


async def test_temporary_refusals_retried_each_with_its_words(px4, caplog) -> None:
    fake, v = px4
    fake.arm_denials = [[("text", 2, "Preflight Fail: GPS fix too low")], []]
    with caplog.at_level(logging.WARNING, logger="companion.vehicle.arming"):
        tries = await arm_when_ready(v, 10.0, first_delay_s=0.2)
    assert tries == 3 and fake.armed
    refusals = [r.getMessage() for r in caplog.records if "refused" in r.getMessage()]
    assert len(refusals) == 2
    assert "GPS not ready" in refusals[0] and "GPS fix too low" in refusals[0]
    assert "PX4 sent no STATUSTEXT or EVENT within 0.5 s" in refusals[1]


async def test_gives_up_at_the_deadline_in_pilot_words(px4) -> None:
    fake, v = px4
    fake.params["NAV_DLL_ACT"] = (struct.unpack("<f", struct.pack("<i", 2))[0], 6)
    words = [
        ("text", 2, "Preflight Fail: No connection to the ground control station"),
        ("event", 0x1234567, b"\x2a\x00\x01", 0x44),  # not in the shared table
    ]
    fake.arm_denials = [list(words) for _ in range(20)]
    t0 = v.clock.now()
    with pytest.raises(ArmRefused) as info:
        await arm_when_ready(v, 2.0)
    assert v.clock.now() - t0 < 3.0
    msg = str(info.value)
    assert msg.startswith("PX4 refuses to arm")
    assert (
        "the ground station link is marked lost and NAV_DLL_ACT=2; "
        "reconnect a GCS or set NAV_DLL_ACT=0" in msg
    )
    assert "unknown event 0x1234567 (arguments 2a0001)" in msg
    assert "gave up after 2 tries" in msg
    assert not fake.armed
