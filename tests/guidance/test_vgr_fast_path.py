"""The VGR per-agent fast paths give the same numbers as the general (vectorised) ones."""

from __future__ import annotations

import copy
from itertools import repeat

import numpy as np
import pytest

from companion.guidance import FormationState, make_law, vgr_risk
from companion.guidance.vgr_risk import (
    SCALAR_PAIRS,
    T_MAX,
    collision_risk,
    conflict_times,
    conflict_times_from_pairs,
    pair_conflicts,
    pair_risk,
    risk_from_times,
)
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


def track_memory_copies(law):
    """Three copies of a law's track memory, each forced down one branch of _update_rates:
    one shared time (no masks), per-row times (masked update), and the id lookup."""
    uniform = copy.deepcopy(law)
    assert uniform._track_t is not None
    masked = copy.deepcopy(law)
    masked._track_t = None
    lookup = copy.deepcopy(law)
    mem = lookup._track  # one extra remembered id forces the searchsorted branch
    lookup._track = {
        "id": np.append(mem["id"], 999),
        "t": np.append(mem["t"], 0.0),
        "track": np.append(mem["track"], 0.0),
        "rate": np.append(mem["rate"], 0.0),
    }
    return uniform, masked, lookup


@pytest.mark.parametrize("seed", range(3))
def test_track_rate_branches_agree_over_ticks(seed):
    # forward ticks, a repeated time and one going back (both keep the old rates)
    rng = np.random.default_rng(seed)
    law = make_law("vgr", {"collision_avoidance": False})
    s = random_state(seed)
    law.compute(s)
    law.compute(random_state(seed, t=0.05))  # now every track shares one time
    last = 0.05
    for t in (0.1, 0.3, 0.3, 0.2, 0.35, 0.4):
        s = random_state(seed, t=t)
        s.vel = s.vel + rng.normal(0.0, 20.0, s.vel.shape)
        track = np.arctan2(s.vel[:, 1], s.vel[:, 0])
        uniform, masked, lookup = track_memory_copies(law)
        a = uniform._update_rates(s, track)
        b = masked._update_rates(s, track)
        c = lookup._update_rates(s, track)
        assert np.array_equal(a, b) and np.array_equal(a, c), t
        for key in ("t", "track", "rate"):
            assert np.array_equal(uniform._track[key], masked._track[key]), (t, key)
            assert np.array_equal(uniform._track[key], lookup._track[key][:-1]), (t, key)
        assert uniform._track_t == max(t, last)
        # the masked update finds one shared time again once every row was updated
        assert masked._track_t == (t if t > last else None)
        law._update_rates(s, track)
        last = max(t, last)
    # the repeated and the earlier time returned the rates of t = 0.3 unchanged
    assert law._track_t == 0.4


def test_leader_waypoint_memory_follows_allclose():
    s = random_state(2)
    law = make_law("vgr")
    law.compute(s, who=np.array([0]))
    start, wp = (a.copy() for a in law._leader_wp)
    s.waypoint = wp * (1 + 1e-7)  # np.allclose: the same waypoint, the route segment stays
    law.compute(s, who=np.array([0]))
    assert np.array_equal(law._leader_wp[0], start) and np.array_equal(law._leader_wp[1], wp)
    s.waypoint = wp + 10.0  # a new one: the segment now starts at the old waypoint
    law.compute(s, who=np.array([0]))
    assert np.array_equal(law._leader_wp[0], wp)
    assert np.array_equal(law._leader_wp[1], wp + 10.0)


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


@pytest.mark.parametrize("risk_time", ["min", "own"])
def test_scalar_risk_matches_the_vectorised_formula(risk_time, monkeypatch):
    rng = np.random.default_rng(7)
    p_i, p_j = rng.uniform(-2000, 2000, (2, 20, 3))
    v_i, v_j = rng.normal(0.0, 150.0, (2, 20, 3))
    p_j[0] = p_i[0]  # co-located, same altitude: the U_CAP case
    p_j[1] = p_i[1] + [50.0, 0.0, 0.0]  # inside the protected zone
    args = (3.0, 100.0, 0.0278, risk_time, 0.02, 150.0, 300.0, 0.0)
    u_s, ct_s = collision_risk(p_i, v_i, p_j, v_j, *args)
    # one agent against many (what the one-row path does): the same rows
    one = pair_conflicts(repeat(p_i[3].tolist()), repeat(v_i[3].tolist()), p_j.tolist(),
                         v_j.tolist(), 0.02, 150.0, 300.0, 0.0)  # fmt: skip
    ct_one = conflict_times_from_pairs(one)
    # risks only: receding pairs outside the protected zone are skipped, never valid ones
    part = pair_conflicts(repeat(p_i[3].tolist()), repeat(v_i[3].tolist()), p_j.tolist(),
                          v_j.tolist(), 0.02, 150.0, 300.0, 0.0, skip_receding=True)  # fmt: skip
    assert 0 < sum(c is None for c in part) < len(part)
    for c_full, c_part in zip(one, part, strict=True):
        assert (c_part is None and not c_full[3]) or c_part == c_full
    ct_3 = conflict_times(np.repeat(p_i[3:4], 20, 0), np.repeat(v_i[3:4], 20, 0), p_j, v_j,
                          0.02, 150.0, 300.0, 0.0)  # fmt: skip
    monkeypatch.setattr(vgr_risk, "SCALAR_PAIRS", 0)
    u_v, ct_v = collision_risk(p_i, v_i, p_j, v_j, *args)
    ct_3v = conflict_times(np.repeat(p_i[3:4], 20, 0), np.repeat(v_i[3:4], 20, 0), p_j, v_j,
                           0.02, 150.0, 300.0, 0.0)  # fmt: skip
    assert u_s[0] == vgr_risk.U_CAP and u_s[1] > 0 and np.count_nonzero(u_s) > 2
    assert np.allclose(u_s, u_v, rtol=1e-12, atol=0.0)
    for ct_a, ct_b in ((ct_s, ct_v), (ct_one, ct_3v), (ct_3, ct_3v)):
        assert np.array_equal(ct_a.valid, ct_b.valid)
        for key in ("t_i", "t_j", "d_z", "miss"):
            a, b = getattr(ct_a, key), getattr(ct_b, key)
            assert a.shape == b.shape and np.allclose(a, b, rtol=1e-12, atol=1e-9), key
    risks = [pair_risk(*row[:4], 3.0, 100.0, 0.0278, risk_time == "own") for row in one]
    u_3v = risk_from_times(
        ct_3v.t_i if risk_time == "own" else np.minimum(ct_3v.t_i, ct_3v.t_j),
        ct_3v.t_i, ct_3v.t_j, ct_3v.d_z, 3.0, 100.0, 0.0278,
    )  # fmt: skip
    assert np.allclose(risks, np.where(ct_3v.valid, u_3v, 0.0), rtol=1e-12, atol=0.0)
