"""Flight checks on a schema-valid mission: can this actually be flown safely?

Types and units are the loader's job; here every waypoint and formation slot is checked against
the geofence, the obstacles and the altitude limits, speeds against the airframe, slot spacing
against ``safety.min_separation``, and the guidance law and its parameters against the law
registry. Every problem is reported (not only the first) with its line, in a pilot's words.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from companion.core.dynamics import FixedWingModel, MulticopterModel
from companion.guidance import GuidanceError, law_class
from companion.guidance.base import Obstacles
from companion.guidance.formation import body_to_world, min_slot_separation, topology
from companion.link.url import ConnectionStringError, parse_url

from .loader import MissionError, load_mission
from .problems import LineIndex, Loc, Problem, Severity, loc_to_field
from .runtime import INF_TOP, obstacles_ned, offsets_for
from .schema import Cylinder, Mission, PolygonObstacle, Sphere, neu_to_ned
from .slots import SlotPlan, arrival_times, route_start_heading, route_start_ned, slot_plan

AIRFRAME_MODELS = {"multicopter": MulticopterModel, "fixed_wing": FixedWingModel}
SPARE_SPEED = 0.85  # route speeds above this fraction of the top speed leave no room to catch up
TOPOLOGIES = ("all_to_all", "bidirectional_leader_follower", "leader_follower", "ring", "graph")


class _Report:
    """Collects problems with lines looked up from the YAML text."""

    def __init__(self, path: str, lines: LineIndex) -> None:
        self.path, self.lines = path, lines
        self.items: list[Problem] = []
        self._seen: set[tuple[str, str]] = set()

    def add(self, loc: Loc, message: str, severity: Severity = "error") -> None:
        field = loc_to_field(loc)
        if (field, message) in self._seen:
            return
        self._seen.add((field, message))
        self.items.append(Problem(self.path, self.lines.line(loc), field, message, severity))

    def warn(self, loc: Loc, message: str) -> None:
        self.add(loc, message, "warning")


# --- geometry ---------------------------------------------------------------------------


def _zone_obstacles(zones) -> tuple[Obstacles, list[str]]:
    """Fence zones as 2-D obstacles (signed distance: negative inside) and their kinds."""
    cyl_c, cyl_r, prisms = [], [], []
    for z in zones:
        if z.circle is not None:
            cyl_c.append(z.circle.center)
            cyl_r.append(z.circle.radius)
    for z in zones:
        if z.polygon is not None:
            prisms.append(np.array(z.polygon, dtype=float))
    # Obstacles.nearest orders cylinders before prisms: keep the index map the same way
    order = [i for i, z in enumerate(zones) if z.circle is not None] + [
        i for i, z in enumerate(zones) if z.polygon is not None
    ]
    kinds = ["circle" if zones[i].circle is not None else "polygon" for i in order]
    obs = Obstacles(
        cyl_centers=np.array(cyl_c, dtype=float).reshape(-1, 2),
        cyl_radii=np.array(cyl_r, dtype=float),
        cyl_top_down=np.full(len(cyl_r), INF_TOP),
        prisms=prisms,
        prism_top_down=[INF_TOP] * len(prisms),
    )
    return obs, [f"{k} geofence.{{kind}}[{i}]" for k, i in zip(kinds, order, strict=True)]


def _zone_dist(zones, pts: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """(P, Z) signed horizontal distances to each zone (negative inside), zone labels."""
    if not zones:
        return np.zeros((len(pts), 0)), []
    obs, labels = _zone_obstacles(zones)
    flat = np.array(pts, dtype=float).reshape(-1, 3).copy()
    flat[:, 2] = 0.0  # fences are 2-D
    d, _, _ = obs.nearest(flat)
    return d, labels


def _obstacle_labels(mission: Mission) -> list[tuple[int, str]]:
    """Mission obstacle indices in the order ``Obstacles.nearest`` reports them."""
    obs = list(enumerate(mission.obstacles))
    order = (
        [(i, "sphere") for i, o in obs if isinstance(o, Sphere)]
        + [(i, "cylinder") for i, o in obs if isinstance(o, Cylinder)]
        + [(i, "polygon") for i, o in obs if isinstance(o, PolygonObstacle)]
    )
    return order


@dataclasses.dataclass
class _Point:
    loc: Loc
    who: str  # "waypoint", "vehicle 2's formation slot (wedge, formation)", ...
    ned: np.ndarray
    airborne: bool = True


class _Checker:
    def __init__(self, mission: Mission, report: _Report) -> None:
        self.m = mission
        self.r = report
        self.obstacles = obstacles_ned(mission)
        self.obs_labels = _obstacle_labels(mission)

    # --- points: fence, obstacles, altitude ---------------------------------------------

    def points(self, pts: list[_Point]) -> None:
        if not pts:
            return
        ned = np.array([p.ned for p in pts], dtype=float)
        fence = self.m.geofence
        if fence is not None:
            d_in, lab_in = _zone_dist(fence.inclusion, ned)
            d_ex, lab_ex = _zone_dist(fence.exclusion, ned)
            for k, p in enumerate(pts):
                if d_in.shape[1] and not np.any(d_in[k] <= 0.0):
                    z = int(np.argmin(d_in[k]))
                    name = lab_in[z].format(kind="inclusion")
                    self.r.add(
                        p.loc,
                        f"{p.who} is outside the geofence by {d_in[k, z]:.1f} m "
                        f"(nearest inclusion zone: {name})",
                    )
                for zx in np.flatnonzero(d_ex[k] < 0.0) if d_ex.shape[1] else []:
                    name = lab_ex[zx].format(kind="exclusion")
                    self.r.add(
                        p.loc,
                        f"{p.who} is inside the no-fly zone {name} by {-d_ex[k, zx]:.1f} m",
                    )
        if self.obstacles.count:
            dist, _, _ = self.obstacles.nearest(ned)
            for k, p in enumerate(pts):
                for col in np.flatnonzero(dist[k] < 0.0):
                    i, kind = self.obs_labels[col]
                    self.r.add(
                        p.loc,
                        f"{p.who} is inside obstacle obstacles[{i}] ({kind}) "
                        f"by {-dist[k, col]:.1f} m",
                    )
                near = (dist[k] >= 0.0) & (dist[k] < self.m.safety.collision_radius)
                for col in np.flatnonzero(near):
                    i, kind = self.obs_labels[col]
                    self.r.warn(
                        p.loc,
                        f"{p.who} is only {dist[k, col]:.1f} m from obstacle obstacles[{i}] "
                        f"({kind}), closer than safety.collision_radius "
                        f"{self.m.safety.collision_radius:g} m",
                    )
        for p in pts:
            up = -float(p.ned[2])
            if up < -1e-6:
                self.r.add(p.loc, f"{p.who} is {-up:.1f} m below the ground (the origin height)")
                continue
            if not p.airborne or fence is None:
                continue
            if fence.max_alt is not None and up > fence.max_alt + 1e-6:
                self.r.add(
                    p.loc,
                    f"{p.who} is at {up:.1f} m, above the geofence max_alt {fence.max_alt:g} m "
                    "(heights are metres above the origin)",
                )
            if fence.min_alt is not None and up < fence.min_alt - 1e-6:
                self.r.add(
                    p.loc,
                    f"{p.who} is at {up:.1f} m, below the geofence min_alt {fence.min_alt:g} m",
                )

    # --- individual checks ----------------------------------------------------------------

    def connections(self) -> None:
        for i, v in enumerate(self.m.vehicles):
            if v.connection is None:
                continue
            try:
                parse_url(v.connection)
            except ConnectionStringError as exc:
                self.r.add(("vehicles", i, "connection"), str(exc))

    def legs(self, plan: SlotPlan) -> None:
        """Warn where a straight leg of the route leaves the fence between two good waypoints
        (a concave fence, or a no-fly zone between them): a vehicle flying it straight breaches."""
        fence = self.m.geofence
        if fence is None or len(plan.route) == 0:
            return
        pts = [route_start_ned(self.m)] if self.m.leader_id() is None else []
        pts += list(plan.route)
        for j in range(1, len(pts)):
            a, b = pts[j - 1], pts[j]
            n = int(min(200, max(2, np.linalg.norm(b - a) / 1.0)))
            samples = a + (b - a) * np.linspace(0.0, 1.0, n)[:, None]
            d_in, _ = _zone_dist(fence.inclusion, samples)
            d_ex, _ = _zone_dist(fence.exclusion, samples)
            outside = np.zeros(len(samples), dtype=bool)
            if d_in.shape[1]:
                outside |= ~np.any(d_in <= 0.0, axis=1)
            if d_ex.shape[1]:
                outside |= np.any(d_ex < 0.0, axis=1)
            ends_ok = not outside[0] and not outside[-1]
            if ends_ok and outside.any():
                k = len(plan.route) - len(pts) + j
                frm = f"waypoint {k - 1}" if k >= 1 else "the route start"
                self.r.warn(
                    ("route", "waypoints", k, "pos"),
                    f"the straight leg from {frm} to waypoint {k} leaves the geofence "
                    "(a concave fence or a no-fly zone in between): add a waypoint around it",
                )

    def vehicles(self) -> None:
        m = self.m
        pts = []
        for i, v in enumerate(m.vehicles):
            ned = neu_to_ned(v.start)[0]
            airborne = v.start[2] > 0.5
            pts.append(_Point(("vehicles", i, "start"), f"vehicle {v.id}'s start", ned, airborne))
            if v.goal is not None:
                pts.append(
                    _Point(("vehicles", i, "goal"), f"vehicle {v.id}'s goal", neu_to_ned(v.goal)[0])
                )
        self.points(pts)
        starts = m.start_ned()
        d, a, b = min_slot_separation(starts)
        if d < m.safety.collision_radius:
            self.r.add(
                ("vehicles", b, "start"),
                f"vehicles {m.vehicles[a].id} and {m.vehicles[b].id} start {d:.1f} m apart, "
                f"closer than safety.collision_radius {m.safety.collision_radius:g} m",
            )
        leader = m.leader_id()
        if leader is not None and leader not in m.ids:
            self.r.add(
                ("formation", "leader"),
                f"leader {leader} is not one of the mission's vehicles {m.ids}",
            )
        for i, v in enumerate(m.vehicles):
            if v.role == "leader" and v.id != leader:
                self.r.warn(
                    ("vehicles", i, "role"),
                    f"vehicle {v.id} says role 'leader' but formation.leader is {m.formation.leader!r}",
                )

    def route(self, plan: SlotPlan | None) -> None:
        m = self.m
        wps = m.route.waypoints
        if not wps and not m.formation.changes and not any(v.goal is not None for v in m.vehicles):
            self.r.warn(
                ("route", "waypoints"),
                "no route waypoints and no vehicle goals: the guidance law must bring its own targets",
            )
        if m.route.start is not None and m.leader_id() is not None:
            self.r.warn(
                ("route", "start"), "ignored: the route starts at the leader vehicle's position"
            )
        if plan is None:
            return
        pts = [
            _Point(("route", "waypoints", j, "pos"), f"waypoint {j}", plan.route[j])
            for j in range(len(wps))
        ]
        if m.leader_id() is None:
            # a virtual leader's formation is already in place at the route's start; with no
            # waypoints every formation (changes by time) is flown about that point
            start = route_start_ned(m)
            yaw = route_start_heading(m)
            loc: Loc = ("route", "start") if m.route.start is not None else ("formation",)
            if m.route.start is not None:
                pts.append(_Point(loc, "the route start", start))
            phases = plan.phases if not wps else plan.phases[:1]
            for ph in phases:
                slots = body_to_world(start, yaw, ph.offsets)
                for vi, vid in enumerate(plan.ids):
                    pts.append(
                        _Point(
                            ph.loc if not wps else loc,
                            f"vehicle {vid}'s slot in the {ph.label} about the route start",
                            slots[vi],
                        )
                    )
        leader = m.leader_id()
        for vi, vid in enumerate(plan.ids):
            if vid == leader:
                continue
            for j in range(len(wps)):
                for arr, k_ph in ((True, plan.phase_arriving[j]), (False, plan.phase_leaving[j])):
                    pos = plan.arriving[vi, j] if arr else plan.leaving[vi, j]
                    label = plan.phases[k_ph].label
                    pts.append(
                        _Point(
                            ("route", "waypoints", j, "pos"),
                            f"vehicle {vid}'s slot in the {label} at waypoint {j}",
                            pos,
                        )
                    )
        self.points(pts)
        rally = [
            _Point(("rally_points", i), f"rally point {i}", neu_to_ned(p)[0], False)
            for i, p in enumerate(m.rally_points)
        ]
        self.points(rally)
        t_end = float(arrival_times(m)[-1]) + wps[-1].hold if wps else 0.0
        if t_end > m.duration and m.reference is None:  # a paper's window is deliberate
            self.r.warn(
                ("duration",),
                f"the route needs about {t_end:.0f} s at the requested speeds, "
                f"longer than duration {m.duration:g} s",
            )

    def altitudes(self) -> None:
        m, fence = self.m, self.m.geofence
        if fence is None:
            return
        if (
            fence.min_alt is not None
            and fence.max_alt is not None
            and fence.min_alt >= fence.max_alt
        ):
            self.r.add(
                ("geofence", "min_alt"),
                f"min_alt {fence.min_alt:g} m must be below max_alt {fence.max_alt:g} m",
            )
        if fence.max_alt is not None and m.takeoff_altitude > fence.max_alt:
            self.r.add(
                ("takeoff_altitude",),
                f"takeoff at {m.takeoff_altitude:g} m is above the geofence max_alt "
                f"{fence.max_alt:g} m",
            )
        if fence.min_alt is not None and m.takeoff_altitude < fence.min_alt:
            self.r.add(
                ("takeoff_altitude",),
                f"takeoff at {m.takeoff_altitude:g} m is below the geofence min_alt "
                f"{fence.min_alt:g} m",
            )

    def formation(self) -> SlotPlan | None:
        m = self.m
        f = m.formation
        if f.topology not in TOPOLOGIES:
            self.r.add(
                ("formation", "topology"),
                f"unknown topology {f.topology!r}; use one of {', '.join(TOPOLOGIES)}",
            )
        else:
            try:
                topology(f.topology, len(m.ids), edges=[])
            except GuidanceError as exc:
                self.r.add(("formation", "topology"), str(exc))
        n_wp = len(m.route.waypoints)
        for k, c in enumerate(f.changes):
            if c.at_waypoint is not None and c.at_waypoint >= n_wp:
                self.r.add(
                    ("formation", "changes", k, "at_waypoint"),
                    f"waypoint {c.at_waypoint} does not exist (the route has {n_wp}: "
                    f"0..{n_wp - 1})",
                )
            if c.at_time is not None and c.at_time > m.duration:
                self.r.warn(
                    ("formation", "changes", k, "at_time"),
                    f"at {c.at_time:g} s, after the end of the mission (duration {m.duration:g} s)",
                )
        # each formation on its own, so a bad change does not hide the others' checks
        ok = True
        specs: list[tuple[Loc, str, float, dict | None, bool]] = [
            (("formation",), f.shape, f.spacing, f.offsets, f.allow_overlap)
        ]
        shape, spacing = f.shape, f.spacing
        for k, c in enumerate(f.changes):
            shape, spacing = c.shape or shape, c.spacing or spacing
            specs.append((("formation", "changes", k), shape, spacing, c.offsets, c.allow_overlap))
        leader = m.leader_id()
        if leader is not None and leader not in m.ids:
            return None  # reported by vehicles(); the slots cannot be placed without it
        for loc, shp, sp, over, overlap_ok in specs:
            try:
                off = offsets_for(m, shp, sp, over).copy()
            except (ValueError, GuidanceError) as exc:
                ok = False
                field = "offsets" if "offset" in str(exc) else "shape"
                self.r.add((*loc, field), _strip_prefix(str(exc)))
                continue
            if leader is not None and leader in m.ids:
                off[m.ids.index(leader)] = 0.0
            d, a, b = min_slot_separation(off)
            if d < m.safety.min_separation:
                msg = (
                    f"the slots of vehicles {m.ids[a]} and {m.ids[b]} are {d:.1f} m apart in "
                    f"this {shp} formation, less than safety.min_separation "
                    f"{m.safety.min_separation:g} m"
                )
                field_loc = (*loc, "offsets" if over else "spacing")
                # a paper's experiment may command overlapping slots on purpose (to test
                # avoidance); so may any mission that says so with allow_overlap
                if overlap_ok or m.reference is not None:
                    why = "allow_overlap" if overlap_ok else "a paper reproduction (reference:)"
                    self.r.warn(field_loc, f"{msg}; accepted as {why}")
                else:
                    self.r.add(field_loc, f"{msg} (set allow_overlap: true if intended)")
            elif d < (kept := _filter_keep_out(m)):
                self.r.warn(
                    (*loc, "offsets" if over else "spacing"),
                    f"the slots of vehicles {m.ids[a]} and {m.ids[b]} are {d:.1f} m apart in "
                    f"this {shp} formation, inside the separation filter's keep-out "
                    f"{kept:g} m (safety.filter): the filter will hold them farther apart",
                )
        if not ok or (leader is not None and leader not in m.ids):
            return None
        return slot_plan(m)

    def speeds(self) -> None:
        m = self.m
        airframes = sorted({v.airframe for v in m.vehicles})
        models = {}
        for af, over in m.dynamics.items():
            if af not in AIRFRAME_MODELS:
                self.r.add(
                    ("dynamics", af),
                    f"unknown airframe {af!r}; use {' or '.join(AIRFRAME_MODELS)}",
                )
                continue
            known = {f.name for f in dataclasses.fields(AIRFRAME_MODELS[af])}
            for name in over:
                if name not in known:
                    self.r.add(
                        ("dynamics", af, name),
                        f"{af} has no dynamics parameter {name!r}; known: {', '.join(sorted(known))}",
                    )
        for af in airframes:
            cls = AIRFRAME_MODELS[af]
            known = {f.name for f in dataclasses.fields(cls)}
            over = {k: v for k, v in m.dynamics.get(af, {}).items() if k in known}
            models[af] = cls(**over)
        # the route's cruise speed only matters if there is a route to fly (planners use goals)
        requested: list[tuple[Loc, float]] = (
            [(("route", "speed"), m.route.speed)] if m.route.waypoints else []
        )
        requested += [
            (("route", "waypoints", j, "speed"), w.speed)
            for j, w in enumerate(m.route.waypoints)
            if w.speed is not None
        ]
        for loc, v in requested:
            for af, model in models.items():
                if isinstance(model, MulticopterModel) and v > model.max_xy_speed + 1e-9:
                    kmh = v / 3.6 <= model.max_xy_speed and v >= 2 * model.max_xy_speed
                    hint = " (speeds are m/s, not km/h)" if kmh else ""
                    self.r.add(
                        loc,
                        f"{v:g} m/s is faster than a {af} can fly "
                        f"(max_xy_speed {model.max_xy_speed:g} m/s, PX4 MPC_XY_VEL_MAX){hint}",
                    )
                if isinstance(model, FixedWingModel):
                    if v > model.v_max + 1e-9:
                        self.r.add(
                            loc,
                            f"{v:g} m/s is faster than the fixed-wing's v_max {model.v_max:g} m/s",
                        )
                    if v < model.v_min - 1e-9:
                        self.r.add(
                            loc,
                            f"{v:g} m/s is below the fixed-wing's stall-safe v_min "
                            f"{model.v_min:g} m/s",
                        )
            if m.safety.max_speed_xy is not None and v > m.safety.max_speed_xy + 1e-9:
                self.r.add(
                    loc, f"{v:g} m/s is above safety.max_speed_xy {m.safety.max_speed_xy:g} m/s"
                )
            top = min(
                (
                    mdl.max_xy_speed if isinstance(mdl, MulticopterModel) else mdl.v_max
                    for mdl in models.values()
                ),
                default=math.inf,
            )
            if len(m.vehicles) > 1 and SPARE_SPEED * top < v <= top:
                self.r.warn(
                    loc,
                    f"{v:g} m/s leaves the followers little spare speed (the airframe's top is "
                    f"{top:g} m/s): an outside slot in a turn, or a follower catching up, needs "
                    "more than the route speed",
                )
        for i, veh in enumerate(m.vehicles):
            model = models.get(veh.airframe)
            if isinstance(model, FixedWingModel) and veh.start_speed > model.v_max + 1e-9:
                self.r.add(
                    ("vehicles", i, "start_speed"),
                    f"{veh.start_speed:g} m/s is above the fixed-wing's v_max {model.v_max:g} m/s",
                )
        s = m.safety
        mc = models.get("multicopter")
        if isinstance(mc, MulticopterModel):
            for name, lim in (
                ("max_speed_up", mc.max_up_speed),
                ("max_speed_down", mc.max_down_speed),
                ("max_speed_xy", mc.max_xy_speed),
            ):
                val = getattr(s, name)
                if val is not None and val > lim + 1e-9:
                    self.r.warn(
                        ("safety", name),
                        f"{val:g} m/s is more than a multicopter can do ({lim:g} m/s); "
                        "the airframe limit applies",
                    )

    def safety(self) -> None:
        s = self.m.safety
        if s.warning_radius < s.collision_radius:
            self.r.add(
                ("safety", "warning_radius"),
                f"{s.warning_radius:g} m must not be smaller than collision_radius "
                f"{s.collision_radius:g} m",
            )
        if s.min_separation < s.collision_radius:
            self.r.warn(
                ("safety", "min_separation"),
                f"{s.min_separation:g} m is smaller than collision_radius {s.collision_radius:g} "
                "m: formation slots would count as collisions",
            )

    def guidance(self) -> None:
        g = self.m.guidance
        try:
            cls = law_class(g.law)
        except GuidanceError as exc:
            self.r.add(("guidance", "law"), str(exc))
            return
        except (ImportError, AttributeError) as exc:
            self.r.warn(
                ("guidance", "law"),
                f"law {g.law!r} is not available in this build ({exc}); "
                "its parameters were not checked",
            )
            return
        try:
            cls.parse_params(dict(g.params))
        except GuidanceError as exc:
            located = False
            params_cls = getattr(cls, "Params", None)
            if params_cls is not None:
                from pydantic import ValidationError

                try:
                    params_cls(**dict(g.params))
                except ValidationError as ve:
                    for e in ve.errors():
                        name = str(e["loc"][0]) if e["loc"] else ""
                        if name in g.params or e["type"] == "extra_forbidden":
                            msg = (
                                f"law {g.law!r} has no parameter {name!r}"
                                if e["type"] == "extra_forbidden"
                                else f"law {g.law!r}: {e['msg']}, got {e.get('input')!r}"
                            )
                            self.r.add(("guidance", "params", name), msg)
                            located = True
                except Exception:  # noqa: BLE001 - only used to find lines
                    pass
            if not located:
                self.r.add(("guidance", "params"), str(exc))
        except (TypeError, ValueError) as exc:
            self.r.add(("guidance", "params"), f"law {g.law!r} rejects its parameters: {exc}")


def _strip_prefix(msg: str) -> str:
    return msg[len("formation: ") :] if msg.startswith("formation: ") else msg


def validate_mission(mission: Mission, path: str | Path | None = None) -> list[Problem]:
    """Flight checks; ``path`` (the mission's file) gives the problems their line numbers."""
    p = str(path) if path is not None else "<mission>"
    lines = LineIndex(None)
    if path is not None:
        try:
            lines = LineIndex.from_text(Path(path).read_text())
        except (OSError, UnicodeDecodeError):
            pass
    return check(mission, p, lines)


def check(mission: Mission, path: str, lines: LineIndex) -> list[Problem]:
    """All flight checks with an explicit line index (for text not on disk)."""
    rep = _Report(path, lines)
    c = _Checker(mission, rep)

    def guarded(name: str, fn: Callable[[], object]) -> object:
        # a bug in one check must not hide the others' findings (nor pass the mission)
        try:
            return fn()
        except Exception as exc:  # noqa: BLE001
            rep.add((), f"internal error while checking {name}: {type(exc).__name__}: {exc}")
            return None

    for name, fn in (
        ("safety", c.safety),
        ("vehicles", c.vehicles),
        ("altitudes", c.altitudes),
        ("connections", c.connections),
    ):
        guarded(name, fn)
    plan = guarded("formation", c.formation)
    plan = plan if isinstance(plan, SlotPlan) else None
    guarded("route", lambda: c.route(plan))
    if plan is not None:
        guarded("route legs", lambda: c.legs(plan))
    guarded("speeds", c.speeds)
    guarded("guidance", c.guidance)
    return rep.items


def _filter_keep_out(m: Mission) -> float:
    """The distance the separation filter keeps between two multicopters (0 when it is off)."""
    f = m.safety.filter
    if not f.enabled or not any(v.airframe == "multicopter" for v in m.vehicles):
        return 0.0
    keep = f.keep_out if f.keep_out is not None else m.safety.warning_radius
    return keep + 2.0 * f.position_noise


def check_file(path: str | Path) -> tuple[Mission | None, list[Problem]]:
    """Schema then flight checks for a file; (mission if schema-valid, every problem)."""
    try:
        mission = load_mission(path)
    except MissionError as exc:
        return None, list(exc.details)
    return mission, validate_mission(mission, path)


def errors(problems: Iterable[Problem]) -> list[Problem]:
    return [p for p in problems if p.is_error]
