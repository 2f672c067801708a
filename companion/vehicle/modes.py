"""PX4 flight modes: custom_mode = main << 16 | sub << 24 (PX4's px4_custom_mode.h)."""

from __future__ import annotations

from enum import StrEnum


class FlightMode(StrEnum):
    MANUAL = "MANUAL"
    ALTCTL = "ALTCTL"
    POSCTL = "POSCTL"
    ACRO = "ACRO"
    OFFBOARD = "OFFBOARD"
    STABILIZED = "STABILIZED"
    RATTITUDE = "RATTITUDE"
    READY = "READY"
    TAKEOFF = "TAKEOFF"
    HOLD = "HOLD"
    MISSION = "MISSION"
    RTL = "RTL"
    LAND = "LAND"
    FOLLOW_TARGET = "FOLLOW_TARGET"
    PRECLAND = "PRECLAND"
    UNKNOWN = "UNKNOWN"


# (main, sub) per mode
_MAIN_SUB: dict[FlightMode, tuple[int, int]] = {
    FlightMode.MANUAL: (1, 0),
    FlightMode.ALTCTL: (2, 0),
    FlightMode.POSCTL: (3, 0),
    FlightMode.ACRO: (5, 0),
    FlightMode.OFFBOARD: (6, 0),
    FlightMode.STABILIZED: (7, 0),
    FlightMode.RATTITUDE: (8, 0),
    FlightMode.READY: (4, 1),
    FlightMode.TAKEOFF: (4, 2),
    FlightMode.HOLD: (4, 3),
    FlightMode.MISSION: (4, 4),
    FlightMode.RTL: (4, 5),
    FlightMode.LAND: (4, 6),
    FlightMode.FOLLOW_TARGET: (4, 8),
    FlightMode.PRECLAND: (4, 9),
}
_BY_MAIN_SUB = {v: k for k, v in _MAIN_SUB.items()}
_ALIASES = {"LOITER": FlightMode.HOLD, "RETURN": FlightMode.RTL, "POSITION": FlightMode.POSCTL}

# Modes an operator (or PX4's failsafe) uses to take a vehicle back from offboard.
OPERATOR_MODES = frozenset(
    {FlightMode.HOLD, FlightMode.LAND, FlightMode.RTL, FlightMode.POSCTL, FlightMode.ALTCTL}
)


def decode_custom_mode(custom_mode: int) -> FlightMode:
    main = (custom_mode >> 16) & 0xFF
    sub = (custom_mode >> 24) & 0xFF
    mode = _BY_MAIN_SUB.get((main, sub))
    if mode is None and main != 4:
        mode = _BY_MAIN_SUB.get((main, 0))
    return mode or FlightMode.UNKNOWN


def main_sub(mode: FlightMode) -> tuple[int, int]:
    if mode not in _MAIN_SUB:
        raise ValueError(f"flight mode {mode} has no PX4 encoding")
    return _MAIN_SUB[mode]


def encode_custom_mode(mode: FlightMode) -> int:
    main, sub = main_sub(mode)
    return main << 16 | sub << 24


def parse_mode(name: str | FlightMode) -> FlightMode:
    """'hold', 'AUTO.LOITER', 'offboard' ... -> FlightMode (ValueError naming the input)."""
    if isinstance(name, FlightMode):
        return name
    key = name.strip().upper().replace("AUTO.", "").replace("-", "_")
    if key in _ALIASES:
        return _ALIASES[key]
    try:
        mode = FlightMode(key)
    except ValueError:
        known = ", ".join(m.value for m in _MAIN_SUB)
        raise ValueError(f"unknown flight mode {name!r}; known: {known}") from None
    if mode is FlightMode.UNKNOWN:
        raise ValueError("flight mode UNKNOWN cannot be requested")
    return mode
