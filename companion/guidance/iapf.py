"""Improved APF with consistency control (improved-apf-consistency.txt), and its baseline.

Agents are double integrators (x' = v, v' = u). A virtual leader, flown by the law itself,
is pulled to its target (F_t), pushed from obstacles (F_o), damped (F_k) and kicked out of
local minima by the loop force (F_h). Followers run the consistency protocol

    u_i = v_d' - sal(E_x, alpha, a, b) - sal(E_v, alpha*gamma, a, b)
          - sum_j a_ij {[(x_i - x*_i) - (x_j - x*_j)] + gamma (v_i - v_j)} + F_i,
    F_i = k1 F_b + k2 F_rep + k3 F_o + k4 F_k,

and the law integrates u into the velocity command it returns, keeping each follower's
velocity state by vehicle id. The gains of Table 2 are stiff: the internal integration is
sub-stepped to at most ``max_dt`` (0.01 s, paper-errata.md), whatever the caller's dt.

``TraditionalAPF`` ("apf") is the baseline of the paper's "30 % lower error" claim, defined
in docs/guidance/iapf.md: first-order attraction to the balance point plus classic
repulsion from drones and obstacles, the same virtual leader without the loop force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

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
    saturate,
)
from .iapf_forces import (
    balance_force,
    damping_force,
    loop_force,
    obstacle_magnitude,
    repulsion_magnitude,
    sal,
    sal_values,
    target_force,
)
from .neighbours import pairs_within


class LeaderParams(LawParams):
    """The virtual leader's forces (Table 2) and the options both laws share."""

    alpha1: float = Field(1.0, gt=0, description="target attraction coefficient")
    alpha4: float = Field(400.0, gt=0, description="obstacle repulsion coefficient")
    alpha5: float = Field(50.0, gt=0, description="damping coefficient, 1/s")
    alpha6: float = Field(1.0, ge=0, description="loop force coefficient")
    d_tmin: float = Field(10.0, gt=0, description="target force threshold, m")
    d_o: float = Field(2.0, gt=0, description="obstacle influence range (from the surface), m")
    eta: float = Field(0.5, gt=0, description="loop-force trigger on the force norm (not given)")
    leader_mode: Literal["apf", "route"] = Field(
        "apf",
        description="apf: the paper's virtual leader flown by F_t+F_o+F_k+F_h toward the "
        "mission waypoint; route: the mission runtime's virtual leader (ref_pos/ref_vel)",
    )
    target_form: Literal["saturated", "printed"] = "printed"  # measured: docs/reproduction.md
    obstacle_form: Literal["gradient", "printed"] = "gradient"
    max_dt: float = Field(0.01, gt=0, le=0.1, description="s: internal integration step cap")
    max_speed: float = Field(12.0, gt=0, description="m/s: cap of the velocity command")
    seed: int = Field(0, description="seed of the loop force's random vector M")


class IAPFParams(LeaderParams):
    """Table 2 of improved-apf-consistency.txt; the forms select working or printed variants."""

    alpha: float = Field(10.0, gt=0, description="consistency gain")
    gamma: float = Field(3.0, gt=0, description="velocity gain")
    a: float = Field(0.1, gt=0, description="variable-gain exponent")
    b: float = Field(0.01, gt=0, description="variable-gain band (x^2 <= b is linear)")
    alpha2: float = Field(1.0, gt=0, description="balance point attraction coefficient")
    alpha3: float = Field(10.0, gt=0, description="anti-collision coefficient")
    k1: float = Field(500.0, ge=0, description="weight of F_b")
    k2: float = Field(10.0, ge=0, description="weight of F_rep")
    k3: float = Field(100.0, ge=0, description="weight of F_o")
    k4: float = Field(1.0, ge=0, description="weight of F_k")
    d_bmin: float = Field(0.005, ge=0, description="balance force threshold, m")
    d_safe: float = Field(0.05, gt=0, description="inter-drone safety threshold, m")
    topology: Literal["ring", "all", "none"] = Field(
        "ring", description="follower graph when the state has no adjacency (paper: ring)"
    )
    leader_weight: float = Field(1.0, ge=0, description="a_i0: every follower hears the leader")
    sal_form: Literal["fal", "printed"] = "fal"
    repulsion_form: Literal["inverse", "printed"] = "inverse"
    loop_trigger: Literal["static", "printed"] = Field(
        "static",
        description="static: ||F_t + F_o|| <= eta with an obstacle in range; "
        "printed: ||F|| <= eta on the resultant",
    )
    max_accel: float | None = Field(
        None, gt=0, description="m/s^2 cap of u (None: the paper's unbounded double integrator)"
    )

    @model_validator(mode="after")
    def _ranges(self) -> IAPFParams:
        if self.d_bmin >= self.d_tmin:
            raise ValueError(f"d_bmin ({self.d_bmin}) must be < d_tmin ({self.d_tmin})")
        return self


