"""A request's tries: a timeout while the vehicle says nothing at all is not a try.

Campaign scenario 00851: 27 % loss, then the vehicle silent for 3.4 s; every PARAM_SET retry
was spent in the silence and the sortie never started. Unit tests on a manual clock, then the
real Vehicle over UDP against the fake PX4 muted for longer than all its tries used to take.
"""

from __future__ import annotations

import asyncio
import math

import pytest

from companion.clock import ManualClock
from companion.vehicle import ParamError
from companion.vehicle.tries import QUIET_S, SILENT_MAX_S, Tries


def _tries(clock: ManualClock, heard: list[float], limit: int = 3) -> Tries:
    return Tries(limit, lambda: heard[0], clock, 0.5)


async def test_timeouts_while_the_vehicle_talks_are_counted() -> None:
    clock, heard = ManualClock(), [0.0]
    t = _tries(clock, heard)
    for _ in range(3):
        assert t.more()
        await clock.advance(0.5)
        heard[0] = clock.now()  # telemetry kept coming; the answer did not
        t.timed_out()
    assert not t.more()
    assert t.why() == "after 3 tries"
    assert t.silence() == ""


async def test_a_silent_window_is_not_a_try() -> None:
    clock, heard = ManualClock(), [0.0]
    t = _tries(clock, heard)
    await clock.advance(QUIET_S + 0.1)  # nothing heard for longer than QUIET_S
    t.timed_out()
    assert t.counted == 0 and t.more()
    heard[0] = clock.now()
    await clock.advance(0.5)
    t.timed_out()
    assert t.counted == 1


async def test_a_long_silence_ends_the_request_with_its_own_reason() -> None:
    clock, heard = ManualClock(), [-math.inf]  # never heard: counted from the request's start
    t = _tries(clock, heard, limit=100)
    while t.more():
        await clock.advance(0.5)
        t.timed_out()
    assert clock.now() == pytest.approx(SILENT_MAX_S + 0.5)
    assert t.counted == int(QUIET_S / 0.5)  # only the first windows, before it was quiet
    assert "the vehicle sent nothing for 10.5 s" in t.why()


async def test_windows_that_do_not_count_are_bounded_too() -> None:
    """A vehicle that talks too rarely for any window to count cannot keep a request alive:
    the request lasts at most its tries' windows plus one longest silence (3 x 0.5 + 10 s)."""
    clock = ManualClock()
    heard = [0.0]
    t = Tries(3, lambda: heard[0], clock, 0.5, quiet_s=0.1)
    while t.more():
        await clock.advance(0.5)
        t.timed_out()
        heard[0] = clock.now() - 0.2  # it talked, but never within quiet_s of a timeout
    assert t.counted == 0 and clock.now() == pytest.approx(3 * 0.5 + SILENT_MAX_S)
    assert "the vehicle was mostly silent: 23 sends in 11.5 s" in t.why()


async def test_the_first_send_always_goes_even_after_a_long_silence() -> None:
    clock = ManualClock(100.0)
    t = Tries(3, lambda: 0.0, clock, 0.5)  # last heard 100 s ago
    assert t.more() and t.sends == 1
    await clock.advance(0.5)
    t.timed_out()
    assert not t.more() and "sent nothing for 100.5 s" in t.why()


async def test_a_set_survives_a_silence_longer_than_all_its_tries(px4) -> None:
    """11 tries x 0.3 s = 3.3 s, all inside a 4 s silence: the set used to fail; now only the
    windows of the silence's first QUIET_S count, and the echo after it ends the wait."""
    fake, v = px4
    await v.get_param("MIS_TAKEOFF_ALT")
    fake.mute_until = asyncio.get_running_loop().time() + 4.0
    await v.set_param("MIS_TAKEOFF_ALT", 10.0, timeout_s=0.3, retries=10)
    assert fake.params["MIS_TAKEOFF_ALT"][0] == pytest.approx(10.0)
    assert asyncio.get_running_loop().time() >= fake.mute_until  # the echo came after it


async def test_a_refusal_while_talking_still_ends_after_its_tries(px4) -> None:
    fake, v = px4
    await v.get_param("MIS_TAKEOFF_ALT")
    fake.refuse_params.add("MIS_TAKEOFF_ALT")
    with pytest.raises(ParamError, match=r"after 3 tries\): refused"):
        await v.set_param("MIS_TAKEOFF_ALT", 10.0, timeout_s=0.2, retries=2)
