"""VGR's one-row compute path: an agent's own row in ``math`` scalars.

An agent calls ``law.compute(state, who=[row])`` every control tick for its own row only.
numpy costs ~1 us per call on 1-element arrays, more than the arithmetic, so this path
computes the route, speed law, steering, TTCA risk and command tail in scalars, with the
same formulas in the same operation order as the vectorised path in vgr.py (which
tests/guidance/test_vgr_one_row.py compares it with, tick by tick); only the per-fleet
parts (track-rate memory, one ``arctan2`` over all rows) stay arrays. Live conflicts are
decided in vgr_conflict_row. ``VirtualGuidanceRoute.scalar_paths = False`` turns it off.
"""

from __future__ import annotations

import math
from itertools import repeat
from typing import TYPE_CHECKING

import numpy as np

from .base import FormationState, GuidanceOutput
from .vgr_conflict_row import LivePair, RowAvoidance, forget_row, resolve_row
from .vgr_morph import MorphResult
from .vgr_risk import SCALAR_PAIRS, collision_risk, pair_conflicts, pair_risk
from .vgr_route import wrap_angle

if TYPE_CHECKING:
    from .vgr import VirtualGuidanceRoute

LIST_SEARCH = 32  # up to this many vehicles an agent's neighbour search runs in Python floats


def rows_within(pl: list[list[float]], row: int, radius: float) -> list[int]:
    """Rows closer than ``radius`` to row ``row`` (itself excluded), ascending: the dense
    one-row branch of ``pairs_within`` in Python floats (the same sums and sqrt, bit for bit),
    cheaper than ~8 numpy calls on a dozen rows."""
    px, py, pz = pl[row]
    out = []
    for k, (x, y, z) in enumerate(pl):
        dx, dy, dz = px - x, py - y, pz - z
        if math.sqrt(dx * dx + dy * dy + dz * dz) < radius and k != row:
            out.append(k)
    return out


def compute_row(law: VirtualGuidanceRoute, state: FormationState, row: int) -> GuidanceOutput:
    """``compute`` for one row (an agent's own) in ``math`` scalars.

    The same formulas as the vectorised path, which tests/guidance/test_vgr_one_row.py
    compares it with: numpy costs ~1 us per call on 1-element arrays, more than the
    arithmetic, so only the per-fleet parts (track memory, neighbour search) use arrays.
    """
    p = law.params
    pos = np.asarray(state.pos, dtype=float)
    vel = np.asarray(state.vel, dtype=float)
    track = np.arctan2(vel[:, 1], vel[:, 0])
    rates = law._update_rates(state, track)
    omega = law._ref_turn_rate(state)
    morph = law._morphed_offsets(state)
    slots = None  # every row's slot, built only when needed
    if morph is None and p.slot_form == "rotation":
        slot = (pos if row == state.leader else np.asarray(state.slot_pos, float))[row]
    else:
        slots = law._slots(state, morph)
        slot = slots[row]
    vx, vy, vz = vel[row].tolist()
    spd = math.sqrt(vx * vx + vy * vy + vz * vz)  # the vectorised speed, bit for bit
    trk = float(track[row])

    dk = math.nan
    if row == state.leader:
        v, u, g = law._leader(state, spd, trk)
    elif p.blend == "linear":
        v, u, g, dk = wingman_one(law, state, row, slot.tolist(), spd, trk, omega)
    else:  # the hysteresis blend keeps d_k per vehicle: the vectorised form on one row
        slots = law._slots(state, morph) if slots is None else slots
        out = np.zeros((4, 1))
        out[3] = np.nan
        speed = np.sqrt((vel * vel).sum(axis=1))
        law._wingmen(state, np.array([row]), np.array([0]), slots, track, speed, omega, *out)
        v, u, g, dk = out[:, 0].tolist()

    av = RowAvoidance()
    if p.avoidance and p.collision_avoidance and state.n > 1:
        av = avoid_row(law, state, row, track, rates, slots, morph)
        if math.isfinite(av.alt_target):
            g = law._climb_one(av.alt_target + float(pos[row, 2]))
        lo, hi = law._speed_bounds(state)
        v = min(max(v + av.d_speed, lo), hi)

    # superposition with precedence (as in compute)
    psi_max, gamma_max = law._psi_max, law._gamma_max
    du, dg = av.d_upsi, av.d_gamma
    room = max(psi_max - abs(du), 0.0)
    ut = min(max(min(max(u, -room), room) + du, -psi_max), psi_max)
    if p.climb_law == "angle":
        room = max(gamma_max - abs(dg), 0.0)
        gt = min(max(min(max(g, -room), room) + dg, -gamma_max), gamma_max)
    else:
        gamma_now = math.atan2(-vz, max(math.hypot(vx, vy), 1e-9))
        gt = min(max(gamma_now + (g + dg) / p.k_gamma_ap, -gamma_max), gamma_max)
    # velocity_from_commands
    psi_c = trk + ut / p.k_ap
    sc = v * math.cos(gt)
    v_cmd = np.array([[sc * math.cos(psi_c), sc * math.sin(psi_c), -v * math.sin(gt)]])
    info = {
        "d_k": np.array([dk]),
        "risk_max": np.array([av.risk_max]),
        "avoiding": np.array([av.avoiding]),
        "priority_value": np.array([av.prio_value]),
        "u_psi": np.array([ut]),
        "slot": slot[None, :].copy(),
        **law._morph_info(morph, [row]),
    }
    return GuidanceOutput(velocity=v_cmd, info=info)


