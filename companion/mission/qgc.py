"""QGroundControl ``.plan`` files <-> missions.

Import: draw a route (and fence, rally points) in QGroundControl, fly it as a formation: the
plan's waypoints become the leader's route, and ``vehicles`` copies of the airframe are placed
in formation at home. Items a formation cannot fly (survey and other complex items, terrain
frames, camera commands, ...) are reported one by one instead of being silently dropped.

Export: one plan per vehicle, its own slot waypoints (``items.py``), for inspection in QGC.

Plan JSON (QGC's documented format): fileType "Plan", version 1, groundStation, mission
{version 2, firmwareType 12 (PX4), vehicleType, cruiseSpeed, hoverSpeed, plannedHomePosition
[lat, lon, alt AMSL], items}, geoFence {version 2, polygons, circles}, rallyPoints {version 2,
points [[lat, lon, alt]]}. A SimpleItem's params are [p1, p2, p3, p4, lat, lon, alt] with NaN
written as null.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from companion.core.geodesy import GeoOrigin
from companion.dialect import mavlink
from companion.guidance.formation import body_to_world, shape_offsets

from . import items as it
from .bounded import BoundError, Limits, load_json, read_bounded
from .schema import Mission

FIRMWARE_PX4 = 12
MAV_TYPE_FIXED_WING = 1
MAV_TYPE_QUADROTOR = 2
MULTICOPTER_TYPES = {2, 3, 4, 13, 14, 15}  # quad, coax, heli, hexa, octo, tri
FIXED_WING_TYPES = {1, 19, 20, 21, 22, 23, 24, 25}  # plane and VTOL planes
FRAME_GLOBAL = 0
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_TERRAIN_ALT = 10
ALTITUDE_MODE_RELATIVE = 1


class PlanError(ValueError):
    """A plan that cannot become a mission; ``problems`` lists each as 'where: what'."""

    def __init__(self, path: str, problems: list[str]) -> None:
        self.path = path
        self.problems = problems
        super().__init__(f"{path}: " + "; ".join(problems))


def _cmd_name(cmd: int) -> str:
    e = mavlink.enums["MAV_CMD"].get(cmd)
    return e.name if e is not None else f"command {cmd}"


def _num(v: Any) -> float:
    """A plan number (null = NaN)."""
    if v is None:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise TypeError(f"expected a number, got {v!r}")
    return float(v)


def _json_num(v: float) -> float | int | None:
    if math.isnan(v):
        return None
    return int(v) if float(v).is_integer() and abs(v) < 1e15 else float(v)


# --- export ---------------------------------------------------------------------------------


def _simple_item(item, jump_id: int) -> dict[str, Any]:
    coord = item.frame in (it.FRAME_GLOBAL_RELATIVE_ALT_INT, it.FRAME_GLOBAL_INT)
    p1 = item.param1
    if item.command == it.CMD_DO_JUMP:
        p1 = p1 + 1  # plans name jump targets by doJumpId (seq + 1), MAVLink by seq
    lat = item.x * 1e-7 if coord else 0.0
    lon = item.y * 1e-7 if coord else 0.0
    out: dict[str, Any] = {"type": "SimpleItem", "autoContinue": bool(item.autocontinue)}
    if coord:
        out.update({"AMSLAltAboveTerrain": None, "Altitude": _json_num(item.z)})
        out["AltitudeMode"] = ALTITUDE_MODE_RELATIVE
    out.update(
        {
            "command": item.command,
            "doJumpId": jump_id,
            "frame": FRAME_GLOBAL_RELATIVE_ALT if coord else item.frame,
            "params": [
                _json_num(p1),
                _json_num(item.param2),
                _json_num(item.param3),
                _json_num(item.param4),
                round(lat, 7),
                round(lon, 7),
                _json_num(item.z),
            ],
        }
    )
    return out


def _fence_json(mission: Mission) -> dict[str, Any]:
    geo = mission.origin.geo()
    polys: list[dict[str, Any]] = []
    circles: list[dict[str, Any]] = []

    def ll(ne) -> list[float]:
        lat, lon, _ = geo.to_int7((ne[0], ne[1], 0.0))
        return [lat * 1e-7, lon * 1e-7]

    fence = mission.geofence
    if fence is not None:
        for inclusion, zones in ((True, fence.inclusion), (False, fence.exclusion)):
            for z in zones:
                if z.polygon is not None:
                    polys.append(
                        {
                            "inclusion": inclusion,
                            "polygon": [[round(a, 7) for a in ll(p)] for p in z.polygon],
                            "version": 1,
                        }
                    )
                elif z.circle is not None:
                    c = [round(a, 7) for a in ll(z.circle.center)]
                    circles.append(
                        {
                            "circle": {"center": c, "radius": z.circle.radius},
                            "inclusion": inclusion,
                            "version": 1,
                        }
                    )
    return {"circles": circles, "polygons": polys, "version": 2}


def export_plan(mission: Mission, vehicle_id: int) -> dict[str, Any]:
    """One vehicle's part of the mission as a QGC plan (JSON-ready dict)."""
    veh = mission.vehicle(vehicle_id)
    vi = it.vehicle_items(mission, vehicle_id)
    geo = mission.origin.geo()
    home_lat, home_lon, home_alt = geo.to_geodetic(np.array([veh.start[0], veh.start[1], 0.0]))
    fixed_wing = veh.airframe == "fixed_wing"
    rally = [[round(r.x * 1e-7, 7), round(r.y * 1e-7, 7), _json_num(r.z)] for r in vi.rally]
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "formation-companion",
        "mission": {
            "version": 2,
            "firmwareType": FIRMWARE_PX4,
            "vehicleType": MAV_TYPE_FIXED_WING if fixed_wing else MAV_TYPE_QUADROTOR,
            "cruiseSpeed": mission.route.speed,
            "hoverSpeed": mission.route.speed,
            "globalPlanAltitudeMode": ALTITUDE_MODE_RELATIVE,
            "plannedHomePosition": [
                round(float(home_lat), 7),
                round(float(home_lon), 7),
                float(home_alt),
            ],
            "items": [_simple_item(x, k + 1) for k, x in enumerate(vi.mission)],
        },
        "geoFence": _fence_json(mission),
        "rallyPoints": {"points": rally, "version": 2},
    }


