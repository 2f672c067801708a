"""Turns a Mission plus the vehicles' current states into the law's FormationState.

Shared by the lockstep simulator and the live agent so both fly a mission the same way:
the leader's waypoint progression, the virtual leader's motion along the route, formation
changes (by time or by waypoint), obstacles and geofence walls in NED, priorities and health.
Pure numpy and time passed in; it keeps only the route progress between calls.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from companion.guidance import FormationState, GuidanceLaw, Obstacles, make_law
from companion.guidance.fence_walls import fence_walls_from_geofence
from companion.guidance.formation import body_to_world, shape_offsets

from .schema import Cylinder, Mission, PolygonObstacle, Sphere, fru_to_frd, neu_to_ned

INF_TOP = -1e9  # NED z of an unbounded top


def obstacles_ned(mission: Mission) -> Obstacles:
    sph = [o for o in mission.obstacles if isinstance(o, Sphere)]
    cyl = [o for o in mission.obstacles if isinstance(o, Cylinder)]
    pol = [o for o in mission.obstacles if isinstance(o, PolygonObstacle)]
    return Obstacles(
        sphere_centers=neu_to_ned([o.center for o in sph]) if sph else np.zeros((0, 3)),
        sphere_radii=np.array([o.radius for o in sph], dtype=float),
        sphere_vel=neu_to_ned([o.velocity for o in sph]) if sph else np.zeros((0, 3)),
        cyl_centers=np.array([o.center for o in cyl], dtype=float).reshape(-1, 2),
        cyl_radii=np.array([o.radius for o in cyl], dtype=float),
        cyl_top_down=np.array([-o.top if o.top is not None else INF_TOP for o in cyl], dtype=float),
        cyl_threat=np.array([o.threat for o in cyl], dtype=float),
        prisms=[np.array(o.vertices, dtype=float) for o in pol],
        prism_top_down=[-o.top if o.top is not None else INF_TOP for o in pol],
    )


def offsets_for(mission: Mission, shape: str, spacing: float, overrides) -> np.ndarray:
    """Body-frame slot offsets (N, 3) FRD for every mission vehicle, in mission order."""
    ids = mission.ids
    leader = mission.leader_id()
    n = len(ids)
    if shape == "custom":
        if not overrides:
            raise ValueError("formation shape 'custom' needs offsets for every vehicle")
        missing = [i for i in ids if i not in overrides and i != leader]
        if missing:
            raise ValueError(f"formation: custom offsets missing for vehicles {missing}")
        out = np.zeros((n, 3))
    else:
        # the leader takes slot 0; the others follow in mission order
        order = ([leader] if leader is not None else []) + [i for i in ids if i != leader]
        base = shape_offsets(shape, n, spacing, leader_in_formation=leader is not None)
        out = np.zeros((n, 3))
        for k, vid in enumerate(order):
            out[ids.index(vid)] = base[k]
    if overrides:
        for vid, off in overrides.items():
            if vid not in ids:
                raise ValueError(f"formation offsets name vehicle {vid}, not in the mission")
            out[ids.index(vid)] = fru_to_frd(off)[0]
    return out


@dataclass
class RouteProgress:
    index: int = 0
    hold_until: float | None = None
    done: bool = False
    vl_pos: np.ndarray | None = None  # virtual leader position
    vl_yaw: float = 0.0
    vl_speed: float = 0.0
    history: list[tuple[float, int]] = field(default_factory=list)


class MissionRuntime:
    """Per-run mission logic; call ``formation_state`` once per control tick, in time order."""

    def __init__(
        self,
        mission: Mission,
        law: str | None = None,
        params: dict | None = None,
        avoidance: bool | None = None,
    ) -> None:
        self.mission = mission
        self.ids = np.array(mission.ids, dtype=int)
        # id -> row (the first, as np.flatnonzero did), looked up per agent tick
        self._row = {int(i): k for k, i in reversed(list(enumerate(mission.ids)))}
        name = law or mission.guidance.law
        p = dict(mission.guidance.params) if law is None or law == mission.guidance.law else {}
        if params:
            p.update(params)
        if avoidance is not None:
            p["avoidance"] = avoidance
        self.law: GuidanceLaw = make_law(name, p)
        self.law_name = name
        self.obstacles = obstacles_ned(mission)
        # only a law that repels from the fence gets walls (the safety filter keeps every law in)
        self.fence_walls = (
            fence_walls_from_geofence(mission.geofence) if self.law.repels_fence_walls else None
        )
        self.leader_id = mission.leader_id()
        self.leader_row = (
            int(np.flatnonzero(self.ids == self.leader_id)[0]) if self.leader_id is not None else -1
        )
        f = mission.formation
        self.offsets = offsets_for(mission, f.shape, f.spacing, f.offsets)
        self._shape, self._spacing = f.shape, f.spacing
        self._pending = sorted(
            f.changes, key=lambda c: c.at_time if c.at_time is not None else math.inf
        )
        self.waypoints = (
            neu_to_ned([w.pos for w in mission.route.waypoints])
            if mission.route.waypoints
            else np.zeros((0, 3))
        )
        self.priority = np.array([v.priority for v in mission.vehicles], dtype=float)
        self.health = np.array([v.health for v in mission.vehicles], dtype=float)
        goals = [v.goal for v in mission.vehicles]
        self.goal = (
            neu_to_ned([g if g is not None else (math.nan,) * 3 for g in goals])
            if any(g is not None for g in goals)
            else None
        )
        self.progress = RouteProgress()
        self.change_log: list[tuple[float, str]] = []
        # fixed per mission, read every tick
        fixed_wing = any(v.airframe == "fixed_wing" for v in mission.vehicles)
        self._airframe = "fixed_wing" if fixed_wing else "multicopter"
        self._max_speed = mission.safety.max_speed_xy or (250.0 if fixed_wing else 12.0)
        self._all_rows = np.arange(len(self.ids))
        if self.leader_id is None:
            start = mission.route.start
            if start is None:
                start_ned = mission.start_ned().mean(axis=0)
            else:
                start_ned = neu_to_ned(start)[0]
            self.progress.vl_pos = start_ned
            self.progress.vl_yaw = math.radians(mission.route.start_heading)

    # --- route --------------------------------------------------------------------------

    def current_waypoint(self) -> np.ndarray | None:
        if len(self.waypoints) == 0:
            return None
        return self.waypoints[min(self.progress.index, len(self.waypoints) - 1)]

    def _wp_speed(self) -> float:
        speed = self.mission.route.speed
        for w in self.mission.route.waypoints[: self.progress.index + 1]:
            if w.speed is not None:
                speed = w.speed
        return speed

    def _advance_route(self, t: float, ref_pos: np.ndarray) -> None:
        pr = self.progress
        if pr.done or len(self.waypoints) == 0:
            return
        wp = self.mission.route.waypoints[pr.index]
        if pr.hold_until is not None:
            if t >= pr.hold_until:
                pr.hold_until = None
                self._next_waypoint(t)
            return
        gap = self.waypoints[pr.index] - ref_pos
        if math.sqrt(gap @ gap) <= wp.acceptance_radius:  # np.linalg.norm's own formula
            if wp.hold > 0:
                pr.hold_until = t + wp.hold
            else:
                self._next_waypoint(t)

    def _next_waypoint(self, t: float) -> None:
        pr = self.progress
        pr.history.append((t, pr.index))
        self._apply_changes(t, reached=pr.index)
        if pr.index + 1 < len(self.waypoints):
            pr.index += 1
        elif self.mission.route.loop:
            pr.index = 0
        else:
            pr.done = True

    def _step_virtual_leader(self, t: float, dt: float) -> None:
        pr = self.progress
        wp = self.current_waypoint()
        if wp is None or pr.done or pr.hold_until is not None:
            pr.vl_speed = 0.0
            return
        d = wp - pr.vl_pos
        dist = math.sqrt(d @ d)  # np.linalg.norm's own formula, without its overhead
        speed = self._wp_speed()
        step = min(speed * dt, dist)
        if dist > 1e-9:
            pr.vl_pos = pr.vl_pos + d / dist * step
            if np.hypot(d[0], d[1]) > 1e-6:
                pr.vl_yaw = math.atan2(d[1], d[0])
        pr.vl_speed = step / dt if dt > 0 else 0.0

    @property
    def route_done(self) -> bool:
        return self.progress.done or len(self.waypoints) == 0

    # --- formation changes --------------------------------------------------------------

    def _apply(self, t: float, change) -> None:
        shape = change.shape or self._shape
        spacing = change.spacing or self._spacing
        self.offsets = offsets_for(self.mission, shape, spacing, change.offsets)
        self._shape, self._spacing = shape, spacing
        self.change_log.append((t, shape))

    def _apply_changes(self, t: float, reached: int | None = None) -> None:
        keep = []
        for c in self._pending:
            if (c.at_time is not None and t >= c.at_time) or (
                reached is not None and c.at_waypoint is not None and c.at_waypoint == reached
            ):
                self._apply(t, c)
            else:
                keep.append(c)
        self._pending = keep

    # --- the snapshot ---------------------------------------------------------------------

    def start_state(self, dt: float) -> FormationState:
        """The formation as the mission declares it at t = 0 (every vehicle at its ``start``
        with ``start_speed`` along ``start_heading``), for ``GuidanceLaw.prepare``.

        Built on a copy of this runtime, so the run's own progress is left untouched.
        """
        probe = copy.deepcopy(self)
        heading = np.radians([v.start_heading for v in self.mission.vehicles])
        speed = np.array([v.start_speed for v in self.mission.vehicles], dtype=float)
        vel = np.column_stack(
            [speed * np.cos(heading), speed * np.sin(heading), np.zeros(len(speed))]
        )
        return probe.formation_state(0.0, dt, self.mission.start_ned(), vel)

    def formation_state(
        self,
        t: float,
        dt: float,
        pos: np.ndarray,
        vel: np.ndarray,
        ids: np.ndarray | None = None,
        age: np.ndarray | None = None,
    ) -> FormationState:
        """FormationState for vehicles ``ids`` (default: all mission vehicles, in order).

        ``pos``/``vel`` rows follow ``ids``. An agent passes itself plus its known neighbours.
        """
        if ids is None:  # the whole fleet in mission order (the simulator): no id lookup
            ids = self.ids
            rows = self._all_rows
        else:
            ids = np.asarray(ids, dtype=int)
            rows = np.array([self._row[int(i)] for i in ids], dtype=int)
        self._apply_changes(t)
        leader_rows: np.ndarray | list[int] = (
            np.flatnonzero(ids == self.leader_id) if self.leader_id is not None else []
        )
        if self.leader_id is not None and len(leader_rows):
            lr = int(leader_rows[0])
            ref_pos = np.asarray(pos[lr], dtype=float)
            ref_vel = np.asarray(vel[lr], dtype=float)
            self._advance_route(t, ref_pos)
            wp = self.current_waypoint()
            if np.hypot(ref_vel[0], ref_vel[1]) > 0.5:
                ref_yaw = math.atan2(ref_vel[1], ref_vel[0])
            elif wp is not None and np.hypot(*(wp - ref_pos)[:2]) > 1e-3:
                ref_yaw = math.atan2(wp[1] - ref_pos[1], wp[0] - ref_pos[0])
            else:
                ref_yaw = self.progress.vl_yaw
            self.progress.vl_yaw = ref_yaw
            leader = lr
        else:
            if self.leader_id is None:
                vl_pos = self.progress.vl_pos
                if vl_pos is None:  # __init__ places the virtual leader when the mission has none
                    raise RuntimeError("mission runtime: the virtual leader has no position")
                self._advance_route(t, vl_pos)
                self._step_virtual_leader(t, dt)
            ref_pos = self.progress.vl_pos if self.progress.vl_pos is not None else pos.mean(0)
            ref_yaw = self.progress.vl_yaw
            ref_vel = self.progress.vl_speed * np.array([math.cos(ref_yaw), math.sin(ref_yaw), 0.0])
            leader = -1
        offsets = self.offsets[rows]
        slots = body_to_world(ref_pos, ref_yaw, offsets)
        if leader >= 0:
            slots[leader] = ref_pos
        goal = self.goal[rows] if self.goal is not None else None
        return FormationState(
            t=t,
            dt=dt,
            ids=ids,
            pos=np.asarray(pos, dtype=float),
            vel=np.asarray(vel, dtype=float),
            slot_pos=slots,
            slot_offset=offsets,
            leader=leader,
            ref_pos=np.asarray(ref_pos, dtype=float),
            ref_vel=ref_vel,
            ref_yaw=ref_yaw,
            waypoint=self.current_waypoint(),
            goal=goal,
            priority=self.priority[rows],
            health=self.health[rows],
            age=age,
            obstacles=self.obstacles,
            fence_walls=self.fence_walls,
            airframe=self._airframe,
            max_speed=self._max_speed,
        )