class APFParams(LeaderParams):
    """The traditional APF baseline: first-order, gains in 1/s."""

    k_att: float = Field(1.0, gt=0, description="attraction to the balance point, 1/s (alpha2)")
    alpha3: float = Field(10.0, gt=0, description="anti-collision coefficient")
    d_safe: float = Field(0.05, gt=0, description="inter-drone safety threshold, m")
    k_obs: float = Field(1.0, ge=0, description="weight of the obstacle term")
    k_rep: float = Field(1.0, ge=0, description="weight of the inter-drone term")


@dataclass
class _Leader:
    """The law's own virtual leader (x_d, v_d, v_d') at time ``t``."""

    t: float
    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    loop_active: bool = False


@dataclass
class _IdIndex:
    """Row bookkeeping of one ``ids`` array, kept while the ids do not change (an agent's
    neighbour set changes rarely): building it costs an argsort and a pass over the ids."""

    key: bytes
    order: np.ndarray  # rows in id order (stable: equal ids keep row order)
    rank: np.ndarray  # each row's position in ``order``
    rows_of: dict[int, list[int]]  # vehicle id -> its rows
    ring_of: dict[int, np.ndarray]  # row -> its ring neighbours (2, 1), filled on demand

    @classmethod
    def build(cls, ids: np.ndarray, key: bytes) -> _IdIndex:
        order = np.argsort(ids, kind="stable")
        rank = np.empty(len(ids), dtype=int)
        rank[order] = np.arange(len(ids))
        rows_of: dict[int, list[int]] = {}
        for r, vid in enumerate(ids.tolist()):
            rows_of.setdefault(int(vid), []).append(r)
        return cls(key, order, rank, rows_of, {})

    def ring(self, w: np.ndarray, cache_one: bool = True) -> np.ndarray:
        """(2, len(w)): the previous and the next row in id order (a ring) of each row.

        One row (``cache_one``) is looked up once per row and kept.
        """
        n = len(self.order)
        if len(w) != 1 or not cache_one:
            rank_w = self.rank[w]
            return np.stack([self.order[(rank_w - 1) % n], self.order[(rank_w + 1) % n]])
        r = int(w[0]) % n
        hit = self.ring_of.get(r)
        if hit is None:
            k = int(self.rank[r])
            hit = self.ring_of[r] = self.order[[[(k - 1) % n], [(k + 1) % n]]]
        return hit