def export_plans(mission: Mission, out_dir: str | Path) -> list[Path]:
    """Write ``<name>-vehicle<id>.plan`` for every vehicle; returns the paths."""
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    paths = []
    for vid in mission.ids:
        p = d / f"{mission.name}-vehicle{vid}.plan"
        p.write_text(json.dumps(export_plan(mission, vid), indent=4) + "\n")
        paths.append(p)
    return paths


# --- import ---------------------------------------------------------------------------------


@dataclass
class ImportOptions:
    vehicles: int = 3
    shape: str = "wedge"
    spacing: float = 5.0
    law: str | None = None  # default: vvf for multicopters, vgr for fixed-wing
    name: str | None = None
    skip_unsupported: bool = False


@dataclass
class ImportResult:
    data: dict[str, Any]  # the mission as YAML-ready data
    warnings: list[str] = field(default_factory=list)


def _dropped(
    warnings: list[str], where: str, cmd: int, params: dict[int, tuple[float, float]]
) -> None:
    """Warn for each plan param the mission cannot keep (export writes the default back)."""
    for k, (value, default) in params.items():
        same = (math.isnan(value) and math.isnan(default)) or value == default
        if not same:
            shown = "NaN" if math.isnan(default) else f"{default:g}"
            warnings.append(
                f"{where}: {_cmd_name(cmd)} param{k} = {value:g} is not kept (exported as {shown})"
            )


def _need(cond: bool, problems: list[str], where: str, what: str) -> bool:
    if not cond:
        problems.append(f"{where}: {what}")
    return cond


def _r(v: float, nd: int = 3) -> float:
    out = round(float(v), nd)
    return 0.0 if out == 0 else out


