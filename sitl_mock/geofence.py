"""Geofence zones from mission-protocol fence items, and a breach check in local NED.

PX4 geofences are 2-D zones (vertex altitudes are ignored) plus optional flat limits
GF_MAX_HOR_DIST / GF_MAX_VER_DIST about home. A vehicle is breached when it is outside every
inclusion zone (if any exists), inside any exclusion zone, or beyond a limit set > 0.

Polygon tests come from ``companion.core.geometry`` (the one implementation the product's
fence margins and the safety filter use too).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from companion.core.geodesy import GeoOrigin
from companion.core.geometry import Polygon
from companion.core.mission_item import MissionItem

# MAV_CMD / MAV_MISSION_RESULT / MAV_FRAME values used here (common.xml).
CMD_FENCE_RETURN_POINT = 5000
CMD_FENCE_POLYGON_INCLUSION = 5001
CMD_FENCE_POLYGON_EXCLUSION = 5002
CMD_FENCE_CIRCLE_INCLUSION = 5003
CMD_FENCE_CIRCLE_EXCLUSION = 5004
FENCE_COMMANDS = frozenset({5000, 5001, 5002, 5003, 5004})
GLOBAL_FRAMES = frozenset({0, 3, 5, 6})

ACK_ERROR = 1
ACK_UNSUPPORTED_FRAME = 2
ACK_UNSUPPORTED = 3
ACK_INVALID_PARAM1 = 6
# The ACK a polygon with fewer than 3 vertices gets. The project contract asks for
# INVALID_PARAM1; PX4's mavlink_mission.cpp answers MAV_MISSION_ERROR (1) for the same check.
FENCE_VERTEX_COUNT_ACK = ACK_INVALID_PARAM1


# --------------------------------------------------------------------------- validation


class FenceError(ValueError):
    """A malformed fence item list; ``ack`` is the MAV_MISSION_RESULT PX4 would answer."""

    def __init__(self, ack: int, seq: int, message: str) -> None:
        super().__init__(f"fence item {seq}: {message}")
        self.ack = ack
        self.seq = seq


_INT_FRAME = {0: 5, 3: 6}  # MAV_FRAME_GLOBAL(_RELATIVE_ALT) -> their _INT forms


def as_px4_stores(item: MissionItem) -> MissionItem:
    """A fence item as PX4 keeps and returns it (reference 10.1): command, param1 (vertex
    count or radius), param2 (inclusion group), x, y and z are kept; the frame comes back in
    its _INT form, autocontinue, param3 and param4 as 0, and ``current`` is 1 on seq 0 only."""
    return replace(
        item,
        frame=_INT_FRAME.get(item.frame, item.frame),
        autocontinue=0,
        param3=0.0,
        param4=0.0,
        current=1 if item.seq == 0 else 0,
    )


def check_fence_item(item: MissionItem) -> FenceError | None:
    """Per-item check done as each fence item arrives (frame, command, vertex count, radius)."""
    if item.command not in FENCE_COMMANDS:
        return FenceError(
            ACK_UNSUPPORTED, item.seq, f"command {item.command} is not a fence command (5000-5004)"
        )
    if item.frame not in GLOBAL_FRAMES:
        return FenceError(
            ACK_UNSUPPORTED_FRAME, item.seq, f"frame {item.frame} is not a global frame (0/3/5/6)"
        )
    if item.command in (CMD_FENCE_POLYGON_INCLUSION, CMD_FENCE_POLYGON_EXCLUSION):
        if not math.isfinite(item.param1) or int(item.param1 + 0.5) < 3:
            return FenceError(
                FENCE_VERTEX_COUNT_ACK,
                item.seq,
                f"polygon vertex count param1={item.param1} (needs >= 3)",
            )
    elif item.command in (CMD_FENCE_CIRCLE_INCLUSION, CMD_FENCE_CIRCLE_EXCLUSION):
        if not math.isfinite(item.param1) or item.param1 <= 0.0:
            return FenceError(
                ACK_INVALID_PARAM1, item.seq, f"circle radius param1={item.param1} (needs > 0)"
            )
    return None


def validate_fence_items(items: Sequence[MissionItem]) -> FenceError | None:
    """Whole-list check: every item valid and polygon vertices grouped as their counts say."""
    i = 0
    n = len(items)
    while i < n:
        item = items[i]
        err = check_fence_item(item)
        if err is not None:
            return err
        if item.command in (CMD_FENCE_POLYGON_INCLUSION, CMD_FENCE_POLYGON_EXCLUSION):
            count = int(item.param1 + 0.5)
            group = items[i : i + count]
            if len(group) < count:
                return FenceError(
                    ACK_INVALID_PARAM1,
                    item.seq,
                    f"polygon of {count} vertices starting here has only {len(group)} items",
                )
            for g in group:
                if g.command != item.command or int(g.param1 + 0.5) != count:
                    return FenceError(
                        ACK_INVALID_PARAM1,
                        g.seq,
                        f"vertex of the polygon starting at item {item.seq} has command "
                        f"{g.command}/count {g.param1}, expected {item.command}/{count}",
                    )
            i += count
        else:
            i += 1
    return None


# --------------------------------------------------------------------------- zones / checker


@dataclass(frozen=True)
class PolygonZone:
    vertices_ne: np.ndarray  # (M, 2) north, east metres about home
    inclusion: bool
    first_seq: int
    polygon: Polygon = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "polygon", Polygon.of(self.vertices_ne))

    def contains(self, pos_ned) -> np.ndarray:
        return self.polygon.contains(pos_ned)

    def contains_xy(self, n: float, e: float) -> bool:
        return self.polygon.contains_point(n, e)

    def describe(self) -> str:
        kind = "inclusion" if self.inclusion else "exclusion"
        last = self.first_seq + len(self.vertices_ne) - 1
        return f"{kind} polygon (items {self.first_seq}-{last})"


@dataclass(frozen=True)
class CircleZone:
    center_ne: np.ndarray  # (2,)
    radius: float
    inclusion: bool
    first_seq: int

    def contains(self, pos_ned) -> np.ndarray:
        p = np.asarray(pos_ned, dtype=float).reshape(-1, 3)
        return np.hypot(p[:, 0] - self.center_ne[0], p[:, 1] - self.center_ne[1]) <= self.radius

    def contains_xy(self, n: float, e: float) -> bool:
        return math.hypot(n - self.center_ne[0], e - self.center_ne[1]) <= self.radius

    def describe(self) -> str:
        kind = "inclusion" if self.inclusion else "exclusion"
        return f"{kind} circle r={self.radius:g} m (item {self.first_seq})"


Zone = PolygonZone | CircleZone


@dataclass
class FenceChecker:
    """Breach test for one vehicle's fence; cheap enough to call at the physics rate."""

    zones: list[Zone] = field(default_factory=list)
    max_hor_dist: float = 0.0  # GF_MAX_HOR_DIST, 0 = off
    max_ver_dist: float = 0.0  # GF_MAX_VER_DIST, 0 = off
    return_point_ned: np.ndarray | None = None  # FENCE_RETURN_POINT, if uploaded

    @classmethod
    def from_items(
        cls,
        items: Iterable[MissionItem],
        home: GeoOrigin,
        max_hor_dist: float = 0.0,
        max_ver_dist: float = 0.0,
    ) -> FenceChecker:
        """Build zones from fence items; raises FenceError (with PX4's ACK code) if malformed."""
        items = list(items)
        err = validate_fence_items(items)
        if err is not None:
            raise err
        zones: list[Zone] = []
        ret: np.ndarray | None = None
        i = 0
        while i < len(items):
            item = items[i]
            if item.command in (CMD_FENCE_POLYGON_INCLUSION, CMD_FENCE_POLYGON_EXCLUSION):
                count = int(item.param1 + 0.5)
                group = items[i : i + count]
                lat = np.array([g.x for g in group], dtype=float) * 1e-7
                lon = np.array([g.y for g in group], dtype=float) * 1e-7
                ne = home.to_ned(lat, lon, home.alt_m)[:, :2]
                zones.append(PolygonZone(ne, item.command == CMD_FENCE_POLYGON_INCLUSION, item.seq))
                i += count
                continue
            if item.command in (CMD_FENCE_CIRCLE_INCLUSION, CMD_FENCE_CIRCLE_EXCLUSION):
                c = home.from_int7(item.x, item.y, home.alt_m)[:2]
                zones.append(
                    CircleZone(
                        c, float(item.param1), item.command == CMD_FENCE_CIRCLE_INCLUSION, item.seq
                    )
                )
            elif item.command == CMD_FENCE_RETURN_POINT:
                ret = home.from_int7(item.x, item.y, item.z)
            i += 1
        return cls(zones, float(max_hor_dist), float(max_ver_dist), ret)

    @property
    def enabled(self) -> bool:
        return bool(self.zones) or self.max_hor_dist > 0 or self.max_ver_dist > 0

    def breached(self, pos_ned) -> bool:
        """Scalar fast path (pure Python) for one vehicle at the physics rate."""
        n, e, d = (float(v) for v in pos_ned[:3])
        if not (math.isfinite(n) and math.isfinite(e) and math.isfinite(d)):
            raise ValueError(f"position must be finite, got {[n, e, d]}")
        has_incl = in_incl = False
        for z in self.zones:
            if z.inclusion:
                has_incl = True
                if not in_incl and z.contains_xy(n, e):
                    in_incl = True
            elif z.contains_xy(n, e):
                return True
        if has_incl and not in_incl:
            return True
        if self.max_hor_dist > 0 and math.hypot(n, e) > self.max_hor_dist:
            return True
        return self.max_ver_dist > 0 and -d > self.max_ver_dist

    def breached_many(self, pos_ned: np.ndarray) -> np.ndarray:
        """Vectorised breach test for (N, 3) positions (a fleet at once)."""
        p = np.asarray(pos_ned, dtype=float).reshape(-1, 3)
        out = np.zeros(len(p), dtype=bool)
        incl = [z for z in self.zones if z.inclusion]
        if incl:
            inside_any = np.zeros(len(p), dtype=bool)
            for z in incl:
                inside_any |= np.asarray(z.contains(p), dtype=bool)
            out |= ~inside_any
        for z in self.zones:
            if not z.inclusion:
                out |= np.asarray(z.contains(p), dtype=bool)
        if self.max_hor_dist > 0:
            out |= np.hypot(p[:, 0], p[:, 1]) > self.max_hor_dist
        if self.max_ver_dist > 0:
            out |= -p[:, 2] > self.max_ver_dist
        return out

    def reason(self, pos_ned) -> str:
        """Why ``pos_ned`` breaches the fence ("" when it does not)."""
        p = np.asarray(pos_ned, dtype=float).reshape(3)
        if not np.all(np.isfinite(p)):
            raise ValueError(f"position must be finite, got {p.tolist()}")
        n, e = float(p[0]), float(p[1])
        incl = [z for z in self.zones if z.inclusion]
        if incl and not any(z.contains_xy(n, e) for z in incl):
            names = ", ".join(z.describe() for z in incl)
            return f"outside every inclusion zone ({names})"
        for z in self.zones:
            if not z.inclusion and z.contains_xy(n, e):
                return f"inside {z.describe()}"
        hor = math.hypot(p[0], p[1])
        if self.max_hor_dist > 0 and hor > self.max_hor_dist:
            return f"horizontal distance {hor:.1f} m > GF_MAX_HOR_DIST {self.max_hor_dist:g} m"
        alt = -p[2]
        if self.max_ver_dist > 0 and alt > self.max_ver_dist:
            return f"altitude {alt:.1f} m above home > GF_MAX_VER_DIST {self.max_ver_dist:g} m"
        return ""
