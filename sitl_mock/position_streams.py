"""Position, attitude and target streams of the mock vehicle (part of ``Telemetry``).

``PositionStreams`` encodes where the vehicle is and where it is going from the shared
``VehicleState``: attitude, local/global position, odometry, IMU, altitude, GPS, origin,
home and the position/attitude targets. GPS noise draws from the vehicle's seeded rng.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable

from companion.dialect import mavlink as mavlink2
from companion.dialect.framing import MessageSpec

from .messages import (
    S_ALTITUDE,
    S_ATT_TARGET,
    S_ATTITUDE,
    S_ATTITUDE_Q,
    S_GLOBAL_POS,
    S_GPS_RAW,
    S_HIGHRES,
    S_HOME,
    S_LOCAL_POS,
    S_ODOMETRY,
    S_ORIGIN,
    S_POS_TARGET_GLOBAL,
    S_POS_TARGET_LOCAL,
)
from .state import MULTICOPTER, TimeBase, VehicleState, clamp

M = mavlink2

_NAN = float("nan")
_NAN21 = [_NAN] * 21
_ZERO4 = [0.0, 0.0, 0.0, 0.0]

Out = tuple[MessageSpec, bytes] | None


class PositionStreams:
    """Generators of the navigation messages; ``force`` set by ``Telemetry.generate``."""

    def __init__(self, state: VehicleState, time: TimeBase, rng: random.Random) -> None:
        self.s = state
        self.time = time
        self._rng = rng
        self.force = False

    def generators(self) -> dict[int, Callable[[float], Out]]:
        return {
            M.MAVLINK_MSG_ID_ATTITUDE: self._g_attitude,
            M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self._g_attitude_q,
            M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._g_local,
            M.MAVLINK_MSG_ID_ODOMETRY: self._g_odometry,
            M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._g_global,
            M.MAVLINK_MSG_ID_HIGHRES_IMU: self._g_highres,
            M.MAVLINK_MSG_ID_ALTITUDE: self._g_altitude,
            M.MAVLINK_MSG_ID_GPS_RAW_INT: self._g_gps_raw,
            M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: self._g_origin,
            M.MAVLINK_MSG_ID_HOME_POSITION: self._g_home,
            M.MAVLINK_MSG_ID_ATTITUDE_TARGET: self._g_attitude_target,
            M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: self._g_target_local,
            M.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT: self._g_target_global,
        }

    def _g_attitude(self, now: float) -> Out:
        return S_ATTITUDE, S_ATTITUDE.payload(
            (
                self.time.boot_ms(now),
                self.s.roll,
                self.s.pitch,
                self.s.yaw,
                0.0,
                0.0,
                self.s.yaw_rate,
            )
        )

    def _g_attitude_q(self, now: float) -> Out:
        q = self.s.quaternion()
        return S_ATTITUDE_Q, S_ATTITUDE_Q.payload(
            (self.time.boot_ms(now), q[0], q[1], q[2], q[3], 0.0, 0.0, self.s.yaw_rate, _ZERO4)
        )

    def _g_local(self, now: float) -> Out:
        x, y, z = self.s.reported_pos()
        o = self.s.origin_ned
        v = self.s.vel
        return S_LOCAL_POS, S_LOCAL_POS.payload(
            (self.time.boot_ms(now), x - o[0], y - o[1], z - o[2], v[0], v[1], v[2])
        )

    def _g_odometry(self, now: float) -> Out:
        x, y, z = self.s.reported_pos()
        o = self.s.origin_ned
        v = self.s.vel
        c, s = math.cos(self.s.yaw), math.sin(self.s.yaw)
        vb = (c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2])
        return S_ODOMETRY, S_ODOMETRY.payload(
            (
                self.time.boot_us(now),
                M.MAV_FRAME_LOCAL_NED,
                M.MAV_FRAME_BODY_FRD,
                x - o[0],
                y - o[1],
                z - o[2],
                list(self.s.quaternion()),
                vb[0],
                vb[1],
                vb[2],
                0.0,
                0.0,
                self.s.yaw_rate,
                _NAN21,
                _NAN21,
                0,
                M.MAV_ESTIMATOR_TYPE_NAIVE,
                100,
            )
        )

    def _g_global(self, now: float) -> Out:
        x, y, z = self.s.reported_pos()
        lat, lon, alt = self.s.proj.to_geodetic(x, y, z)
        v = self.s.vel
        hdg = int(math.degrees(self.s.yaw) * 100) % 36000
        rel = (self.s.home_ned[2] - z) * 1000.0
        return S_GLOBAL_POS, S_GLOBAL_POS.payload(
            (
                self.time.boot_ms(now),
                int(round(lat * 1e7)),
                int(round(lon * 1e7)),
                int(round(alt * 1000)),
                int(round(rel)),
                int(clamp(v[0] * 100, -32768, 32767)),
                int(clamp(v[1] * 100, -32768, 32767)),
                int(clamp(v[2] * 100, -32768, 32767)),
                hdg,
            )
        )

    def _g_highres(self, now: float) -> Out:
        c, s = math.cos(self.s.yaw), math.sin(self.s.yaw)
        a = self.s.acc
        ax, ay = c * a[0] + s * a[1], -s * a[0] + c * a[1]
        alt = self.s.frame_origin.alt_m - self.s.pos[2]
        pressure = 1013.25 * (1 - 2.25577e-5 * alt) ** 5.25588
        return S_HIGHRES, S_HIGHRES.payload(
            (
                self.time.boot_us(now),
                ax,
                ay,
                a[2] - 9.80665,
                0.0,
                0.0,
                self.s.yaw_rate,
                0.21 * c,
                -0.21 * s,
                0.42,
                pressure,
                0.0,
                alt,
                25.0,
                0x1FFF,
                0,
            )
        )

    def _g_altitude(self, now: float) -> Out:
        alt = self.s.frame_origin.alt_m - self.s.pos[2]
        rel = self.s.home_ned[2] - self.s.pos[2]
        local = -(self.s.pos[2] - self.s.origin_ned[2])
        return S_ALTITUDE, S_ALTITUDE.payload(
            (self.time.boot_us(now), alt, alt, local, rel, _NAN, -self.s.pos[2])
        )

    def _g_gps_raw(self, now: float) -> Out:
        x, y, z = self.s.reported_pos()
        if self.s.gps_noise_std > 0:
            x += self._rng.gauss(0.0, self.s.gps_noise_std)
            y += self._rng.gauss(0.0, self.s.gps_noise_std)
        lat, lon, alt = self.s.proj.to_geodetic(x, y, z)
        v = self.s.vel
        gs = math.hypot(v[0], v[1])
        cog = int(math.degrees(math.atan2(v[1], v[0])) * 100) % 36000 if gs > 0.1 else 65535
        return S_GPS_RAW, S_GPS_RAW.payload(
            (
                self.time.boot_us(now),
                3,
                int(round(lat * 1e7)),
                int(round(lon * 1e7)),
                int(round(alt * 1000)),
                80,
                120,
                int(gs * 100),
                cog,
                12,
                int(round((alt + 47.0) * 1000)),
                500,
                800,
                200,
                0,
                0,
            )
        )

    def _g_origin(self, now: float) -> Out:
        o = self.s.origin
        return S_ORIGIN, S_ORIGIN.payload(
            (
                int(round(o.lat_deg * 1e7)),
                int(round(o.lon_deg * 1e7)),
                int(round(o.alt_m * 1000)),
                self.time.boot_us(now),
            )
        )

    def _g_home(self, now: float) -> Out:
        h = self.s.home
        o = self.s.origin_ned
        hx, hy, hz = (self.s.home_ned[i] - o[i] for i in range(3))
        return S_HOME, S_HOME.payload(
            (
                int(round(h.lat_deg * 1e7)),
                int(round(h.lon_deg * 1e7)),
                int(round(h.alt_m * 1000)),
                hx,
                hy,
                hz,
                [1.0, 0.0, 0.0, 0.0],
                0.0,
                0.0,
                0.0,
                self.time.boot_us(now),
            )
        )

    def _g_attitude_target(self, now: float) -> Out:
        q = self.s.quaternion()
        thrust = 0.0
        if self.s.armed:
            thrust = 0.5 if self.s.airframe == MULTICOPTER else 0.65
        return S_ATT_TARGET, S_ATT_TARGET.payload(
            (self.time.boot_ms(now), 0, list(q), 0.0, 0.0, self.s.yaw_rate, thrust)
        )

    def _g_target_local(self, now: float) -> Out:
        # streamed whenever the position controller has a target (measured 10 Hz on SITL,
        # also on the ground in Hold): the hold point when nothing else is commanded
        t = self.s.position_target if self.s.armed else self.s.hold_point()
        o = self.s.origin_ned
        v = self.s.velocity_target
        if t is None:  # velocity-only target (type_mask ignores position)
            x = y = z = 0.0
            mask = 0x0DC7
        else:
            x, y, z = t[0] - o[0], t[1] - o[1], t[2] - o[2]
            mask = 0x0DF8
        return S_POS_TARGET_LOCAL, S_POS_TARGET_LOCAL.payload(
            (
                self.time.boot_ms(now),
                1,
                mask,
                x,
                y,
                z,
                v[0],
                v[1],
                v[2],
                0.0,
                0.0,
                0.0,
                self.s.yaw,
                0.0,
            )
        )

    def _g_target_global(self, now: float) -> Out:
        if not self.s.armed and not self.force:
            return None
        t = self.s.position_target or self.s.position_ned
        lat, lon, alt = self.s.proj.to_geodetic(*t)
        v = self.s.velocity_target
        return S_POS_TARGET_GLOBAL, S_POS_TARGET_GLOBAL.payload(
            (
                self.time.boot_ms(now),
                M.MAV_FRAME_GLOBAL_INT,
                0x0DF8,
                int(round(lat * 1e7)),
                int(round(lon * 1e7)),
                alt,
                v[0],
                v[1],
                v[2],
                0.0,
                0.0,
                0.0,
                self.s.yaw,
                0.0,
            )
        )
