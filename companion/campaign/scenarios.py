"""Seeded scenario generator: law x formation x template x faults, reproducible by id.

Scenario ``k`` of a SPEC draws from its own generator seeded by ``(spec.seed, k)``, so it is
the same whatever the scenario count, the worker it lands on or the order it runs in. A
scenario turns into an ordinary mission document (``mission_dict``) validated by the mission
schema: the campaign flies missions, not a private format.

Templates (all multicopter, virtual leader, inside a circular fence):
- ``route``: the formation flies 2-4 random waypoints inside the fence;
- ``crossing``: the formation flies one straight leg through the fence centre and back (a
  head-on swap of its own slots at the turn);
- ``head_on``: two groups, one row ahead of the leader and one behind, fly a route; at a
  drawn time they swap rows, every vehicle straight at the one facing it (planner laws fly to
  the swapped slots at the route's end: their straight paths cross the same way);
- ``formation_change``: a route whose waypoints switch the shape (and stretch the spacing)
  once or twice on the way.
Template draws come after the shared ones and only in their own branch, so adding a template
never moves the scenarios of a SPEC that does not list it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .spec import CampaignError, CampaignSpec

ALTITUDE_M = 15.0  # m above the origin, the formation's cruise height
FENCE_USE = 0.55  # waypoints lie within this share of the fence radius
ROUTE_SHARE = 0.6  # the route is at most this share of what the cruise speed covers in the run

# Multicopter-scale parameters for laws whose defaults are sized for their paper's vehicles
# (vvf: demo.yaml's values; vgr, hvk: fixed-wing jets scaled down to metres and m/s; apf,
# iapf: a 1 m anti-collision distance for 1 m collision radius). These are campaign choices,
# not tuned: the campaign measures what each law does with them (docs/campaign.md).
# apf/iapf fly the mission's route leader (leader_mode "route"), as the other laws do: the
# paper's own force-driven leader ignores the route speed (damping 50 1/s against a unit
# attraction: it closes on a waypoint with a 50 s time constant), so no route sized to the
# drawn speed and duration could be finished, filter on or off.
LAW_PARAMS: dict[str, dict[str, Any]] = {
    "vvf": {"s1": 10.0, "sm": 30.0, "d_tmax": 5.0, "r_max": 5.0, "b1": 2.0, "b2": 2.0},
    "hvk": {
        "v_min": 1.0,
        "v_max": 6.0,
        "min_separation": 3.0,
        "conflict_radius": 6.0,
        "climb_speed": 1.5,
    },
    "vgr": {
        "v_min": 1.0,
        "v_max": 8.0,
        "delta": 10.0,
        "inner_ellipse": (8.0, 3.0),
        "outer_ellipse": (40.0, 12.0),
        "k_path": 0.075,
        "k_h": 0.15,
        "cross_track_sat": 5.0,
        "protect_radius": 3.0,
        "parallel_miss": 3.0,
        "risk_range": 50.0,
        "avoid_speed": 2.0,
        "avoid_vsep": 4.0,
        "morph_clearance": 2.5,
        "morph_min_separation": 5.0,
        "morph_lookahead": 120.0,
        "morph_behind": 12.0,
        "morph_lateral_range": 60.0,
        "morph_lateral_step": 1.0,
        "morph_long_step": 6.0,
    },
    "apf": {"d_safe": 1.0, "leader_mode": "route"},
    "iapf": {"d_safe": 1.0, "leader_mode": "route"},
}


@dataclass(frozen=True)
class Scenario:
    """One drawn scenario: everything needed to fly it again."""

    id: int
    seed: int
    campaign: str
    engine: str
    law: str
    shape: str
    template: str
    vehicles: int
    spacing_m: float
    speed: float
    duration_s: float
    fence_radius_m: float
    filter: bool
    waypoints: tuple[tuple[float, float], ...]
    faults: dict[str, dict[str, Any]] = field(default_factory=dict)
    formulation: str = "cbf"  # the filter's neighbour rows: cbf or orca
    # formation changes: (at_waypoint index, shape, spacing m); head_on: (-1, "swap", gap m)
    # with swap_at_s the swap's time after the formation starts
    changes: tuple[tuple[int, str, float], ...] = ()
    swap_at_s: float | None = None
    step_s: float = 0.02  # the agent engine's lockstep step (files exported before it: 0.02)

    def as_row(self) -> dict[str, Any]:
        """The drawn parameters as flat JSON columns (faults as 'fault_<kind>_<param>')."""
        row = {k: v for k, v in asdict(self).items() if k not in ("faults", "waypoints", "changes")}
        row["changes"] = ";".join(f"{i}:{sh}:{sp:g}" for i, sh, sp in self.changes) or None
        row["fault_kinds"] = ",".join(sorted(self.faults)) or "none"
        for kind, params in sorted(self.faults.items()):
            for name, value in sorted(params.items()):
                row[f"fault_{kind}_{name}"] = value
        return row


def scenario_seed(master: int, k: int) -> int:
    """A 63-bit seed for scenario k, independent of every other scenario's."""
    return int(
        np.random.SeedSequence([int(master) & (2**63 - 1), k]).generate_state(1, np.uint64)[0] >> 1
    )


