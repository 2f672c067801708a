"""VGR's scalar one-row path (an agent's own row) against the vectorised code on that row.

A seeded sweep over neighbour counts (0, 1, 5, 10, 100, some out of range), obstacles on/off
and every option/regime of the law, flown over several ticks so that track rates, latched
conflicts (taken, held, released), the held vertical offset and morphing all occur. The
reference is the same law with ``scalar_paths`` off and ``vgr_risk.SCALAR_PAIRS = 0``, so its
row goes through the vectorised route, risk and command formulas, including the memory.
"""

from __future__ import annotations

import copy
import math
from collections import Counter

import numpy as np
import pytest

from companion.guidance import FormationState, make_law, vgr_one_row, vgr_risk
from companion.guidance.base import Obstacles

TICKS = 6
DT = 0.5  # s between ticks (vehicles move ~85 m: conflicts start and end within a run)

OPTIONS = {
    "default": {},
    "printed_route": {"route_form": "printed", "route_direction": "printed"},
    "printed_slot": {"slot_form": "printed"},
    "switch": {"blend": "switch"},
    "printed_rate": {"climb_law": "printed_rate"},
    "leader_ff": {
        "speed_feedforward": "leader",
        "turn_feedforward": False,
        "cross_track_sat": 0.0,
        "leader_speed": 170.0,
    },  # fmt: skip
    "own_miss": {"risk_time": "own", "avoid_side_rule": "miss", "miss_radius": 900.0},
    "align_unlatched": {"avoid_side_rule": "align", "latch_decisions": False, "avoid_vsep": 0.0},
    "no_avoidance": {"avoidance": False},
    "no_protect": {"protect_radius": 0.0, "collision_avoidance": True},
}


def make_state(
    seed: int, n: int, t: float = 0.0, *, obstacles: bool = False, spread: float = 1500.0
) -> FormationState:
    """n vehicles ~170 m/s, heading ~north, within ~3 km (some beyond the 2.5 km risk range);
    a few pairs placed inside the protected zone or head-on so that conflicts happen. Every
    third seed is steady formation flight instead: nearly parallel tracks, small risks only."""
    rng = np.random.default_rng(seed)
    steady = seed % 3 == 1
    pos = np.column_stack([rng.uniform(-spread, spread, (2, n)).T, rng.uniform(-3300, -2700, n)])
    heading = rng.normal(0.0, 0.02 if steady else 0.6, n)
    speed = rng.uniform(165.0, 175.0, n) if steady else rng.uniform(130.0, 240.0, n)
    vel = np.column_stack([speed * np.cos(heading), speed * np.sin(heading), rng.normal(0, 4, n)])
    if n >= 4 and not steady:
        pos[2] = pos[1] + [60.0, 90.0, 30.0]  # inside 150 m of row 1
        pos[3] = pos[1] + [1800.0, 200.0, 0.0]  # head-on with row 1
        vel[3] = -vel[1] + [0.0, 15.0, 0.0]
    slot = pos + rng.normal(0.0, 400.0, (n, 3))
    slot[:, 2] = pos[:, 2] + rng.normal(0.0, 60.0, n)
    leader = int(rng.integers(-1, min(n, 3)))
    ref = pos[max(leader, 0)].copy()
    obs = Obstacles()
    if obstacles:
        ahead = ref + 3000.0 * np.array([math.cos(heading[0]), math.sin(heading[0]), 0.0])
        obs = Obstacles(
            cyl_centers=ahead[None, :2] + rng.normal(0, 200, (1, 2)),
            cyl_radii=np.array([400.0]),
            cyl_top_down=np.array([-np.inf]),
        )
    return FormationState(
        t=t,
        dt=DT,
        ids=np.arange(1, n + 1) * 3,
        pos=pos,
        vel=vel,
        slot_pos=slot,
        slot_offset=rng.normal(0.0, 500.0, (n, 3)) * [1.0, 1.0, 0.05],
        leader=leader,
        ref_pos=ref,
        ref_vel=vel[max(leader, 0)].copy(),
        ref_yaw=float(heading[max(leader, 0)]),
        waypoint=None if seed % 5 == 4 else ref + rng.normal(0.0, 4000.0, 3),
        priority=None if seed % 2 else rng.integers(0, 3, n).astype(float),
        health=None if seed % 3 == 2 else rng.uniform(0.2, 1.0, n),
        obstacles=obs,
        airframe="fixed_wing" if seed % 2 else "multicopter",
        max_speed=200.0,
    )


