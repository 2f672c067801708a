"""What the page draws besides the vehicles: the mission's geometry, slots, progress, separation.

The mission is read with ``companion.mission`` (loader, slot phases, obstacles) so the page
shows exactly the geometry the agents fly. Slots and progress are watch's *estimate* from the
wire (the leader's position and heading, waypoints reached within their acceptance radius):
the agents' own slots are not on the GCS link.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from companion.guidance.formation import body_to_world
from companion.mission.schema import FenceZone, Mission, PolygonObstacle, Sphere
from companion.mission.slots import formation_phases, route_points_ned, route_start_ned
from companion.watch.model import FleetModel

FAR_FROM_ORIGIN_M = 2000.0  # a vehicle this far from the mission's origin: wrong mission?


def _zone(z: FenceZone) -> dict[str, Any]:
    if z.circle is not None:
        return {"circle": [z.circle.center[0], z.circle.center[1], z.circle.radius]}
    return {"polygon": [list(p) for p in z.polygon or []]}


def mission_json(m: Mission) -> dict[str, Any]:
    """The static layer: fence, no-fly zones, obstacles, route and waypoints (north/east m)."""
    obstacles: list[dict[str, Any]] = []
    for o in m.obstacles:
        if isinstance(o, Sphere):
            obstacles.append({"circle": [o.center[0], o.center[1], o.radius], "kind": "sphere"})
        elif isinstance(o, PolygonObstacle):
            obstacles.append({"polygon": [list(v) for v in o.vertices], "kind": "prism"})
        else:
            obstacles.append({"circle": [o.center[0], o.center[1], o.radius], "kind": "cylinder"})
    g = m.geofence
    start = route_start_ned(m)
    return {
        "name": m.name,
        "ids": m.ids,
        "leader": m.leader_id(),
        "route": [[float(start[0]), float(start[1]), float(-start[2])]]
        + [list(w.pos) for w in m.route.waypoints],
        "waypoints": [
            {"pos": list(w.pos), "r": w.acceptance_radius, "hold": w.hold}
            for w in m.route.waypoints
        ],  # fmt: skip
        "fence": None
        if g is None
        else {
            "inclusion": [_zone(z) for z in g.inclusion],
            "exclusion": [_zone(z) for z in g.exclusion],
            "min_alt": g.min_alt,
            "max_alt": g.max_alt,
            "action": g.action,
        },  # fmt: skip
        "obstacles": obstacles,
        "warning_radius": m.safety.warning_radius,
        "collision_radius": m.safety.collision_radius,
        "takeoff_altitude": m.takeoff_altitude,
    }


@dataclass
class Separation:
    """Pairs inside the warning radius now, the closest pair now, and the minimum so far."""

    warning_radius: float = 3.0
    collision_radius: float = 1.0
    min_m: float = math.inf
    min_t: float = math.nan
    min_pair: tuple[int, int] | None = None
    now_m: float = math.nan
    pairs: list[tuple[int, int, float]] = field(default_factory=list)

    def update(self, ids: list[int], pos: np.ndarray, t: float) -> None:
        ok = np.all(np.isfinite(pos), axis=1) if len(ids) else np.zeros(0, bool)
        idx = np.flatnonzero(ok)
        self.pairs = []
        self.now_m = math.nan
        if len(idx) < 2:
            return
        p = pos[idx]
        d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
        iu, ju = np.triu_indices(len(idx), 1)
        dd = d[iu, ju]
        k = int(np.argmin(dd))
        self.now_m = float(dd[k])
        if self.now_m < self.min_m:
            self.min_m, self.min_t = self.now_m, t
            self.min_pair = (ids[idx[iu[k]]], ids[idx[ju[k]]])
        close = np.flatnonzero(dd < self.warning_radius)
        self.pairs = [(ids[idx[iu[c]]], ids[idx[ju[c]]], float(dd[c])) for c in close]

    def json(self, t0: float = 0.0) -> dict[str, Any]:
        def r(x: float) -> float | None:
            return round(x, 2) if math.isfinite(x) else None

        return {
            "now": r(self.now_m), "min": r(self.min_m), "min_t": r(self.min_t - t0),
            "min_pair": list(self.min_pair) if self.min_pair else None,
            "pairs": [[a, b, round(d, 2), "collision" if d < self.collision_radius else "warning"]
                      for a, b, d in self.pairs],
        }  # fmt: skip


class MissionTracker:
    """Route progress and estimated slots from the leader as seen on the wire."""

    def __init__(self, mission: Mission) -> None:
        self.m = mission
        self.leader = mission.leader_id()
        self.phases = formation_phases(mission)
        self.points = route_points_ned(mission)
        self.radii = [w.acceptance_radius for w in mission.route.waypoints]
        legs = np.diff(np.vstack([route_start_ned(mission), self.points]), axis=0)
        self.leg_len = np.linalg.norm(legs, axis=1) if len(legs) else np.zeros(0)
        self.reached = 0  # waypoints the leader has reached
        self.heading = math.radians(
            mission.vehicle(self.leader).start_heading if self.leader in mission.ids else 0.0
        )
        self.warnings: dict[str, str] = {}

    def reset(self) -> None:
        self.reached = 0
        self.warnings.clear()

    def _phase_index(self, t_form: float) -> int:
        k = 0
        for j, c in enumerate(self.m.formation.changes):
            if c.at_waypoint is not None and self.reached > c.at_waypoint:
                k = j + 1
            elif c.at_time is not None and math.isfinite(t_form) and t_form >= c.at_time:
                k = j + 1
        return k

    def update(self, fleet: FleetModel, now: float) -> None:
        ids = self.m.ids
        for sid, v in fleet.vehicles.items():
            if sid not in ids:
                self.warnings[f"id{sid}"] = (
                    f"vehicle {sid} is heard but is not in mission {self.m.name!r} "
                    f"(its ids are {ids}): shown without a slot"
                )
            elif np.all(np.isfinite(v.pos)) and math.hypot(v.pos[0], v.pos[1]) > FAR_FROM_ORIGIN_M:
                self.warnings[f"far{sid}"] = (
                    f"vehicle {sid} is {math.hypot(v.pos[0], v.pos[1]) / 1000:.1f} km from mission "
                    f"{self.m.name!r}'s origin: is this the fleet's mission?"
                )
        lead = fleet.vehicles.get(self.leader) if self.leader is not None else None
        if lead is None or not np.all(np.isfinite(lead.pos)):
            return
        while self.reached < len(self.points):
            if np.linalg.norm(lead.pos - self.points[self.reached]) > self.radii[self.reached]:
                break
            self.reached += 1
        speed = math.hypot(lead.vel[0], lead.vel[1])
        if speed > 0.5:
            self.heading = math.atan2(lead.vel[1], lead.vel[0])
        elif math.isfinite(lead.yaw):
            self.heading = lead.yaw
        if lead.mode != "OFFBOARD":
            for sid in ids:
                if sid in fleet.vehicles:
                    fleet.vehicles[sid].slot = None
            return
        phase = self.phases[self._phase_index(now - lead.t_offboard)]
        slots = body_to_world(lead.pos, self.heading, phase.offsets)
        for k, sid in enumerate(ids):
            if sid in fleet.vehicles and sid != self.leader:
                fleet.vehicles[sid].slot = slots[k]

    def progress_json(self, fleet: FleetModel) -> dict[str, Any]:
        total = float(self.leg_len.sum())
        done = float(self.leg_len[: self.reached].sum())
        lead = fleet.vehicles.get(self.leader) if self.leader is not None else None
        if self.reached < len(self.points) and lead is not None and np.all(np.isfinite(lead.pos)):
            left = float(np.linalg.norm(lead.pos - self.points[self.reached]))
            done += max(0.0, float(self.leg_len[self.reached]) - left)
        return {
            "reached": self.reached,
            "waypoints": len(self.points),
            "fraction": round(done / total, 3) if total > 0 else None,
        }
