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

from .base import FormationState, GuidanceError, GuidanceLaw, GuidanceOutput, LawParams, rows
from .hvk_graph import Threats
from .hvk_plan import CooperativePlan, PlanSettings, VehiclePlan, plan
from .hvk_rules import RuleSettings, resolve_conflicts

WINDOW = 64  # polyline segments searched around the last progress each tick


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


class _Follower:
    """Per-vehicle path-following memory: the polyline and the progress along it."""

    def __init__(self, vp: VehiclePlan) -> None:
        self.plan = vp
        self.pts = vp.path
        self.cum = vp.cumulative
        self.seg = 0
        self.s = 0.0

    def progress(self, p: np.ndarray) -> tuple[float, float]:
        """Arc length of the projection of ``p`` (searching a window ahead) and cross-track."""
        lo = self.seg
        hi = min(len(self.pts) - 1, lo + WINDOW)
        a = self.pts[lo:hi]
        b = self.pts[lo + 1 : hi + 1]
        ab = b - a
        den = np.maximum((ab * ab).sum(1), 1e-12)
        t = np.clip(((p - a) * ab).sum(1) / den, 0.0, 1.0)
        c = a + t[:, None] * ab
        d = np.linalg.norm(c - p, axis=1)
        k = int(np.argmin(d))
        self.seg = lo + k
        self.s = max(self.s, float(self.cum[lo + k] + t[k] * np.sqrt(den[k])))
        return self.s, float(d[k])

    def point_at(self, s: float) -> np.ndarray:
        s = min(max(s, 0.0), float(self.cum[-1]))
        k = int(np.clip(np.searchsorted(self.cum, s, side="right") - 1, 0, len(self.pts) - 2))
        seg = self.cum[k + 1] - self.cum[k]
        t = (s - self.cum[k]) / seg if seg > 0 else 0.0
        return self.pts[k] + t * (self.pts[k + 1] - self.pts[k])


class HierarchicalVoronoiPlanner(GuidanceLaw):
    """Plans the cooperative routes once, then follows them at the assigned speeds."""

    name: ClassVar[str] = "hvk"
    title: ClassVar[str] = "Hierarchical Voronoi + K-shortest cooperative planner"
    paper: ClassVar[str] = "hierarchical-voronoi-kshortest.txt"
    Params: ClassVar[type[LawParams]] = HVKParams

    def reset(self) -> None:
        self.plan_result: CooperativePlan | None = None
        self._followers: dict[int, _Follower] = {}

    def make_plan(self, state: FormationState) -> CooperativePlan:
        """Plan from the state's positions and goals (every row must have a finite goal)."""
        p: HVKParams = self.params  # type: ignore[assignment]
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
        self.plan_result = result
        self._followers = {v.id: _Follower(v) for v in result.vehicles}
        self._threats = threats
        return result

    def compute(self, state: FormationState, who: np.ndarray | None = None) -> GuidanceOutput:
        p: HVKParams = self.params  # type: ignore[assignment]
        if self.plan_result is None:
            self.make_plan(state)
        assert self.plan_result is not None
        r = rows(state, who)
        out = np.zeros((len(r), 3))
        arrived = np.zeros(len(r), dtype=bool)
        cross = np.zeros(len(r))
        elapsed = state.t - self.plan_result.t0
        t_left = self.plan_result.arrival_time - elapsed
        for k, row in enumerate(r):
            f = self._followers.get(int(state.ids[row]))
            if f is None:
                continue  # a vehicle the plan does not know: no command
            pos = np.asarray(state.pos[row], dtype=float)
            s, cross[k] = f.progress(pos)
            remaining = float(f.cum[-1]) - s
            speed = f.plan.speed
            if p.time_keeping:
                speed = remaining / t_left if t_left > 1e-3 else p.v_max
            speed = float(np.clip(speed, p.v_min, p.v_max))
            if remaining <= speed * state.dt or remaining < 1.0:
                arrived[k] = True
                out[k] = self._orbit(pos, f.pts[-1], p)
                continue
            carrot = f.point_at(s + max(speed * p.lookahead_time, 1.0))
            d = carrot - pos
            nrm = float(np.linalg.norm(d))
            out[k] = d / nrm * speed if nrm > 1e-9 else 0.0
        rule = [""] * len(r)
        if p.avoidance and p.traffic_rules and state.n > 1:
            res = resolve_conflicts(
                state.pos,
                np.where(
                    np.isin(np.arange(state.n), r)[:, None], _scatter(state.n, r, out), state.vel
                ),
                state.ids,
                state.priorities(),
                RuleSettings(
                    radius=p.conflict_radius,
                    horizon=p.conflict_horizon,
                    climb_speed=p.climb_speed,
                    v_min=p.v_min,
                ),
                self._threats,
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


def _scatter(n: int, r: np.ndarray, values: np.ndarray) -> np.ndarray:
    full = np.zeros((n, values.shape[1]))
    full[r] = values
    return full
