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
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Literal, TypeVar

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
    target_force,
)
from .neighbours import pairs_from, pairs_within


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

    @property
    def neighbour_range(self) -> float:
        """Repulsion acts within d_safe (the graph coupling has no range: ``adjacency``)."""
        return self.d_safe


class APFParams(LeaderParams):
    """The traditional APF baseline: first-order, gains in 1/s."""

    k_att: float = Field(1.0, gt=0, description="attraction to the balance point, 1/s (alpha2)")
    alpha3: float = Field(10.0, gt=0, description="anti-collision coefficient")
    d_safe: float = Field(0.05, gt=0, description="inter-drone safety threshold, m")
    k_obs: float = Field(1.0, ge=0, description="weight of the obstacle term")
    k_rep: float = Field(1.0, ge=0, description="weight of the inter-drone term")

    @property
    def neighbour_range(self) -> float:
        """Repulsion acts within d_safe."""
        return self.d_safe


LP = TypeVar("LP", bound=LeaderParams)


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


class _VirtualLeaderLaw(GuidanceLaw[LP]):
    """Shared: the virtual leader, obstacle and repulsion sums, per-id memory."""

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
        loop = False
        if elapsed > 0:
            n_sub = max(1, math.ceil(elapsed / p.max_dt - 1e-9))
            h = elapsed / n_sub
            for k in range(n_sub):
                if k == 0 and reuse:
                    assert led is not None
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

    def repulsion_forces(
        self,
        pos: np.ndarray,
        w: np.ndarray,
        alpha3: float,
        d_safe: float,
        form: str = "inverse",
        own: np.ndarray | None = None,
    ) -> np.ndarray:
        """Sum over drones within d_safe of |F_rep| n_ij for rows ``w`` (spatial index).

        ``own``: the rows' own positions when predicted inside a tick (neighbours at ``pos``).
        """
        if own is None:
            pairs = pairs_within(pos, d_safe, who=None if len(w) == len(pos) else w)
        else:
            pairs = pairs_from(own, w, pos, d_safe)
        out = np.zeros((len(w), 3))
        if len(pairs.i) == 0:
            return out
        vec = _repulsion_vectors(pairs.diff, pairs.dist, alpha3, d_safe, form)
        if len(w) == 1:  # an agent's own row: every pair is its
            return pairs.sum_into(vec, 1)
        index = np.full(len(pos), -1, dtype=int)
        index[w] = np.arange(len(w))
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

    @staticmethod
    def _output(v: np.ndarray, led: _Leader, x_b: np.ndarray, pos: np.ndarray) -> GuidanceOutput:
        """Commands ``v`` with the balance points ``x_b`` this law steers to (its own leader's
        slots) and its virtual leader, which the simulator acts on."""
        err = pos - x_b
        info = {
            "slot_error_m": np.sqrt((err * err).sum(axis=1)),  # |x_i - x_b| per row (= norm)
            "leader_vel": led.v.copy(),
            "loop_force": led.loop_active,
        }
        return GuidanceOutput(velocity=v, slots=x_b, leader_pos=led.x.copy(), info=info)


class ImprovedAPF(_VirtualLeaderLaw[IAPFParams]):
    """Consistency control + improved APF (loop, anti-collision and damping forces)."""

    name = "iapf"
    title = "Improved APF with consistency control"
    paper = "improved-apf-consistency.txt"
    Params = IAPFParams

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
            ring = self.id_index(state).ring(w)
        sel = _row_selector(w, n)
        n_sub = max(1, math.ceil(state.dt / p.max_dt - 1e-9))
        h = state.dt / n_sub
        # Inside the tick each row predicts only itself; its neighbours stay as measured at the
        # tick's start (an agent knows no more of them). The fleet's computation does the same
        # for every row, so an agent's own row is exactly its row of the fleet's (simulator's).
        s0 = (pos - x_star) + p.gamma * vel  # neighbours' consensus terms, fixed in the tick
        ring_s0 = None if ring is None else s0[ring]  # the ring neighbours' terms, likewise
        x_w = pos[sel].copy()
        v_w = vel[sel].copy()
        v_start = v_w.copy()
        x_d = led.x[None, :]  # (1, 3): no broadcasting against the rows' (k, 3); not mutated
        v_d = led.v[None, :]
        a_d = led.a[None, :]
        for k in range(n_sub):
            u = self._accel(
                state, pos, s0, x_w, v_w, w, sel, x_star, x_d, v_d, a_d, adj, lead_w, ring_s0
            )
            if p.max_accel is not None:
                u = saturate(u, p.max_accel)
            v_w = saturate(v_w + u * h, p.max_speed)
            if k < n_sub - 1:  # the predicted positions only feed the next sub-step
                x_w = x_w + v_w * h
                x_d = x_d + v_d * h
                v_d = v_d + a_d * h
        self._remember(state, w, v_start, v_w)
        x_b = led.x[None, :] + x_star[sel]
        return self._output(v_w, led, x_b, pos[sel])

    def _accel(
        self,
        state: FormationState,
        pos: np.ndarray,
        s0: np.ndarray,
        x_w: np.ndarray,
        v_w: np.ndarray,
        w: np.ndarray,
        sel: np.ndarray | slice,
        x_star: np.ndarray,
        x_d: np.ndarray,
        v_d: np.ndarray,
        a_d: np.ndarray,
        adj: np.ndarray | None,
        lead_w: float,
        ring_s0: np.ndarray | None,
    ) -> np.ndarray:
        """u_i for rows ``w`` at their predicted (x_w, v_w); neighbours at ``pos`` / ``s0``
        (``ring_s0``: the ring neighbours' rows of ``s0``, ``_graph_sum``)."""
        p = self.params
        xs_w = x_star[sel]
        e_x = (x_w - xs_w) - x_d  # z_i - x_d, z_i = x_i - x*_i
        e_v = v_w - v_d
        s_w = (x_w - xs_w) + p.gamma * v_w
        coupling = _graph_sum(adj, s0, s_w, w, sel, p.topology, ring_s0)
        coupling += lead_w * (e_x + p.gamma * e_v)
        f_b = balance_force(x_w, x_d + xs_w, p.alpha2, p.d_bmin)
        f_k = damping_force(v_w, p.alpha5)
        if p.avoidance:
            f_rep = self.repulsion_forces(pos, w, p.alpha3, p.d_safe, p.repulsion_form, x_w)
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
        found: Iterator[tuple[Sequence[int], tuple[float, np.ndarray, np.ndarray] | None]]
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