def avoid_row(
    law: VirtualGuidanceRoute,
    state: FormationState,
    row: int,
    track: np.ndarray,
    rates: np.ndarray,
    slots: np.ndarray | None,
    morph: MorphResult | None,
) -> RowAvoidance:
    """``_avoid`` for one row: its pairs only, scalar risks for few neighbours, and arrays
    only once some pair is (or was) in conflict."""
    p = law.params
    pos = np.asarray(state.pos, dtype=float)
    vel = np.asarray(state.vel, dtype=float)
    # pairs_within's dense branch for one row, inline (same j, same order)
    if len(pos) <= LIST_SEARCH:
        pl, vl = pos.tolist(), vel.tolist()
        jj = rows_within(pl, row, p.risk_range)
        pj, vj = [pl[k] for k in jj], [vl[k] for k in jj]
    else:
        d = pos[row] - pos
        near = np.sqrt((d * d).sum(axis=1)) < p.risk_range
        near[row] = False
        jj = np.flatnonzero(near)
        pj = vj = None
    if len(jj) == 0:
        return RowAvoidance()
    j = np.asarray(jj, dtype=int)
    if len(jj) <= SCALAR_PAIRS:
        # collision_risk's scalar form, one agent against its neighbours; the times of
        # every pair only once some pair is live
        if pj is None:
            pj, vj = pos[j].tolist(), vel[j].tolist()
        own_p, own_v = pos[row].tolist(), vel[row].tolist()
        args = (p.sin_parallel, p.parallel_miss, p.protect_radius, p.miss_radius)
        pcs = pair_conflicts(repeat(own_p), repeat(own_v), pj, vj, *args, skip_receding=True)
        own = p.risk_time == "own"
        k_t, k_tij, k_d = p.k_t, p.k_tij, p.k_d
        us = [
            0.0 if c is None else pair_risk(c[0], c[1], c[2], c[3], k_t, k_tij, k_d, own)
            for c in pcs
        ]
        u_max = max(us)
        if not (u_max > law._live_risk or len(law._conflicts["code"])):
            return RowAvoidance(risk_max=u_max)  # steady flight: nothing to decide
        # a live pair is valid, so pair_conflicts gave its times (not None)
        live = [
            LivePair(k, uk, c[0], c[1], c[4], c[5])
            for k, uk, c in zip(j.tolist(), us, pcs, strict=True)
            if uk > law._live_risk
        ]
    else:  # the vectorised form, the own row broadcast against its neighbours
        u, ct = collision_risk(
            pos[row : row + 1], vel[row : row + 1], pos[j], vel[j], p.k_t, p.k_tij, p.k_d,
            p.risk_time, p.sin_parallel, p.parallel_miss, p.protect_radius, p.miss_radius,
        )  # fmt: skip
        u_max = float(u.max())
        q = np.flatnonzero(u > law._live_risk)
        live = [
            LivePair(*c)
            for c in zip(
                j[q].tolist(), u[q].tolist(), ct.t_i[q].tolist(), ct.t_j[q].tolist(),
                ct.miss[q, 0].tolist(), ct.miss[q, 1].tolist(), strict=True,
            )
        ]  # fmt: skip
    if not live:
        if len(law._conflicts["code"]):
            forget_row(law, int(state.ids[row]))  # the agent's conflicts are over
        return RowAvoidance(risk_max=u_max)
    if p.avoid_side_rule == "slot" and slots is None:
        slots = law._slots(state, morph)
    return resolve_row(law, state, row, live, u_max, track, rates, slots)


