"""Small pieces of the agent's command line and orchestration."""

from __future__ import annotations

import asyncio

import pytest

from companion.agent.options import parse_peers
from companion.clock import ManualClock, MonotonicClock
from companion.launch.fly_cli import _params
from companion.launch.start_gate import StartGate


def test_parse_peers() -> None:
    assert parse_peers("127.0.0.1:15541, 10.0.0.2:15540") == [
        ("127.0.0.1", 15541),
        ("10.0.0.2", 15540),
    ]
    assert parse_peers("") == []
    with pytest.raises(ValueError, match="'nohost': expected host:port"):
        parse_peers("nohost")
    with pytest.raises(ValueError, match="not a number"):
        parse_peers("h:x")


def test_param_overrides() -> None:
    assert _params(["COM_OF_LOSS_T=0.5", "COM_OBL_RC_ACT=5"]) == {
        "COM_OF_LOSS_T": 0.5,
        "COM_OBL_RC_ACT": 5,
    }
    with pytest.raises(ValueError, match="NAME=VALUE"):
        _params(["COM_OF_LOSS_T"])


async def test_start_gate_opens_when_all_arrived_or_withdrew() -> None:
    gate = StartGate({1, 2, 3}, MonotonicClock())
    w1 = asyncio.ensure_future(gate.waiter(1)())
    w2 = asyncio.ensure_future(gate.waiter(2)())
    await asyncio.sleep(0)
    assert not w1.done()
    gate.withdraw(3)  # vehicle 3 failed before the gate: the others must not wait forever
    await asyncio.wait_for(asyncio.gather(w1, w2), 1.0)
    gate.withdraw(1)  # finishing after arriving changes nothing
    assert gate.withdrawn == {3}


async def test_start_gate_opens_after_its_timeout_naming_who_never_came(caplog) -> None:
    """A member that neither arrives nor ends (hung in set-up) holds the others only for the
    timeout, counted on the injected clock from the first arrival."""
    clock = ManualClock(0.0)
    gate = StartGate({1, 2, 3}, clock, timeout_s=5.0)
    w1 = asyncio.ensure_future(gate.waiter(1)())
    await asyncio.sleep(0)  # vehicle 1 arrives at t = 0
    await clock.advance(2.0)
    w2 = asyncio.ensure_future(gate.waiter(2)())
    await asyncio.sleep(0)
    await clock.advance(2.9)
    assert not w1.done() and not w2.done() and not gate.is_open
    with caplog.at_level("WARNING", logger="companion.launch.start_gate"):
        for _ in range(3):
            await clock.advance(0.1)
        await asyncio.wait_for(asyncio.gather(w1, w2), 1.0)
    assert gate.missing_at_start == {3}
    assert "vehicle(s) [3]" in caplog.text
    with pytest.raises(ValueError, match="timeout"):
        StartGate({1}, clock, timeout_s=0.0)
