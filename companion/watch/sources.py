"""Live inputs: the GCS link (vehicles' autopilots) and the swarm bus (the agents).

The GCS link is a plain ``MavLink`` endpoint with the watch's own sysid (default 250, not
QGroundControl's 255, so a mavlink-router in front of both routes ACKs to the right one) and
compid 190 (MAV_COMP_ID_MISSIONPLANNER). Its HEARTBEAT is off unless ``heartbeat=True``: PX4
takes any MAV_TYPE_GCS heartbeat as a ground station, and one that later goes silent
triggers NAV_DLL_ACT (reference section 10). The swarm listener only listens.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from companion.clock import Clock
from companion.dialect import mavlink
from companion.link.mavlink_link import MavLink
from companion.link.transports import UdpTransport
from companion.link.url import parse_url
from companion.watch.model import FleetModel

WATCH_COMPID = mavlink.MAV_COMP_ID_MISSIONPLANNER


class SigningUnavailable(ValueError):
    """``--swarm-key`` given, but this build's swarm bus has no signing API yet."""


@dataclass
class GcsSource:
    url: str
    model: FleetModel
    clock: Clock
    sysid: int = 250
    heartbeat: bool = False
    link: MavLink | None = None

    async def start(self) -> GcsSource:
        self.link = MavLink(
            self.url, sysid=self.sysid, compid=WATCH_COMPID, clock=self.clock,
            heartbeat_hz=1.0 if self.heartbeat else 0.0, mav_type=mavlink.MAV_TYPE_GCS,
        )  # fmt: skip
        self.link.add_handler(self._on)
        await self.link.start()
        return self

    def _on(self, msg: Any) -> None:
        self.model.on_message(msg, self.clock.now())

    def send(self, msg: Any) -> None:
        if self.link is not None:
            self.link.send(msg)

    @property
    def port(self) -> int:
        t = self.link.transport if self.link else None
        return t.local_port if isinstance(t, UdpTransport) else 0

    async def close(self) -> None:
        if self.link is not None:
            await self.link.close()


@dataclass
class SwarmSource:
    """Listens on a UDP port the agents send their swarm-bus traffic to (a roster peer)."""

    url: str
    model: FleetModel
    clock: Clock
    key_file: str | None = None
    link: MavLink | None = None

    async def start(self) -> SwarmSource:
        if self.key_file is not None:
            raise SigningUnavailable(
                f"--swarm-key {self.key_file}: this build's swarm bus has no MAVLink signing "
                "yet (it comes with the swarm-bus security work); watch can only listen to an "
                "unsigned bus for now, so run it without --swarm-key"
            )
        ep = parse_url(self.url)
        if ep.scheme != "udpin":
            raise ValueError(f"--swarm {self.url!r}: the swarm bus is UDP; use udpin://HOST:PORT")
        self.link = MavLink(
            UdpTransport("in", ep.host, ep.port), sysid=250, compid=WATCH_COMPID,
            clock=self.clock, heartbeat_hz=0.0,
        )  # fmt: skip
        self.link.add_handler(self._on)
        await self.link.start()
        return self

    def _on(self, msg: Any) -> None:
        self.model.on_message(msg, self.clock.now())

    @property
    def port(self) -> int:
        t = self.link.transport if self.link else None
        return t.local_port if isinstance(t, UdpTransport) else 0

    async def close(self) -> None:
        if self.link is not None:
            await self.link.close()
