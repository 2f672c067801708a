"""The fake PX4 and our Vehicle connected to it over real UDP on 127.0.0.1, for every test here."""

from __future__ import annotations

import pytest

from companion.link import MavLink
from companion.vehicle import Vehicle
from tests.agent.ports import free_port
from tests.vehicle.fake_px4 import FakePx4


@pytest.fixture
async def px4():
    port = free_port()
    fake = await FakePx4(port).start()
    link = await MavLink(f"udpout://127.0.0.1:{port}", sysid=1, heartbeat_hz=2.0).start()
    v = Vehicle(link, 1)
    await v.wait_connected(timeout=3.0)
    yield fake, v
    v.close()
    await link.close()
    fake.close()
