"""Wiring between the vehicle and the mission engineer's executor and fence checker.

Kept apart from ``vehicle.py`` because it adapts to ``mission_executor.MissionExecutor``
and ``geofence.FenceChecker``; until those exist the vehicle simply holds in Mission mode.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .vehicle import MockVehicle


def update(v: MockVehicle, now: float) -> None:
    """Per-tick mission work: executor step, MISSION_CURRENT on change, fence refresh."""
    return None