class _VirtualLeaderLaw(GuidanceLaw):
    """Shared: the virtual leader, obstacle and repulsion sums, per-id memory."""

    params: LeaderParams
    one_row_path: bool = True
    """An agent's own row (``who`` of one row) takes the fast path: a row slice, the inline
    neighbour search, the cached ring and the scalar speed cap. False sends it through the
    general array path (the reference of tests/guidance/test_iapf_fast_path.py)."""

    def reset(self) -> None:
        self._leader: _Leader | None = None
        self._leader_key: tuple | None = None
        self._prev_ref_vel: np.ndarray | None = None
        self._mem: dict[int, tuple[float, np.ndarray, np.ndarray]] = {}
        self._ids_index: _IdIndex | None = None
        self._rng = np.random.default_rng(self.params.seed)
        self.loop_activations = 0

    # --- virtual leader -------------------------------------------------------------------

    def leader_state(self, state: FormationState) -> _Leader:
        """(x_d, v_d, v_d') for this tick; advanced once per new ``t``."""
        p = self.params
        t = float(state.t)
        led = self._leader
        if led is not None and t == led.t:
            return led
        if p.leader_mode == "route":
            v = np.asarray(state.ref_vel, dtype=float).copy()
            acc = np.zeros(3)
            if led is not None and self._prev_ref_vel is not None and t > led.t:
                acc = (v - self._prev_ref_vel) / (t - led.t)
            self._prev_ref_vel = v
            self._leader = _Leader(t, np.asarray(state.ref_pos, dtype=float).copy(), v, acc)
            return self._leader
        if led is None or t < led.t:
            x, v = np.asarray(state.ref_pos, dtype=float).copy(), np.zeros(3)
            elapsed = 0.0
        else:
            x, v = led.x, led.v  # not modified in place: each step makes new arrays
            elapsed = t - led.t
        target = None if state.waypoint is None else np.asarray(state.waypoint, dtype=float)
        key = (id(state.obstacles), None if target is None else target.tobytes())
        reuse = led is not None and key == self._leader_key  # same state, same forces
        if self.one_row_path:
            x, v, u, loop = self._leader_steps_floats(state, x, v, target, elapsed, reuse)
        else:
            loop = False
            if elapsed > 0:
                n_sub = max(1, math.ceil(elapsed / p.max_dt - 1e-9))
                h = elapsed / n_sub
                for k in range(n_sub):
                    if k == 0 and reuse:
                        u, loop = led.a, led.loop_active  # as last tick
                    else:
                        u, loop = self._leader_accel(state, x, v, target)
                    v = v + u * h
                    x = x + v * h
            u, loop_now = self._leader_accel(state, x, v, target)
            loop = loop or loop_now
        self._leader = _Leader(t, x, v, u, loop)
        self._leader_key = key
        return self._leader

    def _leader_steps_floats(
        self,
        state: FormationState,
        x: np.ndarray,
        v: np.ndarray,
        target: np.ndarray | None,
        elapsed: float,
        reuse: bool,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """``leader_state``'s sub-steps on Python floats (numpy's per-call overhead dominates
        one 3-vector): the same operations in the same order, (x, v, u, loop) as arrays."""
        p = self.params
        led = self._leader
        xf, vf = _vec3(x), _vec3(v)
        tf = None if target is None else _vec3(target)
        loop = False
        if elapsed > 0:
            n_sub = max(1, math.ceil(elapsed / p.max_dt - 1e-9))
            h = elapsed / n_sub
            for k in range(n_sub):
                if k == 0 and reuse:
                    assert led is not None
                    u, loop = _vec3(led.a), led.loop_active  # as last tick
                else:
                    u, loop = self._leader_accel_floats(state, xf, vf, tf)
                vf = _axpy(vf, h, u)
                xf = _axpy(xf, h, vf)
        u, loop_now = self._leader_accel_floats(state, xf, vf, tf)
        return np.array(xf), np.array(vf), np.array(u), loop or loop_now

    def _leader_accel_floats(
        self, state: FormationState, x: Vec3, v: Vec3, target: Vec3 | None
    ) -> tuple[Vec3, bool]:
        """``_leader_accel`` on Python floats; the loop force (rare) through ``_loop``."""
        p = self.params
        zero = (0.0, 0.0, 0.0)
        f_t = zero if target is None else _target3(x, target, p.alpha1, p.d_tmin, p.target_form)
        f_o = zero
        if p.avoidance:
            f_o = self._obstacle3(state, x, p.alpha4, p.d_o)
        f_k = _scale(-p.alpha5, v)
        if self._loop_cannot_fire(f_o):
            f_h, active = zero, False
        else:
            h_arr, active = self._loop(np.array(f_t), np.array(f_o), np.array(f_k))
            f_h = _vec3(h_arr)
        return _add(_add(_add(f_t, f_o), f_k), f_h), active

    def _loop_cannot_fire(self, f_o: Vec3) -> bool:
        """True when ``_loop`` is sure to give zero (then it need not be called)."""
        return True

    def _leader_accel(
        self, state: FormationState, x: np.ndarray, v: np.ndarray, target: np.ndarray | None
    ) -> tuple[np.ndarray, bool]:
        """u_0 = F_l = F_t + F_o + F_k + F_h."""
        p = self.params
        f_t = (
            np.zeros(3)
            if target is None
            else target_force(x, target, p.alpha1, p.d_tmin, p.target_form)
        )
        f_o = (
            self.obstacle_forces(state, x[None], p.alpha4, p.d_o)[0] if p.avoidance else np.zeros(3)
        )
        f_k = damping_force(v, p.alpha5)
        f_h, active = self._loop(f_t, f_o, f_k)
        return f_t + f_o + f_k + f_h, active

    def _loop(self, f_t: np.ndarray, f_o: np.ndarray, f_k: np.ndarray) -> tuple[np.ndarray, bool]:
        return np.zeros(3), False

    # --- sums over obstacles and neighbours --------------------------------------------------

    def obstacle_forces(
        self, state: FormationState, x: np.ndarray, alpha4: float, d_o: float
    ) -> np.ndarray:
        """Sum over obstacles of |F_o| n_io, distances to each obstacle's surface."""
        if state.obstacles is None or state.obstacles.count == 0 or len(x) == 0:
            return np.zeros((len(x), 3))
        dist, away, _ = state.obstacles.nearest(x)
        mag = obstacle_magnitude(dist, alpha4, d_o, self.params.obstacle_form)
        return np.einsum("nm,nmk->nk", mag, away)

    def _obstacle3(self, state: FormationState, x: Vec3, alpha4: float, d_o: float) -> Vec3:
        """``obstacle_forces`` of one 3-vector (zeros without a call when there is none)."""
        if state.obstacles is None or state.obstacles.count == 0:
            return 0.0, 0.0, 0.0
        return _vec3(self.obstacle_forces(state, np.array([x]), alpha4, d_o)[0])

    def repulsion_forces(
        self,
        pos: np.ndarray,
        w: np.ndarray,
        alpha3: float,
        d_safe: float,
        form: str = "inverse",
    ) -> np.ndarray:
        """Sum over drones within d_safe of |F_rep| n_ij for rows ``w`` (spatial index)."""
        if len(w) == 1 and self.one_row_path:
            return _repulsion_one_row(pos, int(w[0]), alpha3, d_safe, form)
        pairs = pairs_within(pos, d_safe, who=None if len(w) == len(pos) else w)
        out = np.zeros((len(w), 3))
        if len(pairs.i) == 0:
            return out
        index = np.full(len(pos), -1, dtype=int)
        index[w] = np.arange(len(w))
        vec = _repulsion_vectors(pairs.diff, pairs.dist, alpha3, d_safe, form)
        return pairs.sum_into(vec, len(w), index)

    def id_index(self, state: FormationState) -> _IdIndex:
        """The ``_IdIndex`` of ``state.ids``, rebuilt only when the ids change."""
        ids = np.asarray(state.ids)
        key = ids.dtype.str.encode() + ids.tobytes()
        idx = self._ids_index
        if idx is None or idx.key != key:
            idx = self._ids_index = _IdIndex.build(ids, key)
        return idx

    @staticmethod
    def formation_offsets(
        state: FormationState, sel: np.ndarray | slice = slice(None)
    ) -> np.ndarray:
        """x*_i: each slot relative to the reference, as the mission geometry sets it."""
        slots = np.asarray(state.slot_pos, dtype=float)[sel]
        return slots - np.asarray(state.ref_pos, dtype=float)

    def _info(self, led: _Leader, x_b: np.ndarray, pos: np.ndarray) -> dict:
        err = pos - x_b
        return {
            "slot_pos": x_b,  # the balance points this law steers to (its own leader)
            "slot_error_m": np.sqrt((err * err).sum(axis=1)),  # |x_i - x_b| per row (= norm)
            "leader_pos": led.x.copy(),
            "leader_vel": led.v.copy(),
            "loop_force": led.loop_active,
        }

    @staticmethod
    def _info_one_row(led: _Leader, x_b: Vec3, x: Vec3) -> dict:
        """``_info`` of one row from its 3-vectors (the same bits, fewer numpy calls)."""
        return {
            "slot_pos": np.array([x_b]),
            "slot_error_m": np.array([_norm3(_sub(x, x_b))]),
            "leader_pos": led.x.copy(),
            "leader_vel": led.v.copy(),
            "loop_force": led.loop_active,
        }


class ImprovedAPF(_VirtualLeaderLaw):
    """Consistency control + improved APF (loop, anti-collision and damping forces)."""

    name = "iapf"
    title = "Improved APF with consistency control"
    paper = "improved-apf-consistency.txt"
    Params = IAPFParams
    params: IAPFParams

    def _loop(self, f_t: np.ndarray, f_o: np.ndarray, f_k: np.ndarray) -> tuple[np.ndarray, bool]:
        p = self.params
        if p.alpha6 == 0 or not p.avoidance:
            return np.zeros(3), False
        if p.loop_trigger == "static":
            fires = float(f_o @ f_o) > 0 and math.sqrt(float((s := f_t + f_o) @ s)) <= p.eta
        else:
            s = f_t + f_o + f_k
            fires = math.sqrt(float(s @ s)) <= p.eta
        if not fires:
            return np.zeros(3), False
        self.loop_activations += 1
        return loop_force(f_t, f_o, p.alpha6, self._rng.random(3)), True

    def _loop_cannot_fire(self, f_o: Vec3) -> bool:
        p = self.params
        if p.alpha6 == 0 or not p.avoidance:
            return True
        return p.loop_trigger == "static" and f_o == (0.0, 0.0, 0.0)  # f_o @ f_o > 0 fails

    def compute(self, state: FormationState, who: np.ndarray | None = None) -> GuidanceOutput:
        p = self.params
        w = rows(state, who)
        n = state.n
        pos = np.asarray(state.pos, dtype=float)
        if pos.shape != (n, 3):
            raise GuidanceError(f"iapf: pos must be ({n}, 3), got {pos.shape}")
        if state.dt <= 0:
            raise GuidanceError(f"iapf: dt must be > 0 s, got {state.dt}")
        check_finite("iapf", state, pos, np.asarray(state.vel, dtype=float))
        led = self.leader_state(state)
        x_star = self.formation_offsets(state)
        vel = self._velocities(state)
        adj, lead_w = self._graph(state)
        ring = None
        if adj is None and p.topology == "ring" and n >= 2:
            ring = self.id_index(state).ring(w, self.one_row_path)
        sel = _row_selector(w, n) if self.one_row_path else w
        cap = _cap if self.one_row_path else saturate
        n_sub = max(1, math.ceil(state.dt / p.max_dt - 1e-9))
        h = state.dt / n_sub
        if isinstance(sel, slice) and adj is None and p.topology != "all":
            r = sel.start  # an agent's own row: Python floats, shared work hoisted
            v_start, v_end = self._own_row_tick(state, pos, vel, r, x_star, led, lead_w, ring)
            self._mem[int(state.ids[r])] = (float(state.t), np.array(v_start), np.array(v_end))
            x_b = _add(_vec3(led.x), _vec3(x_star[r]))
            return GuidanceOutput(
                velocity=np.array([v_end]), info=self._info_one_row(led, x_b, _vec3(pos[r]))
            )
        x = pos.copy() if n_sub > 1 else pos  # predicted within the tick (measured at its start)
        v_start = vel[sel].copy()
        v = vel  # a fresh copy from _velocities
        x_d = led.x[None, :]  # (1, 3): no broadcasting against the rows' (k, 3); not mutated
        v_d = led.v[None, :]
        a_d = led.a[None, :]
        for k in range(n_sub):
            u = self._accel(state, x, v, w, sel, x_star, x_d, v_d, a_d, adj, lead_w, ring)
            if p.max_accel is not None:
                u = cap(u, p.max_accel)
            v_new = cap(v[sel] + u * h, p.max_speed)
            v[sel] = v_new
            if k < n_sub - 1:  # the predicted positions only feed the next sub-step
                x[sel] = x[sel] + v_new * h
                x_d = x_d + v_d * h
                v_d = v_d + a_d * h
        self._remember(state, w, v_start, v[sel])
        x_b = led.x[None, :] + x_star[sel]
        return GuidanceOutput(velocity=v[sel].copy(), info=self._info(led, x_b, pos[sel]))

    def _own_row_tick(
        self,
        state: FormationState,
        pos: np.ndarray,
        vel: np.ndarray,
        r: int,
        x_star: np.ndarray,
        led: _Leader,
        lead_w: float,
        ring: np.ndarray | None,
    ) -> tuple[Vec3, Vec3]:
        """Row ``r``'s sub-steps (ring or no graph): (v at the start, v commanded).

        The general loop's operations in its order on Python floats (numpy's per-call
        overhead dominates 3-vectors). Only this row moves within the tick, so what the
        others give is computed once: the ring neighbours' z_j + gamma v_j and the rows
        that can come within d_safe (``_NearRows``). Same bits as the general path.
        """
        p = self.params
        n_sub = max(1, math.ceil(state.dt / p.max_dt - 1e-9))
        h = state.dt / n_sub
        g = p.gamma
        x, v, xs = _vec3(pos[r]), _vec3(vel[r]), _vec3(x_star[r])
        v_start = v
        x_d, v_d, a_d = _vec3(led.x), _vec3(led.v), _vec3(led.a)
        s_ring = None
        if ring is not None:  # z_j + gamma v_j of the previous and the next row: fixed
            s_ring = [
                _axpy(_sub(_vec3(pos[j]), _vec3(x_star[j])), g, _vec3(vel[j]))
                for j in (int(ring[0, 0]), int(ring[1, 0]))
            ]
        two = len(pos) == 2
        gains = [p.alpha] * 3 + [p.alpha * g] * 3
        k1, k2, k3, k4, damp = p.k1, p.k2, p.k3, p.k4, -p.alpha5
        zero = (0.0, 0.0, 0.0)
        f_rep = f_o = zero
        if p.avoidance:
            reach = p.d_safe + 2.0 * state.dt * p.max_speed + 1e-6  # how far row r can get
            near = _NearRows.around(pos, r, reach)
        for k in range(n_sub):
            e_x = _sub(_sub(x, xs), x_d)  # z_i - x_d
            e_v = _sub(v, v_d)
            graph = zero  # no graph: zeros((1, 3)) plus the leader term
            if s_ring is not None:
                s_w = _axpy(_sub(x, xs), g, v)
                s_prev, s_next = s_ring
                graph = _sub(s_w, s_next) if two else _sub(_sub(_scale(2, s_w), s_prev), s_next)
            coupling = _axpy(graph, lead_w, _axpy(e_x, g, e_v))
            f_b = _balance3(_add(x_d, xs), x, p.alpha2, p.d_bmin)
            if p.avoidance:
                f_rep = near.repulsion(x, k == 0, p.alpha3, p.d_safe, p.repulsion_form)
                f_o = self._obstacle3(state, x, p.alpha4, p.d_o)
            s_xv = sal_values([*e_x, *e_v], gains, p.a, p.b, p.sal_form)
            # u = a_d - sal(E_x) - sal(E_v) - coupling + (k1 F_b + k2 F_rep + k3 F_o + k4 F_k)
            u = tuple(
                (((a_d[i] - s_xv[i]) - s_xv[i + 3]) - coupling[i])
                + (((k1 * f_b[i] + k2 * f_rep[i]) + k3 * f_o[i]) + k4 * (damp * v[i]))
                for i in (0, 1, 2)
            )
            if p.max_accel is not None:
                u = _cap3(u, p.max_accel)
            v = _cap3(_axpy(v, h, u), p.max_speed)
            if k < n_sub - 1:  # the predicted positions only feed the next sub-step
                x = _axpy(x, h, v)
                x_d = _axpy(x_d, h, v_d)
                v_d = _axpy(v_d, h, a_d)
        return v_start, v

    def _accel(
        self,
        state: FormationState,
        x: np.ndarray,
        v: np.ndarray,
        w: np.ndarray,
        sel: np.ndarray | slice,
        x_star: np.ndarray,
        x_d: np.ndarray,
        v_d: np.ndarray,
        a_d: np.ndarray,
        adj: np.ndarray | None,
        lead_w: float,
        ring: np.ndarray | None,
    ) -> np.ndarray:
        """u_i for rows ``w`` (``sel`` selects the same rows, a slice for one row)."""
        p = self.params
        x_w, v_w, xs_w = x[sel], v[sel], x_star[sel]
        e_x = (x_w - xs_w) - x_d  # z_i - x_d, z_i = x_i - x*_i
        e_v = v_w - v_d
        coupling = _graph_sum(adj, x, x_star, v, w, sel, p.gamma, p.topology, ring)
        coupling += lead_w * (e_x + p.gamma * e_v)
        f_b = balance_force(x_w, x_d + xs_w, p.alpha2, p.d_bmin)
        f_k = damping_force(v_w, p.alpha5)
        if p.avoidance:
            f_rep = self.repulsion_forces(x, w, p.alpha3, p.d_safe, p.repulsion_form)
            f_o = self.obstacle_forces(state, x_w, p.alpha4, p.d_o)
        else:
            f_rep = f_o = np.zeros((len(w), 3))
        f_i = p.k1 * f_b + p.k2 * f_rep + p.k3 * f_o + p.k4 * f_k
        return (
            a_d
            - sal(e_x, p.alpha, p.a, p.b, p.sal_form)
            - sal(e_v, p.alpha * p.gamma, p.a, p.b, p.sal_form)
            - coupling
            + f_i
        )

    def _graph(self, state: FormationState) -> tuple[np.ndarray | None, float]:
        if state.adjacency is None:
            return None, self.params.leader_weight
        adj = np.asarray(state.adjacency, dtype=float)
        if adj.shape != (state.n, state.n):
            raise GuidanceError(f"iapf: adjacency must be ({state.n}, {state.n}), got {adj.shape}")
        return adj, self.params.leader_weight

    def _velocities(self, state: FormationState) -> np.ndarray:
        """The double integrators' velocities: remembered by id, measured when unknown."""
        vel = np.asarray(state.vel, dtype=float).copy()
        if not self._mem:
            return vel
        t = float(state.t)
        rows_of = self.id_index(state).rows_of
        if len(self._mem) <= len(rows_of):  # an agent remembers its own id only
            found = ((rows_of.get(vid, ()), m) for vid, m in self._mem.items())
        else:
            found = ((rs, self._mem.get(vid)) for vid, rs in rows_of.items())
        for rs, m in found:
            if m is not None:
                for r in rs:
                    vel[r] = _remembered(m, t, vel[r])
        return vel

    def _remember(
        self, state: FormationState, w: np.ndarray, before: np.ndarray, after: np.ndarray
    ) -> None:
        t = float(state.t)
        for k, r in enumerate(w):
            self._mem[int(state.ids[r])] = (t, before[k].copy(), after[k].copy())


def _remembered(
    m: tuple[float, np.ndarray, np.ndarray], t: float, measured: np.ndarray
) -> np.ndarray:
    """A remembered velocity at ``t``: the same tick again recomputes from the same start."""
    t_m, before, after = m
    if t == t_m:
        return before
    return after if t > t_m else measured


def _row_selector(w: np.ndarray, n: int) -> np.ndarray | slice:
    """``w`` as an index: a slice for one valid row (a view, ~5x cheaper than fancy indexing)."""
    if len(w) == 1 and 0 <= w[0] < n:
        r = int(w[0])
        return slice(r, r + 1)
    return w


def _cap(v: np.ndarray, limit: float) -> np.ndarray:
    """base.saturate(v, limit); one row in Python floats (the same operations and bits)."""
    if v.shape != (1, 3):
        return saturate(v, limit)
    a, b, c = v[0].tolist()
    norm = math.sqrt(a * a + b * b + c * c)  # numpy sums three elements as (a + b) + c
    if not norm > limit:  # NaN: left as is, as np.where does
        return v
    return v * (limit / max(norm, 1e-12))


def _repulsion_vectors(
    diff: np.ndarray,
    dist: np.ndarray,
    alpha3: float,
    d_safe: float,
    form: str,
    all_inside: bool = False,
) -> np.ndarray:
    """|F_rep| n_ij per pair (P, 3), n_ij = diff / dist (from the neighbour to the vehicle).

    ``all_inside``: every ``dist`` is known to be < d_safe (repulsion_magnitude's mask skipped).
    """
    mag = repulsion_magnitude(dist, alpha3, d_safe, form, all_inside)
    return mag[:, None] * diff / np.maximum(dist, 1e-12)[:, None]


Vec3 = tuple[float, float, float]
"""One row's 3-vector as Python floats: each operation rounds as numpy's element-wise one."""


def _vec3(a: np.ndarray) -> Vec3:
    x, y, z = a.tolist()
    return x, y, z


def _add(a: Vec3, b: Vec3) -> Vec3:
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


def _sub(a: Vec3, b: Vec3) -> Vec3:
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


def _scale(s: float, a: Vec3) -> Vec3:
    return s * a[0], s * a[1], s * a[2]


def _axpy(a: Vec3, s: float, b: Vec3) -> Vec3:
    """a + s * b (numpy: ``a + s * b``, the product rounded first)."""
    return a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]