def _u(rng: np.random.Generator, r: tuple[float, float], nd: int = 3) -> float:
    return round(float(rng.uniform(r[0], r[1])), nd) if r[1] > r[0] else float(r[0])


def _faults(spec: CampaignSpec, rng: np.random.Generator, n: int, dur: float) -> dict:
    """Each enabled fault kind is present with its probability; parameters from its ranges.
    Faults that hit one vehicle pick it among the N (id 1..N); times fall inside the run."""
    out: dict[str, dict[str, Any]] = {}
    for kind in type(spec.faults).model_fields:
        f = getattr(spec.faults, kind)
        present = rng.random() < f.probability  # always drawn: keeps the stream aligned
        if not present:
            continue
        params: dict[str, Any] = {}
        for name in type(f).model_fields:
            if name == "probability":
                continue
            params[name] = _u(rng, getattr(f, name))
        if "at_s" in params:
            params["at_s"] = min(params["at_s"], 0.8 * dur)
        if kind in ("dead_neighbour", "telemetry_freeze", "agent_killed"):
            params["vehicle"] = int(rng.integers(1, n + 1))
        if kind == "wind":
            params["direction_deg"] = round(float(rng.uniform(0.0, 360.0)), 1)
        out[kind] = params
    return out


Route2D = tuple[tuple[float, float], ...]  # (north, east) waypoints, m


def _fit_route(wps: Route2D, template: str, budget: float) -> Route2D:
    """Shrink the route about the fence centre until its length (from its start) is at most
    ``budget`` m, so it can be flown within the duration; a shorter route is kept as drawn."""
    pts = np.array(wps, dtype=float)
    start = pts[0] if template == "crossing" else np.zeros(2)
    legs = np.diff(np.vstack([start, pts]), axis=0)
    length = float(np.linalg.norm(legs, axis=1).sum())
    if length > budget > 0:
        pts *= budget / length
    return tuple((float(x), float(y)) for x, y in pts)


