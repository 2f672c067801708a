"""Geofence geometry in local NED: signed margins and the outward normal at the boundary.

Shared by the simulator's limiter (keep commands inside) and the metrics (count breaches), so
a breach means the same thing to both. PX4 semantics: a vehicle is inside when it is within
at least one inclusion zone (if any exist), outside every exclusion zone, and between the
altitude limits. Margins are positive when the vehicle is on the allowed side.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from companion.core.geometry import Polygon
from companion.mission.schema import Geofence, Mission


@dataclass
class FenceZones:
    """A mission's fence in NED arrays; ``None``/empty parts are not enforced."""

    inclusion_polys: list[Polygon] = field(default_factory=list)
    inclusion_circles: list[tuple[np.ndarray, float]] = field(default_factory=list)
    exclusion_polys: list[Polygon] = field(default_factory=list)
    exclusion_circles: list[tuple[np.ndarray, float]] = field(default_factory=list)
    min_alt: float | None = None
    max_alt: float | None = None

    @classmethod
    def from_mission(cls, mission: Mission) -> FenceZones | None:
        return cls.from_geofence(mission.geofence)

    @classmethod
    def from_geofence(cls, g: Geofence | None) -> FenceZones | None:
        if g is None:
            return None
        z = cls(min_alt=g.min_alt, max_alt=g.max_alt)
        for zone, polys, circles in (
            (g.inclusion, z.inclusion_polys, z.inclusion_circles),
            (g.exclusion, z.exclusion_polys, z.exclusion_circles),
        ):
            for item in zone:
                if item.polygon is not None:
                    polys.append(Polygon.of(item.polygon))
                elif item.circle is not None:
                    circles.append(
                        (np.asarray(item.circle.center, dtype=float), item.circle.radius)
                    )
        return z

    @property
    def has_horizontal(self) -> bool:
        return bool(
            self.inclusion_polys
            or self.inclusion_circles
            or self.exclusion_polys
            or self.exclusion_circles
        )

    def horizontal_margin(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed horizontal margin (N,) (m, > 0 allowed) and outward unit normal (N, 2).

        The normal points out of the allowed region at the nearest constraining boundary,
        so removing its positive component from a velocity stops a vehicle crossing it.
        """
        p = np.asarray(pos, dtype=float).reshape(-1, 3)[:, :2]
        n = len(p)
        margins: list[np.ndarray] = []
        normals: list[np.ndarray] = []
        # inclusion: the vehicle needs to be in at least one zone -> best (max) margin
        inc_m, inc_n = [], []
        for poly in self.inclusion_polys:
            d, away = poly.signed_distance(p)  # d < 0 inside; away points outward
            inc_m.append(-d)
            inc_n.append(away)
        for c, r in self.inclusion_circles:
            diff = p - c
            dn = np.sqrt((diff * diff).sum(axis=1))
            inc_m.append(r - dn)
            inc_n.append(diff / np.maximum(dn, 1e-9)[:, None])
        if len(inc_m) == 1:  # one zone (the usual fence): no choice to make
            margins.append(inc_m[0])
            normals.append(inc_n[0])
        elif inc_m:
            m = np.stack(inc_m)
            k = np.argmax(m, axis=0)
            margins.append(m[k, np.arange(n)])
            normals.append(np.stack(inc_n)[k, np.arange(n)])
        for poly in self.exclusion_polys:
            d, away = poly.signed_distance(p)
            margins.append(d)
            normals.append(-away)  # out of the allowed region = into the exclusion zone
        for c, r in self.exclusion_circles:
            diff = p - c
            dn = np.sqrt((diff * diff).sum(axis=1))
            margins.append(dn - r)
            normals.append(-diff / np.maximum(dn, 1e-9)[:, None])
        if not margins:
            return np.full(n, np.inf), np.zeros((n, 2))
        if len(margins) == 1:
            return margins[0], normals[0]
        m = np.stack(margins)
        k = np.argmin(m, axis=0)
        return m[k, np.arange(n)], np.stack(normals)[k, np.arange(n)]

    def altitude_margin(self, pos: np.ndarray) -> np.ndarray:
        """Signed altitude margin (N,) to the nearer altitude limit (inf if none)."""
        alt = -np.asarray(pos, dtype=float).reshape(-1, 3)[:, 2]
        m = np.full(len(alt), np.inf)
        if self.max_alt is not None:
            m = np.minimum(m, self.max_alt - alt)
        if self.min_alt is not None:
            m = np.minimum(m, alt - self.min_alt)
        return m

    def breached(self, pos: np.ndarray) -> np.ndarray:
        """Which positions (N,) are outside the fence."""
        h, _ = self.horizontal_margin(pos)
        return (h < 0) | (self.altitude_margin(pos) < 0)