def _repulsion_vectors(
    diff: np.ndarray,
    dist: np.ndarray,
    alpha3: float,
    d_safe: float,
    form: str,
) -> np.ndarray:
    """|F_rep| n_ij per pair (P, 3), n_ij = diff / dist (from the neighbour to the vehicle)."""
    mag = repulsion_magnitude(dist, alpha3, d_safe, form)
    return mag[:, None] * diff / np.maximum(dist, 1e-12)[:, None]


def _graph_sum(
    adj: np.ndarray | None,
    s0: np.ndarray,
    s_w: np.ndarray,
    w: np.ndarray,
    sel: np.ndarray | slice,
    topology: str,
    ring_s0: np.ndarray | None,
) -> np.ndarray:
    """sum_{j != i} a_ij (s_i - s_j), s = (x - x*) + gamma v, for rows ``w`` (followers).

    ``s_w``: the rows' own (predicted) terms; ``s0``: every vehicle's term as measured at the
    tick's start (what a row knows of its neighbours). ``ring_s0``: for ``ring``, ``s0`` of
    the rows' previous and next rows in id order (``s0[_IdIndex.ring(w)]``, (2, len(w), 3)),
    taken once per tick: it does not change over the sub-steps.
    """
    n = len(s0)
    if adj is not None:
        a = adj[w]
        diag = a[np.arange(len(w)), w][:, None]
        return (a.sum(axis=1)[:, None] - diag) * s_w - (a @ s0 - diag * s0[sel])
    if topology == "none" or n < 2:
        return np.zeros((len(w), 3))
    if topology == "all":
        return (n - 1) * s_w - (s0.sum(axis=0)[None, :] - s0[sel])
    # ring over the vehicles in id order: each hears the previous and the next
    assert ring_s0 is not None
    s_prev, s_next = ring_s0
    if n == 2:
        return s_w - s_next
    return 2 * s_w - s_prev - s_next


class TraditionalAPF(_VirtualLeaderLaw[APFParams]):
    """Baseline: v_i = k_att (x_b - x_i) + k_rep F_rep + k_obs F_o (first order, no consistency).

    The virtual leader is the IAPF one without the loop force; the follower has no velocity
    matching, no variable gain, no graph coupling, no damping and no loop force.
    """

    name = "apf"
    title = "Traditional APF (baseline of improved-apf-consistency.txt)"
    paper = "improved-apf-consistency.txt"
    Params = APFParams

    def compute(self, state: FormationState, who: np.ndarray | None = None) -> GuidanceOutput:
        p = self.params
        w = rows(state, who)
        pos = np.asarray(state.pos, dtype=float)
        if pos.shape != (state.n, 3):
            raise GuidanceError(f"apf: pos must be ({state.n}, 3), got {pos.shape}")
        check_finite("apf", state, pos, np.asarray(state.vel, dtype=float))
        led = self.leader_state(state)
        sel = _row_selector(w, state.n)
        pos_w = pos[sel]
        x_b = led.x[None, :] + self.formation_offsets(state, sel)
        v = p.k_att * (x_b - pos_w)
        if p.avoidance:
            v = v + p.k_rep * self.repulsion_forces(pos, w, p.alpha3, p.d_safe)
            v = v + p.k_obs * self.obstacle_forces(state, pos_w, p.alpha4, p.d_o)
        return self._output(saturate(v, p.max_speed), led, x_b, pos_w)