def advance(state: FormationState, rng: np.random.Generator) -> FormationState:
    """The next tick: everyone moves on and turns/accelerates a little."""
    s = copy.copy(state)
    s.t = state.t + DT
    s.pos = state.pos + DT * state.vel
    turn = rng.normal(0.0, 0.08, state.n)
    c, sn = np.cos(turn), np.sin(turn)
    vx, vy, vz = state.vel.T
    v = np.column_stack([c * vx - sn * vy, sn * vx + c * vy, vz])
    s.vel = v * rng.uniform(0.97, 1.03, (state.n, 1))
    s.ref_pos = state.ref_pos + DT * state.ref_vel
    s.ref_yaw = state.ref_yaw + float(turn[0])
    s.slot_pos = state.slot_pos + DT * state.vel
    return s


def reference_law(options: dict):
    law = make_law("vgr", options)
    law.scalar_paths = False  # the vectorised path, also for one row
    return law


def assert_same(fast, ref, label: str) -> None:
    assert fast.velocity.shape == ref.velocity.shape == (1, 3), label
    assert np.allclose(fast.velocity, ref.velocity, rtol=1e-12, atol=1e-12), label
    assert fast.info.keys() == ref.info.keys(), label
    for key, a in fast.info.items():
        b = ref.info[key]
        assert a.shape == b.shape and a.dtype == b.dtype, (label, key)
        if a.dtype == bool:
            assert np.array_equal(a, b), (label, key)
        else:
            assert np.allclose(a, b, rtol=1e-12, atol=0.0, equal_nan=True), (label, key)


def assert_same_memory(fast, ref, label: str) -> None:
    for key in ("code", "avoider", "side", "vs"):
        assert np.array_equal(fast._conflicts[key], ref._conflicts[key]), (label, key)
    for key in ("id", "t", "track", "rate"):
        assert np.allclose(fast._track[key], ref._track[key], rtol=1e-12, atol=1e-15), label
    assert fast._dk == ref._dk, label
    assert (fast._leader_wp is None) == (ref._leader_wp is None), label
    if fast._leader_wp is not None:
        for a, b in zip(fast._leader_wp, ref._leader_wp, strict=True):
            assert np.array_equal(a, b), label


def fly(
    options: dict, seed: int, n: int, rows: list[int], obstacles: bool, seen: Counter,
    spread: float = 1500.0,
) -> None:  # fmt: skip
    """Both paths, row by row, over TICKS ticks; counts which regimes occurred in ``seen``."""
    state = make_state(seed, n, obstacles=obstacles, spread=spread)
    rng = np.random.default_rng(seed + 1000)
    laws = {r: (make_law("vgr", options), reference_law(options)) for r in rows}
    for tick in range(TICKS):
        for r, (fast, ref) in laws.items():
            label = f"{options} seed={seed} n={n} row={r} tick={tick}"
            held = len(fast._conflicts["code"])
            a = fast.compute(state, who=np.array([r]))
            b = ref.compute(state, who=np.array([r]))
            assert_same(a, b, label)
            assert_same_memory(fast, ref, label)
            seen["rows"] += 1
            seen["avoiding"] += int(a.info["avoiding"][0])
            seen["latched"] += int(len(fast._conflicts["code"]) > 0)
            seen["released"] += int(len(fast._conflicts["code"]) < held)
            seen["risk"] += int(a.info["risk_max"][0] > 0)
            seen["small_risk"] += int(0 < a.info["risk_max"][0] < fast._live_risk and not held)
            seen["morphed"] += int(a.info["morphed"][0])
            seen["leader"] += int(r == state.leader)
            in_range = np.count_nonzero(np.linalg.norm(state.pos - state.pos[r], axis=1) < 2500)
            seen["pairs"] = max(seen["pairs"], in_range - 1)
            seen["few_pairs_many_rows"] += int(n > vgr_one_row.LIST_SEARCH and in_range - 1 <= 24)
        state = advance(state, rng)


@pytest.fixture
def vectorised_risk(monkeypatch):
    """The reference's collision_risk takes the vectorised form for any number of pairs
    (the one-row path keeps its own threshold, bound when vgr_one_row was imported)."""
    monkeypatch.setattr(vgr_risk, "SCALAR_PAIRS", 0)
    assert vgr_one_row.SCALAR_PAIRS == 24


