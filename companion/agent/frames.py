"""Scalar geodetic -> mission NED, for the per-tick hot path.

Same azimuthal-equidistant projection as ``companion.core.geodesy.GeoOrigin`` (PX4's), written
with ``math`` on floats: numpy's per-call overhead is ~10x the arithmetic for one point.
"""

from __future__ import annotations

import math

from companion.core.geodesy import EARTH_RADIUS_M, GeoOrigin


class ScalarFrame:
    def __init__(self, origin: GeoOrigin) -> None:
        self.origin = origin
        self._lat0 = math.radians(origin.lat_deg)
        self._lon0 = math.radians(origin.lon_deg)
        self._sin0 = math.sin(self._lat0)
        self._cos0 = math.cos(self._lat0)

    def to_ned(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        lat = math.radians(lat_deg)
        dlon = math.radians(lon_deg) - self._lon0
        sin_lat, cos_lat = math.sin(lat), math.cos(lat)
        cos_dlon = math.cos(dlon)
        arg = self._sin0 * sin_lat + self._cos0 * cos_lat * cos_dlon
        c = math.acos(max(-1.0, min(1.0, arg)))
        k = c / math.sin(c) if abs(c) > 1e-12 else 1.0
        north = k * (self._cos0 * sin_lat - self._sin0 * cos_lat * cos_dlon) * EARTH_RADIUS_M
        east = k * cos_lat * math.sin(dlon) * EARTH_RADIUS_M
        return north, east, self.origin.alt_m - alt_m
