"""Consensus-aware APF for drone light shows (drone-show-consensus-apf.txt).

Each drone sums a Morse-like pair potential over its neighbour set N_i with weights a_ij
(quadratic attraction, exponential barrier at d_min, range d_max), adds an obstacle barrier
amplified by the closing speed, kappa(V_o) = exp(-1/V_o), treats geofence walls and failed
(stalled) drones as obstacles, and follows its own choreography target:

    V_des = V_form + V_obs + V_nominal

Vectorised over rows and built on ``pairs_within`` so 1000+ drones run at 20 Hz.
Choices where the article is loose are documented in docs/guidance/show_apf.md.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator
from scipy.spatial import cKDTree

from .base import (
    FormationState,
    GuidanceError,
    GuidanceLaw,
    GuidanceOutput,
    LawParams,
    Obstacles,
    check_finite,
    rows,
)
from .neighbours import pairs_within

# --- the paper's formulas, as plain functions (tests check them against hand values) ------


def barrier_potential(d: np.ndarray, b: float, c: float, d_min: float) -> np.ndarray:
    """J_rep = b / (e^{d/c} - e^{d_min/c}) for d > d_min (infinite at d_min)."""
    d = np.asarray(d, dtype=float)
    with np.errstate(divide="ignore", over="ignore"):
        return b / (np.exp(d / c) - np.exp(d_min / c))


def barrier_speed(d: np.ndarray | float, b: float, c: float, d_min: float) -> np.ndarray:
    """-dJ_rep/dd = (b/c) e^{d/c} / (e^{d/c} - e^{d_min/c})^2, written overflow-free.

    Dividing numerator and denominator by e^{2d/c} gives (b/c) e^{-d/c} / (1 - e^{(d_min-d)/c})^2.
    """
    d = np.asarray(d, dtype=float)
    with np.errstate(divide="ignore"):
        return (b / c) * np.exp(-d / c) / (-np.expm1((d_min - d) / c)) ** 2


def kappa(closing_speed: np.ndarray) -> np.ndarray:
    """kappa(V_o) = e^{-1/V_o} for V_o > 0, else 0 (stationary or receding)."""
    v = np.asarray(closing_speed, dtype=float)
    out = np.zeros_like(v)
    pos = v > 0
    out[pos] = np.exp(-1.0 / v[pos])
    return out


class ShowAPFParams(LawParams):
    """Defaults: the article gives no numbers except 1.5-3 m spacing; ours are tuned for it."""

    k: float = Field(1.0, gt=0, description="k_ij: attraction gain, 1/s")
    b: float = Field(20.0, gt=0, description="b: repulsive magnitude, m^2/s")
    c: float = Field(0.25, gt=0, description="c: barrier length scale, m")
    d_min: float = Field(1.0, gt=0, description="d_min: absolute minimum distance, m")
    d_max: float = Field(3.0, gt=0, description="d_max: range of inter-drone influence, m")
    attraction: Literal["consensus", "printed", "none"] = Field(
        "consensus",
        description="consensus: k*a_ij*(rho*_ij - rho_ij) toward the choreographed relative "
        "position; printed: -k*||rho_ij|| toward the neighbour as printed",
    )
    cutoff: Literal["shifted", "printed"] = Field(
        "shifted",
        description="shifted: barrier speed minus its value at d_max (continuous, zero at "
        "d_max); printed: the bare formula, stepping to 0 beyond d_max",
    )
    unlinked_weight: float = Field(
        1.0, ge=0, description="repulsion weight of a drone within range but not in N_i"
    )
    priority_gain: float = Field(
        0.0, ge=0, description="a_ij *= exp(g*(p_j - p_i)), clipped to [0.1, 10]: yield upward"
    )
    b_o: float = Field(20.0, gt=0, description="b_o: obstacle repulsive magnitude")
    c_o: float = Field(0.35, gt=0, description="c_o: obstacle barrier length scale, m")
    d_min_o: float = Field(0.5, gt=0, description="d_min,o: minimum distance to a surface, m")
    d_max_o: float = Field(4.0, gt=0, description="range of obstacle influence, m")
    closing_speed: Literal["relative", "obstacle"] = Field(
        "relative",
        description="V_o from the relative velocity (relative) or the obstacle's own (obstacle)",
    )
    stalled_health: float = Field(
        0.5, ge=0, le=1, description="rows with health below this are obstacles, not neighbours"
    )
    stalled_radius: float = Field(0.5, ge=0, description="m: a stalled drone's sphere radius")
    k_nominal: float = Field(1.0, gt=0, description="1/s: gain toward the own target")
    nominal_speed: float = Field(3.0, gt=0, description="m/s: cap of the nominal velocity")
    feed_forward: bool = Field(True, description="add the reference (virtual leader) velocity")
    max_speed: float = Field(6.0, gt=0, description="m/s: cap of V_des")

    @model_validator(mode="after")
    def _ranges(self) -> ShowAPFParams:
        if self.d_min >= self.d_max:
            raise ValueError(f"d_min ({self.d_min}) must be < d_max ({self.d_max})")
        if self.d_min_o >= self.d_max_o:
            raise ValueError(f"d_min_o ({self.d_min_o}) must be < d_max_o ({self.d_max_o})")
        return self

    @property
    def neighbour_range(self) -> float:
        """Inter-drone influence ends at d_max."""
        return self.d_max


class ConsensusShowAPF(GuidanceLaw[ShowAPFParams]):
    """V_des = V_form + V_obs + V_nominal over neighbour sets with consensus weights."""

    name = "show_apf"
    repels_fence_walls = True
    title = "Consensus-aware APF for drone light shows"
    paper = "drone-show-consensus-apf.txt"
    Params = ShowAPFParams

    # the barrier is evaluated no closer than d_min + FLOOR*c (finite, still huge)
    FLOOR = 0.05
    SAMPLE = 0.5  # m between wall samples of the obstacle prefilter

    def reset(self) -> None:
        p = self.params
        self._sample_cache: dict[int, tuple[Obstacles, cKDTree]] = {}
        # the barriers' values at the end of their range (the shifted cutoff subtracts them)
        self._cut = float(barrier_speed(p.d_max, p.b, p.c, p.d_min))
        self._cut_o = float(barrier_speed(p.d_max_o, p.b_o, p.c_o, p.d_min_o))

    def compute(self, state: FormationState, who: np.ndarray | None = None) -> GuidanceOutput:
        p = self.params
        w = rows(state, who)
        n = state.n
        pos = np.asarray(state.pos, dtype=float)
        vel = np.asarray(state.vel, dtype=float)
        if pos.shape != (n, 3) or vel.shape != (n, 3):
            raise GuidanceError(f"show_apf: pos/vel must be ({n}, 3), got {pos.shape}/{vel.shape}")
        check_finite("show_apf", state, pos, vel)
        one = len(w) == 1 and n > 1  # an agent's own row: no row bookkeeping, plain sums
        if not one:
            out_index = np.full(n, -1, dtype=int)
            out_index[w] = np.arange(len(w))
        target = self._targets(state)
        healthy = np.ones(n, dtype=bool)
        if state.health is not None:
            healthy = np.asarray(state.health, dtype=float) >= p.stalled_health
        all_healthy = bool(healthy.all())
        v_nom = self._nominal(state, target, w)
        v_form = np.zeros((len(w), 3))
        v_obs = np.zeros((len(w), 3))
        n_pairs = np.zeros(len(w), dtype=int)
        closest = np.full(len(w), np.inf)

        pairs = pairs_within(pos, p.d_max, who=None if len(w) == n else w)
        if len(pairs.i):
            # failed drones are obstacles, not neighbours
            i, j, diff, dist = pairs.i, pairs.j, pairs.diff, pairs.dist
            if not all_healthy:
                keep = healthy[i] & healthy[j]
                i, j, diff, dist = i[keep], j[keep], diff[keep], dist[keep]
            unit = diff / np.maximum(dist, 1e-9)[:, None]
            a_att, a_rep = self._weights(state, i, j)
            terms = np.zeros_like(diff)
            if p.attraction == "consensus":
                rho_star = target[i] - target[j]
                terms += -p.k * a_att[:, None] * (diff - rho_star)
            elif p.attraction == "printed":
                terms += (-p.k * a_att * dist)[:, None] * unit
            if p.avoidance:
                terms += (a_rep * self._pair_speed(dist))[:, None] * unit
            if one:
                v_form = terms.sum(0)[None, :]
                n_pairs[0] = len(i)
                closest[0] = dist.min() if len(i) else np.inf
            else:
                oi = out_index[i]
                v_form = _sum_rows(oi, terms, len(w))
                n_pairs = np.bincount(oi, minlength=len(w))
                order = np.argsort(-dist, kind="stable")  # last write per row = its smallest
                closest[oi[order]] = dist[order]

        if p.avoidance and (
            state.obstacles.count or state.fence_walls is not None or not all_healthy
        ):
            v_obs = self._obstacle_velocity(state, pos, vel, w, healthy)
        v = v_form + v_obs + v_nom
        cap = min(p.max_speed, float(state.max_speed))
        v = _cap(v, cap)
        if not all_healthy:
            v[~healthy[w]] = 0.0  # a failed drone holds (the simulator decides what it does)
        return GuidanceOutput(
            velocity=v,
            info={
                "v_form": v_form,
                "v_obs": v_obs,
                "v_nominal": v_nom,
                "neighbours": n_pairs,
                "closest_m": closest,
                "avoiding": (v_obs * v_obs).sum(axis=1) > 0.05**2,
            },
        )

    # --- parts ------------------------------------------------------------------------

    def _targets(self, state: FormationState) -> np.ndarray:
        """Own target per row: ``goal`` where given (a show's frame), else ``slot_pos``."""
        slot = np.asarray(state.slot_pos, dtype=float).reshape(state.n, 3)
        if state.goal is None:
            return slot
        target = slot.copy()
        g = np.asarray(state.goal, dtype=float).reshape(state.n, 3)
        ok = np.isfinite(g).all(axis=1)
        target[ok] = g[ok]
        return target

    def _nominal(self, state: FormationState, target: np.ndarray, w: np.ndarray) -> np.ndarray:
        """The pre-planned velocity: toward the own target at up to ``nominal_speed``."""
        p = self.params
        v = _cap(p.k_nominal * (target[w] - state.pos[w]), p.nominal_speed)
        if p.feed_forward:
            v = v + np.asarray(state.ref_vel, dtype=float)[None, :]
        return v

    def _weights(
        self, state: FormationState, i: np.ndarray, j: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """a_ij for attraction (0 off the graph) and for repulsion (``unlinked_weight``)."""
        p = self.params
        if state.adjacency is None:
            a = np.ones(len(i))
            a_rep = a.copy()
        else:
            adj = np.asarray(state.adjacency, dtype=float)
            if adj.shape != (state.n, state.n):
                raise GuidanceError(
                    f"show_apf: adjacency must be ({state.n}, {state.n}), got {adj.shape}"
                )
            a = adj[i, j]
            a_rep = np.where(a > 0, a, p.unlinked_weight)
        if p.priority_gain > 0:
            pr = state.priorities()
            pr = np.where(np.isfinite(pr), pr, 1e3)
            s = np.clip(np.exp(p.priority_gain * (pr[j] - pr[i])), 0.1, 10.0)
            a, a_rep = a * s, a_rep * s
        return a, a_rep

    def _pair_speed(self, dist: np.ndarray) -> np.ndarray:
        p = self.params
        d = np.maximum(dist, p.d_min + self.FLOOR * p.c)
        s = barrier_speed(d, p.b, p.c, p.d_min)
        if p.cutoff == "shifted":
            s = s - self._cut
        return np.where(dist < p.d_max, np.maximum(s, 0.0), 0.0)

    def _obstacle_speed(self, d: np.ndarray, closing: np.ndarray) -> np.ndarray:
        """(1 + kappa(V_o)) times the barrier's negative gradient, within ``d_max_o``."""
        p = self.params
        de = np.maximum(d, p.d_min_o + self.FLOOR * p.c_o)
        s = barrier_speed(de, p.b_o, p.c_o, p.d_min_o)
        if p.cutoff == "shifted":
            s = s - self._cut_o
        s = (1.0 + kappa(closing)) * np.maximum(s, 0.0)
        return np.where(d < p.d_max_o, s, 0.0)

    def _obstacle_velocity(
        self,
        state: FormationState,
        pos: np.ndarray,
        vel: np.ndarray,
        w: np.ndarray,
        healthy: np.ndarray,
    ) -> np.ndarray:
        p = self.params
        out = np.zeros((len(w), 3))
        sets = [state.obstacles]
        if state.fence_walls is not None:
            sets.append(state.fence_walls)
        for obs in sets:
            if obs is None or obs.count == 0:
                continue
            near = self._maybe_near(obs, pos[w])
            if not np.any(near):
                continue
            dist, away, ovel = obs.nearest(pos[w][near])
            out[near] += self._from_obstacles(dist, away, ovel, vel[w][near])
        stalled = np.flatnonzero(~healthy)
        if len(stalled):
            diff = pos[w, None, :] - pos[None, stalled, :]
            cd = np.linalg.norm(diff, axis=2)
            away = diff / np.maximum(cd, 1e-9)[..., None]
            dist = cd - p.stalled_radius
            dist[np.equal.outer(w, stalled)] = np.inf  # not from itself
            out += self._from_obstacles(dist, away, vel[stalled], vel[w])
        return out

    def _maybe_near(self, obs: Obstacles, pos: np.ndarray) -> np.ndarray:
        """Rows that may be within ``d_max_o`` of ``obs`` (cheap, conservative prefilter).

        Polygon prisms (fence walls have ~100 edges) are sampled every ``SAMPLE`` m into a
        cached KD-tree; a row farther than d_max_o + SAMPLE from every sample is out of range.
        """
        p = self.params
        if len(obs.cyl_radii) or not obs.prisms:
            return np.ones(len(pos), dtype=bool)
        key = id(obs)
        cached = self._sample_cache.get(key)
        if cached is None or cached[0] is not obs:
            pts = [_edge_samples(poly, self.SAMPLE) for poly in obs.prisms]
            cached = (obs, cKDTree(np.concatenate(pts)))
            self._sample_cache = {key: cached}
        d_wall, _ = cached[1].query(pos[:, :2], distance_upper_bound=p.d_max_o + self.SAMPLE)
        near = np.isfinite(d_wall)
        # capped prisms are reached from above too; spheres are cheap to test exactly
        tops = np.asarray(obs.prism_top_down, dtype=float)
        if np.any(tops > -1e8):
            near |= np.any(np.abs(pos[:, None, 2] - tops[None, :]) < p.d_max_o, axis=1)
        if len(obs.sphere_radii):
            ds = np.linalg.norm(pos[:, None, :] - obs.sphere_centers[None], axis=2)
            near |= np.any(ds - obs.sphere_radii[None, :] < p.d_max_o, axis=1)
        return near

    def _from_obstacles(
        self, dist: np.ndarray, away: np.ndarray, ovel: np.ndarray, vel: np.ndarray
    ) -> np.ndarray:
        p = self.params
        if dist.size == 0:
            return np.zeros((len(vel), 3))
        if p.closing_speed == "relative":
            rel = vel[:, None, :] - ovel[None, :, :]
        else:
            rel = -np.broadcast_to(ovel[None, :, :], away.shape)
        closing = -np.einsum("nmk,nmk->nm", rel, away)
        s = self._obstacle_speed(dist, closing)
        return np.einsum("nm,nmk->nk", s, away)


def _cap(v: np.ndarray, limit: float) -> np.ndarray:
    """Scale rows of ``v`` down to at most ``limit`` (base.saturate without its generality)."""
    n2 = (v * v).sum(axis=1)
    over = n2 > limit * limit
    if over.any():
        v = v.copy()
        v[over] *= (limit / np.sqrt(n2[over]))[:, None]
    return v


def _sum_rows(idx: np.ndarray, values: np.ndarray, n_rows: int) -> np.ndarray:
    out = np.zeros((n_rows, 3))
    for k in range(3):
        out[:, k] = np.bincount(idx, weights=values[:, k], minlength=n_rows)
    return out


def _edge_samples(poly: np.ndarray, spacing: float) -> np.ndarray:
    """Points every ``spacing`` m along a closed polygon's edges (north, east)."""
    a = np.asarray(poly, dtype=float)
    b = np.roll(a, -1, axis=0)
    out = [a]
    for pa, pb in zip(a, b, strict=True):
        k = int(np.hypot(*(pb - pa)) // spacing)
        if k > 0:
            t = (np.arange(1, k + 1) / (k + 1))[:, None]
            out.append(pa + t * (pb - pa))
    return np.concatenate(out)