def draw(spec: CampaignSpec, k: int) -> Scenario:
    """Scenario k of the SPEC (0-based)."""
    seed = scenario_seed(spec.seed, k)
    rng = np.random.default_rng(seed)
    law = spec.laws[int(rng.integers(len(spec.laws)))]
    shape = spec.shapes[int(rng.integers(len(spec.shapes)))]
    template = spec.templates[int(rng.integers(len(spec.templates)))]
    n = int(rng.integers(spec.vehicles[0], spec.vehicles[1] + 1))
    spacing = _u(rng, spec.spacing_m, 2)
    speed = _u(rng, spec.speed, 2)
    dur = _u(rng, spec.duration_s, 1)
    reach = FENCE_USE * spec.fence_radius_m
    if template == "crossing":
        a = float(rng.uniform(0.0, 2 * math.pi))
        p = (reach * math.cos(a), reach * math.sin(a))
        wps: Route2D = ((p[0], p[1]), (-p[0], -p[1]))  # start at the first, through the centre
    else:
        m = int(rng.integers(2, 5))
        r = reach * np.sqrt(rng.uniform(0.2, 1.0, m))
        ang = rng.uniform(0.0, 2 * math.pi, m)
        wps = tuple(
            (float(x), float(y)) for x, y in zip(r * np.cos(ang), r * np.sin(ang), strict=True)
        )
    wps = _fit_route(wps, template, ROUTE_SHARE * speed * dur)
    wps = tuple((round(x, 2), round(y, 2)) for x, y in wps)
    faults = _faults(spec, rng, n, dur)
    changes: tuple[tuple[int, str, float], ...] = ()
    swap_at = None
    if template == "head_on":
        shape = "two_rows"
        changes = ((-1, "swap", round(spacing * float(rng.uniform(2.0, 4.0)), 2)),)
        swap_at = round(float(rng.uniform(0.15, 0.45)) * dur, 1)
    elif template == "formation_change":
        shapes = [x for x in spec.shapes if x != shape] or [shape]
        count = min(len(wps), int(rng.integers(1, 3)))
        picks = rng.integers(len(shapes), size=count)
        stretch = rng.uniform(1.0, 1.5, size=count)
        changes = tuple(
            (i, shapes[int(j)], round(spacing * float(f), 2))
            for i, (j, f) in enumerate(zip(picks, stretch, strict=True))
        )
    return Scenario(
        id=k,
        seed=seed,
        campaign=spec.name,
        engine=spec.engine,
        law=law,
        shape=shape,
        template=template,
        vehicles=n,
        spacing_m=spacing,
        speed=speed,
        duration_s=dur,
        fence_radius_m=spec.fence_radius_m,
        filter=spec.filter,
        formulation=spec.formulation,
        waypoints=wps,
        faults=faults,
        changes=changes,
        swap_at_s=swap_at,
        step_s=spec.step_s,
    )


def generate(spec: CampaignSpec) -> list[Scenario]:
    """Every scenario of the SPEC, in id order."""
    return [draw(spec, k) for k in range(spec.scenarios)]


def filter_supported() -> bool:
    """Does this build's mission schema know ``safety.filter``? (The safety filter of issue
    18 adds it; before that merge the key is unknown and a mission carrying it is refused.)"""
    from companion.mission.schema import Safety

    return "filter" in Safety.model_fields


def require_filter_setting(on: bool) -> None:
    """Refuse, before anything runs, a campaign that asks for the filter on a build without it.
    Filter off on such a build is what every mission flies anyway: it runs and says so."""
    if on and not filter_supported():
        raise CampaignError(
            "filter",
            [
                "filter: on, but this build's mission schema has no safety.filter (the safety "
                "filter is not merged yet); run with --filter off to fly the laws raw"
            ],
        )


def mission_dict(sc: Scenario) -> dict[str, Any]:
    """The scenario as a mission document (the schema of missions/*.yaml)."""
    n = sc.vehicles
    ids = list(range(1, n + 1))
    start = sc.waypoints[0] if sc.template == "crossing" else (0.0, 0.0)
    route = sc.waypoints[1:] if sc.template == "crossing" else sc.waypoints
    first = route[0]
    heading = math.degrees(math.atan2(first[1] - start[1], first[0] - start[0]))
    safety: dict[str, Any] = {
        "collision_radius": 1.0,
        "warning_radius": min(3.0, 0.6 * sc.spacing_m),
        "min_separation": min(3.5, 0.8 * sc.spacing_m),
        "max_speed_xy": 8.0,
    }
    if filter_supported():
        safety["filter"] = "on" if sc.filter else "off"
        if sc.filter and sc.formulation != "cbf":
            safety["filter"] = {"enabled": True, "formulation": sc.formulation}
    dead = sc.faults.get("dead_neighbour")
    vehicles = []
    for vid in ids:
        v: dict[str, Any] = {"id": vid, "priority": float(n + 1 - vid)}
        if dead is not None and dead["vehicle"] == vid:
            v["stalled_at"] = dead["at_s"]
        vehicles.append(v)
    doc: dict[str, Any] = {
        "name": f"{sc.campaign}_{sc.id:05d}",
        "description": f"campaign {sc.campaign!r} scenario {sc.id}: {sc.law}, {sc.shape}, "
        f"{sc.template}, faults {sorted(sc.faults) or 'none'}",
        "vehicles": vehicles,
        "formation": _formation(sc),
        "route": {
            "speed": sc.speed,
            "start": [start[0], start[1], ALTITUDE_M],
            "start_heading": round(heading, 2),
            "waypoints": [{"pos": [x, y, ALTITUDE_M], "acceptance_radius": 3.0} for x, y in route],
        },
        "geofence": {
            "inclusion": [{"circle": {"center": [0.0, 0.0], "radius": sc.fence_radius_m}}],
            "max_alt": 40.0,
        },
        "guidance": {"law": sc.law, "params": dict(LAW_PARAMS.get(sc.law, {}))},
        "safety": safety,
        "takeoff_altitude": ALTITUDE_M,
        "end_action": "hold",
        "duration": sc.duration_s,
        "seed": sc.seed % (2**31),
    }
    return doc


