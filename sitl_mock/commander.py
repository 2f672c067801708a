"""PX4's commander as the mock reproduces it: arming, modes, takeoff/landing detection.

``Commander`` owns the health checks, the mode-after-disarm memory and the mode gate; it
changes the shared ``VehicleState`` (armed, mode, targets, landed) and reports through the
``Reporter`` and the ``EventReporter``. Everything it needs from other parts comes in as
the part itself (offboard input, mission glue, battery, GCS link monitor) or a callable.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

from .battery import Battery
from .events import EventReporter
from .gcs_link import GcsLinkMonitor
from .health import MODE_BIT, Facts, HealthChecks, evaluate
from .mission_glue import MissionGlue
from .mode_memory import ModeAfterDisarm
from .modes import FlightMode
from .offboard import OffboardInput
from .reporting import Reporter
from .rtl import return_altitude
from .state import (
    LANDED_IN_AIR,
    LANDED_LANDING,
    LANDED_ON_GROUND,
    LANDED_TAKEOFF,
    SEV_CRITICAL,
    SEV_INFO,
    ParamReader,
    VehicleState,
)

log = logging.getLogger("sitl_mock.vehicle")

# arm_disarm_reason_t by the mock's reason words (companion.dialect.px4_events table).
ARM_DISARM_REASONS = {4: "external command", 5: "mission start"}
_DISARM_REASON = {
    "external command": 4,
    "landing": 6,
    "auto preflight disarming": 7,
    "kill switch": 8,
    "flight termination": 8,
    "failsafe": 3,
}


class Commander:
    """Arming, the mode gate and mode changes, landing detection and auto-disarm."""

    def __init__(
        self,
        state: VehicleState,
        params: ParamReader,
        reporter: Reporter,
        events: EventReporter,
        offboard: OffboardInput,
        mission: MissionGlue,
        battery: Battery,
        gcs_link: GcsLinkMonitor,
        publish_home: Callable[[float], None],
        wants_to_fly: Callable[[float], bool],
    ) -> None:
        self.s = state
        self._params = params.params.values
        self.p = params.p
        self._reporter = reporter
        self.events = events
        self._offboard = offboard
        self._mission = mission
        self._battery = battery
        self._gcs_link = gcs_link
        self._publish_home = publish_home
        self.health = HealthChecks(events)
        self.mode_memory = ModeAfterDisarm()
        self._wants_to_fly = wants_to_fly  # the controller's: does the mode want to lift off?

    # ------------------------------------------------------------------ checks
    def facts(self, now: float) -> Facts:
        """What PX4's health and arming checks look at right now."""
        s = self.s
        outside = False
        fence = self._mission.fence
        if fence is not None and int(self.p("GF_ACTION")) != 0 and not s.armed:
            try:
                outside = fence.enabled and fence.breached(s.pos)
            except ValueError:
                outside = False
        return Facts(
            offboard_signal=self._offboard.signal_ok(now),
            mission_valid=self._mission.has_valid_mission,
            gcs_lost_blocks=self._gcs_link.lost and int(self.p("NAV_DLL_ACT")) > 0,
            sensor_failure=s.arming_failure,
            battery_low=self._battery.remaining < self.p("BAT_EMERGEN_THR"),
            outside_fence=outside,
        )

    def can_run(self, mode: FlightMode, now: float) -> bool:
        """PX4's mode gate while armed: the health checks' can_run modes (health.py)."""
        bit = MODE_BIT.get(mode, 0)
        return not bit or bool(evaluate(self.facts(now), mode).can_run & bit)

    def can_arm_in_mode(self) -> bool:
        """False while the last checks refuse arming in the current mode (HEARTBEAT shows
        system_status UNINIT then, as PX4 does)."""
        out = self.health.last
        return out is None or not out.blocking(self.s.mode)

    def update_health(self, now: float) -> None:
        if now >= self.health.next_eval:
            self.health.update(self.facts(now), self.s.mode, now)

    # ------------------------------------------------------------------ arming
    def arm(self, now: float, reason: int = 4) -> tuple[bool, str]:
        """Run PX4's arming checks; on success arm (home set here, as PX4 does). A refusal
        sends PX4's texts and events itself; ``reason`` is arm_disarm_reason_t."""
        s = self.s
        if s.armed:
            return True, ""
        out = self.health.refresh(self.facts(now), s.mode, now)
        if out.blocking(s.mode):
            why = self.health.deny(
                out,
                s.mode,
                now,
                lambda text: self._reporter.statustext(text, SEV_CRITICAL, now),
            )
            return False, why
        s.armed = True
        s.armed_at = now
        s.took_off_since_arming = False
        s.failsafe = False
        s.failsafe_reason = ""
        if s.landed:
            s.set_home((s.pos[0], s.pos[1], 0.0))
            s.hold_target = s.home_ned
            self._publish_home(now)  # PX4 publishes a new home at once
        text = ARM_DISARM_REASONS.get(reason, "external command")
        self._reporter.statustext(f"Armed by {text}", SEV_INFO, now)
        self.events.emit("commander_armed_by", reason, now=now)
        return True, ""

    def disarm(self, now: float, reason: str = "external command", force: bool = False) -> bool:
        s = self.s
        if not s.armed:
            return True
        if not force and not s.landed:
            return False
        s.armed = False
        s.failsafe = False
        s.failsafe_reason = ""
        self._reporter.statustext(f"Disarmed by {reason}", SEV_INFO, now)
        self.events.emit("commander_disarmed_by", _DISARM_REASON.get(reason, 3), now=now)
        self._enter_mode_after_disarm(now)
        return True

    def _enter_mode_after_disarm(self, now: float) -> None:
        """PX4 switches into the remembered user mode on every disarm (mode_memory.py).
        Quietly: no RTL announcement or mission restart on the ground."""
        s = self.s
        target = self.mode_memory.mode
        if target == s.mode:
            return
        if s.mode == FlightMode.MISSION:
            self._mission.pause()
        log.debug("vehicle %d: %s -> %s after disarm", s.sysid, s.mode.name, target.name)
        s.mode = target
        s.hold_target = s.hold_point()

    # ------------------------------------------------------------------ modes
    def request_mode(self, mode: FlightMode, now: float) -> bool:
        """PX4's mode gate (armed: can the mode run?); on success enter it as user choice."""
        s = self.s
        if s.armed and not self.can_run(mode, now):
            if mode == FlightMode.OFFBOARD:
                self._reporter.statustext(
                    "Switching to Offboard is currently not available", SEV_CRITICAL, now
                )
            return False
        s.failsafe = False
        s.failsafe_reason = ""
        self.set_mode(mode, now, reason="commanded")
        self.mode_memory.user_selected(mode)
        return True

    def set_mode(self, mode: FlightMode, now: float, reason: str = "") -> None:
        """Enter ``mode`` (no checks: callers run the mode gate)."""
        s = self.s
        prev = s.mode
        if prev == mode:
            return  # re-requesting the current mode changes nothing (no RTL restart)
        s.mode = mode
        if prev == FlightMode.MISSION and mode != FlightMode.MISSION:
            self._mission.pause()
        if mode == FlightMode.HOLD:
            s.hold_target = s.hold_point()
        elif mode == FlightMode.TAKEOFF:
            self.start_takeoff(now)
        elif mode == FlightMode.LAND:
            s.land_xy = (s.pos[0], s.pos[1])
            if not s.landed:
                self.events.emit("commander_landing_current_pos", now=now)
        elif mode == FlightMode.RTL:
            self._start_rtl(now)
        elif mode == FlightMode.POSCTL or mode == FlightMode.ALTCTL:
            s.hold_target = s.hold_point()
        elif mode == FlightMode.MISSION:
            self._mission.start(now)
        log.debug("vehicle %d: %s -> %s %s", s.sysid, prev.name, mode.name, reason)

    def start_takeoff(self, now: float, alt_amsl: float | None = None) -> None:
        s = self.s
        if alt_amsl is not None and math.isfinite(alt_amsl):
            z = s.frame_origin.alt_m - alt_amsl
        else:
            z = s.home_ned[2] - self.p("MIS_TAKEOFF_ALT")
        z = min(z, s.pos[2] if not s.landed else 0.0)
        s.takeoff_target = (s.pos[0], s.pos[1], min(z, -0.5))
        s.takeoff_started = now

    def _start_rtl(self, now: float) -> None:
        s = self.s
        s.rtl_phase = "climb"
        s.rtl_phase_since = now
        s.rtl_climb_xy = (s.pos[0], s.pos[1])
        home = s.home_ned
        dist = math.hypot(s.pos[0] - home[0], s.pos[1] - home[1])
        rel = return_altitude(dist, home[2] - s.pos[2], self._params, fixed_wing=s.fixed_wing)
        s.rtl_return_z = home[2] - rel  # NED z of PX4's return altitude (rtl.py)
        self._reporter.statustext(
            f"RTL: start return at {int(round(s.home.alt_m + rel))} m "
            f"({int(round(rel))} m above destination)",
            SEV_INFO,
            now,
        )

    # ------------------------------------------------------------------ per tick
    def detect_landing(self, now: float) -> None:
        s = self.s
        on_ground = s.pos[2] >= -0.05 and s.vel[2] >= -0.1
        if s.landed:
            if s.pos[2] < -0.1:  # climbing clear of the ground (PX4 ~0.7 s after spool-up)
                s.landed = False
                s.ground_since = None
                if s.armed:
                    s.took_off_since_arming = True
                self._reporter.statustext("Takeoff detected", SEV_INFO, now)
                self.events.emit("commander_takeoff_detected", now=now)
            return
        if on_ground:
            if s.ground_since is None:
                s.ground_since = now
            elif now - s.ground_since >= 0.3 or not s.armed:
                s.landed = True
                s.landed_at = now
                s.ground_since = None
                s.pos[2] = 0.0
                s.freeze()
                self._reporter.statustext("Landing detected", SEV_INFO, now)
                self.events.emit("commander_landing_detected", now=now)
        else:
            s.ground_since = None

    def mode_logic(self, now: float) -> None:
        s = self.s
        mode = s.mode
        if s.landed:
            s.landed_state = LANDED_ON_GROUND
        elif mode == FlightMode.TAKEOFF:
            s.landed_state = LANDED_TAKEOFF
        elif mode == FlightMode.LAND or (mode == FlightMode.RTL and s.rtl_phase == "land"):
            s.landed_state = LANDED_LANDING
        else:
            s.landed_state = LANDED_IN_AIR
        if not s.armed:
            return
        if mode == FlightMode.TAKEOFF and s.takeoff_target is not None and not s.landed:
            tt = s.takeoff_target
            if s.fixed_wing:
                reached = s.pos[2] <= tt[2]
            else:
                reached = abs(s.pos[2] - tt[2]) < 0.1
            if reached:
                s.mode = FlightMode.HOLD
                s.hold_target = (
                    s.pos[0] if s.fixed_wing else tt[0],
                    s.pos[1] if s.fixed_wing else tt[1],
                    tt[2],
                )
        # auto-disarm timers
        if s.landed:
            if s.took_off_since_arming:
                t = self.p("COM_DISARM_LAND")
                if t >= 0 and now - s.landed_at >= t:
                    self.disarm(now, "landing")
            else:
                t = self.p("COM_DISARM_PRFLT")
                if t > 0 and now - s.armed_at >= t and not self._wants_to_fly(now):
                    self.disarm(now, "auto preflight disarming")
