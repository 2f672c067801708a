"""PX4's "mode after disarming" (commander UserModeIntention), as measured (reference 10).

PX4 remembers the last mode a user selected that does not itself prevent arming; LAND and
TAKEOFF are never kept, OFFBOARD is. Mode changes PX4 makes on its own (failsafes, the Hold
after a takeoff, the end of a mission) are not user selections. On every disarm PX4 switches
into the remembered mode, so a vehicle that landed from OFFBOARD is back in OFFBOARD (and,
without a setpoint stream, cannot arm) until someone selects another mode.
"""

from __future__ import annotations

from dataclasses import dataclass

from .modes import FlightMode

NEVER_KEPT = frozenset({FlightMode.LAND, FlightMode.TAKEOFF})


@dataclass
class ModeAfterDisarm:
    """The mode a disarm returns to; Hold at boot."""

    mode: FlightMode = FlightMode.HOLD

    def user_selected(self, mode: FlightMode) -> None:
        """A user (DO_SET_MODE, SET_MODE, NAV_RTL, MISSION_START...) chose ``mode``."""
        if mode not in NEVER_KEPT:
            self.mode = mode

    def reset(self) -> None:
        """After a reboot PX4 starts in Hold again."""
        self.mode = FlightMode.HOLD
