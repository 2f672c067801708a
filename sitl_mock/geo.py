"""Scalar versions of ``companion.core.geodesy.GeoOrigin`` conversions for the hot path.

The numpy versions cost ~20 us per call on one point; the mock converts every vehicle's
position at its physics rate, so it uses these plain-math twins (same formulas, same
azimuthal-equidistant projection as PX4's map_projection). Tests check they agree.
"""

from __future__ import annotations

import math

from companion.core.geodesy import EARTH_RADIUS_M, GeoOrigin


class ScalarProjection:
    """NED <-> lat/lon about one origin, with the origin's trigonometry precomputed."""

    __slots__ = ("origin", "_lat0", "_lon0", "_sin_lat0", "_cos_lat0")

    def __init__(self, origin: GeoOrigin) -> None:
        self.origin = origin
        self._lat0 = math.radians(origin.lat_deg)
        self._lon0 = math.radians(origin.lon_deg)
        self._sin_lat0 = math.sin(self._lat0)
        self._cos_lat0 = math.cos(self._lat0)

    def to_geodetic(self, north: float, east: float, down: float) -> tuple[float, float, float]:
        """NED metres -> (lat deg, lon deg, alt m AMSL)."""
        x = north / EARTH_RADIUS_M
        y = east / EARTH_RADIUS_M
        c = math.sqrt(x * x + y * y)
        alt = self.origin.alt_m - down
        if c <= 1e-12:
            return self.origin.lat_deg, self.origin.lon_deg, alt
        sin_c, cos_c = math.sin(c), math.cos(c)
        s = cos_c * self._sin_lat0 + x * sin_c * self._cos_lat0 / c
        lat = math.asin(max(-1.0, min(1.0, s)))
        lon = self._lon0 + math.atan2(
            y * sin_c, c * self._cos_lat0 * cos_c - x * self._sin_lat0 * sin_c
        )
        return math.degrees(lat), math.degrees(lon), alt

    def to_ned(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        """(lat deg, lon deg, alt m AMSL) -> NED metres."""
        lat = math.radians(lat_deg)
        lon = math.radians(lon_deg)
        sin_lat, cos_lat = math.sin(lat), math.cos(lat)
        cos_dlon = math.cos(lon - self._lon0)
        arg = self._sin_lat0 * sin_lat + self._cos_lat0 * cos_lat * cos_dlon
        c = math.acos(max(-1.0, min(1.0, arg)))
        k = c / math.sin(c) if abs(c) > 1e-12 and math.sin(c) != 0.0 else 1.0
        north = (
            k * (self._cos_lat0 * sin_lat - self._sin_lat0 * cos_lat * cos_dlon) * EARTH_RADIUS_M
        )
        east = k * cos_lat * math.sin(lon - self._lon0) * EARTH_RADIUS_M
        return north, east, self.origin.alt_m - alt_m
