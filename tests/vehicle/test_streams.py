"""The ``lean`` telemetry profile against the PX4-like mock (lockstep): the streams the agent
never reads stop, the ones it reads keep PX4's onboard rates; refusals are named."""

from __future__ import annotations

import asyncio
from collections import Counter

import pytest

from companion.dialect import mavlink as M
from companion.vehicle import CommandDenied, CommandTimeout
from companion.vehicle.streams import LEAN_RATES, POSITION_RATES, lean_rates, request_streams

from .test_vehicle_on_mock import mock  # noqa: F401  (the lockstep mock fixture)

USED = (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED)


async def _count(v, clock, seconds: float) -> Counter[int]:
    seen: Counter[int] = Counter()
    remove = v.on_message(lambda m: seen.update([m.get_msgId()]))
    t_end = clock.now() + seconds
    while clock.now() < t_end:
        await asyncio.sleep(0)
    remove()
    return seen


async def test_lean_stops_what_the_agent_never_reads(mock) -> None:  # noqa: F811
    sim, v, clock = mock
    await v.wait_ready(timeout=10.0)
    before = await _count(v, clock, 2.0)
    stopped = [k for k, hz in LEAN_RATES.items() if hz == 0.0]
    present = [k for k in stopped if before[k] > 0]  # PX4 sends some only with a target
    assert len(present) >= len(stopped) - 2, {
        M.mavlink_map[k].msgname: c for k, c in before.items()
    }
    assert await request_streams(v, "lean", 1) == []
    after = await _count(v, clock, 2.0)
    assert all(after[k] == 0 for k in stopped)
    for k in USED:  # position and velocity keep their rates
        assert after[k] >= 0.9 * before[k] > 0
    hz = LEAN_RATES[M.MAVLINK_MSG_ID_ATTITUDE]  # lowered, to the rate asked
    assert 0.8 * hz * 2.0 <= after[M.MAVLINK_MSG_ID_ATTITUDE] <= 1.2 * hz * 2.0 + 1
    assert sum(after.values()) < 0.5 * sum(before.values())


async def test_position_streams_follow_the_control_rate(mock) -> None:  # noqa: F811
    sim, v, clock = mock
    await v.wait_ready(timeout=10.0)
    before = await _count(v, clock, 2.0)
    assert await request_streams(v, "lean", 1, control_hz=20.0) == []
    after = await _count(v, clock, 2.0)
    for k in USED:  # PX4's 50 / 30 Hz asked down to one sample per 20 Hz tick
        assert before[k] >= 1.4 * 20.0 * 2.0
        assert 0.9 * 20.0 * 2.0 <= after[k] <= 1.1 * 20.0 * 2.0 + 1, M.mavlink_map[k].msgname


def test_a_control_rate_never_asks_more_than_px4_sends() -> None:
    fast = lean_rates(100.0)
    assert all(k not in fast for k in POSITION_RATES)  # left at PX4's rates, not asked
    slow = lean_rates(10.0)
    assert all(slow[k] == 10.0 for k in POSITION_RATES)
    assert M.MAVLINK_MSG_ID_LOCAL_POSITION_NED not in lean_rates(40.0)  # 30 Hz < 40
    assert lean_rates(40.0)[M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT] == 40.0
    with pytest.raises(ValueError, match="control rate"):
        lean_rates(0.0)


async def test_px4_profile_changes_nothing(mock) -> None:  # noqa: F811
    sim, v, clock = mock
    await v.wait_ready(timeout=10.0)
    before = await _count(v, clock, 1.0)
    assert await request_streams(v, "px4", 1) == []
    after = await _count(v, clock, 1.0)
    steady = [k for k, c in before.items() if c >= 5]  # >= 5 Hz: counts are stable in 1 s
    assert len(steady) >= 8
    assert all(after[k] >= 0.8 * before[k] for k in steady)


class _Refusing:
    async def set_message_rate(self, msg_id: int | str, rate_hz: float) -> None:
        if msg_id == M.MAVLINK_MSG_ID_HIGHRES_IMU:
            raise CommandDenied(M.MAV_CMD_SET_MESSAGE_INTERVAL, 3, M.MAV_RESULT_DENIED)


async def test_refusals_are_named_and_the_rest_applied() -> None:
    refused = await request_streams(_Refusing(), "lean", 3)
    assert len(refused) == 1 and refused[0].startswith("HIGHRES_IMU")


async def test_unknown_profile_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown profile 'fast'"):
        await request_streams(_Refusing(), "fast", 1)


class _Silent:
    """A vehicle (or a router in between) that never ACKs SET_MESSAGE_INTERVAL."""

    def __init__(self) -> None:
        self.asked: list[int] = []

    async def set_message_rate(self, msg_id: int | str, rate_hz: float) -> None:
        self.asked.append(int(msg_id))
        raise CommandTimeout(M.MAV_CMD_SET_MESSAGE_INTERVAL, 1, 6, 0.5)


async def test_an_unanswered_request_ends_the_set_up_without_an_error() -> None:
    v = _Silent()
    refused = await request_streams(v, "lean", 1)
    assert v.asked == [next(iter(LEAN_RATES))]  # one request's retries, not one per stream
    assert len(refused) == len(LEAN_RATES)
    assert "no COMMAND_ACK" in refused[0] and refused[-1].endswith("not asked")
