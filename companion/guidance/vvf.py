"""Velocity vector field anti-collision control (velocity-vector-field-anti-collision.txt).

Each vehicle's command is a sum of velocity fields: a traction velocity toward its target (the
leader toward its waypoint, a follower toward its formation slot), a threat-avoidance velocity
``V_p`` pushing it away from every vehicle within ``R_max`` plus a guidance velocity ``V_g``
(``V_p`` rotated by -pi/2 or +pi/2, whichever points along the traction velocity) that steers it
around instead of only backwards, and for followers a leader-avoidance velocity ``V_LF``.

The paper's printed traction laws cannot fly its own experiments (paper-errata.md), so the
defaults are working variants; ``leader_traction="printed"`` / ``follower_traction="printed"``
select the literal forms. docs/guidance/vvf.md lists every choice.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from .base import (
    FormationState,
    GuidanceLaw,
    GuidanceOutput,
    LawParams,
    check_finite,
    rows,
    saturate,
)
from .neighbours import pairs_within


class VVFParams(LawParams):
    """Defaults are the paper's Tables 2 and 3 and its sensitivity section (k3 = 2, k4 = 3)."""

    k1: float = Field(4.0, gt=0, description="leader traction gain (m/s far from the waypoint)")
    s1: float = Field(100.0, gt=0, description="S1, m: inner threshold of the leader law")
    sm: float = Field(300.0, gt=0, description="S_m, m: leader's waypoint detection distance")
    k2: float = Field(4.0, gt=0, description="follower traction gain, m/s")
    d_tmax: float = Field(50.0, gt=0, description="d_Tmax, m: follower traction saturates here")
    r_max: float = Field(80.0, gt=0, description="R_max, m: threat radius (avoidance active)")
    b1: float = Field(20.0, gt=0, description="b1, m: warning radius of the threat field")
    b2: float = Field(20.0, gt=0, description="b2, m: leader's warning radius")
    k3: float = Field(2.0, ge=0, description="threat-avoidance gain, m/s at R_max")
    k4: float = Field(3.0, ge=0, description="leader-avoidance gain, m/s at R_max")
    guidance_gain: float = Field(
        1.0, ge=0, description="|V_g| / |V_p| (1: V_g is V_p rotated, as printed)"
    )
    leader_traction: Literal["smooth", "printed"] = "smooth"
    follower_traction: Literal["proportional", "printed"] = "proportional"
    feed_forward: bool = Field(
        True, description="proportional follower law adds the leader's velocity"
    )
    priority_scaling: Literal["yield", "printed", "none"] = "yield"
    priority_factor: float = Field(
        1.5, ge=1.0, description="k3 multiplier for the lower-priority vehicle of a pair"
    )
    planar: bool = Field(False, description="avoid in the horizontal plane only (paper: 2-D)")
    max_speed: float | None = Field(None, gt=0, description="m/s cap; None: the state's")

    @model_validator(mode="after")
    def _ordering(self) -> VVFParams:
        if self.s1 >= self.sm:
            raise ValueError(f"s1 ({self.s1} m) must be < sm ({self.sm} m)")
        if self.b1 >= self.r_max:
            raise ValueError(f"b1 ({self.b1} m) must be < r_max ({self.r_max} m)")
        if self.b2 >= self.r_max:
            raise ValueError(f"b2 ({self.b2} m) must be < r_max ({self.r_max} m)")
        return self

    @property
    def neighbour_range(self) -> float:
        """Threat fields act within R_max."""
        return self.r_max


