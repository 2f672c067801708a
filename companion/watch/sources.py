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
from companion.link.signing import Signing, load_key
from companion.link.transports import UdpTransport
from companion.link.url import parse_url
from companion.watch.model import FleetModel

WATCH_COMPID = mavlink.MAV_COMP_ID_MISSIONPLANNER
# at most this often per vehicle (s): the view needs 10 Hz, PX4 SITL's GCS link sends 50 Hz
THROTTLE_S = {
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 0.04,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 0.1,
}


class FrameFilter:
    """Drops, before pymavlink decodes them, frames the view does not use or needs less often.

    Decoding is most of watch's CPU with many vehicles (PX4 SITL streams ~150 messages/s per
    vehicle on the GCS link); a MAVLink header names the message in its first 10 bytes.
    Anything that does not parse as whole frames is passed on untouched (the link counts it).
    Only for UDP: a datagram starts on a frame, a TCP or serial chunk may start mid-frame.
    """

    def __init__(self, wanted: set[int], forward, clock: Clock) -> None:
        self.wanted, self.forward, self.clock = wanted, forward, clock
        self.last: dict[tuple[int, int, int], float] = {}
        self.dropped = 0

    def __call__(self, data: bytes, addr: Any) -> None:
        keep: list[bytes] = []
        i, n = 0, len(data)
        now = self.clock.now()
        while i < n:
            magic = data[i]
            if magic == 0xFD and i + 10 <= n:
                size = 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)
                src, comp = data[i + 5], data[i + 6]
                msgid = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
            elif magic == 0xFE and i + 6 <= n:
                size, src, comp, msgid = 8 + data[i + 1], data[i + 3], data[i + 4], data[i + 5]
            else:
                keep.append(data[i:])
                break
            if i + size > n:
                keep.append(data[i:])
                break
            if self._keep(msgid, src, comp, now):
                keep.append(data[i : i + size])
            else:
                self.dropped += 1
            i += size
        if keep:
            self.forward(b"".join(keep) if len(keep) > 1 else keep[0], addr)

    def _keep(self, msgid: int, src: int, comp: int, now: float) -> bool:
        if msgid not in self.wanted:
            return False
        gap = THROTTLE_S.get(msgid)
        if gap is None:
            return True
        key = (src, comp, msgid)
        if now - self.last.get(key, -1e9) < gap:
            return False
        self.last[key] = now
        return True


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
        t = self.link.transport
        if isinstance(t, UdpTransport):  # datagrams hold whole frames; a byte stream may not
            t.on_receive = FrameFilter(self.model.wanted, t.on_receive, self.clock)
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
        ep = parse_url(self.url)
        if ep.scheme != "udpin":
            raise ValueError(f"--swarm {self.url!r}: the swarm bus is UDP; use udpin://HOST:PORT")
        # with the fleet key watch is a roster peer of a signed bus: frames not signed with the
        # key (forged, replayed, MAVLink 1, unsigned) are refused and counted by the link; it
        # only listens, so it keeps no timestamp file
        signing = Signing(load_key(self.key_file)) if self.key_file is not None else None
        self.link = MavLink(
            UdpTransport("in", ep.host, ep.port), sysid=250, compid=WATCH_COMPID,
            clock=self.clock, heartbeat_hz=0.0, signing=signing,
            mavlink2_only=signing is not None,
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
