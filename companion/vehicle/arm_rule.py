"""Which modes a vehicle must leave (for Hold) before arming: PX4's "mode after disarming"
(reference 10) leaves it in OFFBOARD, or an operator in Mission, RTL or Land (arming.py says
why Hold first). A rule on telemetry alone, so the vehicle and the arming loop share it.
"""

from __future__ import annotations

from companion.vehicle.modes import FlightMode
from companion.vehicle.telemetry import Telemetry

# A stream younger than this does not count: PX4 wants ~1 s of setpoints before OFFBOARD.
STREAM_OK_S = 0.5
# Left for Hold while on the ground: they cannot arm-and-take-off (or would run a mission).
_LEAVE_ON_GROUND = frozenset({FlightMode.MISSION, FlightMode.RTL, FlightMode.LAND})
# Never arm into a running mission or return, even in the air (as MAVSDK's action.arm).
_LEAVE_ALWAYS = frozenset({FlightMode.MISSION, FlightMode.RTL})


def mode_to_leave(t: Telemetry, streaming_for: float) -> str | None:
    """Why the vehicle must go to Hold before arming, or None when its mode can arm."""
    mode = t.flight_mode
    if mode is FlightMode.OFFBOARD and not t.armed and streaming_for < STREAM_OK_S:
        return "in OFFBOARD without a setpoint stream (PX4 refuses to arm there)"
    if mode in _LEAVE_ALWAYS or (mode in _LEAVE_ON_GROUND and not t.in_air and not t.armed):
        return f"in {mode.value} (left there by an operator or a previous sortie)"
    return None