def leader_traction(
    target: np.ndarray, pos: np.ndarray, k1: float, s1: float, sm: float, printed: bool
) -> np.ndarray:
    """V_TL for rows of positions toward rows of targets.

    printed: k1*Sm^2/(S1*d1), k1*Sm^2/d1^3, k1/d1 times (p_t - p_l) on (0,S1], (S1,Sm], (Sm,inf).
    smooth: speed k1 beyond S1, k1*d1/S1 inside (brakes linearly onto the waypoint).
    """
    e = np.asarray(target, dtype=float) - np.asarray(pos, dtype=float)
    d = np.linalg.norm(e, axis=-1)
    safe = np.maximum(d, 1e-12)
    if printed:
        scale = np.where(
            d <= s1, k1 * sm**2 / (s1 * safe), np.where(d <= sm, k1 * sm**2 / safe**3, k1 / safe)
        )
    else:
        scale = np.where(d <= s1, k1 / s1, k1 / safe)
    scale = np.where(d > 0, scale, 0.0)
    return e * scale[..., None]


def follower_traction(
    slot: np.ndarray,
    pos: np.ndarray,
    k2: float,
    d_tmax: float,
    printed: bool,
    ref_vel: np.ndarray | None = None,
) -> np.ndarray:
    """V_TF toward the slot.

    printed: k2*(p_id - p_f)/d2 (speed k2 at any distance; V_TFmax = the same beyond d_Tmax).
    proportional: k2*(p_id - p_f)/d_Tmax inside d_Tmax (so V_TFmax = k2 at d_Tmax, as the
    paper defines it), k2 along the error beyond, plus ``ref_vel`` (the leader's velocity).
    """
    e = np.asarray(slot, dtype=float) - np.asarray(pos, dtype=float)
    d = np.sqrt((e * e).sum(-1))
    safe = np.maximum(d, 1e-12)
    if printed:
        scale = np.where(d > 0, k2 / safe, 0.0)
        return e * scale[..., None]
    scale = np.where(d <= d_tmax, k2 / d_tmax, k2 / safe)
    out = e * scale[..., None]
    if ref_vel is not None:
        out = out + ref_vel
    return out


def omega(d: np.ndarray, k: float | np.ndarray, r_max: float, b: float) -> np.ndarray:
    """omega(d): k*(R_max/b)^2 on (0,b], k*(R_max/d)^2 on (b,R_max], 0 beyond."""
    d = np.asarray(d, dtype=float)
    inner = np.asarray(k) * (r_max / np.maximum(d, b)) ** 2
    return np.where(d <= r_max, inner, 0.0)


def rotate_quarter(v: np.ndarray, sign: np.ndarray | float) -> np.ndarray:
    """Horizontal part of ``v`` rotated by sign*pi/2 with the paper's R(theta) on (north, east).

    R(theta) = [[cos, -sin], [sin, cos]]: R(-pi/2)(n, e) = (e, -n), R(+pi/2)(n, e) = (-e, n).
    The vertical component is dropped (the paper's field is planar).
    """
    v = np.asarray(v, dtype=float)
    s = np.asarray(sign, dtype=float)
    out = np.zeros_like(v)
    out[..., 0] = -s * v[..., 1]
    out[..., 1] = s * v[..., 0]
    return out


def guidance_velocity(v_p: np.ndarray, v_traction: np.ndarray) -> np.ndarray:
    """V_g: V_p rotated by -pi/2 if that points along the traction velocity, else by +pi/2.

    Ties (traction exactly along +-V_p, or zero) take -pi/2, so the choice is deterministic.
    """
    v_p = np.asarray(v_p, dtype=float)
    vt = np.asarray(v_traction, dtype=float)
    # R(-pi/2) V_p = (e, -n): its dot with the traction decides the sign
    dot = v_p[..., 1] * vt[..., 0] - v_p[..., 0] * vt[..., 1]
    sign = np.where(dot >= 0.0, -1.0, 1.0)
    return rotate_quarter(v_p, sign)


