"""Plane geometry in local NED metres: angle wrapping, polygons and vertical prisms.

The one implementation behind every polygon test in the tree: the laws' polygon obstacles
(``guidance.base.Obstacles``), the geofence margins of the limiter and the metrics
(``safety.fence``), the safety filter's fence rows (``safety.barriers``) and the mock's PX4
geofence (``sitl_mock.geofence``). Pure numpy, no I/O: it sits at the bottom of the layers.

Inside/outside is the even-odd rule; a point exactly on an edge may go either way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import overload

import numpy as np


@overload
def wrap_pi(a: np.ndarray) -> np.ndarray: ...
@overload
def wrap_pi(a: float) -> float: ...
def wrap_pi(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap angle(s) to [-pi, pi). A Python number stays a Python float (the same operations
    without numpy's per-call overhead: the one-row paths of the laws call it per tick)."""
    if isinstance(a, float | int):
        return (a + math.pi) % (2.0 * math.pi) - math.pi
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class Polygon:
    """A polygon (north, east) with its edges prepared once: fences and obstacles are tested
    at the control rate, their shapes change only with a new mission."""

    a: np.ndarray  # (V, 2) vertices
    b: np.ndarray  # (V, 2) each vertex's successor
    ab: np.ndarray  # (V, 2) edge vectors
    ab2: np.ndarray  # (V,) squared edge lengths (>= 1e-12)

    @classmethod
    def of(cls, vertices: np.ndarray | Sequence[Sequence[float]] | Polygon) -> Polygon:
        """Prepare ``vertices`` (V >= 3 rows of north, east[, more]); ValueError if malformed."""
        if isinstance(vertices, Polygon):
            return vertices
        v = np.asarray(vertices, dtype=float)
        if v.ndim != 2 or v.shape[0] < 3 or v.shape[1] < 2:
            raise ValueError(f"a polygon needs >= 3 vertices of (north, east), got shape {v.shape}")
        a = v[:, :2]
        if not np.all(np.isfinite(a)):
            raise ValueError("polygon vertices must be finite")
        b = np.roll(a, -1, axis=0)
        ab = b - a
        return cls(a, b, ab, np.maximum((ab * ab).sum(axis=1), 1e-12))

    def _inside(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Even-odd crossing test, broadcast over the edges (last axis)."""
        straddle = (self.a[:, 1] > y) != (self.b[:, 1] > y)
        dy = np.where(self.ab[:, 1] == 0, 1e-12, self.ab[:, 1])
        x_cross = self.a[:, 0] + (y - self.a[:, 1]) * self.ab[:, 0] / dy
        return (np.count_nonzero(straddle & (x < x_cross), axis=-1) % 2) == 1

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: which points (N, >=2) lie inside."""
        p = _points(points)
        return self._inside(p[:, 0:1], p[:, 1:2])

    def contains_point(self, north: float, east: float) -> bool:
        """Whether one point lies inside (the mock's per-step breach test)."""
        return bool(self._inside(north, east))

    def signed_distance(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance (N,) to the boundary (negative inside) and the outward unit
        direction (N, 2): away from the nearest boundary point, out of the polygon."""
        p = _points(points)
        ap = p[:, None, :] - self.a[None, :, :]  # (N, V, 2)
        t = np.clip(np.einsum("nvk,vk->nv", ap, self.ab) / self.ab2, 0.0, 1.0)
        diff = ap - t[..., None] * self.ab[None]
        dn = np.sqrt((diff * diff).sum(axis=2))
        k = np.argmin(dn, axis=1)
        rows = np.arange(len(p))
        d = dn[rows, k]
        direction = diff[rows, k] / np.maximum(d, 1e-9)[:, None]
        inside = self.contains(p)
        return np.where(inside, -d, d), np.where(inside[:, None], -direction, direction)

    def edges(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """For one point: vectors to each edge's nearest point (V, 2), their lengths (V,),
        and whether the point is inside (the safety filter's per-edge barrier rows)."""
        t = np.clip(((xy - self.a) * self.ab).sum(axis=1) / self.ab2, 0.0, 1.0)
        to_wall = self.a + t[:, None] * self.ab - xy
        dist = np.hypot(to_wall[:, 0], to_wall[:, 1])
        return to_wall, dist, bool(self._inside(float(xy[0]), float(xy[1])))


def distance_to_prism(pos: np.ndarray, poly: Polygon, top: float) -> tuple[np.ndarray, np.ndarray]:
    """Distance (N,) (negative inside) and outward unit direction (N, 3) from a vertical prism
    over ``poly`` with NED top ``top`` (-inf: none): above the prism, the cap counts."""
    d, away = poly.signed_distance(pos[:, :2])
    away3 = np.zeros((len(pos), 3))
    away3[:, :2] = away
    above = pos[:, 2] < top
    d = np.where(above, np.maximum(d, top - pos[:, 2]), d)
    away3[above] = np.array([0.0, 0.0, -1.0])
    return d, away3


def _points(points: np.ndarray | Sequence[float]) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    p = p.reshape(-1, p.shape[-1]) if p.ndim else p.reshape(1, 1)
    if p.shape[1] < 2:
        raise ValueError(f"points need at least 2 coordinates (north, east), got shape {p.shape}")
    return p[:, :2]
