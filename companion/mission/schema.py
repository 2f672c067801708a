"""The mission schema: one pydantic model read by the simulator, the agent and the uploader.

Conventions in YAML (chosen for pilots, converted once here):
- positions are ``[north, east, up]`` metres about ``origin`` (up = height above the origin);
- formation offsets are ``[forward, right, up]`` metres in the leader's body frame;
- speeds m/s, times s, angles degrees.
Internally everything is NED (z down); use the ``*_ned`` helpers, never flip signs by hand.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from companion.core.geodesy import GeoOrigin
from companion.guidance import law_names

Vec3 = tuple[float, float, float]
Vec2 = tuple[float, float]


class Strict(BaseModel):
    """Unknown fields are errors (a typo must not silently change a flight)."""

    model_config = ConfigDict(extra="forbid")


def neu_to_ned(p) -> np.ndarray:
    a = np.asarray(p, dtype=float).reshape(-1, 3).copy()
    a[:, 2] = -a[:, 2]
    return a


def fru_to_frd(p) -> np.ndarray:
    return neu_to_ned(p)


class Origin(Strict):
    lat: float = Field(47.397742, ge=-90, le=90, description="latitude, degrees")
    lon: float = Field(8.545594, ge=-180, le=180, description="longitude, degrees")
    alt: float = Field(488.0, description="altitude AMSL of the local origin, m")

    def geo(self) -> GeoOrigin:
        return GeoOrigin(self.lat, self.lon, self.alt)


class Vehicle(Strict):
    id: int = Field(ge=1, le=254, description="MAVLink system id")
    role: Literal["leader", "follower"] = Field(
        "follower", description="informative; formation.leader decides who leads"
    )
    priority: float = Field(1.0, description="higher has right of way")
    airframe: Literal["multicopter", "fixed_wing"] = Field(
        "multicopter", description="dynamics model and speed limits (companion.core.dynamics)"
    )
    connection: str | None = Field(None, description="e.g. udpin://0.0.0.0:14540")
    start: Vec3 = Field((0.0, 0.0, 0.0), description="[north, east, up] m")
    start_heading: float = Field(0.0, description="deg, 0 = north")
    start_speed: float = Field(0.0, ge=0, description="m/s along the heading (fixed-wing in air)")
    health: float = Field(1.0, ge=0, le=1, description="1 healthy .. 0 failed (fuzzy priority)")
    stalled_at: float | None = Field(
        None, ge=0, description="s: the vehicle stops and hovers here (a failed drone, tests)"
    )
    goal: Vec3 | None = Field(None, description="[north, east, up] m: own target (planner, show)")


class FormationChange(Strict):
    at_time: float | None = Field(None, ge=0, description="s after the formation starts")
    at_waypoint: int | None = Field(None, ge=0, description="when the leader reaches this index")
    shape: str | None = Field(None, description="new shape (None: keep the current one)")
    spacing: float | None = Field(None, gt=0, description="m (None: keep the current one)")
    offsets: dict[int, Vec3] | None = Field(None, description="vehicle id -> [forward, right, up]")
    allow_overlap: bool = Field(
        False,
        description="slots closer than safety.min_separation on purpose (an avoidance test): "
        "validation warns instead of failing",
    )

    @model_validator(mode="after")
    def _one_trigger(self) -> FormationChange:
        if (self.at_time is None) == (self.at_waypoint is None):
            raise ValueError("give exactly one of at_time or at_waypoint")
        return self


class Formation(Strict):
    leader: int | Literal["virtual"] = Field(
        "virtual", description="vehicle id of the leader, or 'virtual' for a virtual leader"
    )
    shape: str = Field(
        "wedge", description="line_abreast, line_astern, wedge, column, circle, grid, custom"
    )
    spacing: float = Field(5.0, gt=0, description="m between neighbouring slots")
    offsets: dict[int, Vec3] | None = Field(
        None, description="vehicle id -> [forward, right, up] m (shape 'custom' or overrides)"
    )
    topology: str = Field(
        "all_to_all",
        description="who listens to whom: all_to_all, bidirectional_leader_follower, "
        "leader_follower, ring, graph",
    )
    allow_overlap: bool = Field(
        False,
        description="slots closer than safety.min_separation on purpose: validation warns",
    )
    changes: list[FormationChange] = Field(
        default_factory=list, description="formation changes, by time or by waypoint"
    )


class Waypoint(Strict):
    pos: Vec3 = Field(description="[north, east, up] m")
    speed: float | None = Field(None, gt=0, description="m/s from here on")
    hold: float = Field(0.0, ge=0, description="s to hold at the waypoint")
    acceptance_radius: float = Field(
        2.0, gt=0, description="m (when not given, PX4 uses its NAV_ACC_RAD, 2 m by default)"
    )
    loiter_radius: float | None = Field(
        None,
        ge=0,
        description="m: loiter here for `hold` s (MAV_CMD_NAV_LOITER_TIME) instead of a plain "
        "waypoint; 0 = PX4's default radius (a multicopter hovers)",
    )


class Route(Strict):
    """The leader's (or virtual leader's) route."""

    speed: float = Field(5.0, gt=0, description="default cruise m/s")
    start: Vec3 | None = Field(None, description="virtual leader start [north, east, up]")
    start_heading: float = Field(0.0, description="deg")
    waypoints: list[Waypoint] = Field(default_factory=list, description="flown in order")
    loop: bool = Field(False, description="after the last waypoint, start again at the first")


class Sphere(Strict):
    type: Literal["sphere"]
    center: Vec3 = Field(description="[north, east, up] m")
    radius: float = Field(gt=0, description="m")
    velocity: Vec3 = Field((0.0, 0.0, 0.0), description="[north, east, up] m/s (moving obstacle)")


class Cylinder(Strict):
    type: Literal["cylinder"]
    center: Vec2 = Field(description="[north, east] m")
    radius: float = Field(gt=0, description="m")
    top: float | None = Field(None, description="height of the top, m (None: unbounded)")
    threat: float = Field(1.0, ge=0, description="threat weight (planner)")


class PolygonObstacle(Strict):
    type: Literal["polygon"]
    vertices: list[Vec2] = Field(min_length=3, description="[[north, east], ...] m, >= 3")
    top: float | None = Field(None, description="height of the top, m (None: unbounded)")


Obstacle = Annotated[Sphere | Cylinder | PolygonObstacle, Field(discriminator="type")]


class FenceCircle(Strict):
    center: Vec2 = Field(description="[north, east] m")
    radius: float = Field(gt=0, description="m")


class FenceZone(Strict):
    polygon: list[Vec2] | None = Field(
        None, min_length=3, description="[[north, east], ...] m, >= 3 vertices"
    )
    circle: FenceCircle | None = Field(None, description="or a circle (one of the two)")

    @model_validator(mode="after")
    def _one_shape(self) -> FenceZone:
        if (self.polygon is None) == (self.circle is None):
            raise ValueError("a fence zone is either a polygon or a circle")
        return self


class Geofence(Strict):
    inclusion: list[FenceZone] = Field(
        default_factory=list, description="stay inside at least one of these (if any)"
    )
    exclusion: list[FenceZone] = Field(default_factory=list, description="no-fly zones")
    min_alt: float | None = Field(None, description="m above origin")
    max_alt: float | None = Field(None, description="m above origin")
    action: Literal["hold", "rtl", "land", "warn"] = Field(
        "hold", description="what a vehicle does on a breach (PX4 GF_ACTION)"
    )


def _law_list(schema: dict[str, Any]) -> None:
    """The registered laws (companion.guidance.LAW_REGISTRY), read when the JSON Schema is
    made: a new law's registry entry is the only list to extend."""
    schema["enum"] = law_names()
    schema["description"] = f"the guidance law: {', '.join(law_names())} (companion.guidance)"


