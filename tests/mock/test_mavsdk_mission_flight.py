"""MAVSDK flies an uploaded mission on the mock: start, progress to the end, land, disarm."""

from __future__ import annotations

import asyncio
import math

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.plugins.mission_raw import MissionItem as RawItem

from companion.core.geodesy import DEFAULT_HOME
from sitl_mock.modes import FlightMode
from sitl_mock.testing import running_fleet

from .mavsdk_helpers import mavsdk_systems, wait_for

pytestmark = pytest.mark.timeout(60)
NAN = float("nan")


def _ll(n: float, e: float) -> tuple[int, int]:
    lat, lon, _ = DEFAULT_HOME.to_int7((n, e, 0.0))
    return lat, lon


def _item(seq, frame, cmd, p, xy, z, current=0):
    return RawItem(seq, frame, cmd, current, 1, p[0], p[1], p[2], p[3], xy[0], xy[1], z, 0)


async def test_mission_start_progress_and_landing(port_block, fast_flight_params):
    base = port_block(1)
    async with running_fleet(1, base, params=fast_flight_params) as fleet:
        v = fleet.vehicles[0]
        items = [
            _item(0, 6, 22, (0, 0, 0, NAN), _ll(0, 0), 3.0, current=1),
            _item(1, 2, 178, (1, 6.0, -1, 0), (0, 0), 0.0),
            _item(2, 6, 16, (0, 1.0, 0, NAN), _ll(12.0, 0.0), 3.0),
            _item(3, 6, 16, (0, 1.0, 0, NAN), _ll(12.0, 9.0), 3.0),
            _item(4, 6, 21, (0, 0, 0, NAN), _ll(12.0, 9.0), 0.0),
        ]
        async with mavsdk_systems(fleet.config.offboard_peer_base) as (_, systems):
            s = systems[0]
            mission, act = MissionRawAsync(s), ActionAsync(s)
            await mission.upload_mission(items)
            down = await mission.download_mission()
            assert [(d.seq, d.command, d.x, d.y) for d in down] == [
                (i.seq, i.command, i.x, i.y) for i in items
            ]
            seen: list[tuple[int, int]] = []

            async def watch() -> None:
                async for prog in mission.subscribe_mission_progress():
                    seen.append((prog.current, prog.total))
                    if prog.current == prog.total:
                        return

            watcher = asyncio.create_task(watch())
            await act.arm()
            await mission.start_mission()
            await wait_for(lambda: v.mode == FlightMode.MISSION, 2.0, "mission mode")
            await asyncio.wait_for(watcher, 40.0)
            assert seen[-1] == (5, 5)
            currents = [c for c, _ in seen]
            assert currents == sorted(currents) and {2, 3, 4} <= set(currents)
            await wait_for(lambda: not v.armed, 10.0, "landed and disarmed")
            assert math.dist(v.position_ned[:2], (12.0, 9.0)) < 1.0
