"""PX4's return altitude, descent altitude and landing speed (navigator RTL, multicopter
auto land), pure.

One implementation used by the RTL mode (``control.py``), the mission's RTL item
(``mission_executor.py``) and every auto landing (LAND mode, RTL, mission LAND).

Return altitude (reference 10; PX4's ``RTL::computeReturnAltitude``, rotary wing; all
altitudes above the destination), with RTL_CONE_ANG > 0:
- at most RTL_RETURN_ALT;
- within RTL_MIN_DIST of the destination, on the cone: dist / tan(RTL_CONE_ANG), the angle
  clamped to 1..89 degrees;
- within NAV_ACC_RAD: 2 * dist;
- outside NAV_ACC_RAD never below 2 * NAV_ACC_RAD;
- never below the current altitude.
RTL_CONE_ANG 0 (and the fixed wing): RTL_RETURN_ALT, or the current altitude if higher.

PX4 then climbs to it where it is, flies to the destination at that altitude, descends to
the loiter altitude min(RTL_DESCEND_ALT, return altitude), waits RTL_LAND_DELAY seconds
(0, the default: not at all; -1: for ever) and lands (``RtlDirect`` / ``RtlArrival``).

The SIH quadrotor's airframe (rc.mc_defaults) sets RTL_RETURN_ALT 30 and RTL_DESCEND_ALT 10
(``params.MULTICOPTER_DEFAULTS``): a return 28 m out at 6 m climbs to 30 m, not 60 m.

Auto-land descent speed: MPC_Z_V_AUTO_DN above MPC_LAND_ALT1, MPC_LAND_SPEED below
MPC_LAND_ALT2, linear in between (PX4's FlightTaskAuto speed limit).
"""

from __future__ import annotations

import math
from collections.abc import Mapping


def return_altitude(
    dist: float, alt: float, params: Mapping[str, float], *, fixed_wing: bool = False
) -> float:
    """Altitude above the destination PX4 returns at, from ``dist`` metres away (horizontal)
    at ``alt`` metres above the destination."""
    max_alt = float(params["RTL_RETURN_ALT"])
    if fixed_wing:  # fixed wing: no cone; it loiters down from at least RTL_DESCEND_ALT
        return max(max_alt, float(params["RTL_DESCEND_ALT"]), alt)
    cone = float(params.get("RTL_CONE_ANG", 45.0))
    if cone <= 0.0:  # no cone: PX4's standard behaviour
        return max(max_alt, alt)
    acc_rad = float(params["NAV_ACC_RAD"])
    ret = max_alt
    if dist <= acc_rad:
        ret = 2.0 * dist
    else:
        if dist <= float(params["RTL_MIN_DIST"]):
            half_angle = math.radians(min(max(cone, 1.0), 89.0))
            ret = min(dist / math.tan(half_angle), ret)
        ret = max(ret, 2.0 * acc_rad)
    return min(max(ret, alt), max(max_alt, alt))


def descend_altitude(return_alt: float, params: Mapping[str, float]) -> float:
    """Altitude above the destination PX4 descends to on arrival before it waits and lands:
    the loiter altitude RTL_DESCEND_ALT, never above the return altitude."""
    return min(float(params["RTL_DESCEND_ALT"]), return_alt)


def land_speed(alt: float, params: Mapping[str, float]) -> float:
    """Descent speed (m/s, positive down) of an auto landing at ``alt`` above the ground."""
    fast = float(params["MPC_Z_V_AUTO_DN"])
    slow = float(params["MPC_LAND_SPEED"])
    alt1 = float(params["MPC_LAND_ALT1"])
    alt2 = float(params["MPC_LAND_ALT2"])
    if alt >= alt1:
        return fast
    if alt <= alt2 or alt1 <= alt2:
        return slow
    return slow + (fast - slow) * (alt - alt2) / (alt1 - alt2)