def _norm3(a: Vec3) -> float:
    """|a| as numpy sums three elements: (x*x + y*y) + z*z."""
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def _cap3(v: Vec3, limit: float) -> Vec3:
    """``_cap`` (base.saturate) of one 3-vector."""
    norm = _norm3(v)
    if not norm > limit:  # NaN: left as is
        return v
    return _scale(limit / max(norm, 1e-12), v)


def _target3(x: Vec3, x_t: Vec3, alpha1: float, d_tmin: float, form: str) -> Vec3:
    """target_force of one 3-vector (its scalar path, without arrays)."""
    if form not in ("printed", "saturated"):
        raise ValueError(f"target_force: unknown form {form!r}")
    diff = _sub(x_t, x)
    d = _norm3(diff)
    if form == "printed":  # np.where: NaN >= d_tmin is False
        mag = alpha1 * d if d >= d_tmin else d_tmin
    else:  # np.minimum, which keeps a NaN
        mag = alpha1 * (d if not d >= d_tmin else d_tmin)
    m = max(d, 1e-12) if d == d else d  # np.maximum propagates NaN, max() would not
    return mag * (diff[0] / m), mag * (diff[1] / m), mag * (diff[2] / m)


def _balance3(x_b: Vec3, x: Vec3, alpha2: float, d_bmin: float) -> Vec3:
    """balance_force of one 3-vector (its scalar path, without arrays)."""
    diff = _sub(x_b, x)
    d = _norm3(diff)
    mag = alpha2 * d if d >= d_bmin else 0.0
    m = max(d, 1e-12) if d == d else d  # np.maximum propagates NaN, max() would not
    return mag * (diff[0] / m), mag * (diff[1] / m), mag * (diff[2] / m)