def two_rows(n: int, spacing: float, gap: float) -> dict[int, list[float]]:
    """head_on's slots: ids 1..ceil(n/2) in a row ``gap/2`` ahead of the leader, the rest a
    row as far behind, each behind-row vehicle right behind one ahead (same lateral place)."""
    front = (n + 1) // 2
    out: dict[int, list[float]] = {}
    for vid in range(1, n + 1):
        i = vid - 1 if vid <= front else vid - 1 - front
        fwd = gap / 2 if vid <= front else -gap / 2
        out[vid] = [fwd, round((i - (front - 1) / 2) * spacing, 3), 0.0]
    return out


def _formation(sc: Scenario) -> dict[str, Any]:
    base: dict[str, Any] = {"leader": "virtual", "shape": sc.shape, "spacing": sc.spacing_m}
    if sc.template == "head_on":
        gap = sc.changes[0][2]
        rows = two_rows(sc.vehicles, sc.spacing_m, gap)
        swapped = {vid: [-f, r, u] for vid, (f, r, u) in rows.items()}
        base.update(shape="custom", offsets=rows)
        base["changes"] = [{"at_time": sc.swap_at_s, "shape": "custom", "offsets": swapped}]
    elif sc.changes:
        base["changes"] = [
            {"at_waypoint": i, "shape": shape, "spacing": spacing}
            for i, shape, spacing in sc.changes
        ]
    return base


def _final_formation(doc: dict[str, Any]) -> dict[str, Any]:
    """The formation after its last change, with no changes (where planner laws fly to)."""
    f = dict(doc["formation"])
    for ch in f.pop("changes", []):
        f.update({k: v for k, v in ch.items() if k in ("shape", "spacing", "offsets")})
    return f


def build_mission(sc: Scenario):
    """The scenario's ``Mission``, vehicles starting in their slots at the route start: in the
    air for the ``sim`` engine (no take-off phase), below them on the ground for ``agent``."""
    from companion.mission.runtime import MissionRuntime
    from companion.mission.schema import Mission

    doc = mission_dict(sc)
    mission = Mission.model_validate(doc)
    start = mission.start_ned()
    slots = MissionRuntime(mission).formation_state(0.0, 0.05, start, np.zeros_like(start)).slot_pos
    final = Mission.model_validate({**doc, "formation": _final_formation(doc)})
    ends = MissionRuntime(final).formation_state(0.0, 0.05, start, np.zeros_like(start)).slot_pos
    # goals (planners fly to them): each vehicle's slot with the leader at the last waypoint
    end = np.array([*doc["route"]["waypoints"][-1]["pos"][:2], -ALTITUDE_M])
    shift = end - np.array([doc["route"]["start"][0], doc["route"]["start"][1], -ALTITUDE_M])
    for v, p, q in zip(doc["vehicles"], slots, ends, strict=True):
        up = 0.0 if sc.engine == "agent" else round(float(-p[2]), 3)  # agents take off
        v["start"] = [round(float(p[0]), 3), round(float(p[1]), 3), up]
        v["start_heading"] = doc["route"]["start_heading"]
        g = q + shift
        v["goal"] = [round(float(g[0]), 3), round(float(g[1]), 3), round(float(-g[2]), 3)]
    return Mission.model_validate(doc)
