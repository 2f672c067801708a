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
from typing import TYPE_CHECKING

from .modes import FlightMode

if TYPE_CHECKING:
    from .vehicle import MockVehicle

SEV_CRITICAL, SEV_WARNING, SEV_INFO = 2, 4, 6


def _act(v: MockVehicle, action: str, now: float, reason: str) -> None:
    v.failsafe = True
    v.failsafe_reason = reason
    if action == "rtl":
        if v.mode != FlightMode.RTL:
            v.set_mode(FlightMode.RTL, now, reason=reason)
    elif action == "land":
        if v.mode != FlightMode.LAND:
            v.set_mode(FlightMode.LAND, now, reason=reason)
    elif action == "hold":
        v.set_mode(FlightMode.HOLD, now, reason=reason)
    elif action in ("terminate", "disarm"):
        v.disarm(now, "failsafe", force=True)
        v.failsafe = True


_OBL = {0: "rtl", 1: "rtl", 2: "rtl", 3: "rtl", 4: "land", 5: "hold", 6: "terminate", 7: "disarm"}
_DLL = {1: "hold", 2: "rtl", 3: "land", 5: "terminate", 6: "disarm"}
_GF = {2: "hold", 3: "rtl", 4: "terminate", 5: "land"}


def check(v: MockVehicle, now: float) -> None:
    if not v.armed:
        return
    # offboard loss
    if v.mode == FlightMode.OFFBOARD and not v.offboard_signal_ok(now):
        v.statustext("Failsafe activated", SEV_CRITICAL, now)
        action = _OBL.get(int(v.p("COM_OBL_RC_ACT")), "rtl")
        _act(v, action, now, "offboard loss")
    _geofence(v, now)
    _battery(v, now)


def datalink_lost(v: MockVehicle, now: float) -> None:
    """The GCS link was just marked lost (gcs_link.py): NAV_DLL_ACT when flying."""
    v.statustext("Connection to ground station lost", SEV_CRITICAL, now)
    action = _DLL.get(int(v.p("NAV_DLL_ACT")))
    if action is not None and v.armed and not v.landed:
        v.statustext("Failsafe activated", SEV_CRITICAL, now)
        _act(v, action, now, "data link loss")


def datalink_regained(v: MockVehicle, now: float) -> None:
    v.statustext("Data link regained", SEV_INFO, now)
    v.events.emit("commander_dl_regained", now=now)


def _geofence(v: MockVehicle, now: float) -> None:
    if v.landed:
        return
    breached = ""
    hx, hy, hz = v.home_ned
    hor = v.p("GF_MAX_HOR_DIST")
    ver = v.p("GF_MAX_VER_DIST")
    if hor > 0 and math.hypot(v.pos[0] - hx, v.pos[1] - hy) > hor:
        breached = "maximum distance from home"
    elif ver > 0 and (hz - v.pos[2]) > ver:
        breached = "maximum altitude"
    elif v.fence is not None:
        try:
            if v.fence.enabled and v.fence.breached(v.pos):
                breached = "fence"
        except Exception:  # a malformed fence must not take the vehicle down
            breached = ""
    was = getattr(v, "_gf_breached", False)
    if not breached:
        v._gf_breached = False
        return
    if was:
        return
    v._gf_breached = True
    action = int(v.p("GF_ACTION"))
    if action == 0:
        return
    v.statustext(f"Geofence breached: {breached}", SEV_CRITICAL, now)
    act = _GF.get(action)
    if act is not None:
        _act(v, act, now, "geofence")


def _battery(v: MockVehicle, now: float) -> None:
    rem = v.battery.remaining
    level = 0
    if rem < v.p("BAT_EMERGEN_THR"):
        level = 3
    elif rem < v.p("BAT_CRIT_THR"):
        level = 2
    elif rem < v.p("BAT_LOW_THR"):
        level = 1
    if level <= v.battery_warning:
        return
    v.battery_warning = level
    text = {1: "Low battery level", 2: "Critical battery level", 3: "Emergency battery level"}
    v.statustext(text[level], SEV_WARNING if level == 1 else SEV_CRITICAL, now)
    act = int(v.p("COM_LOW_BAT_ACT"))
    if v.landed:
        return
    if level == 2 and act in (1, 3):
        _act(v, "rtl", now, "battery")
    elif level == 2 and act == 2:
        _act(v, "land", now, "battery")
    elif level == 3 and act in (2, 3):
        _act(v, "land", now, "battery")
