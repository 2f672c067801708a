"""Input the mock refuses before a handler sees it: out-of-range mission items and commands,
and MAVLink 1 frames.

NaN in a command or item parameter means "use the default" in MAVLink and stays accepted (PX4
takes off on an all-NaN NAV_TAKEOFF). What is refused: infinities anywhere, latitude or
longitude outside the globe, altitudes and speeds no vehicle can fly. PX4's exact answer to
most of these is not in the shared reference (docs/conformance.md, "Input checks"); the mock
uses the MAVLink-defined results: MAV_MISSION_INVALID_PARAMx naming the field, MAV_RESULT_DENIED
for commands. A PX4 set to MAVLink 2 (MAV_PROTO_VER 2) is modelled: MAVLink 1 frames are dropped
and counted as malformed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from companion.dialect import mavlink as M

MAX_ALT_M = 100_000.0  # |altitude| beyond this is absurd for any vehicle (AMSL or relative)
MAX_SPEED_MS = 1_000.0
_LAT_E7, _LON_E7 = 90 * 10**7, 180 * 10**7
MISSION_FRAME = M.MAV_FRAME_MISSION
_PARAM_CODES = (
    M.MAV_MISSION_INVALID_PARAM1,
    M.MAV_MISSION_INVALID_PARAM2,
    M.MAV_MISSION_INVALID_PARAM3,
    M.MAV_MISSION_INVALID_PARAM4,
)
# commands whose params 5/6 are latitude/longitude and 7 an altitude
_POSITION_COMMANDS = frozenset(
    {M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_DO_REPOSITION, M.MAV_CMD_DO_SET_HOME, M.MAV_CMD_NAV_LAND}
)


def _inf(x: float) -> bool:
    return math.isinf(x)


def _bad_lat_lon(x: float, y: float, int_units: bool) -> int | None:
    """0 for a bad latitude, 1 for a bad longitude, None when both are fine (NaN allowed)."""
    if int_units:
        if abs(x) > _LAT_E7:
            return 0
        if abs(y) > _LON_E7:
            return 1
        return None
    if _inf(x) or (not math.isnan(x) and abs(x) > 90.0):
        return 0
    if _inf(y) or (not math.isnan(y) and abs(y) > 180.0):
        return 1
    return None


def mission_item_error(msg: Any, int_msg: bool) -> tuple[int, str] | None:
    """(MAV_MISSION_RESULT, reason) for an item with impossible values, else None."""
    for k, code in enumerate(_PARAM_CODES):
        p = float(getattr(msg, f"param{k + 1}"))
        if _inf(p):
            return code, f"param{k + 1} is {p}"
    if msg.frame != MISSION_FRAME:
        x, y = (int(msg.x), int(msg.y)) if int_msg else (float(msg.x), float(msg.y))
        if not int_msg and (math.isnan(x) or math.isnan(y)):
            return (M.MAV_MISSION_INVALID_PARAM5_X if math.isnan(x) else M.MAV_MISSION_INVALID_PARAM6_Y,
                    "latitude/longitude is NaN")  # fmt: skip
        bad = _bad_lat_lon(x, y, int_msg)
        if bad == 0:
            return M.MAV_MISSION_INVALID_PARAM5_X, f"latitude {x} is outside +-90 deg"
        if bad == 1:
            return M.MAV_MISSION_INVALID_PARAM6_Y, f"longitude {y} is outside +-180 deg"
        z = float(msg.z)
        if not math.isfinite(z) or abs(z) > MAX_ALT_M:
            return M.MAV_MISSION_INVALID_PARAM7, f"altitude {z} is not a finite altitude"
    return None


def command_denied(cmd: int, params: list[float], is_int: bool) -> str | None:
    """Why a command is DENIED for impossible values, else None. NaN = default, accepted."""
    for k, p in enumerate(params):
        if isinstance(p, float) and _inf(p):
            return f"param{k + 1} is {p}"
    if cmd in _POSITION_COMMANDS:
        bad = _bad_lat_lon(params[4], params[5], is_int)
        if bad is not None:
            return f"{'latitude' if bad == 0 else 'longitude'} {params[4 + bad]} out of range"
        alt = params[6]
        if not math.isnan(alt) and abs(alt) > MAX_ALT_M:
            return f"altitude {alt} m is absurd"
    if cmd == M.MAV_CMD_DO_CHANGE_SPEED and not math.isnan(params[1]):
        if abs(params[1]) > MAX_SPEED_MS:
            return f"speed {params[1]} m/s is absurd"
    return None


def deny_command(
    v: Any, link: Any, msg: Any, params: list[float], is_int: bool, now: float
) -> bool:
    """DENIED + a warning STATUSTEXT for a command with impossible values; True if denied."""
    why = command_denied(msg.command, params, is_int)
    if why is None:
        return False
    v.statustext(f"command {msg.command} denied: {why}", 4, now)
    v.ack(link, msg, msg.command, M.MAV_RESULT_DENIED)
    return True


def drop_mavlink1(msgs: list[Any], bad: Callable[[str], None]) -> list[Any]:
    """Messages framed as MAVLink 2 only; each MAVLink 1 frame is reported to ``bad``."""
    out = []
    for m in msgs:
        if m.get_msgbuf()[:1] == b"\xfe":
            bad(f"MAVLink 1 frame ({m.get_type()}) on a MAVLink 2 link")
        else:
            out.append(m)
    return out
