"""What an agent is told (``AgentConfig``) and what it reports (``AgentResult``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from companion.safety.failsafe import FailsafeConfig


class OperatorTookOver(Exception):
    """The flight mode changed to one the agent did not command."""


@dataclass
class AgentConfig:
    vehicle_id: int
    rate_hz: float | None = None  # None: the mission's guidance.rate_hz
    failsafe: FailsafeConfig = field(default_factory=FailsafeConfig)
    upload: bool = True
    ready_timeout_s: float = 30.0
    takeoff_timeout_s: float = 60.0
    land_timeout_s: float = 90.0
    prestream_s: float = 1.0
    log_dir: Path | None = None
    duration_s: float | None = None  # formation phase cap; None: mission.duration
    law: str | None = None
    law_params: dict[str, Any] | None = None
    phase_offset_s: float = 0.0  # shift of the tick grid (spreads agents sharing a process)
    streams: str = "lean"  # companion.vehicle.streams profile: lean | px4
    safety_filter: bool | None = None  # None: the mission's safety.filter.enabled


@dataclass
class AgentResult:
    vehicle_id: int
    outcome: str  # completed | failsafe | operator | signal | error
    reason: str = ""
    ticks: int = 0
    overruns: int = 0
    clips: int = 0
    formation_time_s: float = 0.0
    landed: bool = False  # disarmed when the agent finished
    max_altitude_m: float = 0.0
    changes: list[tuple[float, str]] = field(default_factory=list)  # formation changes seen
    filter_interventions: int = 0  # ticks the separation filter changed the law's command
    filter_infeasible: int = 0  # ticks it was boxed in (flew the most-clearance velocity)
    fault_holds: int = 0  # brief data faults hovered through (failsafe.FaultHold)
    rejoins: int = 0  # ... of which the vehicle rejoined the formation afterwards
    not_tracking: int = 0  # times the vehicle was found deaf to its setpoints (TrackingMonitor)
