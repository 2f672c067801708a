"""The fleet as watch sees it: one ``VehicleView`` per sysid, folded from MAVLink messages.

Messages come from the GCS link (the autopilot, compid 1), the swarm bus (the agents,
compid 191) or a .tlog replay; ``FleetModel.on_message(msg, now)`` takes all three, with
``now`` from whichever clock drives the source (monotonic live, tlog time in replay). A handler
table per (component kind, message id) keeps it one small function per message.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from companion.agent.agent import Phase
from companion.core.geodesy import GeoOrigin
from companion.dialect import mavlink
from companion.vehicle.modes import decode_custom_mode

AUTOPILOT, AGENT = 1, 191
TRAIL_STEP_M = 0.5  # a trail point every half metre of travel
TRAIL_POINTS = 400
EVENTS_KEPT = 500
_SEVERITY = ("EMERG", "ALERT", "CRIT", "ERROR", "WARN", "NOTICE", "INFO", "DEBUG")


@dataclass
class Event:
    seq: int
    t: float
    sysid: int
    kind: str  # statustext | mode | armed | failsafe | link | action | ack | warning
    text: str
    level: str = "info"  # info | warn | error

    def json(self, t0: float = 0.0) -> dict[str, Any]:
        return {"seq": self.seq, "t": round(self.t - t0, 2), "id": self.sysid, "kind": self.kind,
                "text": self.text, "level": self.level}  # fmt: skip


@dataclass
class VehicleView:
    """Everything watch knows about one vehicle; NaN until heard."""

    sysid: int
    pos: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))  # mission-frame NED
    vel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw: float = math.nan  # rad, 0 = north
    mode: str = "?"
    armed: bool = False
    system_status: int = 0
    battery: float | None = None  # percent
    voltage: float | None = None
    landed_state: int = 0
    mission_seq: int | None = None
    mission_total: int | None = None
    phase: int | None = None  # agent phase (swarm bus SW_PHASE or the in-process agent)
    role: int | None = None
    health: float | None = None
    neighbour_ages: dict[int, float] = field(default_factory=dict)
    slot: np.ndarray | None = None
    t_autopilot: float = -math.inf
    t_agent: float = -math.inf
    t_offboard: float = math.nan  # when OFFBOARD was first seen (formation start estimate)
    lost: bool = False
    fixes: list[tuple[int, int, float]] = field(default_factory=list)  # not yet in ``pos``
    trail: deque[tuple[float, float, float]] = field(
        default_factory=lambda: deque(maxlen=TRAIL_POINTS)
    )
    _text: dict[int, str] = field(default_factory=dict)  # STATUSTEXT chunks by id

    @property
    def failsafe(self) -> str:
        """PX4's failsafe shows as system_status CRITICAL/EMERGENCY; the agent's as its phase."""
        if self.system_status >= mavlink.MAV_STATE_CRITICAL:
            return "PX4 failsafe"
        if self.phase == Phase.FAILSAFE:
            return "agent failsafe"
        return ""

    def json(self, now: float) -> dict[str, Any]:
        """One table row and marker; runs 10x a second per vehicle, so kept lean."""
        p, v = self.pos.tolist(), self.vel.tolist()
        nb = self.neighbour_ages
        return {
            "id": self.sysid,
            "n": _r(p[0]), "e": _r(p[1]), "alt": _r(-p[2]),
            "vn": _r(v[0]), "ve": _r(v[1]), "vd": _r(v[2]),
            "yaw": _r(self.yaw, 3),
            "mode": self.mode, "armed": self.armed, "status": self.system_status,
            "failsafe": self.failsafe,
            "phase": None if self.phase is None else _PHASES.get(self.phase, str(self.phase)),
            "leader": None if self.role is None else self.role == 1,
            "battery": self.battery, "voltage": self.voltage,
            "link_age": _r(now - self.t_autopilot, 1),
            "agent_age": _r(now - self.t_agent, 1),
            "neighbour_ages": {str(k): _r(a, 1) for k, a in sorted(nb.items())} if nb else {},
            "slot": None if self.slot is None else [_r(self.slot[0]), _r(self.slot[1]), _r(-self.slot[2])],
            "mission": None if self.mission_seq is None else [self.mission_seq, self.mission_total],
        }  # fmt: skip


_PHASES = {p.value: p.name for p in Phase}
_INF = math.inf


def _r(x: float, nd: int = 2) -> float | None:
    """Rounded for the page; None for NaN/inf (JSON has neither)."""
    return round(x, nd) if -_INF < x < _INF else None


def _text(x: Any) -> str:
    if isinstance(x, bytes | bytearray):
        x = x.decode("utf-8", "replace")
    return str(x).split("\x00", 1)[0].rstrip("\t ")


class FleetModel:
    """Vehicles by sysid, an event log with sequence numbers, and the mission-frame origin."""

    def __init__(self, origin: GeoOrigin | None = None, own_sysid: int = 250) -> None:
        self.origin = origin
        self.own_sysid = own_sysid
        self.t0 = 0.0  # times on the page are shown from here (live: when watch started)
        self.vehicles: dict[int, VehicleView] = {}
        self.events: deque[Event] = deque(maxlen=EVENTS_KEPT)
        self._seq = 0
        self.ack_listeners: list[Callable[[Any, float], None]] = []
        self._handlers: dict[tuple[int, int], Callable[[VehicleView, Any, float], None]] = {
            (AUTOPILOT, mavlink.MAVLINK_MSG_ID_HEARTBEAT): self._heartbeat,
            (AUTOPILOT, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT): self._position,
            (AUTOPILOT, mavlink.MAVLINK_MSG_ID_ATTITUDE): self._attitude,
            (AUTOPILOT, mavlink.MAVLINK_MSG_ID_SYS_STATUS): self._sys_status,
            (AUTOPILOT, mavlink.MAVLINK_MSG_ID_BATTERY_STATUS): self._battery,
            (AUTOPILOT, mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE): self._ext_state,
            (AUTOPILOT, mavlink.MAVLINK_MSG_ID_MISSION_CURRENT): self._mission_current,
            (AUTOPILOT, mavlink.MAVLINK_MSG_ID_STATUSTEXT): self._statustext,
            (AUTOPILOT, mavlink.MAVLINK_MSG_ID_COMMAND_ACK): self._command_ack,
            (AGENT, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT): self._agent_position,
            (AGENT, mavlink.MAVLINK_MSG_ID_NAMED_VALUE_INT): self._agent_named,
            (AGENT, mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT): self._agent_named,
        }

    @property
    def wanted(self) -> set[int]:
        """Message ids some handler reads (the rest can be dropped undecoded)."""
        return {msgid for _, msgid in self._handlers}

    # --- events ------------------------------------------------------------------------
    def event(self, t: float, sysid: int, kind: str, text: str, level: str = "info") -> Event:
        self._seq += 1
        ev = Event(self._seq, t, sysid, kind, text, level)
        self.events.append(ev)
        return ev

    def events_after(self, seq: int) -> list[Event]:
        return [e for e in self.events if e.seq > seq]

    @property
    def last_seq(self) -> int:
        return self._seq

    # --- input -------------------------------------------------------------------------
    def on_message(self, msg: Any, now: float) -> None:
        comp = msg.get_srcComponent()
        kind = AUTOPILOT if comp == AUTOPILOT else AGENT if comp == AGENT else 0
        fn = self._handlers.get((kind, msg.get_msgId()))
        if fn is None:
            return
        sid = msg.get_srcSystem()
        if msg.get_msgId() == mavlink.MAVLINK_MSG_ID_HEARTBEAT and msg.type == mavlink.MAV_TYPE_GCS:
            return  # another ground station, not a vehicle
        v = self.vehicles.get(sid)
        if v is None:
            v = self.vehicles[sid] = VehicleView(sid)
        if kind == AUTOPILOT:
            v.t_autopilot = now
        else:
            v.t_agent = now
        fn(v, msg, now)

    def _heartbeat(self, v: VehicleView, m: Any, now: float) -> None:
        mode = decode_custom_mode(m.custom_mode).value
        armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        was_fs = v.failsafe
        if mode != v.mode:
            if v.mode != "?":
                self.event(now, v.sysid, "mode", f"mode {v.mode} -> {mode}")
            v.mode = mode
            if mode == "OFFBOARD" and not math.isfinite(v.t_offboard):
                v.t_offboard = now
        if armed != v.armed:
            self.event(now, v.sysid, "armed", "armed" if armed else "disarmed")
            v.armed = armed
        v.system_status = m.system_status
        if v.failsafe != was_fs:
            self.event(now, v.sysid, "failsafe", v.failsafe or "failsafe cleared",
                       "error" if v.failsafe else "info")  # fmt: skip

    def _position(self, v: VehicleView, m: Any, now: float) -> None:
        if self.origin is None:  # no mission: the first fix's ground point is the origin
            self.origin = GeoOrigin(m.lat * 1e-7, m.lon * 1e-7, (m.alt - m.relative_alt) * 1e-3)
        v.fixes.append((m.lat, m.lon, m.alt * 1e-3))  # projected in ``settle``, all at once
        v.vel = np.array([m.vx, m.vy, m.vz], dtype=float) * 0.01
        if not math.isfinite(v.yaw) and m.hdg != 65535:
            v.yaw = math.radians(m.hdg / 100.0)

    def settle(self) -> None:
        """Project the fixes that came in since the last call (one numpy call per tick, not
        one per message) and extend the trails with every one of them, in order: a replay
        folds thousands of fixes between two ticks and its trail must hold them all."""
        fresh = [v for v in self.vehicles.values() if v.fixes]
        if not fresh or self.origin is None:
            return
        g = np.array([f for v in fresh for f in v.fixes], dtype=float)
        ned = self.origin.to_ned(g[:, 0] * 1e-7, g[:, 1] * 1e-7, g[:, 2])
        k = 0
        for v in fresh:
            pts, k = ned[k : k + len(v.fixes)], k + len(v.fixes)
            v.fixes.clear()
            v.pos = pts[-1]
            for n, e, d in pts.tolist():
                last = v.trail[-1] if v.trail else None
                if last is None or math.hypot(n - last[0], e - last[1]) >= TRAIL_STEP_M:
                    v.trail.append((round(n, 2), round(e, 2), round(-d, 2)))

    def _agent_position(self, v: VehicleView, m: Any, now: float) -> None:
        if now - v.t_autopilot > 1.0:  # no GCS link for this vehicle: the bus is all there is
            self._position(v, m, now)

    def _attitude(self, v: VehicleView, m: Any, now: float) -> None:
        v.yaw = float(m.yaw)

    def _sys_status(self, v: VehicleView, m: Any, now: float) -> None:
        if m.battery_remaining >= 0:
            v.battery = float(m.battery_remaining)
        if m.voltage_battery != 65535:
            v.voltage = round(m.voltage_battery / 1000.0, 2)

    def _battery(self, v: VehicleView, m: Any, now: float) -> None:
        if m.battery_remaining >= 0:
            v.battery = float(m.battery_remaining)

    def _ext_state(self, v: VehicleView, m: Any, now: float) -> None:
        v.landed_state = m.landed_state

    def _mission_current(self, v: VehicleView, m: Any, now: float) -> None:
        v.mission_seq = int(m.seq)
        total = getattr(m, "total", 0xFFFF)
        v.mission_total = None if total == 0xFFFF else int(total)

    def _statustext(self, v: VehicleView, m: Any, now: float) -> None:
        text = _text(m.text)
        sid, chunk = getattr(m, "id", 0), getattr(m, "chunk_seq", 0)
        if sid:  # a long text in chunks: collect until a chunk shorter than 50 characters
            text = v._text.pop(sid, "") + text if chunk else text
            if len(_text(m.text)) >= 50:
                v._text[sid] = text
                return
        sev = int(m.severity)
        level = "error" if sev <= 3 else "warn" if sev == 4 else "info"
        self.event(now, v.sysid, "statustext", f"{_SEVERITY[min(sev, 7)]}: {text}", level)

    def _command_ack(self, v: VehicleView, m: Any, now: float) -> None:
        if getattr(m, "target_system", 0) not in (0, self.own_sysid):
            return  # an answer to another ground station or to the agent
        for fn in self.ack_listeners:
            fn(m, now)

    def _agent_named(self, v: VehicleView, m: Any, now: float) -> None:
        name = _text(m.name)
        if name == "SW_PHASE":
            self.set_phase(v, int(m.value), now)
        elif name == "SW_ROLE":
            v.role = int(m.value)
        elif name == "SW_HLTH":
            v.health = float(m.value)

    def set_phase(self, v: VehicleView, phase: int, now: float) -> None:
        if phase != v.phase:
            was_fs = v.failsafe
            v.phase = phase
            if v.failsafe != was_fs:
                self.event(now, v.sysid, "failsafe", v.failsafe or "agent failsafe cleared",
                           "error" if v.failsafe else "info")  # fmt: skip

    # --- output ------------------------------------------------------------------------
    def positions(self) -> tuple[list[int], np.ndarray]:
        self.settle()
        ids = sorted(self.vehicles)
        if not ids:
            return [], np.zeros((0, 3))
        return ids, np.array([self.vehicles[i].pos for i in ids])

    def check_links(self, now: float, timeout_s: float = 3.5) -> None:
        """Log a vehicle whose autopilot went silent (QGC's 3.5 s), and when it is back."""
        for v in self.vehicles.values():
            lost = math.isfinite(v.t_autopilot) and now - v.t_autopilot > timeout_s
            if lost != v.lost:
                v.lost = lost
                self.event(now, v.sysid, "link", "link lost" if lost else "link regained",
                           "error" if lost else "info")  # fmt: skip
