"""Hierarchical Voronoi + K-shortest cooperative planner (hierarchical-voronoi-kshortest.txt).

Three layers: behaviour control (Voronoi corridors and K loop-free paths per vehicle,
``hvk_graph``), task management (the cooperative window S, T_a and the path choice minimising
sum lambda*W + (1-lambda)*T, ``hvk_plan``) and the path controller (arc smoothing with
R >= R_min; here also the path follower). The traffic rules (``hvk_rules``) act as a reactive
conflict resolver on top when ``avoidance`` is on.

``compute`` plans once, on its first call, from the vehicles' positions and their ``goal``s,
then per tick only follows each vehicle's smoothed polyline at its assigned speed (a pure
pursuit point ``lookahead_time`` ahead, with a window search around the last progress so the
per-tick cost does not grow with the path length).
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from .base import (
    FormationState,
    GuidanceError,
    GuidanceLaw,
    GuidanceOutput,
    LawParams,
    check_finite,
    rows,
)
from .hvk_graph import Threats
from .hvk_plan import CooperativePlan, PlanSettings, VehiclePlan, plan
from .hvk_rules import RuleSettings, resolve_conflicts

WINDOW = 24  # polyline segments searched from the last progress each tick


class HVKParams(LawParams):
    """Defaults: the paper's simulation (K = 3, 160-220 m/s, lambda = 0.5, n_max 3 g)."""

    k_paths: int = Field(3, ge=1, description="K candidate paths per vehicle")
    k: float = Field(0.5, ge=0.0, le=1.0, description="edge weight: k*length + (1-k)*threat")
    threat_cost: Literal["proximity", "printed"] = "proximity"
    lam: float = Field(0.5, ge=0.0, le=1.0, description="lambda: lambda*W + (1-lambda)*T")
    v_min: float = Field(160.0, gt=0, description="m/s")
    v_max: float = Field(220.0, gt=0, description="m/s")
    n_max: float = Field(3.0, gt=1.0, description="maximum normal load factor, g")
    g: float = Field(9.80665, gt=0, description="m/s^2")
    turn_radius: float | None = Field(
        None, gt=0, description="m: arc radius; None: R_min and the assigned speed's need"
    )
    arrival_time: float | None = Field(
        None, gt=0, description="s: required T_a (must lie in S); None: the cheapest T_a in S"
    )
    clearance: float = Field(0.0, ge=0, description="m kept from threat edges by graph edges")
    link_count: int = Field(3, ge=1, description="Voronoi vertices start/target link to")
    boundary_per_side: int = Field(8, ge=2, description="boundary seeds per side")
    margin: float | None = Field(None, gt=0, description="m around the field; None: 20 %")
    min_separation: float = Field(1000.0, ge=0, description="m wanted between planned paths")
    max_combinations: int = Field(4096, ge=1)
    lookahead_time: float = Field(5.0, gt=0, description="s: pure-pursuit point ahead")
    time_keeping: bool = Field(True, description="adjust speed within [v_min, v_max] to hit T_a")
    traffic_rules: bool = True
    conflict_radius: float = Field(1000.0, gt=0, description="m: traffic-rule conflict distance")
    conflict_horizon: float = Field(30.0, gt=0, description="s: closest-approach look-ahead")
    climb_speed: float = Field(15.0, gt=0, description="m/s: above-passing climb")

    @model_validator(mode="after")
    def _speeds(self) -> HVKParams:
        if self.v_min >= self.v_max:
            raise ValueError(f"v_min ({self.v_min} m/s) must be < v_max ({self.v_max} m/s)")
        return self

    @property
    def neighbour_range(self) -> float:
        """The traffic rules examine every pair that could come within ``conflict_radius``
        inside ``conflict_horizon``: up to that radius plus the horizon at twice v_max."""
        return self.conflict_radius + 2.0 * self.conflict_horizon * self.v_max

    @property
    def conflict_range(self) -> float:
        return self.conflict_radius

    def plan_settings(self) -> PlanSettings:
        return PlanSettings(
            k_paths=self.k_paths,
            k=self.k,
            threat_cost=self.threat_cost,
            lam=self.lam,
            v_min=self.v_min,
            v_max=self.v_max,
            n_max=self.n_max,
            g=self.g,
            turn_radius=self.turn_radius,
            arrival_time=self.arrival_time,
            clearance=self.clearance,
            link_count=self.link_count,
            boundary_per_side=self.boundary_per_side,
            margin=self.margin,
            min_separation=self.min_separation,
            max_combinations=self.max_combinations,
        )


