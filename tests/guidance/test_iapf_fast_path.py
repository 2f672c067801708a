"""The iapf/apf per-agent fast paths give the numbers of the general (vectorised) ones.

An agent asks for its own row only (``who=[row]``): the law then takes a row slice, an
inline one-row neighbour search, cached id order and scalar force helpers for one 3-vector.
Each is checked here against the general path: the force helpers bit for bit against their
array form, the law's one-row commands against the all-rows call over many random states
(neighbour counts 0 to 100, obstacles on/off, every topology, form and cap).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from companion.guidance import FormationState, Obstacles
from companion.guidance.base import saturate
from companion.guidance.iapf import (
    ImprovedAPF,
    TraditionalAPF,
    _cap,
    _IdIndex,
    _repulsion_one_row,
    _repulsion_vectors,
)
from companion.guidance.iapf_forces import balance_force, sal, target_force
from companion.guidance.neighbours import KDTREE_MIN, pairs_within

# --- scalar helpers vs their array form -----------------------------------------------------


def _vectors(seed: int, scales: tuple[float, ...]) -> np.ndarray:
    """Random 3-vectors over many magnitudes, plus zeros, axes and signed zeros."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(400, 3)) * np.repeat(scales, 400 // len(scales))[:, None]
    special = np.array(
        [[0.0, 0.0, 0.0], [-0.0, 0.0, -0.0], [1.0, 0.0, 0.0], [0.0, -2.0, 0.0], [0.1, -0.1, 0.0]]
    )
    return np.vstack([v, special])


@pytest.mark.parametrize("form", ["fal", "printed"])
@pytest.mark.parametrize("p, a, b", [(10.0, 0.1, 0.01), (30.0, 0.1, 0.01), (2.0, 0.5, 0.3)])
def test_sal_one_vector_is_bitwise_the_array_form(form, p, a, b) -> None:
    x = _vectors(1, (1e-3, 0.05, 0.1, 1.0, 50.0))
    x[:5, 0] = [np.sqrt(b), -np.sqrt(b), np.nextafter(np.sqrt(b), 1), 0.0, -np.sqrt(b) / 2]
    whole = sal(x, p, a, b, form)  # (405, 3): the array path
    assert x.size > 3
    near = far = 0
    for k, row in enumerate(x):
        one = sal(row[None, :], p, a, b, form)
        assert one.shape == (1, 3)
        assert np.array_equal(one[0], whole[k]), (row, one, whole[k])
        assert np.array_equal(sal(row, p, a, b, form), whole[k])  # (3,) too
        far += int(np.sum(row * row > b))
        near += int(np.sum(row * row <= b))
    assert near > 100 and far > 100  # both pieces exercised
    assert np.array_equal(
        sal(np.float64(0.3), p, a, b, form), sal(np.array([0.3] * 4), p, a, b, form)[0]
    )


@pytest.mark.parametrize("form", ["saturated", "printed"])
def test_target_force_one_vector_is_bitwise_the_array_form(form) -> None:
    x_t = _vectors(2, (0.5, 5.0, 10.0, 40.0))
    x_t[:3] = [[10.0, 0.0, 0.0], [0.0, 0.0, 0.0], [np.nextafter(10.0, 0.0), 0, 0]]  # at d_tmin
    x = np.full_like(x_t, 0.25)
    x[1] = x_t[1]  # at the target: zero distance
    whole = target_force(x, x_t, 1.5, 10.0, form)
    d = np.linalg.norm(x_t - x, axis=1)
    assert (d < 10.0).sum() > 50 and (d >= 10.0).sum() > 50
    for k in range(len(x)):
        assert np.array_equal(target_force(x[k], x_t[k], 1.5, 10.0, form), whole[k])
        one = target_force(x[k : k + 1], x_t[k], 1.5, 10.0, form)
        assert one.shape == (1, 3) and np.array_equal(one[0], whole[k])
    with pytest.raises(ValueError, match="unknown form"):
        target_force(x[0], x_t[0], 1.0, 10.0, "conic")


