"""Flight control of the mock vehicle: what velocity each PX4 mode commands.

``Controller`` turns the current mode and state into a ``Command`` (a velocity set-point in
the fleet frame plus optional yaw / yaw rate) for the dynamics model: PX4-ish position loops
with the MPC_* limits for the multicopter, loiter circles and climb-outs for the fixed wing
(which cannot hover). It owns no flight state beyond the RTL phase it advances; it reads the
offboard setpoint and the mission executor's target from their parts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .mission_glue import MissionGlue
from .modes import FlightMode
from .offboard import OffboardInput
from .reporting import Reporter
from .rtl import descend_altitude, land_speed
from .state import SEV_INFO, ParamReader, Vec3, VehicleState
from .state import clamp as _clamp


@dataclass
class Command:
    """A velocity command for the dynamics model (fleet frame)."""

    vel: Vec3
    yaw: float | None = None
    yaw_rate: float | None = None
    frozen: bool = False  # on the ground: physics must not move the vehicle


def _finite_or_zero(v: Vec3) -> Vec3:
    """Components PX4 ignores (NaN) count as 0."""
    return (
        v[0] if math.isfinite(v[0]) else 0.0,
        v[1] if math.isfinite(v[1]) else 0.0,
        v[2] if math.isfinite(v[2]) else 0.0,
    )


class Controller:
    """Mode -> velocity command."""

    def __init__(
        self,
        state: VehicleState,
        params: ParamReader,
        offboard: OffboardInput,
        mission: MissionGlue,
        reporter: Reporter,
    ) -> None:
        self.s = state
        self._params = params.params.values
        self.p = params.p
        self.offboard = offboard
        self.mission = mission
        self.reporter = reporter

    def control(self, now: float) -> Command:
        """Velocity command for the dynamics model for the current mode and state."""
        if not self.s.armed:
            if self.s.landed:
                return Command((0.0, 0.0, 0.0), frozen=True)
            return Command((0.0, 0.0, 15.0))  # motors off in the air: it falls
        if self.s.landed and not self.wants_to_fly(now):
            return Command((0.0, 0.0, 0.0), frozen=True)
        if self.s.stall_at is not None and now >= self.s.stall_at and not self.s.landed:
            return self._stalled()
        cmd = self._control_fw(now) if self.s.fixed_wing else self._control_mc(now)
        self.s.velocity_target = cmd.vel  # for POSITION_TARGET_* streams
        return cmd

    def _stalled(self) -> Command:
        """The stall fault: deaf to every command, it holds the point where it stalled, as
        PX4's position controller would (gusts push it off and it comes back)."""
        if self.s.stall_point is None:
            self.s.stall_point = (self.s.pos[0], self.s.pos[1], self.s.pos[2])
        up, down = self.p("MPC_Z_V_AUTO_UP"), self.p("MPC_Z_V_AUTO_DN")
        return Command(
            self._limit_mc(self._goto_velocity(self.s.stall_point, self._cruise(), up, down))
        )

    def wants_to_fly(self, now: float) -> bool:
        mode = self.s.mode
        if mode == FlightMode.TAKEOFF:
            return now - self.s.takeoff_started >= self.p("COM_SPOOLUP_TIME")
        if mode == FlightMode.OFFBOARD:
            sp = self.offboard.sp
            if sp is None:
                return False
            if sp.pos is not None and math.isfinite(sp.pos[2]):
                return sp.pos[2] < self.s.pos[2] - 0.1
            if sp.vel is not None and math.isfinite(sp.vel[2]):
                return sp.vel[2] < -0.05
            if sp.acc is not None and math.isfinite(sp.acc[2]):
                return sp.acc[2] < -0.05
            return False
        if mode == FlightMode.HOLD:
            return self.s.hold_target[2] < -0.3
        if mode == FlightMode.MISSION:
            t = self.mission.target
            return self.mission.executor is not None and t is not None and t[2] < -0.3
        return False

    def _goto_velocity(
        self, target: tuple[float, float, float], speed_xy: float, up: float, down: float
    ) -> tuple[float, float, float]:
        """PX4-ish position loop: P on the error, limited to the mode's speeds."""
        ex = target[0] - self.s.pos[0]
        ey = target[1] - self.s.pos[1]
        ez = target[2] - self.s.pos[2]
        kp = self.p("MPC_XY_P")
        vx, vy = kp * ex, kp * ey
        h = math.hypot(vx, vy)
        if h > speed_xy:
            vx, vy = vx * speed_xy / h, vy * speed_xy / h
        vz = _clamp(self.p("MPC_Z_P") * ez, -up, down)
        return (vx, vy, vz)

    def _limit_mc(self, v: Vec3, xy_max: float | None = None) -> Vec3:
        xy = self.p("MPC_XY_VEL_MAX") if xy_max is None else xy_max
        vx, vy, vz = v
        h = math.hypot(vx, vy)
        if h > xy:
            vx, vy = vx * xy / h, vy * xy / h
        vz = _clamp(vz, -self.p("MPC_Z_VEL_MAX_UP"), self.p("MPC_Z_VEL_MAX_DN"))
        return (vx, vy, vz)

    def _cruise(self) -> float:
        if self.s.speed_override is not None and self.s.speed_override > 0:
            return min(self.s.speed_override, self.p("MPC_XY_VEL_MAX"))
        return self.p("MPC_XY_CRUISE")

    def _control_mc(self, now: float) -> Command:
        mode = self.s.mode
        up, down = self.p("MPC_Z_V_AUTO_UP"), self.p("MPC_Z_V_AUTO_DN")
        if mode == FlightMode.OFFBOARD:
            return self._offboard_mc(now)
        if mode == FlightMode.TAKEOFF and self.s.takeoff_target is not None:
            ramp_t = max(self.p("MPC_TKO_RAMP_T"), 0.1)
            since = now - self.s.takeoff_started - self.p("COM_SPOOLUP_TIME")
            ramp = _clamp(since / ramp_t, 0.02, 1.0)  # PX4 ramps the climb speed up
            v = self._goto_velocity(
                self.s.takeoff_target, self._cruise(), self.p("MPC_TKO_SPEED") * ramp, down
            )
            self.s.position_target = self.s.takeoff_target
            return Command(self._limit_mc(v), yaw=self.s.takeoff_yaw)
        if mode == FlightMode.LAND:
            speed = land_speed(self.s.altitude, self._params)
            vx, vy, _ = self._goto_velocity(
                (self.s.land_xy[0], self.s.land_xy[1], 0.0), self._cruise(), up, down
            )
            self.s.position_target = (self.s.land_xy[0], self.s.land_xy[1], 0.0)
            return Command(self._limit_mc((vx, vy, speed)))
        if mode == FlightMode.RTL:
            return Command(self._limit_mc(self._rtl_mc(now)))
        if mode == FlightMode.MISSION and self.mission.executor is not None:
            return self._mission_control(now)
        # HOLD, POSCTL, ALTCTL, READY, and anything else: hold position
        self.s.position_target = self.s.hold_target
        v = self._goto_velocity(self.s.hold_target, self._cruise(), up, down)
        return Command(self._limit_mc(v))

    def _rtl_mc(self, now: float) -> tuple[float, float, float]:
        up, down = self.p("MPC_Z_V_AUTO_UP"), self.p("MPC_Z_V_AUTO_DN")
        home = self.s.home_ned
        ret_z = self.s.rtl_return_z  # PX4's return altitude, set when RTL started (rtl.py)
        phase = self.s.rtl_phase
        if phase == "climb":  # straight up where RTL started
            xy = self.s.rtl_climb_xy
            target = (xy[0], xy[1], min(ret_z, self.s.pos[2]))
            if self.s.pos[2] <= ret_z + self.p("NAV_MC_ALT_RAD"):
                self._rtl_next("return", now)
        elif phase == "return":
            target = (home[0], home[1], ret_z)
            if math.hypot(home[0] - self.s.pos[0], home[1] - self.s.pos[1]) < self.p("NAV_ACC_RAD"):
                self._rtl_next("descend", now)  # PX4: descend, wait RTL_LAND_DELAY, land
        elif phase == "descend":
            dz = home[2] - descend_altitude(home[2] - ret_z, self._params)
            target = (home[0], home[1], max(self.s.pos[2], dz))
            if self.s.pos[2] >= dz - self.p("NAV_MC_ALT_RAD"):
                self._rtl_next("loiter", now)
        elif phase == "loiter":
            target = (home[0], home[1], self.s.pos[2])
            delay = self.p("RTL_LAND_DELAY")
            if delay >= 0 and now - self.s.rtl_phase_since >= delay:
                self._rtl_next("land", now)
                self.reporter.statustext("RTL: land at destination", SEV_INFO, now)
        else:  # land
            speed = land_speed(self.s.altitude, self._params)
            vx, vy, _ = self._goto_velocity((home[0], home[1], 0.0), self._cruise(), up, down)
            self.s.position_target = (home[0], home[1], 0.0)
            return (vx, vy, speed)
        self.s.position_target = target
        return self._goto_velocity(target, self._cruise(), up, down)

    def _rtl_next(self, phase: str, now: float) -> None:
        self.s.rtl_phase = phase
        self.s.rtl_phase_since = now

    def _offboard_mc(self, now: float) -> Command:
        sp = self.offboard.sp
        if sp is None:
            return Command((0.0, 0.0, 0.0))
        up, down = self.p("MPC_Z_VEL_MAX_UP"), self.p("MPC_Z_VEL_MAX_DN")
        xy_max = self.p("MPC_XY_VEL_MAX")
        if sp.pos is not None:
            px = sp.pos[0] if math.isfinite(sp.pos[0]) else self.s.pos[0]
            py = sp.pos[1] if math.isfinite(sp.pos[1]) else self.s.pos[1]
            pz = sp.pos[2] if math.isfinite(sp.pos[2]) else self.s.pos[2]
            v = list(self._goto_velocity((px, py, pz), xy_max, up, down))
            if sp.vel is not None:
                for i in range(3):
                    if math.isfinite(sp.vel[i]):
                        v[i] += sp.vel[i]
            self.s.position_target = (px, py, pz)
            vel: Vec3 = (v[0], v[1], v[2])
        elif sp.vel is not None:
            vel = _finite_or_zero(sp.vel)
            self.s.position_target = None
        elif sp.acc is not None:
            tau = 0.35
            a = _finite_or_zero(sp.acc)
            cur = self.s.vel
            vel = (cur[0] + a[0] * tau, cur[1] + a[1] * tau, cur[2] + a[2] * tau)
            self.s.position_target = None
        else:
            vel = (0.0, 0.0, 0.0)
        return Command(self._limit_mc(vel), yaw=sp.yaw, yaw_rate=sp.yaw_rate)

    # fixed-wing ------------------------------------------------------------------------
    def _fw_loiter(self, center: Vec3, radius: float | None = None) -> Vec3:
        r = self.p("NAV_LOITER_RAD") if radius is None else radius
        r = max(abs(r), 1.0)
        trim = self._fw_speed()
        dx, dy = self.s.pos[0] - center[0], self.s.pos[1] - center[1]
        d = math.hypot(dx, dy)
        if d < 1e-3:
            dx, dy, d = math.cos(self.s.track), math.sin(self.s.track), 1.0
        ux, uy = dx / d, dy / d  # outward
        tx, ty = -uy, ux  # clockwise tangent
        k = _clamp((r - d) / r * 2.0, -2.0, 2.0)
        vx, vy = tx + k * ux, ty + k * uy
        n = math.hypot(vx, vy)
        vz = _clamp(
            0.5 * (center[2] - self.s.pos[2]), -self.p("FW_T_CLMB_MAX"), self.p("FW_T_SINK_MAX")
        )
        return (trim * vx / n, trim * vy / n, vz)

    def _fw_speed(self) -> float:
        if self.s.speed_override is not None and self.s.speed_override > 0:
            return _clamp(self.s.speed_override, self.p("FW_AIRSPD_MIN"), self.p("FW_AIRSPD_MAX"))
        return self.p("FW_AIRSPD_TRIM")

    def _fw_goto(
        self, target: tuple[float, float, float], loiter_near: bool = True
    ) -> tuple[float, float, float]:
        """Fly towards a point; with ``loiter_near`` (a hold / reposition point) circle it once
        within the loiter radius. Mission waypoints pass ``loiter_near=False``: their
        acceptance radius (~ the turn radius) is far inside the loiter radius, so the
        aircraft must fly at the point itself, as PX4's mission navigation does."""
        dx, dy = target[0] - self.s.pos[0], target[1] - self.s.pos[1]
        d = math.hypot(dx, dy)
        if d < 1e-6 or (loiter_near and d < self.p("NAV_LOITER_RAD") * 1.2):
            return self._fw_loiter(target)
        s = self._fw_speed()
        vz = _clamp(
            0.5 * (target[2] - self.s.pos[2]), -self.p("FW_T_CLMB_MAX"), self.p("FW_T_SINK_MAX")
        )
        return (s * dx / d, s * dy / d, vz)

    def _control_fw(self, now: float) -> Command:
        mode = self.s.mode
        s = self._fw_speed()
        if mode == FlightMode.TAKEOFF and self.s.takeoff_target is not None:
            climb = self.p("FW_T_CLMB_MAX")
            self.s.position_target = self.s.takeoff_target
            return Command((s * math.cos(self.s.yaw), s * math.sin(self.s.yaw), -climb))
        if mode == FlightMode.OFFBOARD:
            sp = self.offboard.sp
            if sp is None:
                return Command(self._fw_loiter(self.s.hold_target))
            if sp.pos is not None:
                px = sp.pos[0] if math.isfinite(sp.pos[0]) else self.s.pos[0]
                py = sp.pos[1] if math.isfinite(sp.pos[1]) else self.s.pos[1]
                pz = sp.pos[2] if math.isfinite(sp.pos[2]) else self.s.pos[2]
                self.s.position_target = (px, py, pz)
                return Command(self._fw_goto((px, py, pz)))
            if sp.vel is not None:
                return Command(_finite_or_zero(sp.vel))
            return Command(self._fw_loiter(self.s.hold_target))
        if mode == FlightMode.LAND:
            sink = self.p("FW_T_SINK_MIN")
            c = (self.s.land_xy[0], self.s.land_xy[1], 0.0)
            vx, vy, _ = self._fw_loiter(c)
            return Command((vx, vy, sink))
        if mode == FlightMode.RTL:
            home = self.s.home_ned
            ret_z = self.s.rtl_return_z
            if self.s.rtl_phase in ("climb", "return"):
                target = (
                    home[0],
                    home[1],
                    min(ret_z, self.s.pos[2]) if self.s.rtl_phase == "climb" else ret_z,
                )
                if self.s.rtl_phase == "climb" and self.s.pos[2] <= ret_z + 1.0:
                    self._rtl_next("return", now)
                if (
                    math.hypot(home[0] - self.s.pos[0], home[1] - self.s.pos[1])
                    < self.p("NAV_LOITER_RAD") * 1.3
                ):
                    if self.s.rtl_phase == "return":
                        self._rtl_next("descend", now)
                self.s.position_target = target
                return Command(self._fw_goto(target))
            if self.s.rtl_phase in ("descend", "loiter"):
                dz = home[2] - self.p("RTL_DESCEND_ALT")
                target = (home[0], home[1], dz)
                if abs(self.s.pos[2] - dz) < 2.0:
                    delay = self.p("RTL_LAND_DELAY")
                    if self.s.rtl_phase == "descend":
                        self._rtl_next("loiter", now)
                    elif delay >= 0 and now - self.s.rtl_phase_since >= delay:
                        self._rtl_next("land", now)
                        self.reporter.statustext("RTL: land at destination", SEV_INFO, now)
                self.s.position_target = target
                return Command(self._fw_loiter(target))
            vx, vy, _ = self._fw_loiter((home[0], home[1], 0.0))
            return Command((vx, vy, self.p("FW_T_SINK_MIN")))
        if mode == FlightMode.MISSION and self.mission.executor is not None:
            return self._mission_control(now)
        self.s.position_target = self.s.hold_target
        return Command(self._fw_loiter(self.s.hold_target))

    # mission --------------------------------------------------------------------------
    def _mission_control(self, now: float) -> Command:
        """Fly the executor's current target (hold until it has given one)."""
        s, ms = self.s, self.mission
        target = ms.target
        if target is None:
            s.position_target = s.hold_target
            if s.fixed_wing:
                return Command(self._fw_loiter(s.hold_target))
            return Command(
                self._limit_mc(self._goto_velocity(s.hold_target, self._cruise(), 3.0, 1.5))
            )
        action, speed, yaw = ms.action, ms.speed, ms.yaw
        s.position_target = target
        if s.fixed_wing:
            if action in ("loiter", "done"):
                return Command(self._fw_loiter(target, ms.loiter_radius or None))
            if action == "land":
                vx, vy, _ = self._fw_loiter((target[0], target[1], 0.0))
                return Command((vx, vy, self.p("FW_T_SINK_MIN")))
            if action == "takeoff" and s.landed:
                sp = self._fw_speed()
                return Command(
                    (sp * math.cos(s.yaw), sp * math.sin(s.yaw), -self.p("FW_T_CLMB_MAX"))
                )
            return Command(self._fw_goto(target, loiter_near=False))
        up, down = self.p("MPC_Z_V_AUTO_UP"), self.p("MPC_Z_V_AUTO_DN")
        cruise = speed if speed is not None and speed > 0 else self._cruise()
        if action == "land":
            sink = land_speed(s.altitude, self._params)
            vx, vy, _ = self._goto_velocity((target[0], target[1], 0.0), cruise, up, down)
            return Command(self._limit_mc((vx, vy, sink)), yaw=yaw)
        if action == "takeoff":
            up = self.p("MPC_TKO_SPEED")
        vel = self._goto_velocity(target, cruise, up, down)
        if yaw is None and math.hypot(vel[0], vel[1]) > 1.0:
            yaw = math.atan2(vel[1], vel[0])  # PX4: face the direction of travel
        return Command(self._limit_mc(vel, xy_max=min(cruise, self.p("MPC_XY_VEL_MAX"))), yaw=yaw)