def wingman_one(
    law: VirtualGuidanceRoute, state: FormationState, row: int, slot: list[float],
    spd: float, trk: float, omega: float,
) -> tuple[float, float, float, float]:  # fmt: skip
    """``_wingmen`` for one row in ``math`` scalars, the same formulas as ``blend_dk`` /
    ``guidance_route`` / ``route_errors`` / ``speed_command``: numpy calls on 1-element
    arrays cost more than the arithmetic (~150 us of overhead per row).

    Returns (v_d, u_psi, gamma_d, d_k)."""
    p = law.params
    psi_l = float(state.ref_yaw)
    c, s = math.cos(psi_l), math.sin(psi_l)
    px, py, pz = np.asarray(state.pos[row], dtype=float).tolist()
    sx, sy, sz = slot
    ex, ey = sx - px, sy - py
    e_long = ex * c + ey * s
    e_lat = ex * -s + ey * c
    # blend_dk: 1 inside the inner ellipse, 0 outside the outer, linear along the ray
    e = math.hypot(e_long, e_lat)
    if e > 1e-12:
        (ai, bi), (ao, bo) = p.inner_ellipse, p.outer_ellipse
        r_in = e / math.sqrt((e_long / ai) ** 2 + (e_lat / bi) ** 2)
        r_out = e / math.sqrt((e_long / ao) ** 2 + (e_lat / bo) ** 2)
        dk = min(max((r_out - e) / max(r_out - r_in, 1e-12), 0.0), 1.0)
    else:
        dk = 1.0
    # guidance_route
    ux, uy = (c, s) if p.route_direction == "heading" else (-s, c)
    bx, by = px + dk * (sx - px), py + dk * (sy - py)
    if p.route_form == "printed":
        g1x, g1y = bx + p.delta * ux, by + p.delta * uy
        g2x, g2y = g1x + p.delta * ux, g1y + p.delta * uy
    else:
        lead = max((px - sx) * ux + (py - sy) * uy, 0.0)
        g1x, g1y = bx, by
        g2x, g2y = sx + (p.delta + lead) * ux, sy + (p.delta + lead) * uy
    # route_errors
    dx, dy = g2x - g1x, g2y - g1y
    psi_r = math.atan2(dy, dx) if math.hypot(dx, dy) > 1e-9 else psi_l
    e_ct = (g1x - px) * -math.sin(psi_r) + (g1y - py) * math.cos(psi_r)
    e_head = wrap_angle(psi_r - trk)
    if p.cross_track_sat > 0:
        e_ct = p.cross_track_sat * math.tanh(e_ct / p.cross_track_sat)
    u = p.k_path * e_ct + p.k_head * e_head
    if p.turn_feedforward:
        u = u + dk * omega
    rvx, rvy, rvz = np.asarray(state.ref_vel, dtype=float).tolist()
    if p.speed_feedforward == "slot":
        rpx, rpy = np.asarray(state.ref_pos, dtype=float).tolist()[:2]
        ax, ay = sx - rpx, sy - rpy
        v_ref = math.hypot(math.hypot(rvx + omega * -ay, rvy + omega * ax), rvz)
    else:
        v_ref = math.sqrt(rvx * rvx + rvy * rvy + rvz * rvz)
    vd = v_ref + p.k1 * e_long + p.k2 * (v_ref - spd * math.cos(trk - psi_r))
    lo, hi = law._speed_bounds(state)
    return min(max(vd, lo), hi), u, law._climb_one(-(sz - pz)), dk
