"""A mission's geofence as obstacles: the walls a potential-field law repels from.

Laws that treat the fence as part of their field (the drone-show APF, show-apf.txt) declare
``repels_fence_walls``; ``MissionRuntime`` builds the walls only for them. Every law is kept
inside the fence by the safety filter regardless (companion/safety/barriers.py).
"""

from __future__ import annotations

import numpy as np

from .base import GuidanceError, Obstacles

WALL_THICKNESS = 1e-3  # m: each fence edge becomes a thin vertical slab


def fence_walls(
    inclusion_polygons: list[np.ndarray] | None = None,
    inclusion_circles: list[tuple[tuple[float, float], float]] | None = None,
    min_alt: float | None = None,
    max_alt: float | None = None,
    circle_segments: int = 48,
) -> Obstacles | None:
    """The fence boundary as ``Obstacles`` whose surfaces are the walls (NED, z down).

    Each inclusion polygon (north/east vertices) or polygonised inclusion circle becomes one
    thin unbounded prism around its boundary (a slit annulus ``WALL_THICKNESS`` wide), so the
    ordinary surface distance is the distance to the nearest wall, from either side, in one
    vectorised call.
        ``min_alt`` and ``max_alt`` become a floor and a ceiling: spheres of 10^7 m radius touching
    those heights from below / above (height error < 0.05 m within 1 km of the origin; below
    the floor the push is still upward). Exclusion zones are ordinary obstacles.
    """
    polys: list[np.ndarray] = []
    tops: list[float] = []
    rings: list[np.ndarray] = [np.asarray(p, dtype=float) for p in inclusion_polygons or []]
    for (cn, ce), r in inclusion_circles or []:
        if r <= 0:
            raise GuidanceError(f"fence_walls: inclusion circle radius must be > 0, got {r}")
        ang = 2 * np.pi * np.arange(circle_segments) / circle_segments
        rings.append(np.stack([cn + r * np.cos(ang), ce + r * np.sin(ang)], axis=1))
    for ring in rings:
        if ring.ndim != 2 or ring.shape[1] != 2 or len(ring) < 3:
            raise GuidanceError(
                f"fence_walls: a polygon needs >= 3 (north, east) vertices, got {ring.shape}"
            )
        polys.append(_thin_annulus(ring))
        tops.append(-1e9)
    centers: list[list[float]] = []
    radii: list[float] = []
    r = 1e7
    if min_alt is not None:
        centers.append([0.0, 0.0, -float(min_alt) + r])
        radii.append(r)
    if max_alt is not None:
        centers.append([0.0, 0.0, -float(max_alt) - r])
        radii.append(r)
    sph_c = np.array(centers, dtype=float).reshape(-1, 3)
    sph_r = np.array(radii, dtype=float)
    if not polys and not len(sph_r):
        return None
    return Obstacles(
        sphere_centers=sph_c,
        sphere_radii=sph_r,
        sphere_vel=np.zeros((len(sph_r), 3)),
        prisms=polys,
        prism_top_down=tops,
    )


def _thin_annulus(ring: np.ndarray) -> np.ndarray:
    """A polygon tracing ``ring`` and, back through a slit, a copy moved inward slightly."""
    centre = ring.mean(axis=0)
    toward = centre - ring
    toward /= np.maximum(np.linalg.norm(toward, axis=1, keepdims=True), 1e-12)
    inset = ring + WALL_THICKNESS * toward
    return np.concatenate([ring, ring[:1], inset[:1], inset[::-1]])


def fence_walls_from_geofence(geofence) -> Obstacles | None:
    """``fence_walls`` for a mission ``Geofence`` (duck-typed: inclusion/exclusion zones with
    ``polygon`` or ``circle``, ``min_alt``, ``max_alt``; north/east metres, heights up).

    Exclusion zones join as ordinary obstacles: polygons as unbounded prisms, circles as
    unbounded cylinders.
    """
    if geofence is None:
        return None
    polys = [np.asarray(z.polygon, dtype=float) for z in geofence.inclusion if z.polygon]
    circles = [
        (tuple(z.circle.center), float(z.circle.radius))
        for z in geofence.inclusion
        if z.circle is not None
    ]
    walls = fence_walls(polys, circles, geofence.min_alt, geofence.max_alt)
    ex_polys = [np.asarray(z.polygon, dtype=float) for z in geofence.exclusion if z.polygon]
    ex_circ = [z.circle for z in geofence.exclusion if z.circle is not None]
    if not ex_polys and not ex_circ:
        return walls
    if walls is None:
        walls = Obstacles()
    walls.prisms = list(walls.prisms) + ex_polys
    walls.prism_top_down = list(walls.prism_top_down) + [-1e9] * len(ex_polys)
    if ex_circ:
        walls.cyl_centers = np.array([c.center for c in ex_circ], dtype=float).reshape(-1, 2)
        walls.cyl_radii = np.array([c.radius for c in ex_circ], dtype=float)
        walls.cyl_top_down = np.full(len(ex_circ), -1e9)
    return walls
