"""The Vehicle API against the PX4-like mock, in lockstep (in-memory link, ManualClock): fast,
deterministic, and the mock is the one MAVSDK is conformance-tested against."""

from __future__ import annotations

import asyncio
import contextlib
import math

import pytest

from companion.clock import ManualClock
from companion.core.geodesy import DEFAULT_HOME
from companion.launch.lockstep import LockstepVehicle
from companion.link import MavLink, MemoryTransport
from companion.vehicle import CommandDenied, FlightMode, MissionItem, Vehicle
from companion.vehicle import mission_transfer as mt


@pytest.fixture
async def mock():
    from sitl_mock.vehicle import MockVehicle, VehicleConfig

    clock = ManualClock(0.0)
    ours, theirs = MemoryTransport.pair("vehicle-test")
    sim = LockstepVehicle(MockVehicle(VehicleConfig(sysid=1), clock.now()), theirs, clock)
    await theirs.open()
    link = await MavLink(ours, sysid=1, clock=clock).start()
    v = Vehicle(link, 1, clock=clock)

    async def stepper() -> None:
        while True:
            sim.step()
            for _ in range(4):
                await asyncio.sleep(0)
            await clock.advance(0.02)

    task = asyncio.ensure_future(stepper())
    yield sim, v, clock
    task.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await task
    v.close()
    await link.close()


async def test_ready_params_rates_and_flight(mock) -> None:
    sim, v, clock = mock
    await v.wait_ready(timeout=10.0)
    t = v.telemetry
    assert t.health.ready_to_fly and t.flight_mode is FlightMode.HOLD and not t.armed
    assert await v.get_param("COM_OBL_RC_ACT") == 0  # INT32, byte-wise
    await v.set_param("COM_OBL_RC_ACT", 5)
    assert await v.get_param("COM_OBL_RC_ACT") == 5
    assert await v.get_param("COM_OF_LOSS_T") == pytest.approx(1.0)
    await v.set_message_rate("GLOBAL_POSITION_INT", 10.0)
    await v.arm()
    await v.wait_until(lambda t: t.armed, 3.0, "armed")
    with pytest.raises(CommandDenied, match="TEMPORARILY_REJECTED"):  # armed, no stream
        await v.set_mode(FlightMode.OFFBOARD)
    assert v.telemetry.flight_mode is not FlightMode.OFFBOARD
    await v.takeoff(3.0)
    await v.wait_until(lambda t: t.relative_alt_m > 2.7, 30.0, "takeoff altitude")
    await v.start_offboard()
    for _ in range(60):  # 3 s north at 2 m/s
        v.set_velocity_ned(2.0, 0.0, 0.0)
        await clock.sleep(0.05)
    assert sim.mock.position_ned[0] > 3.0
    assert v.telemetry.flight_mode is FlightMode.OFFBOARD
    lat, lon, alt = DEFAULT_HOME.to_geodetic([20.0, 5.0, -5.0])
    await v.goto(float(lat), float(lon), float(alt))
    await v.wait_until(lambda t: t.flight_mode is FlightMode.HOLD, 3.0, "Hold after goto")
    await v.land()
    await v.wait_until(lambda t: not t.armed, 60.0, "disarmed after landing")


async def test_missions_fence_and_rally_roundtrip(mock) -> None:
    sim, v, clock = mock
    await v.wait_ready(timeout=10.0)
    home = DEFAULT_HOME
    lat, lon, _ = home.to_int7([10.0, 0.0, 0.0])
    items = [
        MissionItem(0, 3, 22, current=1, param4=math.nan, x=lat, y=lon, z=5.0),
        MissionItem(1, 3, 16, param2=2.0, param4=math.nan, x=lat + 100, y=lon, z=5.0),
        MissionItem(2, 2, 20),
    ]
    fence = [
        MissionItem(i, 0, 5001, param1=4.0, x=x, y=y, mission_type=1)
        for i, (x, y) in enumerate(
            home.to_int7(p)[:2] for p in ([-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0])
        )
    ]
    rally = [MissionItem(0, 3, 5100, x=lat, y=lon, z=10.0, mission_type=2)]
    await mt.upload_verified(v, items, 0)
    await mt.upload_verified(v, fence, 1)
    await mt.upload_verified(v, rally, 2)
    assert mt.verify(items, await mt.download(v, 0)) == []
    await mt.clear(v, 2)
    assert await mt.download(v, 2) == []
    with pytest.raises(mt.MissionTransferError) as info:
        await mt.upload(v, [MissionItem(0, 3, 31999, x=lat, y=lon)], 0)
    assert info.value.code_name == "MAV_MISSION_UNSUPPORTED"
