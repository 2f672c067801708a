"""The one interface every guidance law implements.

A law is pure numpy: no I/O, no clock. It receives a ``FormationState`` snapshot (what one
agent knows about the formation, or the whole fleet in the simulator) and returns velocity
commands for the vehicles it is asked about (``who``). The simulator asks for everyone at once
(vectorised); an agent asks for its own row only. Laws may keep per-vehicle memory between
calls (keyed by vehicle id, never by array index), but time only enters through ``t``/``dt``.

Frame: local NED metres about the mission origin (z down). Headings: 0 = north, clockwise.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar, Generic, TypeVar, cast

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError

from companion.core.arrays import all_finite, some
from companion.core.geometry import Polygon, distance_to_prism


class GuidanceError(ValueError):
    """Bad law name, bad parameters or an impossible problem; the message names the culprit."""


class LawParams(BaseModel):
    """Base of every law's parameters: unknown names are errors, defaults are the paper's,
    and inf/NaN are refused (an infinite radius would turn the commands into inf/NaN)."""

    model_config = ConfigDict(
        extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False
    )

    avoidance: bool = True
    """Collision avoidance on (the papers' "with avoidance" runs) or off (their baselines)."""

    @property
    def neighbour_range(self) -> float:
        """m: how far a vehicle's command depends on other vehicles (0: not at all).

        Benchmarks size their fleets by it (~10 others within it) and the generic tests draw
        neighbours inside it; each law returns its own parameter, nobody guesses a name."""
        return 0.0

    @property
    def conflict_range(self) -> float:
        """m: a neighbour closer than this is a live conflict (the avoidance acts on it).
        Defaults to ``neighbour_range``; laws that look farther than they avoid narrow it."""
        return self.neighbour_range


@dataclass
class Obstacles:
    """Static or moving obstacles: spheres and vertical cylinders (infinite height unless capped).

    Polygonal obstacles from missions are represented by their vertices as a prism
    (``prisms``); ``nearest`` gives the distance to each obstacle's surface.
    """

    sphere_centers: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    sphere_radii: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sphere_vel: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    cyl_centers: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (K, 2) north, east
    cyl_radii: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cyl_top_down: np.ndarray = field(
        default_factory=lambda: np.zeros(0)
    )  # NED z of the top (-inf: none)
    cyl_threat: np.ndarray = field(
        default_factory=lambda: np.zeros(0)
    )  # (K,) threat weight per cylinder (planner); empty: all 1
    prisms: list[np.ndarray] = field(default_factory=list)  # each (V, 2) polygon north/east
    prism_top_down: list[float] = field(default_factory=list)

    @property
    def count(self) -> int:
        return len(self.sphere_radii) + len(self.cyl_radii) + len(self.prisms)

    def prism_polygons(self) -> list[Polygon]:
        """``prisms`` as prepared polygons, built once per list (the laws ask every tick)."""
        cached = self.__dict__.get("_polygons")
        if cached is None or cached[0] is not self.prisms or len(cached[1]) != len(self.prisms):
            cached = (self.prisms, [Polygon.of(p) for p in self.prisms])
            self.__dict__["_polygons"] = cached
        return cached[1]

    def nearest(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distance from each position to each obstacle surface.

        Returns ``dist`` (N, M) (negative inside), ``away`` (N, M, 3) unit vectors from the
        nearest surface point toward the position, and ``obs_vel`` (M, 3) obstacle velocities.
        """
        pos = np.asarray(pos, dtype=float).reshape(-1, 3)
        dists, aways, vels = [], [], []
        if len(self.sphere_radii):
            diff = pos[:, None, :] - self.sphere_centers[None, :, :]
            n = np.linalg.norm(diff, axis=2)
            dists.append(n - self.sphere_radii[None, :])
            aways.append(diff / np.maximum(n, 1e-9)[..., None])
            vels.append(self.sphere_vel if len(self.sphere_vel) else np.zeros((len(n[0]), 3)))
        if len(self.cyl_radii):
            diff = np.zeros((len(pos), len(self.cyl_radii), 3))
            diff[..., :2] = pos[:, None, :2] - self.cyl_centers[None, :, :]
            n = np.linalg.norm(diff[..., :2], axis=2)
            d = n - self.cyl_radii[None, :]
            above = pos[:, None, 2] < self.cyl_top_down[None, :]
            # above a capped cylinder: distance to the cap
            d = np.where(above, np.maximum(d, self.cyl_top_down[None, :] - pos[:, None, 2]), d)
            away = diff / np.maximum(n, 1e-9)[..., None]
            away[above] = np.array([0.0, 0.0, -1.0])
            dists.append(d)
            aways.append(away)
            vels.append(np.zeros((len(self.cyl_radii), 3)))
        for poly, top in zip(self.prism_polygons(), self.prism_top_down, strict=True):
            d, away3 = distance_to_prism(pos, poly, top)
            dists.append(d[:, None])
            aways.append(away3[:, None, :])
            vels.append(np.zeros((1, 3)))
        if not dists:
            return np.zeros((len(pos), 0)), np.zeros((len(pos), 0, 3)), np.zeros((0, 3))
        return (
            np.concatenate(dists, axis=1),
            np.concatenate(aways, axis=1),
            np.concatenate(vels, axis=0),
        )

    def clear_of(self, pos: np.ndarray, clearance: float) -> np.ndarray:
        """(N,) True where every obstacle surface is at least ``clearance`` away.

        The same as ``nearest(pos)[0].min(axis=1) >= clearance`` (tested), but a prism's exact
        polygon distance is only computed for points within ``clearance`` of its bounding box:
        the distance to a polygon is never below the distance to its box, so the others are
        clear of it. Lane checks (formation morphing) sample ~10^4 points against a few large
        polygons, almost all of them far away.
        """
        pos = np.asarray(pos, dtype=float).reshape(-1, 3)
        ok = np.ones(len(pos), dtype=bool)
        if len(self.sphere_radii) or len(self.cyl_radii):
            round_only = dataclasses.replace(self, prisms=[], prism_top_down=[])
            ok &= (round_only.nearest(pos)[0] >= clearance).all(axis=1)
        margin = clearance + 1e-6 * max(1.0, abs(clearance))  # rounding-safe side of the box test
        for pg, top in zip(self.prism_polygons(), self.prism_top_down, strict=True):
            lo, hi = pg.a.min(axis=0), pg.a.max(axis=0)
            gap = np.maximum(np.maximum(lo - pos[:, :2], pos[:, :2] - hi), 0.0)
            near = np.flatnonzero(ok & (np.sqrt((gap * gap).sum(1)) < margin))
            if len(near) == 0:
                continue
            ok[near] = distance_to_prism(pos[near], pg, top)[0] >= clearance
        return ok


@dataclass
class FormationState:
    """A snapshot of the formation as one agent (or the simulator) sees it.

    Arrays have one row per known vehicle. ``slot_pos`` is each vehicle's desired position
    now (from the formation geometry and the leader/virtual-leader reference);
    ``slot_offset`` the same slot in the leader's body frame (forward, right, down).
    """

    t: float
    dt: float
    ids: np.ndarray  # (N,) vehicle ids (MAVLink sysid in flight)
    pos: np.ndarray  # (N, 3)
    vel: np.ndarray  # (N, 3)
    slot_pos: np.ndarray  # (N, 3) desired positions now
    slot_offset: np.ndarray  # (N, 3) body-frame offsets (forward, right, down)
    leader: int = -1  # row of the leader vehicle; -1: virtual leader
    ref_pos: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (virtual) leader position
    ref_vel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    ref_yaw: float = 0.0  # formation heading
    waypoint: np.ndarray | None = None  # the leader's current target
    goal: np.ndarray | None = None  # (N, 3) final targets (drone show / planner) if any
    priority: np.ndarray | None = None  # (N,) higher = right of way
    health: np.ndarray | None = None  # (N,) 1 = healthy, 0 = failed
    age: np.ndarray | None = None  # (N,) seconds since each row was measured
    adjacency: np.ndarray | None = None  # (N, N) weights a_ij; None: all within range
    obstacles: Obstacles = field(default_factory=Obstacles)
    fence_walls: Obstacles | None = None  # geofence boundary as obstacles (drone show APF)
    airframe: str = "multicopter"
    max_speed: float = 12.0

    @property
    def n(self) -> int:
        return len(self.ids)

    def row_of(self, vehicle_id: int) -> int:
        hits = np.flatnonzero(self.ids == vehicle_id)
        if len(hits) == 0:
            raise GuidanceError(f"vehicle id {vehicle_id} is not in the formation state")
        return int(hits[0])

    def priorities(self) -> np.ndarray:
        """Priority per row; default: the leader highest, then lower id first."""
        if self.priority is not None:
            return np.asarray(self.priority, dtype=float)
        p = -np.asarray(self.ids, dtype=float)
        if self.leader >= 0:
            p[self.leader] = np.inf
        return p


@dataclass
class GuidanceOutput:
    """Velocity commands (NED m/s) for the requested rows, plus what the simulator acts on.

    ``slots`` and ``leader_pos`` change what the simulator does, so they are typed fields:
    a law that flies its own reference (a virtual leader, morphed slots) reports the desired
    positions it steers the rows to (``slots``, recorded instead of the mission's) and its
    leader's position (``leader_pos``, which must reach the last waypoint for the route to be
    done). ``info`` only carries per-row diagnostics by name (e.g. "avoiding": bool array)
    that the simulator logs and plots; ``yaw`` optional heading commands (rad, NaN = free).
    """

    velocity: np.ndarray  # (len(who), 3)
    yaw: np.ndarray | None = None
    slots: np.ndarray | None = None  # (len(who), 3) the law's own desired positions
    leader_pos: np.ndarray | None = None  # (3,) the law's own (virtual) leader
    info: dict[str, Any] = field(default_factory=dict)


P = TypeVar("P", bound=LawParams)


class GuidanceLaw(ABC, Generic[P]):
    """Base class: subclasses set ``name``, ``Params`` and implement ``compute``.

    Generic over its parameters: ``class MyLaw(GuidanceLaw[MyParams])`` with
    ``Params = MyParams`` makes ``self.params`` a ``MyParams`` for the type checker."""

    name: ClassVar[str]
    title: ClassVar[str] = ""
    paper: ClassVar[str] = ""  # file name in shared/papers
    Params: ClassVar[type[LawParams]] = LawParams
    # the law repels from the geofence as from obstacles (FormationState.fence_walls)
    repels_fence_walls: ClassVar[bool] = False
    params: P

    def __init__(self, params: LawParams | dict[str, Any] | None = None) -> None:
        self.params = self.parse_params(params)
        self.reset()

    @classmethod
    def parse_params(cls, params: LawParams | dict[str, Any] | None) -> P:
        return cast(P, cls._parse(params))

    @classmethod
    def _parse(cls, params: LawParams | dict[str, Any] | None) -> LawParams:
        if params is None:
            return cls.Params()
        if isinstance(params, cls.Params):
            return params
        if isinstance(params, LawParams):
            params = params.model_dump()
        try:
            return cls.Params(**dict(params))
        except ValidationError as exc:
            problems = "; ".join(
                f"{'.'.join(str(p) for p in e['loc']) or 'params'}: {e['msg']}"
                for e in exc.errors()
            )
            raise GuidanceError(f"law {cls.name!r}: invalid parameters: {problems}") from None

    def reset(self) -> None:
        """Forget per-vehicle memory (start of a run)."""
        return None

    def prepare(self, start: FormationState) -> None:
        """Called once, before the first ``compute``, with the mission's declared start.

        Laws that plan ahead (hvk) plan here, so agents whose live snapshots differ (each
        hears its neighbours with its own delays) still compute one and the same plan.
        """
        return None

    @abstractmethod
    def compute(self, state: FormationState, who: np.ndarray | None = None) -> GuidanceOutput:
        """Velocity commands for rows ``who`` (default: every row)."""

    def __call__(self, state: FormationState, who: np.ndarray | None = None) -> GuidanceOutput:
        return self.compute(state, who)


def rows(state: FormationState, who: np.ndarray | None) -> np.ndarray:
    """Normalise ``who`` to an integer index array (rows of the state, checked)."""
    n = state.n
    if who is None:
        return np.arange(n)
    w = np.atleast_1d(np.asarray(who))
    if w.dtype == bool:
        if len(w) != n:
            raise GuidanceError(f"who: a boolean mask needs {n} entries, got {len(w)}")
        return np.flatnonzero(w)
    w = w.astype(int)
    if len(w) == 1:
        if not 0 <= int(w[0]) < n:
            raise GuidanceError(f"who: row {int(w[0])} is outside the state's rows 0..{n - 1}")
    elif len(w) and (w.min() < 0 or w.max() >= n):
        bad = sorted({int(x) for x in w if not 0 <= x < n})
        raise GuidanceError(f"who: rows {bad} are outside the state's rows 0..{n - 1}")
    return w


def check_finite(law: str, state: FormationState, pos: np.ndarray, vel: np.ndarray) -> None:
    """NaN/inf positions would poison every neighbour sum: name the vehicles instead."""
    if all_finite(pos) and all_finite(vel):
        return
    bad = ~(np.isfinite(pos).all(axis=1) & np.isfinite(vel).all(axis=1))
    ids = [int(x) for x in np.asarray(state.ids)[bad]]
    raise GuidanceError(f"{law}: non-finite position or velocity for vehicle ids {ids}")


def saturate(v: np.ndarray, max_norm: float | np.ndarray) -> np.ndarray:
    """Scale rows of ``v`` down to at most ``max_norm``."""
    n = np.sqrt(np.add.reduce(v * v, axis=-1, keepdims=True))  # np.linalg.norm's formula
    m = np.asarray(max_norm, dtype=float)
    if m.ndim == 1:
        m = m[:, None]
    over = n > m
    if not some(over):  # the usual call: nothing to scale (a copy, as np.where returns)
        return np.array(v, dtype=float)
    return np.where(over, v * (m / np.maximum(n, 1e-12)), v)