@dataclass
class _NearRows:
    """The rows other than ``r`` within ``reach`` of it at the tick's start, in row order:
    with reach = d_safe + the row's travel in the tick, the only ones that can come within
    d_safe in its sub-steps. ``diff``/``dist`` are theirs from the row's start position."""

    pos: np.ndarray  # (m, 3) their positions (fixed within the tick)
    diff: np.ndarray
    dist: np.ndarray

    @classmethod
    def around(cls, pos: np.ndarray, r: int, reach: float) -> _NearRows:
        diff = pos[r] - pos
        dist = np.sqrt(np.add.reduce(diff * diff, axis=1))  # = .sum(axis=1), one call less
        dist[r] = np.inf  # not its own neighbour
        rows = (dist < reach).nonzero()[0]
        return cls(pos[rows], diff[rows], dist[rows])

    def repulsion(self, x: Vec3, at_start: bool, alpha3: float, d_safe: float, form: str) -> Vec3:
        """``_repulsion_one_row`` at the row's position ``x`` (its start one: ``at_start``):
        the same pairs in the same order and the same arithmetic, hence the same sum."""
        if len(self.dist) == 0:
            return 0.0, 0.0, 0.0
        if at_start:
            diff, dist = self.diff, self.dist
        else:
            diff = np.array(x) - self.pos
            dist = np.sqrt(np.add.reduce(diff * diff, axis=1))  # = .sum(axis=1), one call less
        near = dist < d_safe
        count = np.count_nonzero(near)
        if count == 0:
            return 0.0, 0.0, 0.0
        if count < len(near):
            diff, dist = diff[near], dist[near]
        vec = _repulsion_vectors(diff, dist, alpha3, d_safe, form, all_inside=True)
        return _vec3(np.add.reduce(vec, axis=0))


