"""Swarm bus: agents share their vehicles' state with neighbours in standard MAVLink messages.

Each agent speaks as its vehicle's sysid with compid 191 (onboard computer), so MAVProxy or
QGroundControl listening on the same UDP port shows every agent as a component of its vehicle:
- HEARTBEAT (MAV_TYPE_ONBOARD_CONTROLLER) at 1 Hz,
- GLOBAL_POSITION_INT at ``rate_hz`` (position and velocity; frame-independent, so agents
  whose vehicles have different EKF origins still agree),
- NAMED_VALUE_FLOAT ``SW_PRIO`` / ``SW_HLTH`` / ``SW_PACC`` and NAMED_VALUE_INT ``SW_ROLE`` /
  ``SW_PHASE`` at 2 Hz (role 1 = leader, 0 = follower; phase: see ``Phase``; ``SW_PACC``: the
  vehicle's reported 1-std position accuracy in m, sent once known, which sizes the
  neighbours' separation-filter margin for it).

Receivers convert positions into the mission's NED frame and keep a neighbour table with
ages; staleness is decided by the reader (``stale_after_s``), never by deleting entries.
``LocalSwarm`` is the same interface in memory, for many agents in one process (benchmarks).

Nothing on the bus is trusted (docs/security.md). With a ``Signing`` key every frame is signed
and unsigned, badly signed, replayed and MAVLink 1 frames are refused; without one the bus
warns once that it is open. Only roster sysids (not our own) with compid 191 are heard, each
pinned to one address; position reports pass a ``PlausibilityGate`` (a refused one leaves the
last trusted state to age, as a stale neighbour's does) and a phase that ends the formation
must be confirmed (``PhaseFilter``). Learned reply addresses are capped to the roster. All
refusals are counted (``rejections``).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from companion.clock import Clock, MonotonicClock
from companion.core.geodesy import GeoOrigin
from companion.dialect import mavlink
from companion.link.mavlink_link import MavLink
from companion.link.rejections import Rejections
from companion.link.signing import Signing
from companion.link.transports import UdpTransport
from companion.safety.plausibility import PhaseFilter, PlausibilityGate

log = logging.getLogger(__name__)
ROLE_FOLLOWER, ROLE_LEADER = 0, 1
SWARM_COMPID = 191


@dataclass
class SwarmState:
    """What one agent publishes about its vehicle (mission-frame NED)."""

    sysid: int
    pos: np.ndarray
    vel: np.ndarray
    role: int = ROLE_FOLLOWER
    priority: float = 0.0
    health: float = 1.0
    phase: int = 0
    accuracy: float = math.nan  # m, 1-std position accuracy (ESTIMATOR_STATUS); NaN: unknown


@dataclass
class Neighbour:
    sysid: int
    pos: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    vel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    role: int = ROLE_FOLLOWER
    priority: float = 0.0
    health: float = 1.0
    phase: int = 0
    accuracy: float = math.nan  # m, its reported position accuracy (NaN: none heard)
    t_pos: float = -math.inf  # clock time of the last trusted position
    t_seen: float = -math.inf  # clock time of the last message of any kind
    refused: int = 0  # position reports refused by the plausibility gate
    t_refused: float = -math.inf  # clock time of the latest refusal (not cooperative after)
    phase_filter: PhaseFilter = field(default_factory=PhaseFilter, repr=False)

    def age(self, now: float) -> float:
        return now - self.t_pos


class Swarm(Protocol):
    @property
    def neighbours(self) -> Mapping[int, Neighbour]: ...

    def publish(self, state: SwarmState, *, force: bool = False) -> None: ...

    def ages(self, now: float) -> dict[int, float]: ...


def _ages(table: Mapping[int, Neighbour], now: float) -> dict[int, float]:
    return {k: now - n.t_pos for k, n in table.items() if n.t_pos > -math.inf}


class SwarmBus:
    """UDP swarm bus: binds ``host:port``, sends to every ``peers`` address (and to roster
    members that spoke). ``pinned``: sysid -> (host, port) of a configured peer."""

    NAMED_EVERY_S = 0.5

    def __init__(
        self,
        sysid: int,
        origin: GeoOrigin,
        *,
        port: int,
        peers: list[tuple[str, int]],
        host: str = "127.0.0.1",
        clock: Clock | None = None,
        rate_hz: float = 10.0,
        stale_after_s: float = 1.0,
        roster: Iterable[int] | None = None,
        signing: Signing | None = None,
        gate: PlausibilityGate | None = None,
        pinned: dict[int, tuple[str, int]] | None = None,
    ) -> None:
        if rate_hz <= 0:
            raise ValueError(f"swarm rate_hz must be positive, got {rate_hz}")
        if stale_after_s <= 0:
            raise ValueError(f"swarm stale_after_s must be positive, got {stale_after_s}")
        self.sysid, self.origin = sysid, origin
        self.clock: Clock = clock or MonotonicClock()
        self.period = 1.0 / rate_hz
        self.stale_after_s = stale_after_s
        self.roster = frozenset(roster) if roster is not None else None
        self.gate = gate
        self.signing = signing
        others = len(self.roster - {sysid}) if self.roster is not None else 16
        self.transport = UdpTransport("in", host, port, max_peers=others)
        for h, p in peers:
            self.transport.add_peer(h, p)
        self.link = MavLink(
            self.transport, sysid=sysid, compid=SWARM_COMPID, clock=self.clock,
            signing=signing, accept=self._accept, mavlink2_only=True,
        )  # fmt: skip
        for sid, addr in (pinned or {}).items():
            self.link.pins.configure(sid, addr)
        self.link.add_handler(self._on_message)
        self.neighbours: dict[int, Neighbour] = {}
        self._last_pos_sent = -math.inf
        self._last_named_sent = -math.inf
        self.sent = 0
        self.received = 0

    async def start(self) -> SwarmBus:
        await self.link.start()
        if self.signing is None:
            log.warning(
                "swarm bus %s:%d is open: frames are not signed, anyone who can reach it can "
                "impersonate a vehicle (give --swarm-key or swarm.key_file; docs/security.md)",
                self.transport.host, self.port,
            )  # fmt: skip
        return self

    @property
    def rejections(self) -> Rejections:
        """Every refusal so far: link (signing, address, component, roster) and gate."""
        r = Rejections()
        r.merge(self.link.rejections)
        if self.gate is not None:
            r.merge(self.gate.rejections)
        for n in self.neighbours.values():
            if n.phase_filter.unconfirmed:
                r.add("phase_unconfirmed", n.sysid, n.phase_filter.unconfirmed)
        return r

    def _accept(self, m: Any, addr: Any) -> str | None:
        sid = m.get_srcSystem()
        if sid == self.sysid:
            return "own_sysid"
        if self.roster is not None and sid not in self.roster:
            return "not_in_roster"
        if m.get_srcComponent() != SWARM_COMPID:
            return "not_swarm_component"
        return None

    async def close(self) -> None:
        await self.link.close()

    @property
    def port(self) -> int:
        return self.transport.local_port

    # --- publish -------------------------------------------------------------------------
    def publish(self, s: SwarmState, *, force: bool = False) -> None:
        """Offer the latest own state; sent at most at ``rate_hz`` (called every agent tick)."""
        now = self.clock.now()
        if not force and now - self._last_pos_sent < self.period * 0.999:
            return
        self._last_pos_sent = now
        if not np.all(np.isfinite(s.pos)):
            return
        lat, lon, alt = self.origin.to_int7(s.pos)
        c = self.link.codec
        ms = int(now * 1000) & 0xFFFFFFFF
        v = np.nan_to_num(np.asarray(s.vel, dtype=float)) * 100.0
        vx, vy, vz = (int(max(-32767, min(32767, round(x)))) for x in v)
        hdg = int(round(math.degrees(math.atan2(v[1], v[0])) % 360 * 100)) if vx or vy else 65535
        self.link.send(
            c.global_position_int_encode(
                ms, lat, lon, int(round(alt * 1000)), int(round(-s.pos[2] * 1000)), vx, vy, vz, hdg
            )
        )
        self.sent += 1
        if force or now - self._last_named_sent >= self.NAMED_EVERY_S:
            self._last_named_sent = now
            self.link.send(c.named_value_float_encode(ms, b"SW_PRIO", float(s.priority)))
            self.link.send(c.named_value_float_encode(ms, b"SW_HLTH", float(s.health)))
            self.link.send(c.named_value_int_encode(ms, b"SW_ROLE", int(s.role)))
            self.link.send(c.named_value_int_encode(ms, b"SW_PHASE", int(s.phase)))
            if math.isfinite(s.accuracy):
                self.link.send(c.named_value_float_encode(ms, b"SW_PACC", float(s.accuracy)))

    # --- receive -------------------------------------------------------------------------
    def _on_message(self, m: Any) -> None:
        # the link's ``accept`` already refused other components, our sysid and strangers
        sid = m.get_srcSystem()
        now = self.clock.now()
        n = self.neighbours.get(sid)
        if n is None:
            n = self.neighbours[sid] = Neighbour(sid)
        n.t_seen = now
        mid = m.get_msgId()
        if mid == mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            pos = self.origin.from_int7(m.lat, m.lon, m.alt * 1e-3)
            vel = np.array([m.vx, m.vy, m.vz], dtype=float) * 0.01
            if self.gate is not None and not self.gate.neighbour(sid, pos, vel, now):
                n.refused += 1  # keep the last trusted state; it ages like a stale one
                n.t_refused = now
                return
            n.pos, n.vel, n.t_pos = pos, vel, now
            self.received += 1
        elif mid in (
            mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
            mavlink.MAVLINK_MSG_ID_NAMED_VALUE_INT,
        ):
            raw = m.name
            name = (raw if isinstance(raw, str) else raw.decode("ascii", "replace")).rstrip("\x00")
            value = float(m.value)
            if self.gate is not None and not self.gate.value(sid, name, value):
                return
            store = _NAMED.get(name)
            if store is not None:
                store(n, value, now)

    def ages(self, now: float) -> dict[int, float]:
        return _ages(self.neighbours, now)

    def fresh(self, now: float) -> list[Neighbour]:
        return [n for n in self.neighbours.values() if n.age(now) <= self.stale_after_s]


def _set_phase(n: Neighbour, v: float, now: float) -> None:
    n.phase = n.phase_filter.report(n.phase, int(v), now)


def _set_accuracy(n: Neighbour, v: float, now: float) -> None:
    n.accuracy = v if 0.0 <= v <= 1000.0 else math.nan  # also without a gate: never negative


def _set_attr(name: str, cast: Callable[[float], Any] = float) -> Callable[..., None]:
    return lambda n, v, now: setattr(n, name, cast(v))


# a neighbour's named values (already range-checked by the gate) -> where they go
_NAMED: dict[str, Callable[[Neighbour, float, float], None]] = {
    "SW_PRIO": _set_attr("priority"),
    "SW_HLTH": _set_attr("health"),
    "SW_PACC": _set_accuracy,
    "SW_ROLE": _set_attr("role", int),
    "SW_PHASE": _set_phase,
}


class LocalSwarm:
    """In-process swarm: every member sees every other's last published state instantly."""

    def __init__(self, hub: dict[int, Neighbour], sysid: int, clock: Clock) -> None:
        self.hub, self.sysid, self.clock = hub, sysid, clock
        self.neighbours: Mapping[int, Neighbour] = _LocalView(hub, sysid)

    @classmethod
    def group(cls, sysids: list[int], clock: Clock) -> dict[int, LocalSwarm]:
        hub: dict[int, Neighbour] = {}
        return {s: cls(hub, s, clock) for s in sysids}

    def publish(self, s: SwarmState, *, force: bool = False) -> None:
        now = self.clock.now()
        n = self.hub.get(s.sysid)
        if n is None:
            n = self.hub[s.sysid] = Neighbour(s.sysid)
        n.pos, n.vel = np.asarray(s.pos, dtype=float).copy(), np.asarray(s.vel, dtype=float).copy()
        n.role, n.priority, n.health, n.phase = s.role, s.priority, s.health, s.phase
        n.accuracy = s.accuracy
        n.t_pos = n.t_seen = now

    def ages(self, now: float) -> dict[int, float]:
        return _ages(self.neighbours, now)

    async def start(self) -> LocalSwarm:
        return self

    async def close(self) -> None:
        return None


class _LocalView(Mapping[int, Neighbour]):
    """The hub minus oneself, without copying (read-only: members publish into the hub)."""

    def __init__(self, hub: dict[int, Neighbour], me: int) -> None:
        self._hub, self._me = hub, me

    def __iter__(self) -> Iterator[int]:
        return iter([k for k in self._hub if k != self._me])

    def __len__(self) -> int:
        return len(self._hub) - (1 if self._me in self._hub else 0)

    def __getitem__(self, k: int) -> Neighbour:
        if k == self._me:
            raise KeyError(k)
        return self._hub[k]

    def __contains__(self, k: object) -> bool:
        return k != self._me and k in self._hub
