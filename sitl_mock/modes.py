"""PX4 flight modes and their HEARTBEAT encoding (px4_custom_mode.h).

custom_mode = main_mode << 16 | sub_mode << 24; base_mode always carries
CUSTOM_MODE_ENABLED, plus SAFETY_ARMED when armed and the AUTO/GUIDED/STABILIZE bits of
PX4's HEARTBEAT stream, so clients (MAVSDK flight_mode.cpp, pymavlink interpret_px4_mode)
decode exactly what they decode from a real PX4.
"""

from __future__ import annotations

from enum import Enum

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_TEST_ENABLED = 2
MAV_MODE_FLAG_AUTO_ENABLED = 4
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_MODE_FLAG_STABILIZE_ENABLED = 16
MAV_MODE_FLAG_HIL_ENABLED = 32
MAV_MODE_FLAG_MANUAL_INPUT_ENABLED = 64
MAV_MODE_FLAG_SAFETY_ARMED = 128

MAIN_MANUAL = 1
MAIN_ALTCTL = 2
MAIN_POSCTL = 3
MAIN_AUTO = 4
MAIN_ACRO = 5
MAIN_OFFBOARD = 6
MAIN_STABILIZED = 7

SUB_AUTO_READY = 1
SUB_AUTO_TAKEOFF = 2
SUB_AUTO_LOITER = 3
SUB_AUTO_MISSION = 4
SUB_AUTO_RTL = 5
SUB_AUTO_LAND = 6


class FlightMode(Enum):
    """PX4 modes the mock can be in, valued (main_mode, sub_mode)."""

    MANUAL = (MAIN_MANUAL, 0)
    ALTCTL = (MAIN_ALTCTL, 0)
    POSCTL = (MAIN_POSCTL, 0)
    ACRO = (MAIN_ACRO, 0)
    STABILIZED = (MAIN_STABILIZED, 0)
    OFFBOARD = (MAIN_OFFBOARD, 0)
    READY = (MAIN_AUTO, SUB_AUTO_READY)
    TAKEOFF = (MAIN_AUTO, SUB_AUTO_TAKEOFF)
    HOLD = (MAIN_AUTO, SUB_AUTO_LOITER)
    MISSION = (MAIN_AUTO, SUB_AUTO_MISSION)
    RTL = (MAIN_AUTO, SUB_AUTO_RTL)
    LAND = (MAIN_AUTO, SUB_AUTO_LAND)

    @property
    def main(self) -> int:
        return self.value[0]

    @property
    def sub(self) -> int:
        return self.value[1]

    @property
    def custom_mode(self) -> int:
        return (self.main << 16) | (self.sub << 24)

    @property
    def is_auto(self) -> bool:
        return self.main == MAIN_AUTO

    def base_mode(self, armed: bool) -> int:
        """base_mode as PX4's HEARTBEAT stream computes it (multicopter).

        29/157 auto modes, 17/145 offboard, 81/209 position (measured on PX4 SITL).
        """
        base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if armed:
            base |= MAV_MODE_FLAG_SAFETY_ARMED
        if self.main in (MAIN_MANUAL, MAIN_ACRO, MAIN_STABILIZED, MAIN_ALTCTL, MAIN_POSCTL):
            base |= MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if self.main in (
            MAIN_MANUAL,
            MAIN_STABILIZED,
            MAIN_ALTCTL,
            MAIN_POSCTL,
            MAIN_AUTO,
            MAIN_OFFBOARD,
        ):
            base |= MAV_MODE_FLAG_STABILIZE_ENABLED
        if self.main == MAIN_AUTO:
            base |= MAV_MODE_FLAG_AUTO_ENABLED | MAV_MODE_FLAG_GUIDED_ENABLED
        return base

    @classmethod
    def from_main_sub(cls, main: int, sub: int) -> FlightMode | None:
        """Mode for DO_SET_MODE params 2/3; AUTO with sub 0 means Mission (PX4 default)."""
        if main == MAIN_AUTO and sub == 0:
            sub = SUB_AUTO_MISSION
        if main != MAIN_AUTO:
            sub = 0
        for mode in cls:
            if mode.value == (main, sub):
                return mode
        return None

    @classmethod
    def from_custom_mode(cls, custom_mode: int) -> FlightMode | None:
        return cls.from_main_sub((custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF)

    @classmethod
    def parse(cls, name: str) -> FlightMode:
        """Mode by name ('HOLD', 'AUTO.LOITER', 'offboard', ...)."""
        key = name.strip().upper().replace("AUTO.", "")
        aliases = {"LOITER": "HOLD", "POSITION": "POSCTL", "ALTITUDE": "ALTCTL", "RETURN": "RTL"}
        key = aliases.get(key, key)
        try:
            return cls[key]
        except KeyError:
            raise ValueError(f"unknown PX4 flight mode {name!r}") from None


# Modes that need a horizontal position estimate / do not need RC to be flown safely.
NO_RC_MODES = frozenset(
    {
        FlightMode.OFFBOARD,
        FlightMode.READY,
        FlightMode.TAKEOFF,
        FlightMode.HOLD,
        FlightMode.MISSION,
        FlightMode.RTL,
        FlightMode.LAND,
    }
)
