"""Parameter set/get over a slow, reordering link (issue 18), in lockstep: a late PARAM_VALUE
answering an earlier request is never taken for the answer to this one.

PARAM_VALUE carries no request id, so a reply to a PARAM_REQUEST_READ retry that arrives after
the read was answered looks exactly like the echo of a following PARAM_SET. Under 300 ms
latency and 100 ms jitter each way the round trip outlasts the 0.5 s retry timeout, the read
is retried, and its second reply (the old value) used to be taken as the set's echo:
"MIS_TAKEOFF_ALT set to 10.0 but vehicle echoed 2.5". In lockstep with seeded LinkFaults, so
the delays and the reordering are the same on every run. (The whole demo sortie under the
issue's worst link is tests/faults.)
"""

from __future__ import annotations

import asyncio

import pytest

from companion.clock import ManualClock
from companion.launch.lockstep import LinkFaults, LockstepVehicle
from companion.link.mavlink_link import MavLink
from companion.link.transports import MemoryTransport
from companion.vehicle.errors import ParamError
from companion.vehicle.vehicle import Vehicle


async def _vehicle(faults: LinkFaults, params: dict | None = None):
    from sitl_mock.vehicle import MockVehicle, VehicleConfig

    clock = ManualClock(0.0)
    mock = MockVehicle(VehicleConfig(sysid=1, params=dict(params or {}), seed=1), 0.0)
    ours, theirs = MemoryTransport.pair("params")
    sim = LockstepVehicle(mock, theirs, clock, faults)
    await theirs.open()
    link = await MavLink(ours, sysid=1, clock=clock).start()
    return Vehicle(link, 1, clock=clock), sim, clock


async def _drive(clock: ManualClock, sim: LockstepVehicle, dt: float = 0.02) -> None:
    while True:
        sim.step()
        for _ in range(4):
            await asyncio.sleep(0)
        await clock.advance(dt)


async def _run(clock, sim, coro):
    driver = asyncio.create_task(_drive(clock, sim))
    try:
        return await asyncio.wait_for(coro, 30.0)  # wall-clock guard only
    finally:
        driver.cancel()


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
async def test_set_after_retried_read_is_not_fooled_by_its_late_reply(seed):
    faults = LinkFaults(latency_s=0.3, jitter_s=0.1, seed=seed)
    v, sim, clock = await _vehicle(faults)
    await _run(clock, sim, v.set_param("MIS_TAKEOFF_ALT", 10.0))  # read first: type unknown
    assert sim.mock.params["MIS_TAKEOFF_ALT"] == pytest.approx(10.0)
    await _run(clock, sim, v.set_param("MIS_TAKEOFF_ALT", 12.5))  # late 10.0 echoes in flight
    assert sim.mock.params["MIS_TAKEOFF_ALT"] == pytest.approx(12.5)
    assert await _run(clock, sim, v.get_param("MIS_TAKEOFF_ALT")) == pytest.approx(12.5)


@pytest.mark.parametrize("seed", [6, 7])
async def test_lossy_slow_duplicating_link_still_sets(seed):
    faults = LinkFaults(loss=0.3, latency_s=0.3, jitter_s=0.1, duplicate=0.1, seed=seed)
    v, sim, clock = await _vehicle(faults)
    await _run(clock, sim, v.set_param("MIS_TAKEOFF_ALT", 10.0, retries=10))
    assert sim.mock.params["MIS_TAKEOFF_ALT"] == pytest.approx(10.0)


async def test_a_rejected_set_is_still_an_error(monkeypatch):
    """A vehicle that refuses a PARAM_SET echoes the value it kept: that stays an error."""
    v, sim, clock = await _vehicle(LinkFaults(latency_s=0.3, jitter_s=0.1, seed=9))
    store = sim.mock.params
    monkeypatch.setattr(store, "set_from_wire", lambda *a: store.param("MIS_TAKEOFF_ALT"))
    with pytest.raises(ParamError, match="2.5"):
        await _run(clock, sim, v.set_param("MIS_TAKEOFF_ALT", 10.0))
