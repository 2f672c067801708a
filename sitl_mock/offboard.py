"""Offboard setpoints as PX4's mavlink_receiver interprets them.

SET_POSITION_TARGET_LOCAL_NED in MAV_FRAME_LOCAL_NED (1) or MAV_FRAME_BODY_NED (8) and
SET_POSITION_TARGET_GLOBAL_INT in the global frames; every field whose type_mask bit is
set is ignored (NaN here). BODY_NED rotates velocity and acceleration by the current yaw.
Unsupported frames return None: PX4 drops them, so they do not count as proof of life.
``OffboardInput`` is the vehicle part that owns the latest setpoint and its age.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .link import VehicleLink
from .state import ParamReader, Vec3, VehicleState

MAV_FRAME_GLOBAL = 0
MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_INT = 5
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_FRAME_BODY_NED = 8
MAV_FRAME_GLOBAL_TERRAIN_ALT = 10
MAV_FRAME_GLOBAL_TERRAIN_ALT_INT = 11

IGNORE_PX, IGNORE_PY, IGNORE_PZ = 1, 2, 4
IGNORE_VX, IGNORE_VY, IGNORE_VZ = 8, 16, 32
IGNORE_AX, IGNORE_AY, IGNORE_AZ = 64, 128, 256
FORCE_SET = 512
IGNORE_YAW = 1024
IGNORE_YAW_RATE = 2048

LOCAL_FRAMES = (MAV_FRAME_LOCAL_NED, MAV_FRAME_BODY_NED)
GLOBAL_FRAMES = (
    MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_FRAME_GLOBAL_INT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
)
NAN = float("nan")


@dataclass
class OffboardSetpoint:
    """Position (local NED of the vehicle's own origin), velocity, acceleration, yaw."""

    pos: tuple[float, float, float] | None
    vel: tuple[float, float, float] | None
    acc: tuple[float, float, float] | None
    yaw: float | None
    yaw_rate: float | None
    frame: int
    type_mask: int
    time: float

    @property
    def kind(self) -> str:
        if self.pos is not None:
            return "position"
        if self.vel is not None:
            return "velocity"
        if self.acc is not None:
            return "acceleration"
        return "none"


def _vec(mask: int, bits: tuple[int, int, int], vals: tuple[float, float, float]) -> Vec3 | None:
    comps = (
        NAN if mask & bits[0] else float(vals[0]),
        NAN if mask & bits[1] else float(vals[1]),
        NAN if mask & bits[2] else float(vals[2]),
    )
    if all(math.isnan(c) for c in comps):
        return None
    return comps


def _rotate(v: Vec3 | None, yaw: float) -> Vec3 | None:
    if v is None:
        return None
    c, s = math.cos(yaw), math.sin(yaw)
    x = v[0] if math.isfinite(v[0]) else 0.0
    y = v[1] if math.isfinite(v[1]) else 0.0
    return (c * x - s * y, s * x + c * y, v[2])


def _yaws(mask: int, yaw: float, yaw_rate: float) -> tuple[float | None, float | None]:
    y = None if mask & IGNORE_YAW or not math.isfinite(yaw) else float(yaw)
    r = None if mask & IGNORE_YAW_RATE or not math.isfinite(yaw_rate) else float(yaw_rate)
    return y, r


def from_local_ned(msg: Any, now: float, current_yaw: float) -> OffboardSetpoint | None:
    """Decode SET_POSITION_TARGET_LOCAL_NED; None for an unsupported frame."""
    frame = msg.coordinate_frame
    if frame not in LOCAL_FRAMES:
        return None
    mask = msg.type_mask
    pos = _vec(mask, (IGNORE_PX, IGNORE_PY, IGNORE_PZ), (msg.x, msg.y, msg.z))
    vel = _vec(mask, (IGNORE_VX, IGNORE_VY, IGNORE_VZ), (msg.vx, msg.vy, msg.vz))
    acc = _vec(mask, (IGNORE_AX, IGNORE_AY, IGNORE_AZ), (msg.afx, msg.afy, msg.afz))
    if frame == MAV_FRAME_BODY_NED:
        vel = _rotate(vel, current_yaw)
        acc = _rotate(acc, current_yaw)
    yaw, yaw_rate = _yaws(mask, msg.yaw, msg.yaw_rate)
    return OffboardSetpoint(pos, vel, acc, yaw, yaw_rate, frame, mask, now)


def from_global_int(
    msg: Any, now: float, to_local: Callable[[float, float, float], Vec3], home_alt: float
) -> OffboardSetpoint | None:
    """Decode SET_POSITION_TARGET_GLOBAL_INT; ``to_local(lat, lon, alt_amsl)`` -> NED."""
    frame = msg.coordinate_frame
    if frame not in GLOBAL_FRAMES:
        return None
    mask = msg.type_mask
    pos = None
    if (mask & (IGNORE_PX | IGNORE_PY | IGNORE_PZ)) != (IGNORE_PX | IGNORE_PY | IGNORE_PZ):
        alt = float(msg.alt)
        if frame in (MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
            alt += home_alt
        elif frame in (MAV_FRAME_GLOBAL_TERRAIN_ALT, MAV_FRAME_GLOBAL_TERRAIN_ALT_INT):
            alt += home_alt  # flat terrain at home altitude
        n, e, d = to_local(msg.lat_int * 1e-7, msg.lon_int * 1e-7, alt)
        pos = (
            NAN if mask & IGNORE_PX else n,
            NAN if mask & IGNORE_PY else e,
            NAN if mask & IGNORE_PZ else d,
        )
    vel = _vec(mask, (IGNORE_VX, IGNORE_VY, IGNORE_VZ), (msg.vx, msg.vy, msg.vz))
    acc = _vec(mask, (IGNORE_AX, IGNORE_AY, IGNORE_AZ), (msg.afx, msg.afy, msg.afz))
    yaw, yaw_rate = _yaws(mask, msg.yaw, msg.yaw_rate)
    return OffboardSetpoint(pos, vel, acc, yaw, yaw_rate, frame, mask, now)


class OffboardInput:
    """The latest offboard setpoint and when one last arrived (PX4's offboard signal)."""

    def __init__(self, state: VehicleState, params: ParamReader, compid: int) -> None:
        self._state = state
        self._params = params
        self._compid = compid
        self.sp: OffboardSetpoint | None = None
        self.last_setpoint_time = -1e9

    def _addressed(self, msg: Any) -> bool:
        return bool(
            msg.target_system == self._state.sysid and msg.target_component in (self._compid, 0)
        )

    def signal_ok(self, now: float) -> bool:
        return now - self.last_setpoint_time < self._params.p("COM_OF_LOSS_T")

    def reset(self) -> None:
        self.sp = None
        self.last_setpoint_time = -1e9

    def _signal(self, sp: OffboardSetpoint, now: float) -> None:
        self.sp = sp
        self.last_setpoint_time = now

    def on_local_ned(self, msg: Any, link: VehicleLink, now: float) -> None:
        if not self._addressed(msg):
            return
        sp = from_local_ned(msg, now, self._state.yaw)
        if sp is not None:
            if sp.pos is not None:
                o = self._state.origin_ned
                sp.pos = (sp.pos[0] + o[0], sp.pos[1] + o[1], sp.pos[2] + o[2])
            self._signal(sp, now)

    def on_global_int(self, msg: Any, link: VehicleLink, now: float) -> None:
        if not self._addressed(msg):
            return
        st = self._state
        sp = from_global_int(msg, now, st.proj.to_ned, st.home.alt_m)
        if sp is not None:
            self._signal(sp, now)

    def on_attitude_target(self, msg: Any, link: VehicleLink, now: float) -> None:
        if not self._addressed(msg):
            return
        # proof of life only; attitude control is not simulated: hold velocity 0
        self.last_setpoint_time = now
        if self.sp is None:
            self.sp = OffboardSetpoint(None, (0.0, 0.0, 0.0), None, None, None, 1, 0, now)