class Guidance(Strict):
    law: str = Field(
        "vvf",
        description="the guidance law: a name in companion.guidance.LAW_REGISTRY",
        json_schema_extra=_law_list,
    )
    params: dict[str, Any] = Field(
        default_factory=dict, description="the law's parameters (docs/guidance/<law>.md)"
    )
    rate_hz: float = Field(20.0, gt=0, le=200, description="Hz, control rate")


def _on_off_schema(schema: dict[str, Any]) -> None:
    """JSON Schema of ``safety.filter``: the mapping, or the ``on``/``off`` shorthand."""
    ref = {k: schema.pop(k) for k in ("$ref", "allOf") if k in schema}
    schema["anyOf"] = [ref, {"type": "boolean"}, {"enum": ["on", "off", "true", "false"]}]


class SafetyFilter(Strict):
    """The separation filter under every law (companion/safety/filter.py, docs/safety-filter.md).

    ``safety.filter: on`` / ``off`` (YAML booleans) is short for ``{enabled: true/false}``.
    """

    enabled: bool = Field(True, description="run the filter between the law and the limits")
    keep_out: float | None = Field(
        None,
        gt=0,
        description="m centre to centre kept from every neighbour (None: warning_radius)",
    )
    alpha: float = Field(1.0, gt=0, le=20, description="1/s: barrier decay rate")
    accel_max: float = Field(3.0, gt=0, le=20, description="m/s^2 the vehicle brakes with")
    lag_s: float = Field(
        1.0, ge=0, le=5, description="s: velocity-loop lag plus link round trip (command to effect)"
    )
    neighbour_accel_max: float = Field(
        5.0, gt=0, le=50, description="m/s^2 an unobserved neighbour may accelerate"
    )
    neighbour_speed_max: float = Field(
        12.0, ge=0, le=100, description="m/s bound on an unobserved neighbour's speed"
    )
    dead_reckon_s: float = Field(
        1.0, ge=0, le=10, description="s: a neighbour's last velocity is extrapolated this long"
    )
    uncertainty_max: float = Field(
        5.0, ge=0, le=100, description="m: cap on a silent neighbour's growing uncertainty"
    )
    position_noise: float = Field(
        0.25,
        ge=0,
        le=20,
        description="m position uncertainty per state (the floor under a reported accuracy)",
    )
    reported_accuracy: bool = Field(
        True,
        description="size each pair's margin from the vehicles' reported 1-std position "
        "accuracies (ESTIMATOR_STATUS, shared on the swarm bus): 3 std of their relative "
        "error, each capped at uncertainty_max",
    )
    fence_margin: float = Field(1.0, ge=0, le=50, description="m kept inside fence, off obstacles")
    formulation: Literal["cbf", "orca"] = Field(
        "cbf",
        description="neighbour constraints: control barrier functions (cbf) or ORCA half-spaces "
        "(docs/safety-filter.md, 'CBF or ORCA')",
    )
    orca_horizon_s: float = Field(3.0, gt=0, le=30, description="s: ORCA's time horizon")

    @model_validator(mode="before")
    @classmethod
    def _on_off(cls, value: Any) -> Any:
        if isinstance(value, bool):
            return {"enabled": value}
        if isinstance(value, str) and value.strip().lower() in ("on", "off", "true", "false"):
            return {"enabled": value.strip().lower() in ("on", "true")}
        return value


