"""The VGR per-agent fast paths give the same numbers as the general (vectorised) ones."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from companion.guidance import FormationState, make_law
from companion.guidance.vgr_risk import SCALAR_PAIRS, T_MAX, conflict_times
from companion.guidance.vgr_route import heading_rate_command, route_errors


def random_state(seed: int, n: int = 11, t: float = 0.0) -> FormationState:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-1500.0, 1500.0, (n, 3))
    pos[:, 2] = rng.uniform(-1200.0, -800.0, n)
    vel = np.column_stack(
        [rng.normal(170.0, 30.0, n), rng.normal(0.0, 60.0, n), rng.normal(0, 5, n)]
    )
    slot = pos + rng.normal(0.0, 300.0, (n, 3))
    return FormationState(
        t=t,
        dt=0.05,
        ids=np.arange(1, n + 1),
        pos=pos,
        vel=vel,
        slot_pos=slot,
        slot_offset=slot - pos[0],
        leader=0,
        ref_pos=pos[0].copy(),
        ref_vel=vel[0].copy(),
        ref_yaw=float(np.arctan2(vel[0, 1], vel[0, 0])),
        waypoint=pos[0] + rng.normal(0.0, 3000.0, 3),
        health=rng.uniform(0.3, 1.0, n),
    )


OPTIONS = [
    None,
    {"route_form": "printed", "route_direction": "printed", "speed_feedforward": "leader"},
    {"cross_track_sat": 0.0, "turn_feedforward": False, "climb_law": "printed_rate"},
]


@pytest.mark.parametrize("options", OPTIONS)
@pytest.mark.parametrize("seed", range(5))
def test_own_row_matches_the_full_computation_over_ticks(seed, options):
    full = make_law("vgr", options)
    rows = {r: make_law("vgr", options) for r in (0, 1, 3, 7)}
    for tick in range(3):
        s = random_state(seed, t=tick * 0.05)
        s.vel = s.vel + tick * 2.0  # tracks change: nonzero track rates
        ref = full.compute(s)
        for r, law in rows.items():
            out = law.compute(s, who=np.array([r]))
            assert np.allclose(out.velocity[0], ref.velocity[r], rtol=1e-12, atol=1e-9)
            # (priority_value is a diagnostic filled only when some pair of the call is live,
            # so it legitimately differs between a one-row and an all-rows call)
            for key in ("u_psi", "risk_max", "avoiding", "d_k", "slot"):
                a, b = out.info[key][0], ref.info[key][r]
            assert np.allclose(a, b, rtol=1e-12, atol=1e-12, equal_nan=True), key


@pytest.mark.parametrize("seed", range(5))
def test_leader_scalar_path_matches_the_route_functions(seed):
    s = random_state(seed)
    law = make_law("vgr", {"collision_avoidance": False})
    out = law.compute(s, who=np.array([0]))
    lr = s.leader
    track = np.arctan2(s.vel[:, 1], s.vel[:, 0])
    p = law.params
    prev, wp = law._leader_wp
    _, e_ct, e_head = route_errors(
        s.pos[None, lr, :2], track[lr : lr + 1], prev[None, :2], wp[None, :2], track[lr]
    )
    u = heading_rate_command(e_ct, e_head, p.k_path, p.k_head, p.cross_track_sat)[0]
    lim = np.radians(p.psi_dot_max_deg)
    assert np.allclose(out.info["u_psi"][0], np.clip(u, -lim, lim), rtol=1e-12, atol=1e-15)


def test_track_rate_steady_path_matches_the_id_lookup():
    s0, s1 = random_state(1), random_state(1, t=0.1)
    s1.vel = s1.vel + np.random.default_rng(2).normal(0.0, 20.0, s1.vel.shape)
    steady = make_law("vgr")
    steady.compute(s0)
    lookup = copy.deepcopy(steady)
    mem = lookup._track  # one extra remembered id forces the searchsorted branch
    lookup._track = {
        "id": np.append(mem["id"], 999),
        "t": np.append(mem["t"], 0.0),
        "track": np.append(mem["track"], 0.0),
        "rate": np.append(mem["rate"], 0.0),
    }
    track = np.arctan2(s1.vel[:, 1], s1.vel[:, 0])
    a = steady._update_rates(s1, track)
    b = lookup._update_rates(s1, track)
    assert np.allclose(a, b, rtol=1e-12, atol=1e-15)
    assert np.allclose(steady._track["rate"], lookup._track["rate"][:-1])


def reference_conflict_times(p_i, v_i, p_j, v_j, sin_parallel, parallel_miss, protect, miss_r):
    """The general formulas (linalg.norm, nan_to_num, clip) the fast version replaced."""
    r = p_j - p_i
    w = v_j - v_i
    closing = (r * w).sum(axis=1) < 0.0
    w2 = (w * w).sum(axis=1)
    tau = np.maximum(np.where(w2 > 1e-12, -(r * w).sum(axis=1) / np.maximum(w2, 1e-12), 0.0), 0)
    miss = r + w * tau[:, None]
    cross = lambda a, b: a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]  # noqa: E731
    cr = cross(v_i, v_j)
    crossing = np.abs(cr) > sin_parallel * np.linalg.norm(v_i[:, :2], axis=1) * np.linalg.norm(
        v_j[:, :2], axis=1
    )
    safe = np.where(crossing, cr, 1.0)
    with np.errstate(all="ignore"):
        t_i = np.where(crossing, cross(r, v_j) / safe, tau)
        t_j = np.where(crossing, cross(r, v_i) / safe, tau)
    t_i = np.clip(np.nan_to_num(t_i, nan=T_MAX, posinf=T_MAX, neginf=-T_MAX), -T_MAX, T_MAX)
    t_j = np.clip(np.nan_to_num(t_j, nan=T_MAX, posinf=T_MAX, neginf=-T_MAX), -T_MAX, T_MAX)
    par_ok = np.linalg.norm(miss[:, :2], axis=1) <= parallel_miss
    valid = closing & (t_i >= 0.0) & (t_j >= 0.0) & np.where(crossing, True, par_ok)
    if miss_r > 0:
        valid &= np.linalg.norm(miss, axis=1) < miss_r
    inside = (np.linalg.norm(r, axis=1) < protect) & ~valid
    t_i, t_j = np.where(inside, 0.0, t_i), np.where(inside, 0.0, t_j)
    return t_i, t_j, valid | inside, miss


@pytest.mark.parametrize("seed", range(4))
def test_conflict_times_match_the_general_formulas(seed):
    rng = np.random.default_rng(seed)
    p_i, p_j = rng.uniform(-2000, 2000, (2, 40, 3))
    v_i, v_j = rng.normal(0.0, 150.0, (2, 40, 3))
    v_j[:5] = v_i[:5]  # parallel, same speed
    v_j[5:10] = 2.0 * v_i[5:10]  # parallel, different speed
    v_i[10:12] = 0.0  # hovering
    v_i[12, :2] = [1e-300, 0.0]  # crossing test passes, t_i overflows to inf -> T_MAX
    v_j[12] = [0.0, 100.0, 0.0]
    ref = [reference_conflict_times(p_i, v_i, p_j, v_j, 0.02, 150.0, 300.0, m) for m in (0, 800)]
    # 40 pairs take the vectorised form, slices of <= SCALAR_PAIRS the scalar loop
    for sl in (slice(0, 40), slice(0, SCALAR_PAIRS), slice(SCALAR_PAIRS, 40), slice(3, 4)):
        for miss_r, (t_i, t_j, valid, miss) in zip((0.0, 800.0), ref, strict=True):
            ct = conflict_times(p_i[sl], v_i[sl], p_j[sl], v_j[sl], 0.02, 150.0, 300.0, miss_r)
            assert np.array_equal(ct.valid, valid[sl])
            assert np.allclose(ct.t_i, t_i[sl]) and np.allclose(ct.t_j, t_j[sl])
            assert np.allclose(ct.miss, miss[sl])
