"""A mission's per-vehicle MAVLink items: mission, geofence and rally lists, as PX4 takes them.

Each vehicle flies its own slot along the leader's route: a follower's waypoints are the route
waypoints moved by its slot offset in the route's heading (``slots.py``), so an autopilot alone,
without the companion, flies the formation's shape along straight legs.

Frames (PX4's mavlink_mission.cpp): navigation items in MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (6),
heights relative to home, which we take to be the origin's height (``origin.alt`` = the ground
the vehicles start on); DO_CHANGE_SPEED, DO_JUMP and RTL in MAV_FRAME_MISSION (2); fence
vertices and circles in MAV_FRAME_GLOBAL_INT (5, their altitude is ignored); rally points in 6.
Exactly one item has current=1: the first mission item.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from companion.core.mission_item import (
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
    MissionItem,
)

from .schema import Mission, neu_to_ned
from .slots import slot_plan

FRAME_GLOBAL_INT = 5
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT_INT = 6

CMD_NAV_WAYPOINT = 16
CMD_NAV_LOITER_UNLIM = 17
CMD_NAV_LOITER_TIME = 19
CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_NAV_LAND = 21
CMD_NAV_TAKEOFF = 22
CMD_DO_JUMP = 177
CMD_DO_CHANGE_SPEED = 178
CMD_FENCE_POLYGON_INCLUSION = 5001
CMD_FENCE_POLYGON_EXCLUSION = 5002
CMD_FENCE_CIRCLE_INCLUSION = 5003
CMD_FENCE_CIRCLE_EXCLUSION = 5004
CMD_NAV_RALLY_POINT = 5100

SPEED_AIRSPEED = 0.0
SPEED_GROUNDSPEED = 1.0
LOOP_REPEATS = 1000  # DO_JUMP has no "forever"; a looping route repeats this many times

NAN = math.nan


@dataclass(frozen=True)
class VehicleItems:
    """Everything one vehicle is sent: its mission, the (shared) fence and rally points."""

    vehicle_id: int
    mission: list[MissionItem]
    fence: list[MissionItem] = field(default_factory=list)
    rally: list[MissionItem] = field(default_factory=list)

    def lists(self) -> dict[int, list[MissionItem]]:
        """mission_type -> items, for the transfer client."""
        return {
            MISSION_TYPE_MISSION: self.mission,
            MISSION_TYPE_FENCE: self.fence,
            MISSION_TYPE_RALLY: self.rally,
        }


def _global(mission: Mission, ned: np.ndarray) -> tuple[int, int, float]:
    """NED -> (lat degE7, lon degE7, height above the origin m)."""
    lat, lon, _ = mission.origin.geo().to_int7(ned)
    return lat, lon, float(-ned[2]) + 0.0  # no -0.0 in item dumps


def _renumber(items: list[MissionItem], mission_type: int) -> list[MissionItem]:
    out = []
    for i, it in enumerate(items):
        out.append(
            MissionItem(
                seq=i,
                frame=it.frame,
                command=it.command,
                current=1 if (i == 0 and mission_type == MISSION_TYPE_MISSION) else 0,
                autocontinue=it.autocontinue,
                param1=it.param1,
                param2=it.param2,
                param3=it.param3,
                param4=it.param4,
                x=it.x,
                y=it.y,
                z=it.z,
                mission_type=mission_type,
            )
        )
    return out


def mission_items(mission: Mission, vehicle_id: int) -> list[MissionItem]:
    """The vehicle's MAVLink mission: takeoff, its slot waypoints, speed changes, end action."""
    veh = mission.vehicle(vehicle_id)
    plan = slot_plan(mission)
    own = plan.of(vehicle_id)
    fixed_wing = veh.airframe == "fixed_wing"
    speed_type = SPEED_AIRSPEED if fixed_wing else SPEED_GROUNDSPEED

    def nav(cmd: int, ned, p1=0.0, p2=0.0, p3=0.0, p4=NAN) -> MissionItem:
        lat, lon, up = _global(mission, np.asarray(ned, dtype=float))
        return MissionItem(
            0, FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1, p1, p2, p3, p4, lat, lon, up
        )

    def speed(v: float) -> MissionItem:
        # p1 speed type, p2 speed m/s, p3 throttle (-1: no change), p4 0 = absolute
        return MissionItem(0, FRAME_MISSION, CMD_DO_CHANGE_SPEED, 0, 1, speed_type, v, -1.0, 0.0)

    items: list[MissionItem] = []
    start = neu_to_ned(veh.start)[0]
    climb = start.copy()
    climb[2] = -mission.takeoff_altitude
    # p1 minimum pitch (fixed-wing), p4 yaw (NaN: keep heading)
    items.append(nav(CMD_NAV_TAKEOFF, climb, p1=15.0 if fixed_wing else 0.0))
    items.append(speed(mission.route.speed))
    current_speed = mission.route.speed
    first_wp_seq = None
    for j, w in enumerate(mission.route.waypoints):
        if w.speed is not None and not math.isclose(w.speed, current_speed):
            items.append(speed(w.speed))
            current_speed = w.speed
        if first_wp_seq is None:
            first_wp_seq = len(items)
        if w.loiter_radius is not None:
            # p1 time s, p2 heading required (0), p3 radius m (positive: clockwise), p4 xtrack
            items.append(nav(CMD_NAV_LOITER_TIME, own[j], p1=w.hold, p3=w.loiter_radius, p4=0.0))
        else:
            # p1 hold s, p2 acceptance radius m (0: PX4's NAV_ACC_RAD: only a radius the
            # mission wrote is sent), p3 pass radius (0: through), p4 yaw (NaN)
            acc = w.acceptance_radius if "acceptance_radius" in w.model_fields_set else 0.0
            items.append(nav(CMD_NAV_WAYPOINT, own[j], p1=w.hold, p2=acc))
    if mission.route.loop and first_wp_seq is not None:
        items.append(
            MissionItem(
                0, FRAME_MISSION, CMD_DO_JUMP, 0, 1, float(first_wp_seq), float(LOOP_REPEATS)
            )
        )
    last = own[-1] if len(own) else climb
    if mission.end_action == "land":
        ground = np.array([last[0], last[1], 0.0])
        # p1 abort altitude (0: default), p2 precision land mode (0: off), p4 yaw
        items.append(nav(CMD_NAV_LAND, ground))
    elif mission.end_action == "rtl":
        items.append(MissionItem(0, FRAME_MISSION, CMD_NAV_RETURN_TO_LAUNCH, 0, 1))
    else:  # hold: loiter at the last slot until told otherwise
        items.append(nav(CMD_NAV_LOITER_UNLIM, last, p3=0.0))
    return _renumber(items, MISSION_TYPE_MISSION)


