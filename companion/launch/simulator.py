"""The simulator backend the launchers start vehicles with (``companion fly``, lockstep).

The product imports no simulator: a backend registers itself under the entry-point group
``companion.simulators`` (the mock does, as ``sitl_mock``), and is looked up here by name,
once, when a launcher first needs it. ``companion run`` on a real vehicle never loads one.
"""

from __future__ import annotations

import functools
from importlib.metadata import entry_points
from typing import Any, Protocol

GROUP = "companion.simulators"
DEFAULT = "sitl_mock"


class Backend(Protocol):
    """The names a launcher uses (the mock's ``sitl_mock/backend.py`` lists them)."""

    name: str
    FleetConfig: Any
    MockFleet: Any
    MockVehicle: Any
    VehicleConfig: Any
    ONBOARD_LINK: str
    GCS_LINK: str
    step_physics: Any


class NoSimulator(RuntimeError):
    """No backend of that name is installed."""


@functools.cache
def backend(name: str = DEFAULT) -> Backend:
    found = [ep for ep in entry_points(group=GROUP) if ep.name == name]
    if not found:
        have = sorted(ep.name for ep in entry_points(group=GROUP)) or ["none"]
        raise NoSimulator(
            f"no simulator backend {name!r} registered under {GROUP!r} (installed: "
            f"{', '.join(have)}); install the project with its mock: pip install -e ."
        )
    obj: Backend = found[0].load()
    return obj
