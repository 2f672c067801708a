"""The mock vehicle's shared flight state, its time base and the constants every part uses.

``VehicleState`` is plain data (no behaviour beyond kinematic bookkeeping): the parts of
``MockVehicle`` (commander, controller, telemetry, failsafes, mission glue, offboard) read
and write it, each through the fields it owns or needs. It lives at the bottom of the
package so no part has to import the vehicle to see it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar, overload

from companion.core.geodesy import GeoOrigin
from companion.core.geometry import wrap_pi

from .geo import ScalarProjection
from .modes import FlightMode
from .params import ParamStore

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

G = 9.80665
Vec3 = tuple[float, float, float]


def clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


T = TypeVar("T")


class StateField(Generic[T]):
    """An attribute that lives in one of its owner's parts (by default ``state``, the shared
    ``VehicleState``): the vehicle keeps its public attributes (``v.armed``, ``v.pos``,
    ``v.statustexts``) while the parts own the values."""

    def __init__(self, part: str = "state", name: str = "") -> None:
        self.part = part
        self.name = name

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = self.name or name

    @overload
    def __get__(self, obj: None, objtype: type | None = None) -> StateField[T]: ...

    @overload
    def __get__(self, obj: object, objtype: type | None = None) -> T: ...

    def __get__(self, obj: Any, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        return getattr(getattr(obj, self.part), self.name)

    def __set__(self, obj: Any, value: T) -> None:
        setattr(getattr(obj, self.part), self.name, value)


class ParamReader:
    """``p(name)``: a parameter as a number (int parameters stay exact ints)."""

    def __init__(self, params: ParamStore) -> None:
        self.params = params
        self._values = params.values

    def p(self, name: str) -> float:
        return self._values[name]


@dataclass
class TimeBase:
    """Boot-relative and wall-clock time stamps. ``unix_offset`` comes from the injected
    wall clock once at boot, so a lockstep run's SYSTEM_TIME/PING are deterministic."""

    boot_time: float
    unix_offset: float

    @classmethod
    def at_boot(cls, now: float, wall_clock: Callable[[], float]) -> TimeBase:
        return cls(boot_time=now, unix_offset=wall_clock() - now)

    def boot_ms(self, now: float) -> int:
        return int((now - self.boot_time) * 1000) & 0xFFFFFFFF

    def boot_us(self, now: float) -> int:
        return int((now - self.boot_time) * 1e6)

    def boot_ns(self, now: float) -> int:
        return int((now - self.boot_time) * 1e9)

    def unix_us(self, now: float) -> int:
        return int((self.unix_offset + now) * 1e6)


@dataclass
class VehicleState:
    """Where the vehicle is, what it is doing and where it is going (fleet-frame NED)."""

    sysid: int
    airframe: str
    frame_origin: GeoOrigin
    proj: ScalarProjection
    origin_ned: Vec3
    origin: GeoOrigin
    home_ned: Vec3
    home: GeoOrigin
    pos: list[float]
    yaw: float
    now: float  # time of the last update (texts stamped without an explicit time)
    vel: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    acc: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    yaw_rate: float = 0.0
    airspeed: float = 0.0
    track: float = 0.0
    gamma: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    # flight state
    armed: bool = False
    mode: FlightMode = FlightMode.HOLD
    landed: bool = True
    landed_state: int = LANDED_ON_GROUND
    failsafe: bool = False
    failsafe_reason: str = ""
    arming_failure: str | None = None
    armed_at: float = 0.0
    landed_at: float = 0.0
    took_off_since_arming: bool = False
    ground_since: float | None = None
    speed_override: float | None = None
    # targets
    hold_target: Vec3 = (0.0, 0.0, 0.0)
    takeoff_target: Vec3 | None = None
    takeoff_yaw: float | None = None
    takeoff_started: float = 0.0
    rtl_phase: str = ""
    rtl_phase_since: float = 0.0
    rtl_climb_xy: tuple[float, float] = (0.0, 0.0)
    rtl_return_z: float = 0.0
    land_xy: tuple[float, float] = (0.0, 0.0)
    position_target: Vec3 | None = None
    velocity_target: Vec3 = (0.0, 0.0, 0.0)
    # faults
    gps_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    gps_noise_std: float = 0.0
    # environment and airframe faults (the campaign's wind and mid-air stall): the air's
    # velocity now (NED m/s), what the velocity loop has learnt of it and not yet; the time
    # from which the vehicle holds where it is whatever it is told (a stuck controller)
    wind: Vec3 = (0.0, 0.0, 0.0)
    wind_est: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    wind_residual: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    stall_at: float | None = None
    stall_point: Vec3 | None = None  # where it stalled (it holds there)

    @property
    def fixed_wing(self) -> bool:
        return self.airframe == FIXED_WING

    @property
    def position_ned(self) -> Vec3:
        return (self.pos[0], self.pos[1], self.pos[2])

    @property
    def velocity_ned(self) -> Vec3:
        return (self.vel[0], self.vel[1], self.vel[2])

    @property
    def altitude(self) -> float:
        """Metres above the ground (home level)."""
        return -self.pos[2]

    def hold_point(self) -> Vec3:
        if self.landed:
            return (self.pos[0], self.pos[1], 0.0)
        return (self.pos[0], self.pos[1], self.pos[2])

    def set_home(self, ned: Vec3) -> None:
        self.home_ned = ned
        lat, lon, alt = self.proj.to_geodetic(*ned)
        self.home = GeoOrigin(lat, lon, alt)

    def reported_pos(self) -> Vec3:
        g = self.gps_offset
        return (self.pos[0] + g[0], self.pos[1] + g[1], self.pos[2] + g[2])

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

    # ------------------------------------------------------------------ kinematics
    def apply_kinematics(
        self,
        pos: list[float],
        vel: list[float],
        acc: list[float],
        yaw: float,
        airspeed: float,
        track: float,
        gamma: float,
        dt: float,
    ) -> None:
        """Take the stepped state (plain floats); derives attitude for the telemetry."""
        if dt > 0:
            self.yaw_rate = float(wrap_pi(yaw - self.yaw)) / dt
        self.pos, self.vel, self.acc = pos, vel, acc
        self.yaw, self.airspeed, self.track, self.gamma = yaw, airspeed, track, gamma
        if self.airframe == FIXED_WING:
            self.roll = math.atan2(self.airspeed * self.yaw_rate, G) if not self.landed else 0.0
            self.pitch = gamma
        else:
            c, s = math.cos(yaw), math.sin(yaw)
            a_fwd = c * acc[0] + s * acc[1]
            a_right = -s * acc[0] + c * acc[1]
            self.pitch = -math.atan2(a_fwd, G)
            self.roll = math.atan2(a_right, G)

    def freeze(self) -> None:
        self.vel = [0.0, 0.0, 0.0]
        self.acc = [0.0, 0.0, 0.0]
        self.yaw_rate = 0.0
        self.roll = self.pitch = 0.0
        if self.airframe == FIXED_WING:
            self.airspeed = 0.0
            self.gamma = 0.0
