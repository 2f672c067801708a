"""Always-current telemetry of one vehicle, updated in place from its MAVLink messages.

Readers take ``vehicle.telemetry`` at any moment; each group carries the clock time of its
last update, so staleness is a subtraction (the agent's failsafes depend on that).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from companion.dialect import mavlink
from companion.vehicle.modes import FlightMode, decode_custom_mode

NEVER = float("-inf")

# SYS_STATUS sensor bits MAVSDK reads for health.
SENSOR_GYRO = 1
SENSOR_ACCEL = 2
SENSOR_MAG = 4
SENSOR_GPS = 32
SENSOR_PREARM = 0x10000000

LANDED_UNDEFINED = 0
LANDED_ON_GROUND = 1
LANDED_IN_AIR = 2
LANDED_TAKEOFF = 3
LANDED_LANDING = 4


@dataclass
class Health:
    gyro_ok: bool = False
    accel_ok: bool = False
    mag_ok: bool = False
    gps_ok: bool = False
    prearm_ok: bool = False
    home_ok: bool = False
    local_position_ok: bool = False
    global_position_ok: bool = False

    @property
    def ready_to_fly(self) -> bool:
        """What the agent waits for before arming (MAVSDK's health_all_ok)."""
        return (
            self.gyro_ok
            and self.accel_ok
            and self.gps_ok
            and self.home_ok
            and self.local_position_ok
            and self.global_position_ok
        )

    def missing(self) -> list[str]:
        return [k for k, v in self.__dict__.items() if not v]


@dataclass
class Telemetry:
    sysid: int
    # local NED about the vehicle's own origin (LOCAL_POSITION_NED)
    position_ned: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    velocity_ned: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    t_local: float = NEVER
    # global (GLOBAL_POSITION_INT)
    lat_deg: float = math.nan
    lon_deg: float = math.nan
    alt_amsl_m: float = math.nan
    relative_alt_m: float = math.nan
    velocity_global_ned: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    heading_deg: float = math.nan
    t_global: float = NEVER
    # attitude (ATTITUDE), radians
    roll: float = math.nan
    pitch: float = math.nan
    yaw: float = math.nan
    t_attitude: float = NEVER
    # HEARTBEAT
    armed: bool = False
    base_mode: int = 0
    custom_mode: int = 0
    flight_mode: FlightMode = FlightMode.UNKNOWN
    system_status: int = 0
    mav_type: int = 0
    autopilot: int = 0
    t_heartbeat: float = NEVER
    # EXTENDED_SYS_STATE
    landed_state: int = LANDED_UNDEFINED
    t_landed: float = NEVER
    # battery (SYS_STATUS / BATTERY_STATUS)
    battery_voltage_v: float = math.nan
    battery_remaining_pct: float = math.nan
    # home (HOME_POSITION)
    home_lat_deg: float = math.nan
    home_lon_deg: float = math.nan
    home_alt_m: float = math.nan
    home_ned: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    t_home: float = NEVER
    health: Health = field(default_factory=Health)
    # ESTIMATOR_STATUS: the EKF's 1-std horizontal position accuracy, m (NaN: none yet or
    # not believable); the separation filter widens this vehicle's margin to it
    position_accuracy_m: float = math.nan
    t_estimator: float = NEVER
    # mission progress (MISSION_CURRENT / MISSION_ITEM_REACHED)
    mission_seq: int = -1
    mission_total: int = 0
    mission_state: int = 0
    mission_reached: int = -1
    statustexts: deque[tuple[float, int, str]] = field(default_factory=lambda: deque(maxlen=50))
    # position samples pass this first (companion.safety.plausibility); False: not stored
    gate: Callable[[Any, float], bool] | None = field(default=None, repr=False)

    @property
    def in_air(self) -> bool:
        return self.landed_state in (LANDED_IN_AIR, LANDED_LANDING, LANDED_TAKEOFF)

    @property
    def altitude_m(self) -> float:
        """Altitude above home (-z)."""
        return self.relative_alt_m

    def position_age(self, now: float) -> float:
        return now - max(self.t_global, self.t_local)


def _update_heartbeat(t: Telemetry, m: Any, now: float) -> None:
    t.base_mode, t.custom_mode = m.base_mode, m.custom_mode
    t.armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    t.flight_mode = decode_custom_mode(m.custom_mode)
    t.system_status, t.mav_type, t.autopilot = m.system_status, m.type, m.autopilot
    t.t_heartbeat = now


def _update_local(t: Telemetry, m: Any, now: float) -> None:
    if t.gate is not None and not t.gate(m, now):
        return
    t.position_ned = (m.x, m.y, m.z)
    t.velocity_ned = (m.vx, m.vy, m.vz)
    t.t_local = now
    t.health.local_position_ok = True


def _update_global(t: Telemetry, m: Any, now: float) -> None:
    if t.gate is not None and not t.gate(m, now):
        return
    t.lat_deg, t.lon_deg = m.lat * 1e-7, m.lon * 1e-7
    t.alt_amsl_m, t.relative_alt_m = m.alt * 1e-3, m.relative_alt * 1e-3
    t.velocity_global_ned = (m.vx * 0.01, m.vy * 0.01, m.vz * 0.01)
    t.heading_deg = m.hdg * 0.01 if m.hdg != 65535 else math.nan
    t.t_global = now
    t.health.global_position_ok = True


def _update_attitude(t: Telemetry, m: Any, now: float) -> None:
    t.roll, t.pitch, t.yaw = m.roll, m.pitch, m.yaw
    t.t_attitude = now


def _update_ext(t: Telemetry, m: Any, now: float) -> None:
    t.landed_state = m.landed_state
    t.t_landed = now


ACCURACY_MAX_M = 1000.0  # a larger (or negative, NaN) report is no figure: kept unknown


def _update_estimator(t: Telemetry, m: Any, now: float) -> None:
    acc = float(m.pos_horiz_accuracy)
    t.position_accuracy_m = acc if 0.0 <= acc <= ACCURACY_MAX_M else math.nan
    t.t_estimator = now


def _update_sys_status(t: Telemetry, m: Any, now: float) -> None:
    ok = m.onboard_control_sensors_health
    h = t.health
    h.gyro_ok = bool(ok & SENSOR_GYRO)
    h.accel_ok = bool(ok & SENSOR_ACCEL)
    h.mag_ok = bool(ok & SENSOR_MAG)
    h.gps_ok = bool(ok & SENSOR_GPS)
    h.prearm_ok = bool(ok & SENSOR_PREARM)
    if m.voltage_battery != 65535:
        t.battery_voltage_v = m.voltage_battery * 1e-3
    if m.battery_remaining >= 0:
        t.battery_remaining_pct = float(m.battery_remaining)


def _update_battery(t: Telemetry, m: Any, now: float) -> None:
    if m.battery_remaining >= 0:
        t.battery_remaining_pct = float(m.battery_remaining)


def _update_home(t: Telemetry, m: Any, now: float) -> None:
    t.home_lat_deg, t.home_lon_deg, t.home_alt_m = (
        m.latitude * 1e-7,
        m.longitude * 1e-7,
        m.altitude * 1e-3,
    )
    t.home_ned = (m.x, m.y, m.z)
    t.t_home = now
    t.health.home_ok = True


def _update_mission_current(t: Telemetry, m: Any, now: float) -> None:
    t.mission_seq = m.seq
    t.mission_total = getattr(m, "total", 0)
    t.mission_state = getattr(m, "mission_state", 0)


def _update_reached(t: Telemetry, m: Any, now: float) -> None:
    t.mission_reached = m.seq


def _update_text(t: Telemetry, m: Any, now: float) -> None:
    text = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
    t.statustexts.append((now, m.severity, text.rstrip("\x00").rstrip()))


UPDATERS = {
    mavlink.MAVLINK_MSG_ID_HEARTBEAT: _update_heartbeat,
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: _update_local,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: _update_global,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: _update_attitude,
    mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: _update_ext,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: _update_sys_status,
    mavlink.MAVLINK_MSG_ID_ESTIMATOR_STATUS: _update_estimator,
    mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: _update_battery,
    mavlink.MAVLINK_MSG_ID_HOME_POSITION: _update_home,
    mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: _update_mission_current,
    mavlink.MAVLINK_MSG_ID_MISSION_ITEM_REACHED: _update_reached,
    mavlink.MAVLINK_MSG_ID_STATUSTEXT: _update_text,
}
