"""What the companion's launchers use of the mock, as one object: the simulator backend.

The mock registers it as an entry point (``companion.simulators``: ``sitl_mock`` in
pyproject.toml), and ``companion.launch.simulator`` finds it there, so no companion module
imports this package: the product knows the names below only through the backend it is given,
and another simulator can take the mock's place by registering its own.
"""

from __future__ import annotations

from types import SimpleNamespace

from .fleet import FleetConfig, MockFleet
from .physics import step_physics
from .vehicle import GCS_LINK, ONBOARD_LINK, MockVehicle, VehicleConfig

BACKEND = SimpleNamespace(
    name="sitl_mock",
    FleetConfig=FleetConfig,
    MockFleet=MockFleet,
    MockVehicle=MockVehicle,
    VehicleConfig=VehicleConfig,
    ONBOARD_LINK=ONBOARD_LINK,
    GCS_LINK=GCS_LINK,
    step_physics=step_physics,
)