def import_plan(
    plan: dict[str, Any], path: str = "<plan>", options: ImportOptions | None = None
) -> ImportResult:
    """A parsed .plan -> mission data; raises PlanError listing everything it cannot fly."""
    opt = options or ImportOptions()
    problems: list[str] = []
    warnings: list[str] = []
    if not isinstance(plan, dict):
        raise PlanError(path, ["the file is not a QGroundControl plan (JSON object expected)"])
    _need(plan.get("fileType") == "Plan", problems, "fileType", 'must be "Plan"')
    if plan.get("version") != 1:
        warnings.append(f"version: plan file version {plan.get('version')!r}, expected 1")
    mis = plan.get("mission")
    if not isinstance(mis, dict):
        raise PlanError(path, problems + ["mission: missing (a plan needs a mission object)"])
    fw = mis.get("firmwareType")
    if fw != FIRMWARE_PX4:
        warnings.append(f"mission.firmwareType: {fw!r} is not PX4 (12); converting anyway")
    vt = mis.get("vehicleType", MAV_TYPE_QUADROTOR)
    if not isinstance(vt, int) or isinstance(vt, bool):  # a list here was a TypeError (fuzz)
        _need(False, problems, "mission.vehicleType", f"must be a MAV_TYPE number, got {vt!r}")
        vt = MAV_TYPE_QUADROTOR
    if vt in FIXED_WING_TYPES:
        airframe = "fixed_wing"
    else:
        airframe = "multicopter"
        if vt not in MULTICOPTER_TYPES:
            warnings.append(f"mission.vehicleType: MAV_TYPE {vt!r} treated as a multicopter")
    home = mis.get("plannedHomePosition")
    if not (
        isinstance(home, list) and len(home) == 3 and all(isinstance(a, int | float) for a in home)
    ):
        raise PlanError(
            path, problems + ["mission.plannedHomePosition: must be [lat, lon, alt AMSL]"]
        )
    origin = GeoOrigin(float(home[0]), float(home[1]), float(home[2]))
    cruise = mis.get("hoverSpeed" if airframe == "multicopter" else "cruiseSpeed")
    speed = float(cruise) if isinstance(cruise, int | float) and cruise > 0 else 5.0
    raw_items = mis.get("items")
    if not isinstance(raw_items, list):
        raise PlanError(path, problems + ["mission.items: must be a list"])

    def ned_of(where: str, frame: int, lat: float, lon: float, alt: float) -> np.ndarray | None:
        if frame in (FRAME_GLOBAL_RELATIVE_ALT, it.FRAME_GLOBAL_RELATIVE_ALT_INT):
            up = alt
        elif frame in (FRAME_GLOBAL, it.FRAME_GLOBAL_INT):
            up = alt - origin.alt_m
        elif frame == FRAME_GLOBAL_TERRAIN_ALT or frame == 11:
            problems.append(
                f"{where}: altitude above terrain (frame {frame}) cannot be flown in formation; "
                "use altitude relative to home"
            )
            return None
        else:
            problems.append(f"{where}: frame {frame} has no position a formation can fly")
            return None
        p = origin.to_ned(lat, lon, origin.alt_m).reshape(3)
        p[2] = -up
        return p

    takeoff_alt: float | None = None
    waypoints: list[dict[str, Any]] = []
    pending_speed: float | None = None
    route_speed = speed
    end_action = "hold"
    ended_at: int | None = None
    loop = False
    jump_targets: dict[int, int] = {}  # doJumpId -> waypoint index that follows it

    for k, raw in enumerate(raw_items):
        where = f"mission.items[{k}]"
        if not isinstance(raw, dict):
            problems.append(f"{where}: not an item object")
            continue
        kind = raw.get("type")
        if kind == "ComplexItem":
            ctype = raw.get("complexItemType", "complex item")
            problems.append(
                f"{where}: a QGroundControl {ctype} pattern cannot be flown as a formation; "
                "replace it with plain waypoints"
            )
            continue
        if kind != "SimpleItem":
            problems.append(f"{where}: unknown item type {kind!r}")
            continue
        try:
            cmd = int(raw["command"])
            frame = int(raw.get("frame", FRAME_GLOBAL_RELATIVE_ALT))
            params = [_num(v) for v in raw["params"]]
            if len(params) != 7:
                raise ValueError(f"params must hold 7 numbers, got {len(params)}")
        except (KeyError, TypeError, ValueError) as exc:
            problems.append(f"{where}: malformed SimpleItem ({exc})")
            continue
        jid = raw.get("doJumpId")
        if isinstance(jid, int):
            jump_targets[jid] = len(waypoints)
        if ended_at is not None:
            warnings.append(
                f"{where}: {_cmd_name(cmd)} after the mission's end at item {ended_at} is ignored"
            )
            continue
        p1, p2, p3, _p4, lat, lon, alt = params
        if cmd == it.CMD_NAV_TAKEOFF:
            if takeoff_alt is not None or waypoints:
                problems.append(f"{where}: a second takeoff cannot be flown")
                continue
            takeoff_alt = alt if frame != FRAME_GLOBAL else alt - origin.alt_m
            continue
        if cmd == it.CMD_DO_CHANGE_SPEED:
            if math.isfinite(p2) and p2 > 0:
                if waypoints:
                    pending_speed = p2
                else:
                    route_speed = p2
            continue
        if cmd in (it.CMD_NAV_WAYPOINT, it.CMD_NAV_LOITER_TIME, it.CMD_NAV_LOITER_UNLIM):
            p = ned_of(where, frame, lat, lon, alt)
            if p is None:
                continue
            wp: dict[str, Any] = {"pos": [_r(p[0], 2), _r(p[1], 2), _r(-p[2], 2)]}
            if pending_speed is not None:
                wp["speed"] = pending_speed
                pending_speed = None
            if cmd == it.CMD_NAV_WAYPOINT:
                if math.isfinite(p1) and p1 > 0:
                    wp["hold"] = p1
                if math.isfinite(p2) and p2 > 0:
                    wp["acceptance_radius"] = p2  # 0: PX4's NAV_ACC_RAD, exported as 0 again
                _dropped(warnings, where, cmd, {3: (p3, 0.0), 4: (params[3], math.nan)})
            elif cmd == it.CMD_NAV_LOITER_TIME:
                # stays a LOITER_TIME item, radius 0 (PX4's default) included
                if math.isfinite(p1) and p1 > 0:
                    wp["hold"] = p1
                wp["loiter_radius"] = abs(p3) if math.isfinite(p3) else 0.0
                if math.isfinite(p3) and p3 < 0:
                    warnings.append(
                        f"{where}: LOITER_TIME counter-clockwise (radius {p3:g}) becomes clockwise"
                    )
                _dropped(warnings, where, cmd, {2: (p2, 0.0), 4: (params[3], 0.0)})
            else:  # loiter unlimited: the route ends here, holding
                end_action, ended_at = "hold", k
            waypoints.append(wp)
            continue
        if cmd == it.CMD_NAV_LAND:
            end_action, ended_at = "land", k
            if math.isfinite(lat) and math.isfinite(lon) and (lat != 0.0 or lon != 0.0):
                p = origin.to_ned(lat, lon, origin.alt_m).reshape(3)
                last = waypoints[-1]["pos"] if waypoints else None
                if last is None or math.hypot(p[0] - last[0], p[1] - last[1]) > 1.0:
                    up = last[2] if last is not None else (takeoff_alt or 10.0)
                    waypoints.append({"pos": [_r(p[0], 2), _r(p[1], 2), up]})
            continue
        if cmd == it.CMD_NAV_RETURN_TO_LAUNCH:
            end_action, ended_at = "rtl", k
            continue
        if cmd == it.CMD_DO_JUMP:
            target = jump_targets.get(int(p1)) if math.isfinite(p1) else None
            if target == 0 and waypoints:
                loop = True
                if p2 < 10:
                    warnings.append(
                        f"{where}: DO_JUMP repeats {p2:g} times; the formation loops until "
                        "the mission's duration ends"
                    )
                continue
            problems.append(f"{where}: DO_JUMP to a point other than the first waypoint")
            continue
        msg = f"{where}: {_cmd_name(cmd)} cannot be flown by the formation"
        if opt.skip_unsupported:
            warnings.append(msg + " (skipped)")
        else:
            problems.append(msg)

    if not waypoints:
        problems.append("mission.items: the plan has no waypoints to fly")
    fence = _import_fence(plan.get("geoFence"), origin, problems)
    rally = _import_rally(plan.get("rallyPoints"), origin, problems)
    if problems:
        raise PlanError(path, problems)

    n = max(1, int(opt.vehicles))
    heading = 0.0
    if waypoints:
        dn, de = waypoints[0]["pos"][0], waypoints[0]["pos"][1]
        if math.hypot(dn, de) > 1e-6:
            heading = math.atan2(de, dn)
    offs = shape_offsets(opt.shape, n, opt.spacing, leader_in_formation=True)
    starts = body_to_world(np.zeros(3), heading, offs)
    law = opt.law or ("vgr" if airframe == "fixed_wing" else "vvf")
    vehicles = []
    for i in range(n):
        v: dict[str, Any] = {"id": i + 1, "role": "leader" if i == 0 else "follower"}
        if airframe != "multicopter":
            v["airframe"] = airframe
        v["start"] = [_r(starts[i, 0]), _r(starts[i, 1]), 0.0]
        v["start_heading"] = _r(math.degrees(heading), 1)
        vehicles.append(v)
    name = opt.name or Path(path).stem or "imported"
    data: dict[str, Any] = {
        "name": name,
        "description": f"Imported from QGroundControl plan {Path(path).name}",
        "origin": {"lat": origin.lat_deg, "lon": origin.lon_deg, "alt": origin.alt_m},
        "vehicles": vehicles,
        "formation": {"leader": 1, "shape": opt.shape, "spacing": opt.spacing},
        "route": {"speed": route_speed, "waypoints": waypoints, "loop": loop},
    }
    if fence is not None:
        data["geofence"] = fence
    data["guidance"] = {"law": law}
    if rally:
        data["rally_points"] = rally
    if takeoff_alt is not None and takeoff_alt > 0:
        data["takeoff_altitude"] = _r(takeoff_alt)
    data["end_action"] = end_action
    if not loop:
        data["route"].pop("loop")
    return ImportResult(data, warnings)