@pytest.mark.parametrize("name", sorted(OPTIONS))
def test_one_row_matches_the_vectorised_path_over_ticks(name, vectorised_risk):
    seen: Counter = Counter()
    for seed in range(6):
        for n in (1, 2, 6, 11):  # 0, 1, 5, 10 neighbours
            fly(OPTIONS[name], seed, n, sorted({0, 1, n - 1} & set(range(n))), False, seen)
    assert seen["rows"] > 100
    if OPTIONS[name].get("avoidance", True):
        # the sweep really went through the conflict branches, not only steady flight
        assert seen["risk"] > 20 and seen["avoiding"] > 5 and seen["leader"] > 5
        assert seen["small_risk"] > 5  # steady flight: risks below the threshold
        if OPTIONS[name].get("latch_decisions", True):
            assert seen["latched"] > 5 and seen["released"] > 0
    else:
        assert seen["risk"] == 0 and seen["avoiding"] == 0


@pytest.mark.parametrize("name", ["default", "switch", "own_miss", "printed_rate"])
def test_one_row_matches_with_100_neighbours(name, vectorised_risk):
    # more than SCALAR_PAIRS pairs: the one-row path's vectorised risk branch
    seen: Counter = Counter()
    for seed in range(2):
        fly(OPTIONS[name], seed, 101, [0, 1, 2, 57], False, seen)
    assert seen["risk"] > 10 and seen["avoiding"] > 0 and seen["pairs"] > 24


@pytest.mark.parametrize("name", ["default", "own_miss", "printed_slot"])
def test_one_row_matches_in_a_sparse_fleet_of_40(name, vectorised_risk):
    # more rows than LIST_SEARCH (numpy neighbour search), few pairs (scalar risk loop)
    seen: Counter = Counter()
    for seed in range(3):
        fly(OPTIONS[name], seed, 40, [0, 1, 2, 39], False, seen, spread=5000.0)
    assert seen["few_pairs_many_rows"] > 20 and seen["risk"] > 5


@pytest.mark.parametrize("name", ["default", "printed_slot"])
def test_one_row_matches_with_obstacles_and_morphing(name, vectorised_risk):
    seen: Counter = Counter()
    for seed in range(3):
        fly(OPTIONS[name], seed, 6, [0, 2, 5], True, seen)
    assert seen["morphed"] > 0  # some slot was moved around the obstacle


@pytest.mark.parametrize("seed", range(6))
def test_one_row_matches_the_all_rows_call_on_a_first_tick(seed):
    # without memory (first tick) the agent's own row is the fleet computation's row
    s = make_state(seed, 11)
    full = make_law("vgr").compute(s)
    for r in range(s.n):
        out = make_law("vgr").compute(s, who=np.array([r]))
        assert np.allclose(out.velocity[0], full.velocity[r], rtol=1e-12, atol=1e-9)
        for key in ("u_psi", "risk_max", "avoiding", "d_k", "slot", "d_avoid"):
            a, b = out.info[key][0], full.info[key][r]
            assert np.allclose(a, b, rtol=1e-12, atol=1e-12, equal_nan=True), (r, key)


def test_every_spelling_of_one_row_takes_the_same_path():
    s = make_state(3, 11)
    ref = reference_law({}).compute(s, who=np.array([4]))
    for who in (np.array([4]), np.array([4], dtype=np.int32), [4], 4, np.arange(11) == 4):
        law = make_law("vgr")
        assert law._single_row(s, who) == 4
        out = law.compute(s, who=who)
        assert np.allclose(out.velocity, ref.velocity, rtol=1e-12, atol=1e-9), who
    # several rows, or none, are not the one-row case
    law = make_law("vgr")
    assert law._single_row(s, np.array([1, 2])) is None
    assert law._single_row(s, None) is None
    assert law._single_row(s, np.array([], dtype=int)) is None


# --- live conflicts on the one-row path (vgr_conflict_row) --------------------------------


