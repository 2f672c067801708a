"""Local NED <-> WGS-84 geodetic conversion about an origin.

Uses the azimuthal equidistant projection PX4 uses for its local frame
(``map_projection`` in PX4's geo library), so positions computed here match what a PX4
vehicle reports in LOCAL_POSITION_NED for the same home.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

EARTH_RADIUS_M = 6371000.0


@dataclass(frozen=True)
class GeoOrigin:
    """Reference point of a local NED frame (degrees, metres AMSL)."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def to_ned(self, lat_deg, lon_deg, alt_m) -> np.ndarray:
        """Geodetic -> NED metres (arrays broadcast); returns (..., 3)."""
        lat0, lon0 = math.radians(self.lat_deg), math.radians(self.lon_deg)
        lat = np.radians(np.asarray(lat_deg, dtype=float))
        lon = np.radians(np.asarray(lon_deg, dtype=float))
        sin_lat0, cos_lat0 = math.sin(lat0), math.cos(lat0)
        sin_lat, cos_lat = np.sin(lat), np.cos(lat)
        cos_dlon = np.cos(lon - lon0)
        arg = np.clip(sin_lat0 * sin_lat + cos_lat0 * cos_lat * cos_dlon, -1.0, 1.0)
        c = np.arccos(arg)
        k = np.where(np.abs(c) > 1e-12, c / np.where(np.sin(c) == 0, 1.0, np.sin(c)), 1.0)
        north = k * (cos_lat0 * sin_lat - sin_lat0 * cos_lat * cos_dlon) * EARTH_RADIUS_M
        east = k * cos_lat * np.sin(lon - lon0) * EARTH_RADIUS_M
        down = self.alt_m - np.asarray(alt_m, dtype=float)
        return np.stack(np.broadcast_arrays(north, east, down), axis=-1)

    def to_geodetic(self, ned) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """NED metres (..., 3) -> (lat_deg, lon_deg, alt_m)."""
        ned = np.asarray(ned, dtype=float)
        x = ned[..., 0] / EARTH_RADIUS_M
        y = ned[..., 1] / EARTH_RADIUS_M
        lat0, lon0 = math.radians(self.lat_deg), math.radians(self.lon_deg)
        sin_lat0, cos_lat0 = math.sin(lat0), math.cos(lat0)
        c = np.sqrt(x * x + y * y)
        # sin(c)/c without a snap near the origin: np.sinc is exact down to c = 0, so a point
        # micrometres from the origin keeps its offset (a cut-off here once moved it onto it)
        sinc = np.sinc(c / np.pi)
        cos_c = np.cos(c)
        lat = np.arcsin(np.clip(cos_c * sin_lat0 + x * sinc * cos_lat0, -1.0, 1.0))
        # atan2's two arguments are both divided by c > 0 (sign kept), so c = 0 gives lon0
        lon = lon0 + np.arctan2(y * sinc, cos_lat0 * cos_c - x * sin_lat0 * sinc)
        alt = self.alt_m - ned[..., 2]
        return np.degrees(lat), np.degrees(lon), alt

    def to_int7(self, ned) -> tuple[int, int, float]:
        """One NED point -> (lat degE7, lon degE7, alt m) as MAVLink *_INT messages carry."""
        lat, lon, alt = self.to_geodetic(np.asarray(ned, dtype=float).reshape(3))
        return int(round(float(lat) * 1e7)), int(round(float(lon) * 1e7)), float(alt)

    def from_int7(self, lat_e7: int, lon_e7: int, alt_m: float) -> np.ndarray:
        return self.to_ned(lat_e7 * 1e-7, lon_e7 * 1e-7, alt_m).reshape(3)


# PX4 SITL's default home (Zurich, as in PX4's sitl launch defaults).
DEFAULT_HOME = GeoOrigin(47.397742, 8.545594, 488.0)