class Safety(Strict):
    collision_radius: float = Field(1.0, gt=0, description="m: closer than this is a collision")
    warning_radius: float = Field(3.0, gt=0, description="m: closer is a warning-zone intrusion")
    min_separation: float = Field(2.0, gt=0, description="m: required between formation slots")
    max_speed_xy: float | None = Field(None, gt=0, description="m/s horizontal cap")
    max_speed_up: float | None = Field(None, gt=0, description="m/s climb cap")
    max_speed_down: float | None = Field(None, gt=0, description="m/s descent cap")
    neighbour_timeout: float = Field(1.0, gt=0, description="s before a neighbour is stale")
    neighbour_lost_action: Literal["widen", "hold"] = Field(
        "widen", description="when a neighbour goes stale: widen the gap or hold"
    )
    offboard_loss_action: Literal["hold", "land", "return", "keep"] = Field(
        "hold",
        description="what PX4 does when this vehicle's agent stops (COM_OBL_RC_ACT, set by the "
        "agent before arming): hold stays where the swarm last saw it; return flies home unseen "
        "by the others; keep leaves the vehicle's own setting",
    )
    filter: SafetyFilter = Field(
        default_factory=SafetyFilter,
        description="separation filter: on, off or its parameters",
        json_schema_extra=_on_off_schema,
    )


