"""Telemetry of the mock vehicle: the message streams PX4 sends, built from its state.

``TelemetryMixin`` is mixed into ``MockVehicle``: one generator per stream message turns
the vehicle's plain-float state into an encoded payload (``encoder.MessageSpec``), cached
for the tick so both links share it. The constants here (sensor bits, capabilities,
message specs, airframe names) are re-exported by ``vehicle``.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable

from companion.dialect import mavlink as mavlink2

from . import commands
from .encoder import MessageSpec, spec_for
from .params import MAV_PARAM_TYPE_UINT32

M = mavlink2

ONBOARD_LINK = "onboard"
GCS_LINK = "gcs"
MULTICOPTER = "multicopter"
FIXED_WING = "fixed_wing"

LANDED_UNDEFINED = 0
LANDED_ON_GROUND = 1
LANDED_IN_AIR = 2
LANDED_TAKEOFF = 3
LANDED_LANDING = 4

SEV_EMERGENCY, SEV_ALERT, SEV_CRITICAL, SEV_ERROR = 0, 1, 2, 3
SEV_WARNING, SEV_NOTICE, SEV_INFO, SEV_DEBUG = 4, 5, 6, 7

_SENSORS = (
    M.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | M.MAV_SYS_STATUS_SENSOR_3D_MAG
    | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | M.MAV_SYS_STATUS_SENSOR_GPS
    | M.MAV_SYS_STATUS_AHRS
)
_CONTROL = (
    M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | M.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
)
_RC = M.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
_BATTERY = M.MAV_SYS_STATUS_SENSOR_BATTERY
_PREARM = M.MAV_SYS_STATUS_PREARM_CHECK
_LOGGING = M.MAV_SYS_STATUS_LOGGING

CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | M.MAV_PROTOCOL_CAPABILITY_FTP
    | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)
PX4_VERSION = (1 << 24) | (15 << 16) | (4 << 8) | 255  # v1.15.4 official

S_HEARTBEAT = spec_for(M.MAVLink_heartbeat_message)
S_ATTITUDE = spec_for(M.MAVLink_attitude_message)
S_ATTITUDE_Q = spec_for(M.MAVLink_attitude_quaternion_message)
S_LOCAL_POS = spec_for(M.MAVLink_local_position_ned_message)
S_GLOBAL_POS = spec_for(M.MAVLink_global_position_int_message)
S_ODOMETRY = spec_for(M.MAVLink_odometry_message)
S_HIGHRES = spec_for(M.MAVLink_highres_imu_message)
S_ALTITUDE = spec_for(M.MAVLink_altitude_message)
S_VFR = spec_for(M.MAVLink_vfr_hud_message)
S_SYS_STATUS = spec_for(M.MAVLink_sys_status_message)
S_EXT_STATE = spec_for(M.MAVLink_extended_sys_state_message)
S_GPS_RAW = spec_for(M.MAVLink_gps_raw_int_message)
S_ORIGIN = spec_for(M.MAVLink_gps_global_origin_message)
S_HOME = spec_for(M.MAVLink_home_position_message)
S_BATTERY = spec_for(M.MAVLink_battery_status_message)
S_ESTIMATOR = spec_for(M.MAVLink_estimator_status_message)
S_TIMESYNC = spec_for(M.MAVLink_timesync_message)
S_PING = spec_for(M.MAVLink_ping_message)
S_SYSTEM_TIME = spec_for(M.MAVLink_system_time_message)
S_POS_TARGET_LOCAL = spec_for(M.MAVLink_position_target_local_ned_message)
S_ATT_TARGET = spec_for(M.MAVLink_attitude_target_message)
S_POS_TARGET_GLOBAL = spec_for(M.MAVLink_position_target_global_int_message)
S_MISSION_CURRENT = spec_for(M.MAVLink_mission_current_message)
S_EVENT_SEQUENCE = spec_for(M.MAVLink_current_event_sequence_message)
S_STATUSTEXT = spec_for(M.MAVLink_statustext_message)
S_COMMAND_ACK = spec_for(M.MAVLink_command_ack_message)
S_PARAM_VALUE = spec_for(M.MAVLink_param_value_message)

_PV_FLOAT = struct.Struct("<fHH16sB")
_PV_INT = struct.Struct("<iHH16sB")
_PV_UINT = struct.Struct("<IHH16sB")


def param_value_payload(name: str, value: float | int, ptype: int, count: int, index: int) -> bytes:
    """PARAM_VALUE payload packed from the value itself (byte-wise ints stay bit-exact)."""
    if ptype == 9:
        raw = _PV_FLOAT.pack(float(value), count, index, name.encode(), ptype)
    elif ptype == MAV_PARAM_TYPE_UINT32:
        raw = _PV_UINT.pack(int(value) & 0xFFFFFFFF, count, index, name.encode(), ptype)
    else:
        raw = _PV_INT.pack(int(value), count, index, name.encode(), ptype)
    trimmed = raw.rstrip(b"\x00")
    return trimmed if trimmed else raw[:1]


_NAN = float("nan")
_NAN21 = [_NAN] * 21
_ZERO4 = [0.0, 0.0, 0.0, 0.0]


def _clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


class TelemetryMixin:
    """Stream generators; expects MockVehicle's state attributes."""

    def _make_generators(self) -> dict[int, Callable[[float], tuple[MessageSpec, bytes] | None]]:
        return {
            M.MAVLINK_MSG_ID_HEARTBEAT: self._g_heartbeat,
            M.MAVLINK_MSG_ID_ATTITUDE: self._g_attitude,
            M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self._g_attitude_q,
            M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._g_local,
            M.MAVLINK_MSG_ID_ODOMETRY: self._g_odometry,
            M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._g_global,
            M.MAVLINK_MSG_ID_HIGHRES_IMU: self._g_highres,
            M.MAVLINK_MSG_ID_ALTITUDE: self._g_altitude,
            M.MAVLINK_MSG_ID_VFR_HUD: self._g_vfr,
            M.MAVLINK_MSG_ID_SYS_STATUS: self._g_sys_status,
            M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self._g_ext_state,
            M.MAVLINK_MSG_ID_GPS_RAW_INT: self._g_gps_raw,
            M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: self._g_origin,
            M.MAVLINK_MSG_ID_HOME_POSITION: self._g_home,
            M.MAVLINK_MSG_ID_BATTERY_STATUS: self._g_battery,
            M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: self._g_estimator,
            M.MAVLINK_MSG_ID_TIMESYNC: self._g_timesync,
            M.MAVLINK_MSG_ID_PING: self._g_ping,
            M.MAVLINK_MSG_ID_SYSTEM_TIME: self._g_system_time,
            M.MAVLINK_MSG_ID_ATTITUDE_TARGET: self._g_attitude_target,
            M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: self._g_target_local,
            M.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT: self._g_target_global,
            M.MAVLINK_MSG_ID_MISSION_CURRENT: self._g_mission_current,
            M.MAVLINK_MSG_ID_CURRENT_EVENT_SEQUENCE: self._g_event_sequence,
        }

    def can_generate(self, msgid: int) -> bool:
        return msgid in self._generators or msgid == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION

    def generate(
        self, msgid: int, now: float, force: bool = False
    ) -> tuple[MessageSpec, bytes] | None:
        """Encoded payload for a stream message (cached per tick and sample time, so both
        links share one encoding of the same sample)."""
        key = (self._tick, now)
        cached = self._payload_cache.get(msgid)
        if cached is not None and cached[0] == key and not force:
            return cached[1]  # type: ignore[return-value]
        gen = self._generators.get(msgid)
        if gen is None:
            return None
        self._force = force
        out = gen(now)
        self._payload_cache[msgid] = (key, out)  # type: ignore[assignment]
        return out

    def _emit_streams(self, now: float) -> None:
        if self.silent:
            return
        for lk in self.links.values():
            for msgid, count in lk.streams.due(now):
                if count == 1:
                    out = self.generate(msgid, now)
                    if out is not None:
                        lk.send_payload(*out)
                    continue
                # A stream faster than the physics tick (ATTITUDE at 100 Hz on 50 Hz physics)
                # sends each message as its own sample, time-stamped at its slot in the tick,
                # as PX4 emits a stream per estimator update, never the same sample twice.
                interval = lk.streams.streams[msgid].interval
                for k in range(count - 1, -1, -1):
                    out = self.generate(msgid, now - k * interval)
                    if out is None:
                        break
                    lk.send_payload(*out)

    def _boot_ms(self, now: float) -> int:
        return int((now - self.boot_time) * 1000) & 0xFFFFFFFF

    def _boot_us(self, now: float) -> int:
        return int((now - self.boot_time) * 1e6)

    def system_status(self) -> int:
        if self.failsafe:
            return M.MAV_STATE_CRITICAL
        if self.armed:
            return M.MAV_STATE_ACTIVE
        # PX4 reports UNINIT while its checks refuse arming in the current mode (10.1)
        return M.MAV_STATE_STANDBY if self.can_arm_in_mode() else M.MAV_STATE_UNINIT

    def _g_heartbeat(self, now: float):
        return S_HEARTBEAT, S_HEARTBEAT.payload(
            (
                self.mav_type,
                M.MAV_AUTOPILOT_PX4,
                self.mode.base_mode(self.armed),
                self.mode.custom_mode,
                self.system_status(),
                3,
            )
        )

    def _g_attitude(self, now: float):
        return S_ATTITUDE, S_ATTITUDE.payload(
            (self._boot_ms(now), self.roll, self.pitch, self.yaw, 0.0, 0.0, self.yaw_rate)
        )

    def quaternion(self) -> tuple[float, float, float, float]:
        cr, sr = math.cos(self.roll / 2), math.sin(self.roll / 2)
        cp, sp = math.cos(self.pitch / 2), math.sin(self.pitch / 2)
        cy, sy = math.cos(self.yaw / 2), math.sin(self.yaw / 2)
        return (
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        )

    def _g_attitude_q(self, now: float):
        q = self.quaternion()
        return S_ATTITUDE_Q, S_ATTITUDE_Q.payload(
            (self._boot_ms(now), q[0], q[1], q[2], q[3], 0.0, 0.0, self.yaw_rate, _ZERO4)
        )

    def _reported_pos(self) -> tuple[float, float, float]:
        g = self.gps_offset
        return (self.pos[0] + g[0], self.pos[1] + g[1], self.pos[2] + g[2])

    def _g_local(self, now: float):
        x, y, z = self._reported_pos()
        o = self.origin_ned
        v = self.vel
        return S_LOCAL_POS, S_LOCAL_POS.payload(
            (self._boot_ms(now), x - o[0], y - o[1], z - o[2], v[0], v[1], v[2])
        )

    def _g_odometry(self, now: float):
        x, y, z = self._reported_pos()
        o = self.origin_ned
        v = self.vel
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        vb = (c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2])
        return S_ODOMETRY, S_ODOMETRY.payload(
            (
                self._boot_us(now),
                M.MAV_FRAME_LOCAL_NED,
                M.MAV_FRAME_BODY_FRD,
                x - o[0],
                y - o[1],
                z - o[2],
                list(self.quaternion()),
                vb[0],
                vb[1],
                vb[2],
                0.0,
                0.0,
                self.yaw_rate,
                _NAN21,
                _NAN21,
                0,
                M.MAV_ESTIMATOR_TYPE_NAIVE,
                100,
            )
        )

    def _g_global(self, now: float):
        x, y, z = self._reported_pos()
        lat, lon, alt = self._proj.to_geodetic(x, y, z)
        v = self.vel
        hdg = int(math.degrees(self.yaw) * 100) % 36000
        rel = (self.home_ned[2] - z) * 1000.0
        return S_GLOBAL_POS, S_GLOBAL_POS.payload(
            (
                self._boot_ms(now),
                int(round(lat * 1e7)),
                int(round(lon * 1e7)),
                int(round(alt * 1000)),
                int(round(rel)),
                int(_clamp(v[0] * 100, -32768, 32767)),
                int(_clamp(v[1] * 100, -32768, 32767)),
                int(_clamp(v[2] * 100, -32768, 32767)),
                hdg,
            )
        )

    def _g_highres(self, now: float):
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        a = self.acc
        ax, ay = c * a[0] + s * a[1], -s * a[0] + c * a[1]
        alt = self.frame_origin.alt_m - self.pos[2]
        pressure = 1013.25 * (1 - 2.25577e-5 * alt) ** 5.25588
        return S_HIGHRES, S_HIGHRES.payload(
            (
                self._boot_us(now),
                ax,
                ay,
                a[2] - 9.80665,
                0.0,
                0.0,
                self.yaw_rate,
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

    def _g_altitude(self, now: float):
        alt = self.frame_origin.alt_m - self.pos[2]
        rel = self.home_ned[2] - self.pos[2]
        local = -(self.pos[2] - self.origin_ned[2])
        return S_ALTITUDE, S_ALTITUDE.payload(
            (self._boot_us(now), alt, alt, local, rel, _NAN, -self.pos[2])
        )

    def _g_vfr(self, now: float):
        v = self.vel
        gs = math.hypot(v[0], v[1])
        airspeed = (
            self.airspeed if self.airframe == FIXED_WING else math.sqrt(gs * gs + v[2] * v[2])
        )
        heading = int(math.degrees(self.yaw)) % 360
        throttle = 0
        if self.armed:
            throttle = 50 if self.airframe == MULTICOPTER else 65
            if self.landed:
                throttle = 0 if self.airframe == FIXED_WING else 10
        return S_VFR, S_VFR.payload(
            (airspeed, gs, heading, throttle, self.frame_origin.alt_m - self.pos[2], -v[2])
        )

    def _g_sys_status(self, now: float):
        present = _SENSORS | _CONTROL | _RC | _BATTERY | _PREARM | _LOGGING
        enabled = _SENSORS | _BATTERY | _PREARM | _LOGGING
        if self.armed:
            enabled |= _CONTROL
        health = _SENSORS | _CONTROL | _BATTERY | _PREARM | _LOGGING
        if self.arming_failure:
            health &= ~_PREARM
        if self.battery.remaining < self.p("BAT_CRIT_THR"):
            health &= ~_BATTERY
        b = self.battery
        return S_SYS_STATUS, S_SYS_STATUS.payload(
            (
                present,
                enabled,
                health,
                250,
                int(b.voltage * 1000),
                int(b.current_a * 100),
                int(round(b.remaining * 100)),
                0,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
            )
        )

    def _g_ext_state(self, now: float):
        return S_EXT_STATE, S_EXT_STATE.payload((0, self.landed_state))

    def _g_gps_raw(self, now: float):
        x, y, z = self._reported_pos()
        if self.gps_noise_std > 0:
            x += self.rng.gauss(0.0, self.gps_noise_std)
            y += self.rng.gauss(0.0, self.gps_noise_std)
        lat, lon, alt = self._proj.to_geodetic(x, y, z)
        v = self.vel
        gs = math.hypot(v[0], v[1])
        cog = int(math.degrees(math.atan2(v[1], v[0])) * 100) % 36000 if gs > 0.1 else 65535
        return S_GPS_RAW, S_GPS_RAW.payload(
            (
                self._boot_us(now),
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

    def _g_origin(self, now: float):
        o = self.origin
        return S_ORIGIN, S_ORIGIN.payload(
            (
                int(round(o.lat_deg * 1e7)),
                int(round(o.lon_deg * 1e7)),
                int(round(o.alt_m * 1000)),
                self._boot_us(now),
            )
        )

    def _g_home(self, now: float):
        h = self.home
        o = self.origin_ned
        hx, hy, hz = (self.home_ned[i] - o[i] for i in range(3))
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
                self._boot_us(now),
            )
        )

    def _g_battery(self, now: float):
        b = self.battery
        cells = [int(b.cell_voltage * 1000)] * b.cells + [65535] * (10 - b.cells)
        rem = b.remaining
        if rem < self.p("BAT_EMERGEN_THR"):
            charge = M.MAV_BATTERY_CHARGE_STATE_EMERGENCY
        elif rem < self.p("BAT_CRIT_THR"):
            charge = M.MAV_BATTERY_CHARGE_STATE_CRITICAL
        elif rem < self.p("BAT_LOW_THR"):
            charge = M.MAV_BATTERY_CHARGE_STATE_LOW
        else:
            charge = M.MAV_BATTERY_CHARGE_STATE_OK
        time_left = int(rem * b.capacity_mah * 3.6 / max(b.current_a, 0.1)) if self.armed else 0
        return S_BATTERY, S_BATTERY.payload(
            (
                0,
                M.MAV_BATTERY_FUNCTION_ALL,
                M.MAV_BATTERY_TYPE_LIPO,
                32767,
                cells[:10],
                int(b.current_a * 100),
                int(b.consumed_mah),
                -1,
                int(round(rem * 100)),
                time_left,
                charge,
                [0, 0, 0, 0],
                0,
                0,
            )
        )

    def _g_estimator(self, now: float):
        flags = (
            M.ESTIMATOR_ATTITUDE
            | M.ESTIMATOR_VELOCITY_HORIZ
            | M.ESTIMATOR_VELOCITY_VERT
            | M.ESTIMATOR_POS_HORIZ_REL
            | M.ESTIMATOR_POS_HORIZ_ABS
            | M.ESTIMATOR_POS_VERT_ABS
            | M.ESTIMATOR_PRED_POS_HORIZ_REL
            | M.ESTIMATOR_PRED_POS_HORIZ_ABS
        )
        return S_ESTIMATOR, S_ESTIMATOR.payload(
            (self._boot_us(now), flags, 0.05, 0.05, 0.05, 0.05, 0.0, 0.0, 0.5, 0.8)
        )

    def _g_timesync(self, now: float):
        return S_TIMESYNC, S_TIMESYNC.payload((0, int((now - self.boot_time) * 1e9)))

    def _g_ping(self, now: float):
        self._ping_seq = (self._ping_seq + 1) & 0xFFFFFFFF
        return S_PING, S_PING.payload((int((self._unix_offset + now) * 1e6), self._ping_seq, 0, 0))

    def _g_system_time(self, now: float):
        return S_SYSTEM_TIME, S_SYSTEM_TIME.payload(
            (int((self._unix_offset + now) * 1e6), self._boot_ms(now))
        )

    def _g_attitude_target(self, now: float):
        q = self.quaternion()
        thrust = 0.0
        if self.armed:
            thrust = 0.5 if self.airframe == MULTICOPTER else 0.65
        return S_ATT_TARGET, S_ATT_TARGET.payload(
            (self._boot_ms(now), 0, list(q), 0.0, 0.0, self.yaw_rate, thrust)
        )

    def _g_target_local(self, now: float):
        # streamed whenever the position controller has a target (measured 10 Hz on SITL,
        # also on the ground in Hold): the hold point when nothing else is commanded
        t = self.position_target if self.armed else self._hold_point()
        o = self.origin_ned
        v = self.velocity_target
        if t is None:  # velocity-only target (type_mask ignores position)
            x = y = z = 0.0
            mask = 0x0DC7
        else:
            x, y, z = t[0] - o[0], t[1] - o[1], t[2] - o[2]
            mask = 0x0DF8
        return S_POS_TARGET_LOCAL, S_POS_TARGET_LOCAL.payload(
            (self._boot_ms(now), 1, mask, x, y, z, v[0], v[1], v[2], 0.0, 0.0, 0.0, self.yaw, 0.0)
        )

    def _g_target_global(self, now: float):
        if not self.armed and not getattr(self, "_force", False):
            return None
        t = self.position_target or self.position_ned
        lat, lon, alt = self._proj.to_geodetic(*t)
        v = self.velocity_target
        return S_POS_TARGET_GLOBAL, S_POS_TARGET_GLOBAL.payload(
            (
                self._boot_ms(now),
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
                self.yaw,
                0.0,
            )
        )

    def _g_mission_current(self, now: float):
        return commands.mission_current_payload(self, force=getattr(self, "_force", False))

    def _g_event_sequence(self, now: float):
        """CURRENT_EVENT_SEQUENCE: the newest EVENT's sequence, so clients see gaps."""
        return S_EVENT_SEQUENCE, S_EVENT_SEQUENCE.payload((self.events.latest_sequence, 0))
