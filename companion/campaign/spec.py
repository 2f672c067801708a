"""A campaign SPEC: what the scenario generator draws from, validated before anything runs.

The SPEC is data (YAML, safe-loaded) in the mission schema's style: unknown fields are errors,
ranges are ``[low, high]`` with ``low <= high``, and every problem names its field. Fault kinds
carry a probability (how often a scenario gets the fault) and the ranges its parameters are
drawn from. Which fault kinds an engine can model is a table (``ENGINE_FAULTS``); asking an
engine for one it cannot model is an error, never a fault silently left out.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from companion.guidance import law_names
from companion.mission.schema import Guidance

Range = tuple[float, float]
# The agent engine's lockstep step: the mock vehicles' physics, streams and link releases run
# at this period, and every message waits for the next step (a request and its reply: one
# step). 0.05 s (campaigns/agent.yaml) steps the mocks 2.5 times less often, but each set-up
# exchange and each command waits up to one longer step: the default stays at the closer
# 0.02 s.
AGENT_STEP_S = 0.02
# the agents' control period: the generated missions fly the schema's default guidance rate
CONTROL_PERIOD_S = 1.0 / Guidance.model_fields["rate_hz"].default
SHAPES = ("line_abreast", "line_astern", "wedge", "column", "circle", "grid")
TEMPLATES = ("route", "crossing", "head_on", "formation_change")


class CampaignError(ValueError):
    """A SPEC that cannot run: one 'field: reason' per problem, all at once."""

    def __init__(self, source: str, problems: list[str]) -> None:
        self.source, self.problems = source, problems
        super().__init__(f"{source}: " + "; ".join(problems))


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


def _ordered(v: Range) -> Range:
    lo, hi = v
    if lo > hi:
        raise ValueError(f"range [{lo}, {hi}] has low > high")
    return v


class _Fault(_Strict):
    probability: float = Field(0.0, ge=0, le=1, description="share of scenarios with this fault")


class GpsNoise(_Fault):
    std_m: Range = Field((0.1, 1.0), description="m, position noise standard deviation")
    _r = field_validator("std_m")(_ordered)


class Wind(_Fault):
    speed: Range = Field((0.5, 4.0), description="m/s, steady wind (any direction, horizontal)")
    gust: Range = Field((0.0, 2.0), description="m/s, amplitude of a sinusoidal gust")
    gust_period_s: Range = Field((4.0, 15.0), description="s, gust period")
    _r = field_validator("speed", "gust", "gust_period_s")(_ordered)


class DeadNeighbour(_Fault):
    at_s: Range = Field((5.0, 40.0), description="s: one vehicle stops and hovers (dies)")
    _r = field_validator("at_s")(_ordered)


class PacketLoss(_Fault):
    loss: Range = Field((0.0, 0.3), description="probability a MAVLink datagram is lost")
    _r = field_validator("loss")(_ordered)


class Duplicates(_Fault):
    rate: Range = Field((0.0, 0.1), description="probability a datagram arrives twice")
    _r = field_validator("rate")(_ordered)


class Latency(_Fault):
    latency_ms: Range = Field((0.0, 300.0), description="ms added to every datagram")
    jitter_ms: Range = Field((0.0, 100.0), description="ms, uniform extra delay")
    _r = field_validator("latency_ms", "jitter_ms")(_ordered)


class TelemetryFreeze(_Fault):
    at_s: Range = Field((10.0, 40.0), description="s: one vehicle stops sending")
    for_s: Range = Field((1.0, 5.0), description="s the freeze lasts")
    _r = field_validator("at_s", "for_s")(_ordered)


class AgentKilled(_Fault):
    at_s: Range = Field((10.0, 40.0), description="s: one agent stops (a non-cooperative peer)")
    _r = field_validator("at_s")(_ordered)


class Faults(_Strict):
    gps_noise: GpsNoise = Field(default_factory=GpsNoise)
    wind: Wind = Field(default_factory=Wind)
    dead_neighbour: DeadNeighbour = Field(default_factory=DeadNeighbour)
    packet_loss: PacketLoss = Field(default_factory=PacketLoss)
    latency: Latency = Field(default_factory=Latency)
    duplicates: Duplicates = Field(default_factory=Duplicates)
    telemetry_freeze: TelemetryFreeze = Field(default_factory=TelemetryFreeze)
    agent_killed: AgentKilled = Field(default_factory=AgentKilled)

    def enabled(self) -> list[str]:
        return [k for k in type(self).model_fields if getattr(self, k).probability > 0]


# What each engine can model. 'sim' is companion.sim.simulate (the law, the limiter and the
# mock's dynamics, no links); 'agent' is companion.launch.lockstep.fly_lockstep (agents, swarm
# bus, mock vehicles, links).
FAULT_KINDS: tuple[str, ...] = tuple(Faults.model_fields)  # in the SPEC's order
ENGINE_FAULTS: dict[str, frozenset[str]] = {
    "sim": frozenset({"gps_noise", "wind", "dead_neighbour"}),
    "agent": frozenset(FAULT_KINDS),  # every kind: links, GPS, wind, stall, freeze, kill
}


class CampaignSpec(_Strict):
    name: str = Field("campaign", description="names the output and the report")
    seed: int = Field(0, description="master seed: scenario k's seed derives from it and k")
    scenarios: int = Field(1000, ge=1, description="how many scenarios")
    engine: Literal["sim", "agent"] = Field("sim", description="which lockstep engine flies them")
    filter: bool = Field(True, description="the mission's safety.filter (on/off)")
    formulation: Literal["cbf", "orca"] = Field(
        "cbf", description="the filter's neighbour constraints (safety.filter.formulation)"
    )
    laws: list[str] = Field(default_factory=lambda: list(law_names()), min_length=1)
    shapes: list[str] = Field(default_factory=lambda: list(SHAPES), min_length=1)
    templates: list[str] = Field(default_factory=lambda: list(TEMPLATES), min_length=1)
    vehicles: tuple[int, int] = Field((3, 8), description="vehicle count range")
    duration_s: Range = Field((60.0, 120.0), description="s flown per scenario")
    spacing_m: Range = Field((4.0, 8.0), description="m between formation slots")
    speed: Range = Field((2.0, 5.0), description="m/s cruise")
    fence_radius_m: float = Field(120.0, gt=0, description="m, circular inclusion fence")
    step_s: float = Field(
        AGENT_STEP_S,
        gt=0,
        le=CONTROL_PERIOD_S,
        description="s, the agent engine's lockstep step (mock physics, streams, link "
        "release): at most the agents' 20 Hz control period (they tick at the first step at "
        "or after each deadline)",
    )
    faults: Faults = Field(default_factory=Faults)

    _r = field_validator("duration_s", "spacing_m", "speed")(_ordered)

    @field_validator("vehicles")
    @classmethod
    def _vehicles(cls, v: tuple[int, int]) -> tuple[int, int]:
        if not 2 <= v[0] <= v[1] <= 50:
            raise ValueError(f"need 2 <= low <= high <= 50, got {list(v)}")
        return v

    @field_validator("laws")
    @classmethod
    def _laws(cls, v: list[str]) -> list[str]:
        bad = [x for x in v if x not in law_names()]
        if bad:
            raise ValueError(f"unknown law(s) {bad}; known: {', '.join(law_names())}")
        return v

    @field_validator("shapes")
    @classmethod
    def _shapes(cls, v: list[str]) -> list[str]:
        bad = [x for x in v if x not in SHAPES]
        if bad:
            raise ValueError(f"unknown shape(s) {bad}; known: {', '.join(SHAPES)}")
        return v

    @field_validator("templates")
    @classmethod
    def _templates(cls, v: list[str]) -> list[str]:
        bad = [x for x in v if x not in TEMPLATES]
        if bad:
            raise ValueError(f"unknown template(s) {bad}; known: {', '.join(TEMPLATES)}")
        return v

    @model_validator(mode="after")
    def _engine_faults(self) -> CampaignSpec:
        unsupported = [k for k in self.faults.enabled() if k not in ENGINE_FAULTS[self.engine]]
        if unsupported:
            raise ValueError(
                f"engine {self.engine!r} cannot model fault(s) {unsupported}: it models "
                f"{sorted(ENGINE_FAULTS[self.engine])}; set their probability to 0 or change engine"
            )
        return self


def _where(loc: tuple) -> str:
    return ".".join(str(p) for p in loc) or "(spec)"


def parse_spec(data: object, source: str = "<spec>") -> CampaignSpec:
    """Validate a SPEC document; raise ``CampaignError`` naming every bad field."""
    if not isinstance(data, dict):
        raise CampaignError(source, [f"a SPEC is a mapping of fields, got {type(data).__name__}"])
    try:
        return CampaignSpec.model_validate(data)
    except ValidationError as exc:
        problems = [f"{_where(e['loc'])}: {e['msg']}" for e in exc.errors()]
        raise CampaignError(source, problems) from None


def load_spec(path: str | Path) -> CampaignSpec:
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise CampaignError(str(p), [f"cannot read: {exc.strerror}"]) from None
    except yaml.YAMLError as exc:
        raise CampaignError(str(p), [f"not valid YAML: {exc}"]) from None
    return parse_spec(data, str(p))
