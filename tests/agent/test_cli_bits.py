"""Small pieces of the agent's command line and orchestration."""

from __future__ import annotations

import asyncio

import pytest

from companion.agent.options import parse_peers
from companion.launch.fly import StartGate
from companion.launch.fly_cli import _params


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
    gate = StartGate(3)
    w1 = asyncio.ensure_future(gate.waiter(1)())
    w2 = asyncio.ensure_future(gate.waiter(2)())
    await asyncio.sleep(0)
    assert not w1.done()
    gate.withdraw(3)  # vehicle 3 failed before the gate: the others must not wait forever
    await asyncio.wait_for(asyncio.gather(w1, w2), 1.0)
    gate.withdraw(1)  # finishing after arriving changes nothing
    assert gate.withdrawn == {3}