class SwarmBus(Strict):
    key_file: str | None = Field(
        None,
        description="MAVLink 2 signing key of the swarm bus: 32 raw bytes or 64 hex characters, "
        "mode 0600; relative to the mission file (docs/security.md). None: the bus is open",
    )


class Reference(Strict):
    """What the paper reports, for the reproduction report (free-form numbers)."""

    paper: str | None = Field(None, description="file name in shared/papers")
    experiment: str | None = Field(None, description="which experiment")
    claims: dict[str, Any] = Field(default_factory=dict, description="name -> reported value")


class Mission(Strict):
    name: str = Field(description="mission name (plans and reports are named after it)")
    description: str = Field("", description="free text for people")
    origin: Origin = Field(default_factory=Origin, description="the local frame's (0, 0, 0)")
    vehicles: list[Vehicle] = Field(min_length=1, description="at least one")
    formation: Formation = Field(default_factory=Formation, description="slots and changes")
    route: Route = Field(default_factory=Route, description="the (virtual) leader's route")
    obstacles: list[Obstacle] = Field(
        default_factory=list, description="spheres, cylinders, prisms"
    )
    geofence: Geofence | None = Field(None, description="None: no fence")
    guidance: Guidance = Field(default_factory=Guidance, description="the guidance law")
    safety: Safety = Field(default_factory=Safety, description="distances and limits")
    swarm: SwarmBus = Field(default_factory=SwarmBus, description="the agents' swarm bus")
    dynamics: dict[str, dict[str, float]] = Field(
        default_factory=dict, description="airframe -> model parameter overrides"
    )
    takeoff_altitude: float = Field(10.0, gt=0, description="m")
    end_action: Literal["land", "rtl", "hold"] = Field(
        "land", description="after the route: land in place, return to launch, or hover/loiter"
    )
    rally_points: list[Vec3] = Field(
        default_factory=list, description="[north, east, up] m: safe points for RTL (rally items)"
    )
    duration: float = Field(300.0, gt=0, description="s, default simulated duration")
    seed: int = Field(0, description="random seed of the simulation (noise, faults)")
    reference: Reference | None = Field(None, description="a paper reproduction's claims")

    @field_validator("vehicles")
    @classmethod
    def _unique_ids(cls, v: list[Vehicle]) -> list[Vehicle]:
        ids = [x.id for x in v]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise ValueError(f"vehicle ids must be unique; repeated: {dup}")
        return v

    # --- helpers used by the simulator and the agent ------------------------------------

    def vehicle(self, vid: int) -> Vehicle:
        for v in self.vehicles:
            if v.id == vid:
                return v
        raise KeyError(f"mission {self.name!r} has no vehicle {vid}")

    @property
    def ids(self) -> list[int]:
        return [v.id for v in self.vehicles]

    def start_ned(self) -> np.ndarray:
        return neu_to_ned([v.start for v in self.vehicles])

    def leader_id(self) -> int | None:
        return None if self.formation.leader == "virtual" else int(self.formation.leader)