def conflict_state(
    seed: int, n_conflicts: int, n_neigh: int = 10, *, twin: bool = False
) -> FormationState:
    """Row 0 with ``n_neigh`` neighbours in risk range, ``n_conflicts`` of them on collision
    courses (head-on, crossing from either side, converging or overtaking; 5-14 s to go,
    passing up to ~110 m above or below; all starting within the risk range), the rest in
    loose formation (low risk).

    ``twin``: one head-on conflict with the same speed, no health and no priorities, so on a
    first tick (no track rates yet) both fuzzy values tie and the hierarchy decides."""
    rng = np.random.default_rng(seed)
    n = n_neigh + 1
    h0 = rng.uniform(-math.pi, math.pi)
    s0 = rng.uniform(150.0, 200.0)
    pos = np.zeros((n, 3))
    pos[0, 2] = -3000.0
    vel = np.zeros((n, 3))
    vel[0] = [s0 * math.cos(h0), s0 * math.sin(h0), 0.0 if twin else rng.normal(0, 2)]
    k = n_neigh - n_conflicts  # formation neighbours: rows 1..k
    ang, rad = rng.uniform(-math.pi, math.pi, k), rng.uniform(500.0, 2300.0, k)
    pos[1 : k + 1] = pos[0] + np.column_stack([rad * np.cos(ang), rad * np.sin(ang),
                                               rng.normal(0, 50, k)])  # fmt: skip
    vel[1 : k + 1] = vel[0] + rng.normal(0.0, 2.0, (k, 3))
    for c in range(k + 1, n):
        t_go = rng.uniform(5.0, 14.0)
        if twin:
            turn, speed = math.pi, s0
        else:
            turn = rng.choice([math.pi, math.pi / 2, -math.pi / 2, 2.4, -2.4, 0.9, -0.9, 0.3])
            speed = rng.uniform(140.0, 210.0)
        h = h0 + turn
        vel[c] = [speed * math.cos(h), speed * math.sin(h), 0.0 if twin else rng.normal(0, 3)]
        t_go = min(t_go, 2300.0 / np.linalg.norm(vel[c] - vel[0]))  # start within risk range
        meet = pos[0] + vel[0] * t_go + [*rng.normal(0.0, 40.0, 2), 0.0]
        pos[c] = meet - vel[c] * t_go
        pos[c, 2] = pos[0, 2] + (0.0 if twin else rng.uniform(-110.0, 110.0))
    slot = pos + rng.normal(0.0, 400.0, (n, 3)) * [1.0, 1.0, 0.1]
    leader = -1 if twin else int(rng.choice([-1, 1, n - 1]))
    ref = pos[max(leader, 0)].copy()
    return FormationState(
        t=0.0,
        dt=DT,
        ids=np.arange(1, n + 1) * 3 + 1,
        pos=pos,
        vel=vel,
        slot_pos=slot,
        slot_offset=slot - ref,
        leader=leader,
        ref_pos=ref,
        ref_vel=vel[max(leader, 0)].copy(),
        ref_yaw=h0,
        waypoint=ref + 4000.0 * np.array([math.cos(h0), math.sin(h0), 0.0]),
        priority=None if twin or seed % 2 else rng.integers(0, 2, n).astype(float),
        health=None if twin or seed % 3 == 2 else rng.uniform(0.2, 1.0, n),
        airframe="fixed_wing",
        max_speed=250.0,
    )


CONFLICT_OPTIONS = {
    "default": {},  # slot side rule, table priority, latched, vertical offset held
    "inverted": {"priority_rule": "inverted"},
    "align": {"avoid_side_rule": "align"},
    "miss_own": {"avoid_side_rule": "miss", "risk_time": "own"},
    "no_vsep": {"avoid_vsep": 0.0, "tie_tolerance": 0.0},
    "unlatched": {"latch_decisions": False},
    "wide_tie": {"tie_tolerance": 0.3, "risk_full": 5.0},
}
CONFLICT_TICKS = 14  # 7 s: most conflicts are decided, held and released within a run


def live_pairs(law, state: FormationState, row: int) -> int:
    """How many of the row's pairs are live (U above the latch's release level)."""
    p = law.params
    others = np.flatnonzero(np.linalg.norm(state.pos - state.pos[row], axis=1) < p.risk_range)
    others = others[others != row]
    u, _ = vgr_risk.collision_risk(
        state.pos[[row] * len(others)], state.vel[[row] * len(others)], state.pos[others],
        state.vel[others], p.k_t, p.k_tij, p.k_d, p.risk_time, p.sin_parallel,
        p.parallel_miss, p.protect_radius, p.miss_radius,
    )  # fmt: skip
    return int(np.count_nonzero(u > law._live_risk))


