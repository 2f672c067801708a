"""PX4's return altitude and landing speed (navigator RTL, multicopter auto land), pure.

One implementation used by the RTL mode (``control.py``), the mission's RTL item
(``mission_executor.py``) and every auto landing (LAND mode, RTL, mission LAND).

Return altitude (reference 10, rotary wing; all altitudes above the destination):
- at most RTL_RETURN_ALT;
- within RTL_MIN_DIST of the destination, on the cone: dist / tan(RTL_CONE_ANG)
  (RTL_CONE_ANG 0 = no cone);
- within NAV_ACC_RAD: 2 * dist;
- outside NAV_ACC_RAD never below 2 * NAV_ACC_RAD;
- never below the current altitude.

PX4 then climbs to it where it is, flies to the destination at that altitude and, with
RTL_LAND_DELAY 0 (the default), lands straight away; otherwise it first descends to
RTL_DESCEND_ALT and waits RTL_LAND_DELAY seconds (-1: for ever).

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
    acc_rad = float(params["NAV_ACC_RAD"])
    ret = max_alt
    if dist <= acc_rad:
        ret = 2.0 * dist
    else:
        cone = float(params.get("RTL_CONE_ANG", 45.0))
        if dist < float(params["RTL_MIN_DIST"]) and 0.0 < cone < 90.0:
            ret = dist / math.tan(math.radians(cone))
        elif dist < float(params["RTL_MIN_DIST"]) and cone >= 90.0:
            ret = 0.0  # vertical cone: return at the current altitude
        ret = max(ret, 2.0 * acc_rad)
    ret = min(ret, max_alt)
    return max(ret, alt)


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
