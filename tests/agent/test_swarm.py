"""Swarm bus over real UDP on 127.0.0.1 (ports from tests/agent/ports.py): standard messages, ages, staleness."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from companion.agent.swarm import ROLE_LEADER, LocalSwarm, SwarmBus, SwarmState
from companion.clock import ManualClock
from companion.core.geodesy import DEFAULT_HOME
from companion.dialect import mavlink
from tests.agent.ports import free_port


class Listener(asyncio.DatagramProtocol):
    """What MAVProxy/QGC would see: plain pymavlink decoding."""

    def __init__(self) -> None:
        self.codec = mavlink.MAVLink(None)
        self.codec.robust_parsing = True
        self.msgs: list = []

    def datagram_received(self, data, addr):
        self.msgs += [m for m in self.codec.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]


async def test_two_agents_exchange_state_and_ground_station_sees_it() -> None:
    loop = asyncio.get_running_loop()
    gcs = Listener()
    pa, pb, pg = (free_port() for _ in range(3))
    gtr, _ = await loop.create_datagram_endpoint(lambda: gcs, local_addr=("127.0.0.1", pg))
    a = await SwarmBus(1, DEFAULT_HOME, port=pa, host="127.0.0.1",
                       peers=[("127.0.0.1", pb), ("127.0.0.1", pg)], rate_hz=20).start()  # fmt: skip
    b = await SwarmBus(
        2, DEFAULT_HOME, port=pb, host="127.0.0.1", peers=[("127.0.0.1", pa)]
    ).start()
    try:
        a.publish(SwarmState(1, np.array([10.0, -5.0, -12.0]), np.array([1.0, 2.0, -0.5]),
                             role=ROLE_LEADER, priority=3.0, health=0.8, phase=5,
                             accuracy=0.8))  # fmt: skip
        b.publish(SwarmState(2, np.array([0.0, 0.0, -10.0]), np.zeros(3)))
        for _ in range(100):
            if 1 in b.neighbours and b.neighbours[1].phase == 5 and 2 in a.neighbours:
                break
            await asyncio.sleep(0.02)
        n = b.neighbours[1]
        assert n.pos == pytest.approx([10.0, -5.0, -12.0], abs=0.03)
        assert n.vel == pytest.approx([1.0, 2.0, -0.5], abs=0.01)
        assert (n.role, n.priority, n.health, n.phase) == (ROLE_LEADER, 3.0, pytest.approx(0.8), 5)
        assert n.accuracy == pytest.approx(0.8)  # SW_PACC: sizes b's filter margin for 1
        assert a.neighbours[2].pos == pytest.approx([0.0, 0.0, -10.0], abs=0.03)
        assert np.isnan(a.neighbours[2].accuracy)  # 2 reported none: the filter's floor
        now = b.clock.now()
        assert 0 <= b.ages(now)[1] < 1.0 and [x.sysid for x in b.fresh(now)] == [1]
        assert b.fresh(now + 5.0) == []  # stale after stale_after_s, but still in the table
        assert 1 in b.neighbours
        await asyncio.sleep(0.1)
        kinds = {(m.get_type(), m.get_srcSystem(), m.get_srcComponent()) for m in gcs.msgs}
        assert ("GLOBAL_POSITION_INT", 1, 191) in kinds
        assert ("NAMED_VALUE_FLOAT", 1, 191) in kinds and ("NAMED_VALUE_INT", 1, 191) in kinds
        hb = [m for m in gcs.msgs if m.get_type() == "HEARTBEAT"]
        assert hb and hb[0].type == mavlink.MAV_TYPE_ONBOARD_CONTROLLER
    finally:
        await a.close()
        await b.close()
        gtr.close()


async def test_publish_is_rate_limited() -> None:
    clock = ManualClock()
    bus = SwarmBus(
        3,
        DEFAULT_HOME,
        port=free_port(),
        host="127.0.0.1",
        peers=[],
        clock=clock,
        rate_hz=10,
    )
    await bus.start()
    try:
        for _ in range(10):
            bus.publish(SwarmState(3, np.zeros(3), np.zeros(3)))
            clock._now += 0.02  # 50 Hz offered
        assert bus.sent == 2  # 0.2 s at 10 Hz
    finally:
        await bus.close()


def test_bad_parameters_are_named() -> None:
    with pytest.raises(ValueError, match="rate_hz"):
        SwarmBus(1, DEFAULT_HOME, port=0, peers=[], rate_hz=0)
    with pytest.raises(ValueError, match="stale_after_s"):
        SwarmBus(1, DEFAULT_HOME, port=0, peers=[], stale_after_s=-1)


def test_local_swarm_hides_self() -> None:
    clock = ManualClock(5.0)
    g = LocalSwarm.group([1, 2, 3], clock)
    for i in (1, 2, 3):
        g[i].publish(SwarmState(i, np.full(3, float(i)), np.zeros(3)))
    assert sorted(k for k, _ in g[2].neighbours.items()) == [1, 3]
    assert 2 not in g[2].neighbours and len(g[2].neighbours) == 2
    assert g[1].ages(6.0) == {2: 1.0, 3: 1.0}
    view = g[2].neighbours  # a read-only mapping over the shared hub, not a copy
    assert dict(view).keys() == {1, 3} and len(view.items()) == 2
    assert view.get(2) is None and view.get(1) is view[1]
    with pytest.raises(KeyError):
        view[2]
    g[4] = LocalSwarm(g[1].hub, 4, clock)  # a member joining later is seen at once
    g[4].publish(SwarmState(4, np.zeros(3), np.zeros(3)))
    assert sorted(view) == [1, 3, 4]