def _repulsion_one_row(
    pos: np.ndarray, r: int, alpha3: float, d_safe: float, form: str
) -> np.ndarray:
    """F_rep (1, 3) of row ``r``: pairs_within's dense search for one row, inline.

    The same pairs in the same (row) order, the same distance rounding (norm = sqrt of the
    summed squares) and the same sequential sum as ``Pairs.sum_into``'s bincount.
    """
    diff = pos[r] - pos
    dist = np.sqrt((diff * diff).sum(axis=1))
    dist[r] = np.inf  # not its own neighbour
    near = dist < d_safe
    if not near.any():
        return np.zeros((1, 3))
    vec = _repulsion_vectors(diff[near], dist[near], alpha3, d_safe, form)
    return vec.sum(axis=0, keepdims=True)


def _graph_sum(
    adj: np.ndarray | None,
    x: np.ndarray,
    x_star: np.ndarray,
    v: np.ndarray,
    w: np.ndarray,
    sel: np.ndarray | slice,
    gamma: float,
    topology: str,
    ring: np.ndarray | None,
) -> np.ndarray:
    """sum_j a_ij [(z_i - z_j) + gamma (v_i - v_j)], z = x - x*, for rows ``w`` (followers).

    ``ring``: the rows' previous and next rows in id order (``_IdIndex.ring``), for ``ring``.
    """
    if adj is not None:
        s = (x - x_star) + gamma * v
        a = adj[w]
        return a.sum(axis=1)[:, None] * s[sel] - a @ s
    n = len(x)
    if topology == "none" or n < 2:
        return np.zeros((len(w), 3))
    if topology == "all":
        s = (x - x_star) + gamma * v
        return n * s[sel] - s.sum(axis=0)[None, :]
    # ring over the vehicles in id order: each hears the previous and the next
    assert ring is not None
    s = (x - x_star) + gamma * v
    s_w = s[sel]
    s_prev, s_next = s[ring]
    if n == 2:
        return s_w - s_next
    return 2 * s_w - s_prev - s_next


