"""One MAVLink mission item, as MISSION_ITEM_INT carries it.

Shared by the mission converter (``companion.mission``), the mission transfer client
(``companion.vehicle``) and the mock's mission server, so "download equals upload" can be
checked field by field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

MISSION_TYPE_MISSION = 0
MISSION_TYPE_FENCE = 1
MISSION_TYPE_RALLY = 2


@dataclass(frozen=True)
class MissionItem:
    """Fields of MISSION_ITEM_INT (x, y are degE7 in global frames, z metres)."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = MISSION_TYPE_MISSION

    def same_as(self, other: MissionItem, z_tol: float = 1e-3) -> bool:
        """Field-wise equality with NaN == NaN and float32 rounding tolerated."""

        def feq(a: float, b: float) -> bool:
            if math.isnan(a) and math.isnan(b):
                return True
            return math.isclose(a, b, rel_tol=1e-6, abs_tol=z_tol)

        return (
            self.seq == other.seq
            and self.frame == other.frame
            and self.command == other.command
            and self.autocontinue == other.autocontinue
            and self.x == other.x
            and self.y == other.y
            and self.mission_type == other.mission_type
            and all(
                feq(a, b)
                for a, b in zip(
                    (self.param1, self.param2, self.param3, self.param4, self.z),
                    (other.param1, other.param2, other.param3, other.param4, other.z),
                    strict=True,
                )
            )
        )

    def differences(self, other: MissionItem) -> list[str]:
        """Names of the fields that differ (for read-back reports)."""
        out = []
        for name in (
            "seq",
            "frame",
            "command",
            "autocontinue",
            "param1",
            "param2",
            "param3",
            "param4",
            "x",
            "y",
            "z",
            "mission_type",
        ):
            a, b = getattr(self, name), getattr(other, name)
            if isinstance(a, float) or isinstance(b, float):
                if math.isnan(a) and math.isnan(b):
                    continue
                if math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-3):
                    continue
            elif a == b:
                continue
            out.append(f"{name}: {a!r} != {b!r}")
        return out