class VelocityVectorField(GuidanceLaw[VVFParams]):
    """Leader-follower velocity vector field with priority-scaled threat fields."""

    name: ClassVar[str] = "vvf"
    title: ClassVar[str] = "Velocity vector field anti-collision"
    paper: ClassVar[str] = "velocity-vector-field-anti-collision.txt"
    Params: ClassVar[type[LawParams]] = VVFParams

    def priority_scale(self, prio_affected: np.ndarray, prio_source: np.ndarray) -> np.ndarray:
        """Multiplier on k3 for the vehicle being pushed, from the pair's priorities.

        yield: the lower-priority vehicle of the pair avoids more (x factor) and the higher one
        less (/ factor), so the leader yields least. printed: the reverse ("higher priority means
        larger k3"). none: 1.
        """
        p = self.params
        f = p.priority_factor
        if p.priority_scaling == "none" or f == 1.0:
            return np.ones(np.shape(prio_affected))
        lower = prio_affected < prio_source
        higher = prio_affected > prio_source
        if p.priority_scaling == "printed":
            lower, higher = higher, lower
        return np.where(lower, f, np.where(higher, 1.0 / f, 1.0))

    def compute(self, state: FormationState, who: np.ndarray | None = None) -> GuidanceOutput:
        p = self.params
        r = rows(state, who)
        pos = np.asarray(state.pos, dtype=float)
        check_finite("vvf", state, pos, np.asarray(state.vel, dtype=float))
        lead = state.leader
        is_leader = r == lead if lead >= 0 else np.zeros(len(r), dtype=bool)
        # --- traction
        v_t = follower_traction(
            state.slot_pos[r],
            pos[r],
            p.k2,
            p.d_tmax,
            p.follower_traction == "printed",
            state.ref_vel if p.feed_forward and p.follower_traction != "printed" else None,
        )
        if lead >= 0 and is_leader.any():
            target = state.waypoint if state.waypoint is not None else pos[lead]
            v_t[is_leader] = leader_traction(
                np.asarray(target, dtype=float)[None, :],
                pos[lead][None, :],
                p.k1,
                p.s1,
                p.sm,
                p.leader_traction == "printed",
            )
        n_out = len(r)
        v_a = np.zeros((n_out, 3))
        v_lf = np.zeros((n_out, 3))
        nearest = np.full(n_out, np.inf)
        if p.avoidance and state.n > 1:
            geo = pos
            if p.planar:
                geo = pos.copy()
                geo[:, 2] = 0.0
            pairs = pairs_within(geo, p.r_max * (1 + 1e-12), who=r)
            one = n_out == 1  # an agent's own row: no row bookkeeping, plain sums
            if one:
                out_row = None
                o = np.zeros(len(pairs.i), dtype=int)
            else:
                out_row = np.full(state.n, -1, dtype=int)
                out_row[r] = np.arange(n_out)
                o = out_row[pairs.i]
            if len(pairs.i):
                if one:
                    nearest[0] = pairs.dist.min()
                else:
                    np.minimum.at(nearest, o, pairs.dist)
                prio = np.array(state.priorities(), dtype=float)
                if lead >= 0:
                    prio[lead] = np.inf  # the leader always has right of way (the paper)
                k3 = p.k3 * self.priority_scale(prio[pairs.i], prio[pairs.j])
                dist = np.maximum(pairs.dist, 1e-9)
                w = omega(pairs.dist, k3, p.r_max, p.b1)
                v_p = pairs.diff * (w / dist)[:, None]
                v_g = p.guidance_gain * guidance_velocity(v_p, v_t[o])
                v_sum = v_p + v_g
                v_a = v_sum.sum(0)[None, :] if one else pairs.sum_into(v_sum, n_out, out_row)
                if lead >= 0:
                    m = (pairs.j == lead) & (pairs.i != lead)
                    if m.any():
                        w4 = omega(pairs.dist[m], p.k4, p.r_max, p.b2)
                        contrib = pairs.diff[m] * (w4 / dist[m])[:, None]
                        v_lf = np.zeros((n_out, 3))
                        np.add.at(v_lf, o[m], contrib)
        total = v_t + v_a + v_lf
        cap = p.max_speed if p.max_speed is not None else state.max_speed
        vel = saturate(total, cap)
        return GuidanceOutput(
            velocity=vel,
            info={
                "avoiding": np.abs(v_a + v_lf).sum(axis=1) > 0,
                "v_traction": v_t,
                "v_avoid": v_a,
                "v_leader_avoid": v_lf,
                "nearest_m": nearest,
            },
        )
