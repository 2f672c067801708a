"""The one module of the product that imports the mock (``sitl_mock``).

Everything else reaches mock vehicles through these names, and the import contract
``launchers`` (pyproject.toml) forbids any other companion module to import sitl_mock, so the
product's dependency on its mock is one line to read and one module to replace. Imported
lazily by the launchers, so ``companion run`` on a real vehicle never loads the mock.
"""

from __future__ import annotations

from sitl_mock.fleet import FleetConfig, MockFleet
from sitl_mock.physics import step_physics
from sitl_mock.vehicle import GCS_LINK, ONBOARD_LINK, MockVehicle, VehicleConfig

__all__ = [
    "GCS_LINK",
    "ONBOARD_LINK",
    "FleetConfig",
    "MockFleet",
    "MockVehicle",
    "VehicleConfig",
    "step_physics",
]