def _import_fence(raw: Any, origin: GeoOrigin, problems: list[str]) -> dict[str, Any] | None:
    if raw is None:
        return None
    if not isinstance(raw, dict):
        problems.append("geoFence: must be an object")
        return None
    inc: list[dict[str, Any]] = []
    exc: list[dict[str, Any]] = []

    def ne(lat: Any, lon: Any) -> list[float]:
        p = origin.to_ned(float(lat), float(lon), origin.alt_m).reshape(3)
        return [_r(p[0], 2), _r(p[1], 2)]

    for k, poly in enumerate(raw.get("polygons") or []):
        where = f"geoFence.polygons[{k}]"
        try:
            pts = [ne(a, b) for a, b in poly["polygon"]]
        except (KeyError, TypeError, ValueError):
            problems.append(f"{where}: needs 'polygon': [[lat, lon], ...]")
            continue
        if len(pts) < 3:
            problems.append(f"{where}: a fence polygon needs at least 3 vertices, got {len(pts)}")
            continue
        (inc if poly.get("inclusion", True) else exc).append({"polygon": pts})
    for k, circ in enumerate(raw.get("circles") or []):
        where = f"geoFence.circles[{k}]"
        try:
            c = circ["circle"]
            center = ne(*c["center"])
            radius = float(c["radius"])
        except (KeyError, TypeError, ValueError):
            problems.append(f"{where}: needs 'circle': {{'center': [lat, lon], 'radius': m}}")
            continue
        if not radius > 0:
            problems.append(f"{where}: radius must be > 0 m, got {radius:g}")
            continue
        zone = {"circle": {"center": center, "radius": radius}}
        (inc if circ.get("inclusion", True) else exc).append(zone)
    if not inc and not exc:
        return None
    out: dict[str, Any] = {}
    if inc:
        out["inclusion"] = inc
    if exc:
        out["exclusion"] = exc
    return out