class TraditionalAPF(_VirtualLeaderLaw):
    """Baseline: v_i = k_att (x_b - x_i) + k_rep F_rep + k_obs F_o (first order, no consistency).

    The virtual leader is the IAPF one without the loop force; the follower has no velocity
    matching, no variable gain, no graph coupling, no damping and no loop force.
    """

    name = "apf"
    title = "Traditional APF (baseline of improved-apf-consistency.txt)"
    paper = "improved-apf-consistency.txt"
    Params = APFParams
    params: APFParams

    def compute(self, state: FormationState, who: np.ndarray | None = None) -> GuidanceOutput:
        p = self.params
        w = rows(state, who)
        pos = np.asarray(state.pos, dtype=float)
        if pos.shape != (state.n, 3):
            raise GuidanceError(f"apf: pos must be ({state.n}, 3), got {pos.shape}")
        check_finite("apf", state, pos, np.asarray(state.vel, dtype=float))
        led = self.leader_state(state)
        sel = _row_selector(w, state.n) if self.one_row_path else w
        cap = _cap if self.one_row_path else saturate
        pos_w = pos[sel]
        x_b = led.x[None, :] + self.formation_offsets(state, sel)
        v = p.k_att * (x_b - pos_w)
        if p.avoidance:
            v = v + p.k_rep * self.repulsion_forces(pos, w, p.alpha3, p.d_safe)
            v = v + p.k_obs * self.obstacle_forces(state, pos_w, p.alpha4, p.d_o)
        return GuidanceOutput(velocity=cap(v, p.max_speed), info=self._info(led, x_b, pos_w))