def test_balance_force_one_vector_is_bitwise_the_array_form() -> None:
    x_b = _vectors(3, (1e-3, 3e-3, 0.01, 1.0))
    x_b[0] = [0.005, 0.0, 0.0]  # exactly d_bmin
    x = np.zeros_like(x_b)
    whole = balance_force(x, x_b, 2.0, 0.005)
    d = np.linalg.norm(x_b, axis=1)
    assert (d < 0.005).sum() > 50 and (d >= 0.005).sum() > 50
    for k in range(len(x)):
        one = balance_force(x[k : k + 1], x_b[k : k + 1], 2.0, 0.005)
        assert one.shape == (1, 3) and np.array_equal(one[0], whole[k])


def test_speed_cap_of_one_row_is_bitwise_saturate() -> None:
    v = _vectors(4, (0.1, 5.0, 12.0, 100.0))
    v[0] = [12.0, 0.0, 0.0]  # exactly at the cap
    v[1] = [np.nan, 1.0, 0.0]
    capped = saturate(v, 12.0)
    n = np.linalg.norm(v, axis=1)
    assert (n > 12.0).sum() > 50 and (n <= 12.0).sum() > 50
    for k in range(len(v)):
        one = _cap(v[k : k + 1], 12.0)
        assert np.array_equal(one[0], capped[k], equal_nan=True)
    assert np.array_equal(_cap(v, 12.0), capped, equal_nan=True)  # more rows: saturate itself