def fence_items(mission: Mission) -> list[MissionItem]:
    """Geofence items (mission_type 1): polygons as vertex runs (p1 = count), circles p1 = r."""
    fence = mission.geofence
    if fence is None:
        return []
    geo = mission.origin.geo()
    items: list[MissionItem] = []
    for zones, poly_cmd, circ_cmd in (
        (fence.inclusion, CMD_FENCE_POLYGON_INCLUSION, CMD_FENCE_CIRCLE_INCLUSION),
        (fence.exclusion, CMD_FENCE_POLYGON_EXCLUSION, CMD_FENCE_CIRCLE_EXCLUSION),
    ):
        for z in zones:
            if z.polygon is not None:
                n = len(z.polygon)
                for ne in z.polygon:
                    lat, lon, _ = geo.to_int7((ne[0], ne[1], 0.0))
                    # p2: inclusion group (PX4 ignores it; 0 for every polygon)
                    items.append(
                        MissionItem(
                            0, FRAME_GLOBAL_INT, poly_cmd, 0, 1, float(n), 0.0, x=lat, y=lon
                        )
                    )
            elif z.circle is not None:
                c = z.circle.center
                lat, lon, _ = geo.to_int7((c[0], c[1], 0.0))
                items.append(
                    MissionItem(
                        0, FRAME_GLOBAL_INT, circ_cmd, 0, 1, float(z.circle.radius), x=lat, y=lon
                    )
                )
    return _renumber(items, MISSION_TYPE_FENCE)


def rally_items(mission: Mission) -> list[MissionItem]:
    """Rally points (mission_type 2), heights relative to home."""
    items = []
    for p in mission.rally_points:
        lat, lon, up = _global(mission, neu_to_ned(p)[0])
        items.append(
            MissionItem(
                0, FRAME_GLOBAL_RELATIVE_ALT_INT, CMD_NAV_RALLY_POINT, 0, 1, x=lat, y=lon, z=up
            )
        )
    return _renumber(items, MISSION_TYPE_RALLY)


def vehicle_items(mission: Mission, vehicle_id: int) -> VehicleItems:
    return VehicleItems(
        vehicle_id, mission_items(mission, vehicle_id), fence_items(mission), rally_items(mission)
    )


def all_vehicle_items(mission: Mission) -> dict[int, VehicleItems]:
    """vehicle id -> its items, for every mission vehicle."""
    fence, rally = fence_items(mission), rally_items(mission)
    return {v: VehicleItems(v, mission_items(mission, v), fence, rally) for v in mission.ids}
