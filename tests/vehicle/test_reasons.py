"""Reason collection (STATUSTEXT chunks, EVENTs) and the pilot words built from it."""

from __future__ import annotations

import asyncio
import struct

from companion.clock import ManualClock
from companion.dialect import mavlink, px4_events
from companion.vehicle.advice import hint_keys, pilot_words
from companion.vehicle.errors import CommandDenied
from companion.vehicle.reasons import Reasons, describe_said

_tx = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
_rx = mavlink.MAVLink(None, srcSystem=255, srcComponent=0)


def wire(msg):
    """Through the codec and back, as the link delivers it."""
    (out,) = _rx.parse_buffer(msg.pack(_tx))
    return out


def text(sev: int, raw: bytes, sid: int = 0, seq: int = 0):
    return wire(_tx.statustext_encode(sev, raw, sid, seq))


def event(eid: int, args: bytes = b"", levels: int = 0x33, seq: int = 1):
    return wire(_tx.event_encode(0, 0, eid, 0, seq, levels, list(args.ljust(40, b"\0"))))


async def test_chunks_joined_by_id_and_seq_events_decoded() -> None:
    clock = ManualClock(10.0)
    r = Reasons(clock)
    full = b"Arming denied: Resolve system health failures first\t"
    r.feed(text(2, full[:50], sid=7, seq=0))
    await clock.advance(0.01)
    r.feed(text(6, b"Takeoff detected\t"))  # another message between the chunks
    r.feed(text(2, full[50:], sid=7, seq=1))
    offboard = px4_events.BY_NAME["check_modes_offboard_signal"].id
    r.feed(event(offboard, struct.pack("<IB", 8, 6)))
    r.feed(event(offboard, struct.pack("<IB", 8, 6)))  # same sequence: a re-send, dropped
    summary = px4_events.BY_NAME["commander_arming_check_summary"].id
    r.feed(event(summary, b"\0" * 21, levels=0x88, seq=2))  # protocol data, not for the pilot
    said = r.between(9.0, 11.0)
    assert [s.text for s in said] == [
        "Arming denied: Resolve system health failures first",
        "Takeoff detected",
        "No offboard signal",
    ]
    assert said[0].level == "critical" and said[2].name == "check_modes_offboard_signal"
    assert said[2].args == {"modes": 8, "health_component_index": 6}
    assert len(r.between(9.0, 11.0, pilot_only=False)) == 4


async def test_lost_last_chunk_keeps_what_came_and_unknown_event_shows_id_and_args() -> None:
    clock = ManualClock(0.0)
    r = Reasons(clock)
    r.feed(text(2, b"x" * 50, sid=3, seq=0))  # the closing chunk never comes
    r.feed(event(0x1234567, b"\x05\x06", levels=0x44))
    await clock.advance(1.0)
    said = {s.source: s for s in r.between(0.0, 1.0)}
    assert said["STATUSTEXT"].text == "x" * 50
    assert not said["EVENT"].known
    assert "0x1234567" in said["EVENT"].text and "0506" in said["EVENT"].text
    said = list(said.values())
    assert "0x1234567" in describe_said(said)


async def test_window_around_an_ack() -> None:
    clock = ManualClock(5.0)
    r = Reasons(clock)
    r.feed(text(4, b"old news\t"))  # 5.0: too early for an ACK at 6.0
    await clock.advance(0.7)
    r.feed(text(2, b"Preflight Fail: GPS fix too low\t"))
    task = asyncio.ensure_future(r.around(6.0))
    await clock.advance(0.3)  # 6.0: the ACK
    r.feed(text(2, b"after the ack\t"))
    await clock.advance(0.4)
    assert not task.done()  # still inside the 0.5 s after the ACK
    await clock.advance(0.2)
    said = await task
    assert [s.text for s in said] == ["Preflight Fail: GPS fix too low", "after the ack"]


def test_pilot_words_per_problem() -> None:
    clock = ManualClock(0.0)
    r = Reasons(clock)
    r.feed(text(2, b"Preflight Fail: No connection to the ground control station\t"))
    r.feed(text(2, b"Arming denied: Resolve system health failures first\t"))
    said = r.between(-1, 1)
    assert hint_keys(said) == {"gcs_lost", "health"}
    words = pilot_words(said, {"NAV_DLL_ACT": 2})
    assert words == [
        "the ground station link is marked lost and NAV_DLL_ACT=2; "
        "reconnect a GCS or set NAV_DLL_ACT=0"
    ]  # the generic "health" line is left out when a precise one matched
    r2 = Reasons(clock)
    r2.feed(event(px4_events.BY_NAME["commander_dl_regained"].id, levels=0x66, seq=9))
    assert pilot_words(r2.between(-1, 1)) == []  # info-level good news explains nothing
    err = CommandDenied(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, 1, said)
    msg = str(err)
    assert msg.startswith("PX4 refuses to arm (MAV_CMD_COMPONENT_ARM_DISARM to sysid 1: ")
    assert "NAV_DLL_ACT is set (> 0)" in msg and "Resolve system health failures" in msg
    assert "NAV_DLL_ACT=1" in str(err.with_context({"NAV_DLL_ACT": 1}))
    none = CommandDenied(mavlink.MAV_CMD_NAV_TAKEOFF, 2, 4, [])
    assert "PX4 refuses to take off" in str(none)
    assert "sent no STATUSTEXT or EVENT within 0.5 s" in str(none)


def test_mode_check_events_only_speak_for_the_mode_the_vehicle_is_in() -> None:
    """PX4 lists every mode that cannot run with each arming check; in Hold with the GCS
    lost, only the GCS advice is the pilot's business (the issue's example sentence)."""
    clock = ManualClock(0.0)
    r = Reasons(clock)
    for seq, name in enumerate(("check_rc_dl_no_dllink", "check_modes_offboard_signal")):
        r.feed(event(px4_events.BY_NAME[name].id, levels=0x33, seq=seq + 1))
    r.feed(event(px4_events.BY_NAME["check_modes_manual_control"].id, levels=0x44, seq=3))
    said = r.between(-1, 1)
    in_hold = CommandDenied(
        mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, 1, said, context={"mode": "HOLD"}
    ).with_context({"NAV_DLL_ACT": 2})
    assert in_hold.hints == {"gcs_lost"}
    assert str(in_hold).startswith(
        "PX4 refuses to arm (MAV_CMD_COMPONENT_ARM_DISARM to sysid 1: "
        "MAV_RESULT_TEMPORARILY_REJECTED): the ground station link is marked lost and "
        "NAV_DLL_ACT=2; reconnect a GCS or set NAV_DLL_ACT=0. PX4 said: "
    )
    assert 'EVENT check_modes_offboard_signal "No offboard signal"' in str(in_hold)  # kept
    in_offboard = CommandDenied(1, 1, 1, said, context={"mode": "OFFBOARD"})
    assert in_offboard.hints == {"gcs_lost", "offboard"}
    assert hint_keys(said) == {"gcs_lost", "offboard", "manual"}  # mode unknown: all of them
