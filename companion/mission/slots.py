"""Where each vehicle should be at each route waypoint: the formation in force, moved along.

The validator checks these positions against the fence and obstacles, and the item converter
turns them into each vehicle's own MAVLink waypoints, so both read the same geometry.
Formation changes follow ``MissionRuntime``: a change triggered by waypoint k applies once the
leader has reached (and held at) k, i.e. from the leg k -> k+1 on; a change by time applies
from the estimated time the route gets there (distance / speed plus holds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from companion.guidance.formation import body_to_world

from .problems import Loc
from .runtime import offsets_for
from .schema import Mission, Vec3, neu_to_ned


@dataclass(frozen=True)
class Phase:
    """One formation in force: the initial one (``index`` 0) or ``formation.changes[index-1]``."""

    index: int
    loc: Loc
    shape: str
    spacing: float
    offsets: np.ndarray  # (N, 3) FRD body offsets, mission vehicle order; the leader's row is 0

    @property
    def label(self) -> str:
        if self.index == 0:
            return f"{self.shape} formation"
        return f"{self.shape} formation of formation.changes[{self.index - 1}]"


def formation_phases(mission: Mission) -> list[Phase]:
    """Every formation the mission flies, in declaration order (ValueError if one is bad)."""
    f = mission.formation
    leader = mission.leader_id()
    ids = mission.ids
    out: list[Phase] = []
    shape, spacing, overrides = f.shape, f.spacing, f.offsets
    specs: list[tuple[str, float, dict[int, Vec3] | None, Loc]] = [
        (shape, spacing, overrides, ("formation",))
    ]
    for k, c in enumerate(f.changes):
        shape = c.shape or shape
        spacing = c.spacing or spacing
        specs.append((shape, spacing, c.offsets, ("formation", "changes", k)))
    for i, (shape, spacing, over, loc) in enumerate(specs):
        off = offsets_for(mission, shape, spacing, over).copy()
        if leader is not None:
            off[ids.index(leader)] = 0.0  # the runtime pins the leader's slot to itself
        out.append(Phase(i, loc, shape, spacing, off))
    return out


def route_start_ned(mission: Mission) -> np.ndarray:
    """Where the route begins: the leader's start, else ``route.start``, else the fleet centre."""
    leader = mission.leader_id()
    if leader is not None and leader in mission.ids:
        return neu_to_ned(mission.vehicle(leader).start)[0]
    if mission.route.start is not None:
        return neu_to_ned(mission.route.start)[0]
    return mission.start_ned().mean(axis=0)


def route_start_heading(mission: Mission) -> float:
    """Initial formation heading, rad."""
    leader = mission.leader_id()
    if leader is not None and leader in mission.ids:
        return math.radians(mission.vehicle(leader).start_heading)
    return math.radians(mission.route.start_heading)


def route_points_ned(mission: Mission) -> np.ndarray:
    wps = mission.route.waypoints
    return neu_to_ned([w.pos for w in wps]) if wps else np.zeros((0, 3))


def arrival_headings(mission: Mission) -> np.ndarray:
    """Heading (rad) of the leg arriving at each waypoint; a vertical leg keeps the last one."""
    pts = route_points_ned(mission)
    prev = route_start_ned(mission)
    yaw = route_start_heading(mission)
    out = np.zeros(len(pts))
    for i, p in enumerate(pts):
        d = p - prev
        if math.hypot(d[0], d[1]) > 1e-6:
            yaw = math.atan2(d[1], d[0])
        out[i] = yaw
        prev = p
    return out


def departure_headings(mission: Mission) -> np.ndarray:
    """Heading (rad) of the leg leaving each waypoint (the last keeps its arrival heading)."""
    arr = arrival_headings(mission)
    out = arr.copy()
    if len(arr) > 1:
        out[:-1] = arr[1:]
    if mission.route.loop and len(arr) > 1:
        pts = route_points_ned(mission)
        d = pts[0] - pts[-1]
        if math.hypot(d[0], d[1]) > 1e-6:
            out[-1] = math.atan2(d[1], d[0])
    return out


def waypoint_speeds(mission: Mission) -> list[float]:
    """Commanded speed on the leg into each waypoint (a waypoint's speed holds from there on)."""
    speed = mission.route.speed
    out = []
    for w in mission.route.waypoints:
        if w.speed is not None:
            speed = w.speed
        out.append(speed)
    return out


def arrival_times(mission: Mission) -> np.ndarray:
    """Estimated time (s) from the route's start to reaching each waypoint (before its hold)."""
    pts = route_points_ned(mission)
    prev = route_start_ned(mission)
    t = 0.0
    out = np.zeros(len(pts))
    for i, (p, v, w) in enumerate(
        zip(pts, waypoint_speeds(mission), mission.route.waypoints, strict=True)
    ):
        t += float(np.linalg.norm(p - prev)) / v
        out[i] = t
        t += w.hold
        prev = p
    return out


def phase_per_waypoint(mission: Mission) -> tuple[list[int], list[int]]:
    """Index of the phase in force arriving at, and leaving, each waypoint."""
    changes = mission.formation.changes
    times = arrival_times(mission)
    holds = [w.hold for w in mission.route.waypoints]
    arriving, leaving = [], []
    for j in range(len(times)):

        def active(c, *, leave: bool, j=j) -> bool:
            if c.at_waypoint is not None:
                return c.at_waypoint < j or (leave and c.at_waypoint == j)
            t = times[j] + (holds[j] if leave else 0.0)
            return c.at_time is not None and c.at_time <= t

        a = [k + 1 for k, c in enumerate(changes) if active(c, leave=False)]
        lv = [k + 1 for k, c in enumerate(changes) if active(c, leave=True)]
        arriving.append(a[-1] if a else 0)
        leaving.append(lv[-1] if lv else 0)
    return arriving, leaving


@dataclass(frozen=True)
class SlotPlan:
    """Per-vehicle slot positions (NED) at each waypoint, arriving and leaving."""

    ids: list[int]
    route: np.ndarray  # (W, 3) leader / virtual leader waypoints
    arriving: np.ndarray  # (N, W, 3)
    leaving: np.ndarray  # (N, W, 3)
    phase_arriving: list[int]
    phase_leaving: list[int]
    phases: list[Phase]

    def of(self, vid: int) -> np.ndarray:
        """The vehicle's own waypoints (W, 3): its slot on arrival at each route waypoint."""
        return self.arriving[self.ids.index(vid)]


def slot_plan(mission: Mission) -> SlotPlan:
    """Slots for every vehicle at every waypoint (ValueError from a bad formation)."""
    phases = formation_phases(mission)
    pts = route_points_ned(mission)
    arr_yaw, dep_yaw = arrival_headings(mission), departure_headings(mission)
    ph_a, ph_l = phase_per_waypoint(mission)
    n, w = len(mission.ids), len(pts)
    arriving = np.zeros((n, w, 3))
    leaving = np.zeros((n, w, 3))
    for j in range(w):
        arriving[:, j] = body_to_world(pts[j], float(arr_yaw[j]), phases[ph_a[j]].offsets)
        leaving[:, j] = body_to_world(pts[j], float(dep_yaw[j]), phases[ph_l[j]].offsets)
    return SlotPlan(list(mission.ids), pts, arriving, leaving, ph_a, ph_l, phases)
