"""Geofence zones from mission-protocol fence items, and a breach check in local NED.

PX4 geofences are 2-D zones (vertex altitudes are ignored) plus optional flat limits
GF_MAX_HOR_DIST / GF_MAX_VER_DIST about home. A vehicle is breached when it is outside every
inclusion zone (if any exists), inside any exclusion zone, or beyond a limit set > 0.

The polygon helpers at the top are pure, vectorised numpy and work on any (north, east)
coordinates, so the rest of the project (planning, the simulator) can reuse them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from companion.geodesy import GeoOrigin
from companion.vehicle.mission_item import MissionItem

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


# --------------------------------------------------------------------------- pure helpers


def _as_points(points: np.ndarray | Sequence[float]) -> tuple[np.ndarray, bool]:
    """(..., >=2) -> (N, 2) float array of the first two columns, and whether input was 1 point."""
    arr = np.asarray(points, dtype=float)
    single = arr.ndim == 1
    arr = arr.reshape(-1, arr.shape[-1])
    if arr.shape[1] < 2:
        raise ValueError(f"points need at least 2 coordinates (north, east), got shape {arr.shape}")
    return arr[:, :2], single


def _as_polygon(polygon: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
    poly = np.asarray(polygon, dtype=float)
    if poly.ndim != 2 or poly.shape[0] < 3 or poly.shape[1] < 2:
        raise ValueError(f"a polygon needs >= 3 vertices of (north, east), got shape {poly.shape}")
    if not np.all(np.isfinite(poly[:, :2])):
        raise ValueError("polygon vertices must be finite")
    return poly[:, :2]


def points_in_polygon(points, polygon) -> np.ndarray | bool:
    """Even-odd rule: which points (N, 2|3, NED metres) lie inside the polygon (M, 2).

    Vectorised over points and edges (O(N*M) memory). Returns a bool array, or a bool for a
    single point. Points exactly on an edge may go either way.
    """
    p, single = _as_points(points)
    v = _as_polygon(polygon)
    a = v[None, :, :]
    b = np.roll(v, -1, axis=0)[None, :, :]
    px = p[:, 0:1]
    py = p[:, 1:2]
    ay, by = a[..., 1], b[..., 1]
    straddle = (ay > py) != (by > py)
    dy = np.where(straddle, by - ay, 1.0)
    x_cross = a[..., 0] + (py - ay) * (b[..., 0] - a[..., 0]) / dy
    crossings = np.count_nonzero(straddle & (px < x_cross), axis=1)
    inside = (crossings % 2) == 1
    return bool(inside[0]) if single else inside


def distance_to_polygon(points, polygon) -> np.ndarray | float:
    """Horizontal distance (m) from each point to the polygon's boundary (always >= 0)."""
    p, single = _as_points(points)
    v = _as_polygon(polygon)
    a = v[None, :, :]
    ab = (np.roll(v, -1, axis=0) - v)[None, :, :]
    ap = p[:, None, :] - a
    len2 = np.einsum("...i,...i->...", ab, ab)
    t = np.clip(np.einsum("...i,...i->...", ap, ab) / np.where(len2 > 0, len2, 1.0), 0.0, 1.0)
    closest = a + t[..., None] * ab
    d = np.min(np.linalg.norm(p[:, None, :] - closest, axis=-1), axis=1)
    return float(d[0]) if single else d


def signed_distance_to_polygon(points, polygon) -> np.ndarray | float:
    """Distance to the boundary, negative inside the polygon (a margin: how far in you are)."""
    d = np.atleast_1d(distance_to_polygon(points, polygon))
    inside = np.atleast_1d(points_in_polygon(points, polygon))
    s = np.where(inside, -d, d)
    return float(s[0]) if np.asarray(points, dtype=float).ndim == 1 else s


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


def _point_in_polygon_xy(n: float, e: float, verts: tuple[tuple[float, float], ...]) -> bool:
    """Scalar even-odd test in plain Python: ~20x faster than numpy for one point."""
    inside = False
    an, ae = verts[-1]
    for bn, be in verts:
        if (ae > e) != (be > e) and n < an + (e - ae) * (bn - an) / (be - ae):
            inside = not inside
        an, ae = bn, be
    return inside


@dataclass(frozen=True)
class PolygonZone:
    vertices_ne: np.ndarray  # (M, 2) north, east metres about home
    inclusion: bool
    first_seq: int
    _verts: tuple[tuple[float, float], ...] = field(default=(), repr=False, compare=False)

    def __post_init__(self) -> None:
        verts = tuple((float(n), float(e)) for n, e in self.vertices_ne)
        object.__setattr__(self, "_verts", verts)

    def contains(self, pos_ned) -> np.ndarray | bool:
        return points_in_polygon(pos_ned, self.vertices_ne)

    def contains_xy(self, n: float, e: float) -> bool:
        return _point_in_polygon_xy(n, e, self._verts)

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

    def contains(self, pos_ned) -> np.ndarray | bool:
        p, single = _as_points(pos_ned)
        inside = np.hypot(p[:, 0] - self.center_ne[0], p[:, 1] - self.center_ne[1]) <= self.radius
        return bool(inside[0]) if single else inside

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
