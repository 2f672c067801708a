"""How a mock fleet is set up: ``FleetConfig`` (ports, airframe, layout, parameters, faults,
clocks), checked on construction so a bad value is refused before anything binds.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from companion.core.geodesy import DEFAULT_HOME, GeoOrigin

from .faults import FaultConfig
from .params import PX4_DEFAULTS, ParamError, coerce

LAYOUTS = ("line", "grid", "circle")


class FleetConfigError(ValueError):
    pass


@dataclass
class FleetConfig:
    vehicles: int = 1
    offboard_bind_base: int = 14580
    offboard_peer_base: int = 14540
    gcs_bind_base: int = 18570
    gcs_peer_port: int = 14550
    bind_host: str = "127.0.0.1"
    peer_host: str = "127.0.0.1"
    airframe: str = "multicopter"
    home: GeoOrigin = DEFAULT_HOME
    spacing: float = 5.0
    layout: str = "line"
    start_positions: Sequence[Sequence[float]] | None = None  # fleet-frame NED per vehicle
    start_yaw: float = 0.0
    params: Mapping[str, float | int | str] = field(default_factory=dict)
    vehicle_params: Mapping[int, Mapping[str, float | int | str]] = field(default_factory=dict)
    param_file: str | Path | None = None
    param_store: str | Path | None = None  # loaded at start if present, saved at stop
    faults: FaultConfig | Mapping[int, FaultConfig] | None = None
    physics_hz: float = 50.0
    sitl_gcs_rates: bool = True
    seed: int | None = None
    wall_clock: Callable[[], float] = time.time  # Unix time for SYSTEM_TIME, read at boot

    def validate(self) -> None:
        if not 1 <= self.vehicles <= 254:
            raise FleetConfigError(f"vehicles must be 1..254 (8-bit sysids), got {self.vehicles}")
        if self.layout not in LAYOUTS:
            raise FleetConfigError(f"layout must be one of {LAYOUTS}, got {self.layout!r}")
        if not self.spacing > 0 or not math.isfinite(self.spacing):
            raise FleetConfigError(f"spacing must be > 0 m, got {self.spacing}")
        if not 10.0 <= self.physics_hz <= 1000.0:
            raise FleetConfigError(f"physics_hz must be 10..1000, got {self.physics_hz}")
        n = self.vehicles
        for name in ("offboard_bind_base", "offboard_peer_base", "gcs_bind_base"):
            base = getattr(self, name)
            if not 1 <= base and base + n - 1 <= 65535:
                raise FleetConfigError(f"{name}={base}: ports {base}..{base + n - 1} out of range")
            if base + n - 1 > 65535 or base < 1:
                raise FleetConfigError(f"{name}={base}: ports {base}..{base + n - 1} out of range")
        if not 1 <= self.gcs_peer_port <= 65535:
            raise FleetConfigError(f"gcs_peer_port {self.gcs_peer_port} out of range")
        ob = set(range(self.offboard_bind_base, self.offboard_bind_base + n))
        gb = set(range(self.gcs_bind_base, self.gcs_bind_base + n))
        if ob & gb:
            raise FleetConfigError("offboard and GCS bind port ranges overlap")
        if self.start_positions is not None:
            if len(self.start_positions) != n:
                raise FleetConfigError(
                    f"start_positions has {len(self.start_positions)} entries for {n} vehicles"
                )
            for i, p in enumerate(self.start_positions):
                if len(p) not in (2, 3) or not all(math.isfinite(float(c)) for c in p):
                    raise FleetConfigError(f"start_positions[{i}] must be (north, east[, down])")
        for name, value in self.params.items():
            _check_param(name, value, "params")
        for idx, values in self.vehicle_params.items():
            if not 0 <= idx < n:
                raise FleetConfigError(f"vehicle_params for index {idx}, fleet has {n}")
            for name, value in values.items():
                _check_param(name, value, f"vehicle_params[{idx}]")

    def start_ned(self, i: int) -> tuple[float, float, float]:
        if self.start_positions is not None:
            p = [float(c) for c in self.start_positions[i]]
            return (p[0], p[1], p[2] if len(p) == 3 else 0.0)
        return layout_position(self.layout, i, self.vehicles, self.spacing)


def _check_param(name: str, value: float | int | str, where: str) -> None:
    if name not in PX4_DEFAULTS:
        raise FleetConfigError(f"{where}: unknown PX4 parameter {name!r}")
    try:
        coerce(name, PX4_DEFAULTS[name][0], value)
    except ParamError as exc:
        raise FleetConfigError(f"{where}: {exc}") from None


def layout_position(layout: str, i: int, n: int, spacing: float) -> tuple[float, float, float]:
    """Start position (fleet-frame NED, on the ground) of vehicle i of n."""
    if layout == "line":
        return (0.0, i * spacing, 0.0)
    if layout == "grid":
        cols = max(1, math.ceil(math.sqrt(n)))
        return ((i // cols) * spacing, (i % cols) * spacing, 0.0)
    if layout == "circle":
        if n == 1:
            return (0.0, 0.0, 0.0)
        radius = spacing / (2.0 * math.sin(math.pi / n))
        a = 2.0 * math.pi * i / n
        return (radius * math.cos(a), radius * math.sin(a), 0.0)
    raise FleetConfigError(f"layout must be one of {LAYOUTS}, got {layout!r}")
