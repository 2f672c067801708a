"""``companion fly --watch``: the watch page beside the flight, in the same process.

The mock fleet's GCS links send to the watch's GCS port (like a mavlink-router endpoint),
the agents list the watch's swarm port as one more peer, and the agents' own neighbour
tables and phases are read directly (``probe``), which the wire does not carry.
"""

from __future__ import annotations

from typing import Any

from companion.mission.schema import Mission
from companion.watch.cli import parse_http, serve
from companion.watch.hub import Watch, WatchOptions
from companion.watch.server import WatchServer

DEFAULT_WATCH_GCS_PORT = 14551  # QGroundControl keeps 14550


async def start_beside_fly(
    mission: Mission, http: str, gcs_port: int
) -> tuple[Watch, WatchServer, tuple[str, int]]:
    """Start watch on 127.0.0.1:gcs_port; returns it, its server and its swarm address."""
    host, port = parse_http(http)
    o = WatchOptions(
        gcs=f"udpin://127.0.0.1:{gcs_port}", swarm="udpin://127.0.0.1:0", mission=mission,
        http_host=host, http_port=port,
    )  # fmt: skip
    watch, server = await serve(o)
    assert watch.swarm is not None
    return watch, server, ("127.0.0.1", watch.swarm.port)


def probe(agents: list[Any]):
    """What each agent knows that the wire does not say: its phase and neighbour ages."""

    def read() -> dict[int, dict[str, Any]]:
        out = {}
        for a in agents:
            now = a.clock.now()
            ages = a.swarm.ages(now) if a.swarm is not None else {}
            out[a.vid] = {"phase": int(a.phase), "neighbour_ages": ages}
        return out

    return read