@pytest.mark.parametrize("n", [1, 2, 3, 6, 11, 60, KDTREE_MIN - 1, KDTREE_MIN, 101, 180])
def test_one_row_repulsion_is_the_pairs_within_sum(n) -> None:
    rng = np.random.default_rng(n)
    pos = rng.uniform(-2.0, 2.0, (n, 3))
    if n > 3:
        pos[1] = pos[0]  # coincident vehicles: distance 0
        pos[2] = pos[0] + [0.5, 0.0, 0.0]  # exactly at d_safe from row 0
    for form in ("inverse", "printed"):
        for r in sorted({0, n // 2, n - 1}):
            pairs = pairs_within(pos, 0.5, who=np.array([r]))
            want = np.zeros((1, 3))
            if len(pairs.i):
                vec = _repulsion_vectors(pairs.diff, pairs.dist, 10.0, 0.5, form)
                want = pairs.sum_into(vec, 1, np.zeros(n, dtype=int))
            got = _repulsion_one_row(pos, r, 10.0, 0.5, form)
            assert got.shape == (1, 3)
            assert np.array_equal(got, want), (n, r, form)
            # and the all-rows sum of the same row (kd-tree pairs above KDTREE_MIN)
            full = pairs_within(pos, 0.5)
            sel = full.i == r
            ref = _repulsion_vectors(full.diff[sel], full.dist[sel], 10.0, 0.5, form).sum(0)
            np.testing.assert_allclose(got[0], ref, rtol=1e-12, atol=1e-12)


def test_ring_of_one_row_is_the_ring_of_all_rows() -> None:
    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 5, 12):
        for ids in (np.arange(1, n + 1), rng.permutation(n) + 10, rng.integers(0, 3, n)):
            idx = _IdIndex.build(ids, b"")
            order = np.argsort(ids, kind="stable")  # the original ring: ranks in id order
            rank = np.empty(n, dtype=int)
            rank[order] = np.arange(n)
            prev, nxt = order[(rank - 1) % n], order[(rank + 1) % n]
            both = idx.ring(np.arange(n))
            assert np.array_equal(both, np.stack([prev, nxt]))
            for r in range(n):
                assert np.array_equal(idx.ring(np.array([r]))[:, 0], [prev[r], nxt[r]])
                assert np.array_equal(idx.ring(np.array([r - n]))[:, 0], [prev[r], nxt[r]])
            assert sorted(idx.rows_of) == sorted(set(ids.tolist()))


# --- the law: one row vs all rows -----------------------------------------------------------


def _state(
    seed: int, n: int, t: float, dt: float, obstacles: bool, adjacency: bool, spread: float
) -> FormationState:
    """n vehicles, about n - 1 within 3 m of row 0, slots and velocities over all regimes."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    pos = u * rng.uniform(0.2, 2.9, (n, 1)) + [0.0, 0.0, -20.0]
    pos[0] = [0.0, 0.0, -20.0]
    ref = np.array([0.5, -0.5, -20.0])
    slot = pos + rng.normal(0.0, spread, (n, 3)) * rng.choice([0.0, 0.01, 1.0], (n, 1))
    ids = rng.permutation(n) + 1 if seed % 2 else np.arange(1, n + 1)
    obs = Obstacles()
    if obstacles:
        obs = Obstacles(
            sphere_centers=np.array([[1.5, 0.0, -20.0], [0.5, -0.5, -21.5]]),
            sphere_radii=np.array([0.5, 0.4]),
            cyl_centers=np.array([[-2.0, 1.0]]),
            cyl_radii=np.array([0.7]),
            cyl_top_down=np.array([-np.inf]),
        )
    return FormationState(
        t=t,
        dt=dt,
        ids=ids,
        pos=pos,
        vel=rng.normal(0.0, 2.0, (n, 3)) * rng.choice([0.0, 0.01, 1.0, 20.0], (n, 1)),
        slot_pos=slot,
        slot_offset=slot - ref,
        ref_pos=ref,
        ref_vel=np.array([1.0, 0.2, 0.0]) * (1.0 + t),
        waypoint=np.array([30.0, 5.0, -20.0]) if seed % 3 else np.array([2.0, 0.0, -20.0]),
        adjacency=rng.uniform(0.0, 1.0, (n, n)) * (rng.uniform(size=(n, n)) < 0.5)
        if adjacency
        else None,
        obstacles=obs,
    )


IAPF_OPTIONS = [
    {},
    {"topology": "all", "max_accel": 30.0},
    {"topology": "none", "avoidance": False},
    {"sal_form": "printed", "repulsion_form": "printed", "target_form": "printed"},
    {"obstacle_form": "printed", "loop_trigger": "printed", "max_speed": 1.0},
    {"eta": 1e4, "leader_mode": "apf"},  # the loop force fires whenever an obstacle is in range
    {"leader_mode": "route", "leader_weight": 0.0, "topology": "all"},
    {"d_safe": 0.05},  # Table 2's: no neighbour in range
]
APF_OPTIONS = [{}, {"avoidance": False}, {"max_speed": 0.5, "obstacle_form": "printed"}]
NEIGHBOURS = [0, 1, 5, 10, 100]


def _compare(make, options: dict, seed: int, n: int, **kw) -> tuple[int, int]:
    """Three ticks (one repeated) of agents asking for their own row, against the same rows
    through the general array path and, with one sub-step a tick, against all rows at once.

    Each agent has its own law, as in flight; with one sub-step the measured velocities are
    the last commands (a perfect vehicle), so every law's memory agrees with the all-rows one. Returns (rows compared with the
    all-rows call, of them equal bit for bit).
    """
    options = {"d_safe": 3.0, **options}  # the neighbours are 0.2 to 2.9 m from row 0
    full = make(options)
    picks = sorted({0, 1 % n, n // 2, n - 1})
    fast = {r: make(options) for r in picks}
    general = {r: make(options) for r in picks}
    for law in general.values():
        law.one_row_path = False
    single_step = kw["dt"] <= full.params.max_dt
    compared = exact = 0
    vel = None
    for tick in range(3):
        s = _state(seed, n, tick * kw["dt"], **kw)
        if vel is not None and single_step:
            s.vel = vel  # else: measured != remembered, so the memory lookup matters
        ref = full.compute(s)
        for r in picks:
            for _ in range(2 if tick == 1 else 1):  # a repeated tick recomputes the same
                out = fast[r].compute(s, who=np.array([r]))
                gen = general[r].compute(s, who=np.array([r]))
            assert np.array_equal(out.velocity, gen.velocity), (tick, r)
            for key in ("slot_pos", "slot_error_m", "leader_pos", "leader_vel", "loop_force"):
                assert np.array_equal(out.info[key], gen.info[key]), key
            if single_step:
                np.testing.assert_allclose(out.velocity[0], ref.velocity[r], rtol=1e-12, atol=1e-12)
                np.testing.assert_allclose(out.info["slot_error_m"][0], ref.info["slot_error_m"][r])
                assert np.array_equal(out.info["slot_pos"][0], ref.info["slot_pos"][r])
                assert np.array_equal(out.info["leader_pos"], ref.info["leader_pos"])
                compared += 1
                exact += int(np.array_equal(out.velocity[0], ref.velocity[r]))
        vel = ref.velocity
    if getattr(full, "loop_activations", 0):
        assert all(a.loop_activations == full.loop_activations for a in fast.values())
    return compared, exact


@pytest.mark.parametrize("options", IAPF_OPTIONS)
@pytest.mark.parametrize("k", NEIGHBOURS)
def test_iapf_own_row_matches_the_general_path(options, k) -> None:
    n = k + 1
    compared = 0
    for seed, (obstacles, adjacency, dt) in enumerate(
        itertools.product((False, True), (False, True), (0.005, 0.02, 0.05))
    ):
        kw = {"dt": dt, "obstacles": obstacles, "adjacency": adjacency, "spread": 0.3 + seed}
        c, e = _compare(ImprovedAPF, options, seed, n, **kw)
        compared += c
        if not adjacency and n < KDTREE_MIN:
            assert e == c, kw  # the same operations in the same order: the same bits
    assert compared == 4 * 3 * len({0, 1 % n, n // 2, n - 1})


@pytest.mark.parametrize("options", APF_OPTIONS)
@pytest.mark.parametrize("k", NEIGHBOURS)
def test_apf_own_row_matches_the_general_path(options, k) -> None:
    n = k + 1
    for seed, obstacles in enumerate((False, True, True)):
        kw = {"dt": 0.005, "obstacles": obstacles, "adjacency": False, "spread": 1.0 + seed}
        c, e = _compare(TraditionalAPF, options, seed, n, **kw)
        assert c == 3 * len({0, 1 % n, n // 2, n - 1})
        if n < KDTREE_MIN:
            assert e == c


@pytest.mark.parametrize("topology", ["ring", "none"])
def test_own_row_tick_is_the_path_taken(monkeypatch, topology) -> None:
    """The comparisons above do test the float tick: an own row without adjacency takes it."""
    calls = []
    tick = ImprovedAPF._own_row_tick
    monkeypatch.setattr(
        ImprovedAPF, "_own_row_tick", lambda self, *a: calls.append(1) or tick(self, *a)
    )
    law = ImprovedAPF({"topology": topology})
    s = _state(1, 11, 0.0, 0.02, obstacles=True, adjacency=False, spread=0.3)
    law.compute(s, who=np.array([3]))
    assert calls == [1]
    law.one_row_path = False
    law.compute(s, who=np.array([3]))
    ImprovedAPF({"topology": topology}).compute(s)  # all rows
    assert calls == [1]


@pytest.mark.parametrize("dt", [0.02, 0.05])
def test_a_neighbour_reached_within_the_tick_is_repelled(dt) -> None:
    """The rows searched in the sub-steps are those within d_safe plus the row's travel:
    a neighbour the row only reaches in a later sub-step counts, as in the general path."""
    d_safe = 0.5
    pos = np.array([[0.0, 0.0, -20.0], [d_safe + 0.4 * 12.0 * dt, 0.0, -20.0], [0, 3.0, -20]])
    s = FormationState(
        t=0.0,
        dt=dt,
        ids=np.array([1, 2, 3]),
        pos=pos,
        vel=np.array([[12.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
        slot_pos=pos.copy(),
        slot_offset=pos - pos[2],
        ref_pos=pos[2],
        ref_vel=np.zeros(3),
        waypoint=None,
        obstacles=Obstacles(),
    )
    params = {"d_safe": d_safe, "k2": 1e3, "alpha5": 0.01, "max_speed": 30.0}  # keeps moving
    out = {}
    for fast in (True, False):
        law = ImprovedAPF(params)
        law.one_row_path = fast
        out[fast] = law.compute(s, who=np.array([0])).velocity
    assert np.array_equal(out[True], out[False])
    far = s.pos.copy()
    far[1, 0] += 10.0  # out of reach for the whole tick
    s_far = FormationState(
        **{**vars(s), "pos": far, "slot_pos": s.slot_pos + [[0, 0, 0], [10, 0, 0], [0, 0, 0]]}
    )
    alone = ImprovedAPF(params).compute(s_far, who=np.array([0])).velocity
    assert not np.array_equal(out[True], alone)  # the neighbour's repulsion did act
    assert np.linalg.norm(pos[1] - pos[0]) > d_safe  # only reached within the tick


def test_the_sweep_reaches_every_regime() -> None:
    """The states above do cover the branches: repulsion, obstacles, caps, loop force, sal."""
    law = ImprovedAPF({"eta": 1e4, "max_speed": 1.0, "max_accel": 30.0})
    s = _state(3, 11, 0.0, 0.05, obstacles=True, adjacency=False, spread=0.3)
    out = law.compute(s, who=np.array([0]))
    assert law.loop_activations > 0  # the loop force fired
    assert np.isclose(np.linalg.norm(out.velocity[0]), 1.0)  # the speed cap bit
    x = s.pos - (s.slot_pos - s.ref_pos)
    e_x = x - law.leader_state(s).x
    assert (e_x * e_x > 0.01).any() and (e_x * e_x <= 0.01).any()  # both sal pieces
    d = np.linalg.norm(s.pos[1:] - s.pos[0], axis=1)
    assert (d < 3.0).sum() == 10  # ten neighbours within a d_safe of 3 m
    dist, _, _ = s.obstacles.nearest(s.pos[:1])
    assert (dist < 2.0).any()  # an obstacle within d_o of row 0
    wide = ImprovedAPF({"d_safe": 3.0}).compute(s, who=np.array([0])).velocity
    table2 = ImprovedAPF({"d_safe": 0.05}).compute(s, who=np.array([0])).velocity
    assert not np.allclose(wide, table2)  # repulsion acts on the row at d_safe = 3 m


@pytest.mark.parametrize("remembered", [1, 3, 12])
def test_velocity_memory_lookup_by_id(remembered) -> None:
    """Few remembered ids (an agent) look up their rows; many walk the rows: same result."""
    rng = np.random.default_rng(remembered)
    law = ImprovedAPF()
    ids = rng.permutation(12) + 5
    t = 1.0
    for vid in ids[:remembered]:
        t_m = rng.choice([0.5, 1.0, 2.0])  # earlier: after; same tick: before; later: measured
        law._mem[int(vid)] = (t_m, rng.normal(size=3), rng.normal(size=3))
    s = _state(0, 12, t, 0.005, obstacles=False, adjacency=False, spread=1.0)
    s.ids = ids
    got = law._velocities(s)
    for r, vid in enumerate(ids):
        m = law._mem.get(int(vid))
        want = s.vel[r] if m is None else {m[0] < t: m[2], m[0] == t: m[1]}.get(True, s.vel[r])
        assert np.array_equal(got[r], want), (r, m)
    assert not np.array_equal(got, s.vel)