def _import_rally(raw: Any, origin: GeoOrigin, problems: list[str]) -> list[list[float]]:
    if raw is None:
        return []
    out = []
    pts = raw.get("points") if isinstance(raw, dict) else None
    for k, p in enumerate(pts or []):
        try:
            lat, lon, alt = (float(a) for a in p)
        except (TypeError, ValueError):
            problems.append(f"rallyPoints.points[{k}]: must be [lat, lon, alt]")
            continue
        q = origin.to_ned(lat, lon, origin.alt_m).reshape(3)
        out.append([_r(q[0], 2), _r(q[1], 2), _r(alt, 2)])
    return out


def read_plan(path: str | Path, limits: Limits | None = None) -> dict[str, Any]:
    """Parse a .plan file within ``limits`` (size, nesting): PlanError otherwise."""
    p = Path(path)
    limits = limits or Limits.from_env()
    try:
        return load_json(read_bounded(p, limits), limits)
    except OSError as exc:
        raise PlanError(str(p), [f"cannot read file: {exc.strerror}"]) from None
    except BoundError as exc:
        raise PlanError(str(p), [str(exc)]) from None
    except (ValueError, UnicodeDecodeError) as exc:  # JSONDecodeError, over-long integers
        raise PlanError(str(p), [f"not a JSON plan file: {exc}"]) from None
