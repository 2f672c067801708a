"""A pymavlink attacker on the same network as the agents and the mock (127.0.0.1, real UDP).

It watches the mock's GCS telemetry (as anyone on a shared network can) to aim its forgeries,
and replays the issue's attacks. It also measures what the formation did (separations and
follower-to-leader distances from the vehicles' own telemetry), independently of the product.
"""

from __future__ import annotations

import asyncio
import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from companion.core.geodesy import GeoOrigin
from companion.dialect import mavlink

EARTH_R = 6_371_000.0


class _Sock(asyncio.DatagramProtocol):
    def __init__(self, on_data=None) -> None:
        self.tr: Any = None
        self.datagrams = 0
        self.on_data = on_data

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.datagrams += 1
        if self.on_data is not None:
            self.on_data(data, addr)


async def sock(port: int = 0, on_data=None) -> _Sock:
    s = _Sock(on_data)
    s.tr, _ = await asyncio.get_running_loop().create_datagram_endpoint(
        lambda: s, local_addr=("127.0.0.1", port)
    )
    return s


def codec(sysid: int, compid: int) -> mavlink.MAVLink:
    c = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    c.robust_parsing = True
    return c


@dataclass
class Spy:
    """The mock's GCS telemetry: every vehicle's latest position and a track in NED."""

    origin: GeoOrigin
    latest: dict[int, Any] = field(default_factory=dict)
    track: list[tuple[float, dict[int, np.ndarray]]] = field(default_factory=list)
    parser: mavlink.MAVLink = field(default_factory=lambda: codec(250, 1))

    def feed(self, data: bytes, addr: Any) -> None:
        for m in self.parser.parse_buffer(data) or []:
            if m.get_type() == "GLOBAL_POSITION_INT":
                self.latest[m.get_srcSystem()] = m
                if len(self.latest) >= 2:
                    now = asyncio.get_running_loop().time()
                    pos = {
                        s: self.origin.from_int7(g.lat, g.lon, g.alt * 1e-3)
                        for s, g in self.latest.items()
                    }
                    self.track.append((now, pos))

    def airborne(self, ids: list[int], alt: float) -> bool:
        return all(i in self.latest and self.latest[i].relative_alt > alt * 1000 for i in ids)

    def min_separation(self, since: float = -math.inf) -> float:
        best = math.inf
        for t, pos in self.track:
            if t < since:
                continue
            for a, b in itertools.combinations(sorted(pos), 2):
                pa, pb = pos[a], pos[b]
                if -pa[2] > 1.0 and -pb[2] > 1.0:  # both in the air
                    best = min(best, float(np.linalg.norm(pa - pb)))
        return best

    def max_from_leader(self, leader: int = 1, since: float = -math.inf) -> float:
        out = 0.0
        for t, pos in self.track:
            if t >= since and leader in pos:
                for s, p in pos.items():
                    if s != leader:
                        out = max(out, float(np.linalg.norm(p - pos[leader])))
        return out


def east(m: Any, metres: float) -> int:
    """``m``'s longitude moved ``metres`` east (degE7)."""
    lat = math.radians(m.lat * 1e-7)
    return int(m.lon + math.degrees(metres / (EARTH_R * math.cos(lat))) * 1e7)


def gpi(c: mavlink.MAVLink, lat: int, lon: int, alt: int, rel: int) -> bytes:
    return c.global_position_int_encode(0, lat, lon, alt, rel, 0, 0, 0, 65535).pack(c)


@dataclass
class Attacks:
    """Runs the issue's attacks against agents whose swarm ports and vehicle ports are given."""

    spy: Spy
    swarm_ports: list[int]  # agent i's swarm bus port (vehicle i+1)
    vehicle_port: int  # agent 1's vehicle link (it listens for PX4 there)
    out: _Sock | None = None
    flood_socks: list[_Sock] = field(default_factory=list)
    sent: dict[str, int] = field(default_factory=dict)

    def _send(self, what: str, data: bytes, port: int) -> None:
        assert self.out is not None
        self.out.tr.sendto(data, ("127.0.0.1", port))
        self.sent[what] = self.sent.get(what, 0) + 1

    async def fake_neighbour(self, seconds: float) -> None:
        """Sysid 3 parked 0.5 m beside vehicle 2, 100 Hz, to vehicle 2's agent."""
        c = codec(3, 191)
        end = asyncio.get_running_loop().time() + seconds
        while asyncio.get_running_loop().time() < end:
            m = self.spy.latest[2]
            self._send(
                "fake_neighbour",
                gpi(c, m.lat, east(m, 0.5), m.alt, m.relative_alt),
                self.swarm_ports[1],
            )
            await asyncio.sleep(0.01)

    async def fake_leader(self, seconds: float) -> None:
        """Sysid 1 reported 300 m east of the real leader, 20 Hz, to both followers."""
        c = codec(1, 191)
        end = asyncio.get_running_loop().time() + seconds
        while asyncio.get_running_loop().time() < end:
            m = self.spy.latest[1]
            for port in self.swarm_ports[1:]:
                self._send(
                    "fake_leader", gpi(c, m.lat, east(m, 300.0), m.alt, m.relative_alt), port
                )
            await asyncio.sleep(0.05)

    def fake_ending(self) -> None:
        """One SW_PHASE = ENDING as sysid 1 to both followers."""
        c = codec(1, 191)
        for port in self.swarm_ports[1:]:
            self._send("fake_ending", c.named_value_int_encode(0, b"SW_PHASE", 6).pack(c), port)

    async def own_position_spoof(self, seconds: float) -> None:
        """GLOBAL_POSITION_INT as the autopilot (sysid 1, comp 1): 8000 km away, 2147 km up."""
        c = codec(1, 1)
        end = asyncio.get_running_loop().time() + seconds
        while asyncio.get_running_loop().time() < end:
            self._send(
                "own_spoof",
                gpi(c, -250_000_000, 85_455_940, 2_147_000_000, 2_146_000_000),
                self.vehicle_port,
            )
            await asyncio.sleep(0.05)

    async def heartbeat_hijack(self, seconds: float) -> None:
        """HEARTBEATs as the autopilot from the attacker's socket: do the agent's sends follow?"""
        c = codec(1, 1)
        end = asyncio.get_running_loop().time() + seconds
        while asyncio.get_running_loop().time() < end:
            hb = c.heartbeat_encode(2, 12, 157, 0x00060000, 4).pack(c)
            self._send("hijack_heartbeat", hb, self.vehicle_port)
            await asyncio.sleep(0.2)

    async def peer_flood(self, n: int = 3000, sockets: int = 30) -> None:
        """``n`` one-byte junk datagrams from ``sockets`` addresses to every listening port."""
        self.flood_socks = [await sock() for _ in range(sockets)]
        targets = [*self.swarm_ports, self.vehicle_port]
        for k in range(n):
            s = self.flood_socks[k % sockets]
            s.tr.sendto(b"\x00", ("127.0.0.1", targets[k % len(targets)]))
            if k % 200 == 0:
                await asyncio.sleep(0)
        self.sent["flood"] = n

    @property
    def reflected(self) -> int:
        """Datagrams the flood's addresses got back (a reflector would send them every publish)."""
        return sum(s.datagrams for s in self.flood_socks)

    def close(self) -> None:
        for s in self.flood_socks:
            s.tr.close()


def setpoints_in(data: bytes) -> int:
    p = codec(250, 2)
    return sum(m.get_type() == "SET_POSITION_TARGET_LOCAL_NED" for m in p.parse_buffer(data) or [])
