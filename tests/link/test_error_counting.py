"""A swallowed exception is counted on its object, logged, and fails the test it happens in.

Each case provokes one on purpose (hence ``logged_errors``) and checks the three parts: the
process goes on, the counter moved, and the suite's autouse check (tests/conftest.py) saw it.
"""

from __future__ import annotations

import asyncio

import pytest

from companion.dialect import mavlink
from companion.link import MemoryTransport
from sitl_mock.testing import running_fleet
from tests.agent.ports import fleet_block
from tests.conftest import error_counts

pytestmark = pytest.mark.logged_errors


def _boom(*_args) -> None:
    raise RuntimeError("boom")


async def test_transport_counts_a_receiver_that_raises(no_logged_errors) -> None:
    a, b = MemoryTransport.pair()
    await a.open()
    await b.open()
    b.on_receive = _boom
    a.send(b"x")
    a.send(b"y")
    await asyncio.sleep(0)  # MemoryTransport delivers on the next loop turn (call_soon)
    assert b.rx_errors == 2 and b.bytes_in == 2  # both delivered, both counted
    assert [r.name for r in no_logged_errors] == ["companion.link.transports"] * 2
    assert any("rx_errors = 2" in line for line in error_counts())


async def test_mock_vehicle_and_fleet_count_handler_and_tick_errors(
    no_logged_errors, monkeypatch
) -> None:
    async with running_fleet(1, fleet_block(1)) as fleet:
        v = fleet.vehicles[0]
        monkeypatch.setattr(v, "_dispatch", _boom)
        codec = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        frame = codec.heartbeat_encode(6, 8, 0, 0, 0).pack(codec)
        v.receive(frame, next(iter(v.links)), None, 0.0)
        assert v.handler_errors == 1
        tick = fleet.tick
        calls = {"n": 0}

        def bad_tick(now: float, dt: float) -> None:
            calls["n"] += 1
            if calls["n"] == 1:
                raise RuntimeError("bad tick")
            tick(now, dt)

        monkeypatch.setattr(fleet, "tick", bad_tick)
        ticks = fleet.ticks
        # a count of ticks, not a sleep: a loaded machine may give the loop few in 0.2 s
        loop = asyncio.get_running_loop()
        end = loop.time() + 20.0
        while fleet.ticks <= ticks + 3 and loop.time() < end:
            await asyncio.sleep(0.02)
        assert fleet.tick_errors == 1 and fleet.ticks > ticks + 3  # the fleet kept ticking
    names = {r.name.split(".")[0] for r in no_logged_errors}
    assert names == {"sitl_mock"} and len(no_logged_errors) == 2
    found = " ".join(error_counts())
    assert "handler_errors = 1" in found and "tick_errors = 1" in found
