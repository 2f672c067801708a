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

    def same_as(
        self, other: MissionItem, z_tol: float = 1e-3, fields: tuple[str, ...] | None = None
    ) -> bool:
        """Field-wise equality with NaN == NaN and float32 rounding tolerated (over ``fields``,
        default every field but ``current``)."""
        return not self.differences(other, fields, tol=z_tol)

    def differences(
        self, other: MissionItem, fields: tuple[str, ...] | None = None, *, tol: float = 1e-3
    ) -> list[str]:
        """'name: mine != theirs' for each of ``fields`` that differs (read-back reports)."""
        return [f"{n}: {a!r} != {b!r}" for n, a, b in self.field_diffs(other, fields, tol=tol)]

    def field_diffs(
        self, other: MissionItem, fields: tuple[str, ...] | None = None, *, tol: float = 1e-3
    ) -> list[tuple[str, object, object]]:
        """(name, mine, theirs) for each of ``fields`` (default: all but ``current``) that
        differs; NaN equals NaN and float32 rounding is tolerated."""
        out: list[tuple[str, object, object]] = []
        for name in fields or ALL_FIELDS:
            a, b = getattr(self, name), getattr(other, name)
            if isinstance(a, float) or isinstance(b, float):
                if math.isnan(a) and math.isnan(b):
                    continue
                if math.isclose(a, b, rel_tol=1e-6, abs_tol=tol):
                    continue
            elif a == b:
                continue
            out.append((name, a, b))
        return out


ALL_FIELDS = (
    "seq", "frame", "command", "autocontinue", "param1", "param2", "param3", "param4",
    "x", "y", "z", "mission_type",
)  # fmt: skip
# What PX4 keeps of an uploaded item, per mission type (reference 10 and 10.1): a fence item
# comes back with frame GLOBAL_INT, autocontinue 0 and param3/param4 zeroed whatever was sent;
# mission items and rally points come back field for field. ``current`` is PX4's, never ours.
STORED_FIELDS: dict[int, tuple[str, ...]] = {
    MISSION_TYPE_MISSION: ALL_FIELDS,
    MISSION_TYPE_FENCE: ("seq", "command", "param1", "param2", "x", "y", "z", "mission_type"),
    MISSION_TYPE_RALLY: ALL_FIELDS,
}


def stored_fields(mission_type: int) -> tuple[str, ...]:
    """The fields an autopilot keeps for ``mission_type`` (what a verified upload compares)."""
    return STORED_FIELDS.get(mission_type, ALL_FIELDS)
