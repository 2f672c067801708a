"""watch on a signed swarm bus (--swarm-key): a roster peer with the fleet key sees the agents'
signed states; an unsigned or foreign-key sender is refused and counted, never shown."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from companion.agent.swarm import SwarmBus, SwarmState
from companion.clock import MonotonicClock
from companion.core.geodesy import DEFAULT_HOME
from companion.link.signing import KeyFileError, Signing, load_key, make_key_file
from companion.watch.model import FleetModel
from companion.watch.sources import SwarmSource
from tests.agent.ports import free_port


async def _publish(bus: SwarmBus, sysid: int, north: float) -> None:
    for _ in range(5):
        bus.publish(SwarmState(sysid, np.array([north, 2.0, -10.0]), np.zeros(3)), force=True)
        await asyncio.sleep(0.02)


async def test_signed_states_shown_unsigned_and_foreign_refused(tmp_path) -> None:
    key = make_key_file(tmp_path / "fleet.key")
    other = make_key_file(tmp_path / "other.key")
    model = FleetModel(DEFAULT_HOME)
    port = free_port()
    src = await SwarmSource(f"udpin://127.0.0.1:{port}", model, MonotonicClock(), str(key)).start()
    peers = [("127.0.0.1", port)]
    good = SwarmBus(1, DEFAULT_HOME, port=0, peers=peers, signing=Signing(load_key(key)))
    forged = SwarmBus(2, DEFAULT_HOME, port=0, peers=peers, signing=Signing(load_key(other)))
    plain = SwarmBus(3, DEFAULT_HOME, port=0, peers=peers)
    buses = [good, forged, plain]
    try:
        for b in buses:
            await b.start()
        await _publish(good, 1, 5.0)
        await _publish(forged, 2, 6.0)
        await _publish(plain, 3, 7.0)
        await asyncio.sleep(0.1)
        assert 1 in model.vehicles
        assert 2 not in model.vehicles and 3 not in model.vehicles
        assert src.link is not None and src.link.rejections.total >= 10
    finally:
        for b in buses:
            await b.close()
        await src.close()


async def test_a_bad_key_file_is_named(tmp_path) -> None:
    bad = tmp_path / "open.key"
    bad.write_bytes(b"0" * 64)
    bad.chmod(0o644)
    src = SwarmSource("udpin://127.0.0.1:0", FleetModel(DEFAULT_HOME), MonotonicClock(), str(bad))
    with pytest.raises(KeyFileError, match="open.key is readable"):
        await src.start()
