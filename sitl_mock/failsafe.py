"""PX4's failsafes as the mock reproduces them (commander/failsafe, section 9 timings).

- Offboard loss: in OFFBOARD, armed, no setpoint for COM_OF_LOSS_T -> "Failsafe
  activated", then COM_OBL_RC_ACT (without RC, Position/Altitude/Stabilized end in RTL).
- Data-link loss: NAV_DLL_ACT after COM_DL_LOSS_T without a GCS HEARTBEAT, only once a
  GCS has been heard.
- Geofence: GF_MAX_HOR_DIST / GF_MAX_VER_DIST around home and an uploaded inclusion fence
  -> GF_ACTION.
- Battery: warnings at BAT_LOW_THR / BAT_CRIT_THR / BAT_EMERGEN_THR, COM_LOW_BAT_ACT.
No failsafe fires while disarmed. system_status is CRITICAL while a failsafe is active.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

from .battery import Battery
from .events import EventReporter
from .mission_glue import MissionGlue
from .modes import FlightMode
from .reporting import Reporter
from .state import ParamReader, VehicleState

SEV_CRITICAL, SEV_WARNING, SEV_INFO = 2, 4, 6

_OBL = {0: "rtl", 1: "rtl", 2: "rtl", 3: "rtl", 4: "land", 5: "hold", 6: "terminate", 7: "disarm"}
_DLL = {1: "hold", 2: "rtl", 3: "land", 5: "terminate", 6: "disarm"}
_GF = {2: "hold", 3: "rtl", 4: "terminate", 5: "land"}


class ModeActions(Protocol):
    """What a failsafe does to the vehicle (the commander provides it)."""

    def set_mode(self, mode: FlightMode, now: float, reason: str = "") -> None: ...

    def disarm(self, now: float, reason: str = "external command", force: bool = False) -> bool: ...


class Failsafes:
    """Owns the failsafe latches (geofence breached, battery warning level)."""

    def __init__(
        self,
        state: VehicleState,
        params: ParamReader,
        reporter: Reporter,
        events: EventReporter,
        battery: Battery,
        mission: MissionGlue,
        actions: ModeActions,
        offboard_ok: Callable[[float], bool],
    ) -> None:
        self._s = state
        self.p = params.p
        self._reporter = reporter
        self._events = events
        self._battery = battery
        self._mission = mission
        self._actions = actions
        self._offboard_ok = offboard_ok
        self.gf_breached = False
        self.battery_warning = 0

    def _act(self, action: str, now: float, reason: str) -> None:
        s, a = self._s, self._actions
        s.failsafe = True
        s.failsafe_reason = reason
        if action == "rtl":
            if s.mode != FlightMode.RTL:
                a.set_mode(FlightMode.RTL, now, reason=reason)
        elif action == "land":
            if s.mode != FlightMode.LAND:
                a.set_mode(FlightMode.LAND, now, reason=reason)
        elif action == "hold":
            a.set_mode(FlightMode.HOLD, now, reason=reason)
        elif action in ("terminate", "disarm"):
            a.disarm(now, "failsafe", force=True)
            s.failsafe = True

    def check(self, now: float) -> None:
        s = self._s
        if not s.armed:
            return
        # offboard loss
        if s.mode == FlightMode.OFFBOARD and not self._offboard_ok(now):
            self._reporter.statustext("Failsafe activated", SEV_CRITICAL, now)
            action = _OBL.get(int(self.p("COM_OBL_RC_ACT")), "rtl")
            self._act(action, now, "offboard loss")
        self._geofence(now)
        self._battery_check(now)

    def datalink_lost(self, now: float) -> None:
        """The GCS link was just marked lost (gcs_link.py): NAV_DLL_ACT when flying."""
        s = self._s
        self._reporter.statustext("Connection to ground station lost", SEV_CRITICAL, now)
        action = _DLL.get(int(self.p("NAV_DLL_ACT")))
        if action is not None and s.armed and not s.landed:
            self._reporter.statustext("Failsafe activated", SEV_CRITICAL, now)
            self._act(action, now, "data link loss")

    def datalink_regained(self, now: float) -> None:
        self._reporter.statustext("Data link regained", SEV_INFO, now)
        self._events.emit("commander_dl_regained", now=now)

    def _geofence(self, now: float) -> None:
        s = self._s
        if s.landed:
            return
        breached = ""
        hx, hy, hz = s.home_ned
        hor = self.p("GF_MAX_HOR_DIST")
        ver = self.p("GF_MAX_VER_DIST")
        fence = self._mission.fence
        if hor > 0 and math.hypot(s.pos[0] - hx, s.pos[1] - hy) > hor:
            breached = "maximum distance from home"
        elif ver > 0 and (hz - s.pos[2]) > ver:
            breached = "maximum altitude"
        elif fence is not None:
            try:
                if fence.enabled and fence.breached(s.pos):
                    breached = "fence"
            except Exception:  # a malformed fence must not take the vehicle down
                breached = ""
        was = self.gf_breached
        if not breached:
            self.gf_breached = False
            return
        if was:
            return
        self.gf_breached = True
        action = int(self.p("GF_ACTION"))
        if action == 0:
            return
        self._reporter.statustext(f"Geofence breached: {breached}", SEV_CRITICAL, now)
        act = _GF.get(action)
        if act is not None:
            self._act(act, now, "geofence")

    def _battery_check(self, now: float) -> None:
        rem = self._battery.remaining
        level = 0
        if rem < self.p("BAT_EMERGEN_THR"):
            level = 3
        elif rem < self.p("BAT_CRIT_THR"):
            level = 2
        elif rem < self.p("BAT_LOW_THR"):
            level = 1
        if level <= self.battery_warning:
            return
        self.battery_warning = level
        text = {1: "Low battery level", 2: "Critical battery level", 3: "Emergency battery level"}
        self._reporter.statustext(text[level], SEV_WARNING if level == 1 else SEV_CRITICAL, now)
        act = int(self.p("COM_LOW_BAT_ACT"))
        if self._s.landed:
            return
        if level == 2 and act in (1, 3):
            self._act("rtl", now, "battery")
        elif level == 2 and act == 2:
            self._act("land", now, "battery")
        elif level == 3 and act in (2, 3):
            self._act("land", now, "battery")
