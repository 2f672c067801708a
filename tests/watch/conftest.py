"""A mock fleet and a watch on it, in this process, on ports from the suite's blocks."""

from __future__ import annotations

import contextlib
from collections.abc import AsyncIterator
from pathlib import Path

from companion.mission.loader import load_mission
from companion.mission.schema import Mission
from companion.watch.cli import serve
from companion.watch.hub import Watch, WatchOptions
from companion.watch.server import WatchServer
from sitl_mock.fleet import FleetConfig, MockFleet
from tests.agent.ports import block

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "missions" / "demo.yaml"
QUICK = ROOT / "tests" / "agent" / "quick_line.yaml"


@contextlib.asynccontextmanager
async def fleet_and_watch(
    mission: Mission | None = None, vehicles: int = 3, **watch_kw
) -> AsyncIterator[tuple[MockFleet, Watch, WatchServer]]:
    m = mission or load_mission(DEMO)
    p = block()
    starts = [(-5.0 * i, 3.0 * i, 0.0) for i in range(vehicles)]
    fleet = MockFleet(
        FleetConfig(
            vehicles=vehicles, offboard_bind_base=p.fleet, offboard_peer_base=p.connect,
            gcs_bind_base=p.gcs, gcs_peer_port=p.gcs_peer, home=m.origin.geo(),
            start_positions=starts,
        )
    )  # fmt: skip
    await fleet.start()
    o = WatchOptions(gcs=f"udpin://127.0.0.1:{p.gcs_peer}", mission=m, http_port=0, **watch_kw)
    watch = server = None
    try:
        watch, server = await serve(o)
        yield fleet, watch, server
    finally:
        if server is not None:
            await server.close()
        if watch is not None:
            await watch.close()
        await fleet.stop()