class PathTracker:
    """Every planned vehicle's polyline in padded arrays, and its progress along it.

    Per tick the projection is searched in a window of ``WINDOW`` segments starting at the
    last segment reached, vectorised over vehicles, so the cost per tick is O(N * WINDOW)
    whatever the path lengths (a 2 h flight has a few hundred polyline points).
    """

    def __init__(self, vehicles: list[VehiclePlan]) -> None:
        self.ids = np.array([v.id for v in vehicles], dtype=int)
        self.index = {int(v.id): k for k, v in enumerate(vehicles)}
        pmax = max(len(v.path) for v in vehicles)
        n = len(vehicles)
        self.pts = np.zeros((n, pmax, 3))
        self.cum = np.zeros((n, pmax))
        self.nseg = np.zeros(n, dtype=int)
        for k, v in enumerate(vehicles):
            m = len(v.path)
            self.pts[k, :m] = v.path
            self.pts[k, m:] = v.path[-1]
            c = v.cumulative
            self.cum[k, :m] = c
            self.cum[k, m:] = c[-1]
            self.nseg[k] = max(m - 1, 1)
        self.total = self.cum[:, -1].copy()
        self.speed = np.array([v.speed for v in vehicles], dtype=float)
        self.seg = np.zeros(n, dtype=int)
        self.s = np.zeros(n)
        self._win = np.arange(WINDOW)
        # per-segment constants so a tick does no more than gather and a few products
        self.ab = self.pts[:, 1:] - self.pts[:, :-1]  # (n, pmax-1, 3)
        self.len2 = np.maximum((self.ab * self.ab).sum(-1), 1e-12)
        self.seglen = np.sqrt(self.len2)

    def _window(self, k: np.ndarray) -> np.ndarray:
        return np.minimum(self.seg[k, None] + self._win[None, :], self.nseg[k, None] - 1)

    def project(self, k: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Progress (arc length, never decreasing) and cross-track distance of tracks ``k``."""
        idx = self._window(k)
        rows_ = k[:, None]
        a = self.pts[rows_, idx]
        ab = self.ab[rows_, idx]
        ap = pos[:, None, :] - a
        t = np.minimum(np.maximum((ap * ab).sum(-1) / self.len2[rows_, idx], 0.0), 1.0)
        off = ap - t[..., None] * ab
        d2 = (off * off).sum(-1)
        j = np.argmin(d2, axis=1)
        r = np.arange(len(k))
        seg = idx[r, j]
        s = self.cum[k, seg] + t[r, j] * self.seglen[k, seg]
        self.seg[k] = seg
        self.s[k] = np.maximum(self.s[k], s)
        return self.s[k], np.sqrt(d2[r, j])

    def point_at(self, k: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Points at arc lengths ``s`` on tracks ``k`` (searched from the current segment)."""
        idx = self._window(k)
        s = np.minimum(s, self.total[k])
        j = np.maximum((self.cum[k[:, None], idx] <= s[:, None]).sum(axis=1) - 1, 0)
        seg = idx[np.arange(len(k)), j]
        t = np.minimum(np.maximum((s - self.cum[k, seg]) / self.seglen[k, seg], 0.0), 1.0)
        return self.pts[k, seg] + t[:, None] * self.ab[k, seg]


class HierarchicalVoronoiPlanner(GuidanceLaw[HVKParams]):
    """Plans the cooperative routes once, then follows them at the assigned speeds."""

    name: ClassVar[str] = "hvk"
    title: ClassVar[str] = "Hierarchical Voronoi + K-shortest cooperative planner"
    paper: ClassVar[str] = "hierarchical-voronoi-kshortest.txt"
    Params: ClassVar[type[LawParams]] = HVKParams

    def reset(self) -> None:
        self.plan_result: CooperativePlan | None = None
        self.tracker: PathTracker | None = None
        self._threats: Threats | None = None
        self._lookup_cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def prepare(self, start: FormationState) -> None:
        """Plan from the mission's declared start (the same inputs, so the same plan, on
        every agent), unless a plan was made or given already."""
        if self.plan_result is None:
            self.make_plan(start)

    def make_plan(self, state: FormationState) -> CooperativePlan:
        """Plan from the state's positions and goals (every row must have a finite goal)."""
        p = self.params
        if state.goal is None:
            raise GuidanceError("hvk: the formation state has no goals (set vehicles[].goal)")
        goals = np.asarray(state.goal, dtype=float)
        bad = [int(state.ids[i]) for i in range(state.n) if not np.all(np.isfinite(goals[i]))]
        if bad:
            raise GuidanceError(f"hvk: vehicles {bad} have no goal; the planner needs one each")
        threats = Threats.from_obstacles(state.obstacles)
        result = plan(
            state.pos,
            goals,
            threats,
            p.plan_settings(),
            ids=state.ids,
            priority=state.priorities(),
            t0=state.t,
        )
        self.use_plan(result, threats)
        return result

    def use_plan(self, result: CooperativePlan, threats: Threats | None = None) -> None:
        """Follow a plan made elsewhere (one agent's or a ground station's, shared so every
        agent flies the same one; a benchmark's), with ``threats`` for the right-side check."""
        self.plan_result = result
        self.tracker = PathTracker(result.vehicles)
        self._lookup_cache = {}
        self._threats = threats

    def compute(self, state: FormationState, who: np.ndarray | None = None) -> GuidanceOutput:
        p = self.params
        check_finite("hvk", state, np.asarray(state.pos, dtype=float), np.asarray(state.vel))
        if self.plan_result is None:
            self.make_plan(state)
        assert self.plan_result is not None
        r = rows(state, who)
        tr = self.tracker
        assert tr is not None
        rules = p.avoidance and p.traffic_rules and state.n > 1
        # The rules judge every pair on the vehicles' intended velocities. Every agent flies
        # the same shared plan, so a neighbour's intended velocity is its path-following
        # command from its own position: computing it for all rows makes an agent's own row
        # exactly its row of the fleet's computation (the simulator's). Vehicles the plan
        # does not know keep their measured velocity.
        follow_rows = np.arange(state.n) if rules else r
        cmd, arrived, cross = self._follow(state, follow_rows, p)
        out, arrived, cross = (cmd[r], arrived[r], cross[r]) if rules else (cmd, arrived, cross)
        rule = [""] * len(r)
        if rules:
            known = self._lookup(state.ids)[0]
            res = resolve_conflicts(
                state.pos,
                _merge_rows(state.vel, known, cmd[known]),
                state.ids,
                state.priorities(),
                RuleSettings(
                    radius=p.conflict_radius,
                    horizon=p.conflict_horizon,
                    climb_speed=p.climb_speed,
                    v_min=p.v_min,
                ),
                self._threats,
                None if len(r) == state.n else r,
            )
            out = out + res.dv[r]
            cap = res.speed_cap[r]
            h = np.linalg.norm(out[:, :2], axis=1)
            scale = np.where(h > cap, cap / np.maximum(h, 1e-12), 1.0)
            out[:, :2] *= scale[:, None]
            rule = [res.rule[i] for i in r]
        return GuidanceOutput(
            velocity=out,
            info={
                "arrived": arrived,
                "cross_track_m": cross,
                "rule": rule,
                "avoiding": np.array([bool(x) for x in rule]),
            },
        )

    def _follow(
        self, state: FormationState, r: np.ndarray, p: HVKParams
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Path-following commands, arrival flags and cross-track distances of rows ``r``."""
        tr = self.tracker
        plan_ = self.plan_result
        assert tr is not None and plan_ is not None
        out = np.zeros((len(r), 3))
        arrived = np.zeros(len(r), dtype=bool)
        cross = np.full(len(r), np.nan)
        sel, k = self._lookup(state.ids[r])
        if len(sel):
            pos = np.asarray(state.pos, dtype=float)[r[sel]]
            s_now, cross[sel] = tr.project(k, pos)
            remaining = tr.total[k] - s_now
            speed = tr.speed[k].copy()
            if p.time_keeping:
                t_left = plan_.arrival_time - (state.t - plan_.t0)
                speed = remaining / t_left if t_left > 1e-3 else np.full(len(k), p.v_max)
            speed = np.minimum(np.maximum(speed, p.v_min), p.v_max)
            done = (remaining <= speed * state.dt) | (remaining < 1.0)
            carrot = tr.point_at(k, s_now + np.maximum(speed * p.lookahead_time, 1.0))
            d = carrot - pos
            nrm = np.sqrt((d * d).sum(1))
            cmd = d * (speed / np.maximum(nrm, 1e-9))[:, None]
            cmd[nrm <= 1e-9] = 0.0
            for q in np.flatnonzero(done):
                cmd[q] = self._orbit(pos[q], tr.pts[k[q], -1], p)
            out[sel] = cmd
            arrived[sel] = done
        return out, arrived, cross

    def _lookup(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Output rows the plan knows and their track indices (cached per id list)."""
        key = ids.tobytes()
        hit = self._lookup_cache.get(key)
        if hit is None:
            tr = self.tracker
            assert tr is not None
            known = np.array([int(i) in tr.index for i in ids], dtype=bool)
            sel = np.flatnonzero(known)
            k = np.array([tr.index[int(i)] for i in ids[sel]], dtype=int)
            hit = (sel, k)
            if len(self._lookup_cache) > 64:
                self._lookup_cache.clear()
            self._lookup_cache[key] = hit
        return hit

    @staticmethod
    def _orbit(pos: np.ndarray, centre: np.ndarray, p: HVKParams) -> np.ndarray:
        """After arrival: circle the goal at the turn radius (a fixed-wing cannot stop)."""
        radius = p.turn_radius or p.v_min**2 / (p.g * math.sqrt(p.n_max**2 - 1.0))
        rel = pos[:2] - centre[:2]
        d = float(np.linalg.norm(rel))
        if d < 1e-6:
            return np.array([p.v_min, 0.0, 0.0])
        radial = rel / d
        tangent = np.array([-radial[1], radial[0]])
        v2 = p.v_min * (tangent + np.clip((radius - d) / radius, -1.0, 1.0) * radial)
        v2 = v2 / max(float(np.linalg.norm(v2)), 1e-9) * p.v_min
        return np.array([v2[0], v2[1], 0.5 * (centre[2] - pos[2])])


def _merge_rows(base: np.ndarray, r: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``base`` with rows ``r`` replaced by ``values`` (commands of the rows being computed)."""
    full = np.array(base, dtype=float, copy=True)
    full[r] = values
    return full