def fly_conflicts(options: dict, state: FormationState, seed: int, seen: Counter) -> None:
    """Both paths for row 0 and each conflicting row (each an agent with its own law) over
    CONFLICT_TICKS ticks; outputs and memory compared every tick, regimes counted."""
    rng = np.random.default_rng(seed + 7)
    rows = [0, *range(state.n - 2, state.n)]
    laws = {r: (make_law("vgr", options), reference_law(options)) for r in rows}
    for tick in range(CONFLICT_TICKS):
        for r, (fast, ref) in laws.items():
            label = f"{options} seed={seed} row={r} tick={tick}"
            before = set(fast._conflicts["code"].tolist())
            calls = seen["resolve_row"]
            a = fast.compute(state, who=np.array([r]))
            b = ref.compute(state, who=np.array([r]))
            assert_same(a, b, label)
            assert_same_memory(fast, ref, label)
            after = set(fast._conflicts["code"].tolist())
            live = a.info["risk_max"][0] > fast._live_risk
            # every live tick of the agent went through the scalar conflict path
            assert seen["resolve_row"] - calls == int(live), label
            seen["ticks"] += 1
            seen["live"] += int(live)
            seen["decided"] += int(bool(after - before))
            seen["held"] += int(live and bool(before) and before <= after and after == before)
            seen["released"] += int(bool(before - after))
            seen["avoiding"] += int(a.info["avoiding"][0])
            seen["gives_way_to_us"] += int(live and not a.info["avoiding"][0])
            n_live = live_pairs(fast, state, r) if live else 0
            seen["several"] += int(n_live >= 2)
            own_id = int(state.ids[r])
            mem = fast._conflicts
            mine = mem["avoider"] == own_id
            for key in ("side", "vs"):
                for sign in (-1.0, 1.0):
                    seen[f"{key}{sign:+.0f}"] += int(np.any(mem[key][mine] == sign))
            if live and state.health is not None and len(after - before):
                seen["health_differs"] += 1
        state = advance(state, rng)


@pytest.fixture
def count_resolve_row(monkeypatch):
    """Counts the one-row path's calls of vgr_conflict_row.resolve_row (the fast path)."""
    seen: Counter = Counter()
    real = vgr_one_row.resolve_row

    def counted(*args, **kwargs):
        seen["resolve_row"] += 1
        return real(*args, **kwargs)

    monkeypatch.setattr(vgr_one_row, "resolve_row", counted)
    return seen


@pytest.mark.parametrize("name", sorted(CONFLICT_OPTIONS))
def test_live_conflicts_on_the_one_row_path_match_the_vectorised_path(
    name, vectorised_risk, count_resolve_row
):
    seen = count_resolve_row
    options = CONFLICT_OPTIONS[name]
    for seed in range(8):
        for n_conflicts in (1, 2, 3):
            fly_conflicts(options, conflict_state(seed, n_conflicts), seed, seen)
    assert seen["live"] > 100 and seen["avoiding"] > 20 and seen["gives_way_to_us"] > 20
    assert seen["several"] > 20  # two or three live conflicts at once
    assert seen["resolve_row"] == seen["live"]
    if options.get("latch_decisions", True):
        assert seen["decided"] > 20 and seen["held"] > 50 and seen["released"] > 5
        assert seen["health_differs"] > 5
        # both turn directions and both vertical sides were decided (and held)
        assert min(seen["side-1"], seen["side+1"], seen["vs-1"], seen["vs+1"]) > 5, seen
    else:
        assert seen["decided"] == seen["held"] == 0  # nothing remembered


@pytest.mark.parametrize("seed", range(4))
def test_a_fuzzy_tie_on_the_one_row_path_goes_by_the_hierarchy(seed, vectorised_risk):
    # identical twins head-on on a first tick (no track rates): equal fuzzy values, so the
    # lower in the hierarchy (default: the higher id, no leader here) avoids; both agents
    # must agree, and the one-row path must match the vectorised one
    state = conflict_state(seed, 1, n_neigh=1, twin=True)
    other = state.n - 1
    for r in (0, other):
        fast, ref = make_law("vgr"), reference_law({})
        a, b = fast.compute(state, who=np.array([r])), ref.compute(state, who=np.array([r]))
        assert_same(a, b, f"seed={seed} row={r}")
        assert_same_memory(fast, ref, f"seed={seed} row={r}")
        assert a.info["risk_max"][0] > fast.params.risk_threshold
        assert fast._conflicts["avoider"].tolist() == [int(state.ids[other])]
        assert bool(a.info["avoiding"][0]) == (r == other)
