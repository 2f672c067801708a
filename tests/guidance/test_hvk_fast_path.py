"""hvk traffic rules: the vectorised resolver equals the pair-by-pair loop it replaced, and the
one-agent path (only pairs touching ``who``) equals the full one, at any fleet size."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from companion.guidance import FormationState, Obstacles, make_law
from companion.guidance import hvk_rules as rules
from companion.guidance.hvk_graph import Threats
from companion.guidance.hvk_rules import (
    HEAD_ON_COS,
    OVERTAKE_COS,
    Resolution,
    RuleSettings,
    resolve_conflicts,
)
from companion.guidance.neighbours import KDTREE_MIN, pairs_naive

SETTINGS = RuleSettings(radius=1000.0, horizon=30.0, climb_speed=15.0, v_min=160.0)


def _encounters(seed: int, n: int) -> tuple[np.ndarray, ...]:
    """A crowded random airspace with head-on, overtaking and crossing pairs planted."""
    rng = np.random.default_rng(seed)
    span = 1500.0 * max(1.0, (n / 12) ** 0.5)
    pos = rng.uniform(-span, span, (n, 3))
    vel = np.column_stack([rng.normal(170.0, 40.0, n), rng.normal(0.0, 90.0, n), np.zeros(n)])
    if n >= 6:
        pos[1] = pos[0] + [300.0, 50.0, 10.0]
        vel[1] = -vel[0]  # head-on
        vel[2] = 1.1 * vel[3]  # overtaking
        pos[2] = pos[3] - 0.5 * vel[3]
        vel[5] = [0.0, 0.0, 0.0]  # a hovering one: no right side
    ids = rng.permutation(np.arange(1, n + 1))
    prio = rng.integers(0, 3, n).astype(float)  # ties: right of way by id
    return pos, vel, ids, prio


def _threats(seed: int, pos: np.ndarray) -> Threats:
    rng = np.random.default_rng(seed + 100)
    k = rng.integers(1, 6)
    centres = pos[rng.integers(0, len(pos), k), :2] + rng.normal(0.0, 800.0, (k, 2))
    return Threats.circles(np.column_stack([centres, rng.uniform(200.0, 900.0, k)]))


def _same(a: Resolution, b: Resolution, rows) -> None:
    rows = list(rows)
    assert np.allclose(a.dv[rows], b.dv[rows], rtol=1e-12, atol=1e-9)
    assert np.array_equal(a.speed_cap[rows], b.speed_cap[rows])
    assert [a.rule[i] for i in rows] == [b.rule[i] for i in rows]


@pytest.fixture(params=["one-by-one", "vectorised"])
def path(request, monkeypatch):
    """Run the resolver's Python-loop path or its masked-array path for every pair count."""
    monkeypatch.setattr(rules, "SCALAR_MAX", 10**9 if request.param == "one-by-one" else -1)
    return request.param


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("n", [2, 6, 12, 40])
@pytest.mark.parametrize("with_threats", [False, True])
def test_resolver_equals_the_pair_loop(seed, n, with_threats, path):
    pos, vel, ids, prio = _encounters(seed, n)
    threats = _threats(seed, pos) if with_threats else None
    ref = _loop_reference(pos, vel, ids, prio, SETTINGS, threats)
    new = resolve_conflicts(pos, vel, ids, prio, SETTINGS, threats)
    _same(new, ref, range(n))


def test_the_sweep_exercises_every_rule_on_every_row_alone(path):
    seen: set[str] = set()
    for seed in range(12):
        for n in (6, 12, 40):
            pos, vel, ids, prio = _encounters(seed, n)
            for threats in (None, _threats(seed, pos)):
                full = resolve_conflicts(pos, vel, ids, prio, SETTINGS, threats)
                for i in range(n):  # each agent alone (the one-row paths) agrees with the fleet
                    own = resolve_conflicts(pos, vel, ids, prio, SETTINGS, threats, np.array([i]))
                    _same(own, full, [i])
                    seen |= {x for x in own.rule[i].split("+") if x}
    assert seen == {"right-side", "above", "hold-level", "yield"}


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("n", [12, KDTREE_MIN + 24])
def test_rules_for_who_match_the_all_pairs_resolution(seed, n, path):
    pos, vel, ids, prio = _encounters(seed, n)
    threats = _threats(seed, pos)
    full = resolve_conflicts(pos, vel, ids, prio, SETTINGS, threats)
    assert any(full.rule)  # the rules acted
    for who in ([0], [1], [7], [2, 3], [5, 0, 11]):
        part = resolve_conflicts(pos, vel, ids, prio, SETTINGS, threats, who=np.array(who))
        _same(part, full, who)


# --- the oracle: the first, pair-by-pair implementation, kept verbatim in logic ----------------


def _loop_reference(
    pos: np.ndarray,
    vel: np.ndarray,
    ids: np.ndarray,
    priority: np.ndarray,
    settings: RuleSettings,
    threats: Threats | None = None,
) -> Resolution:
    """The rules pair by pair in a Python loop, as first written (the oracle)."""
    pos = np.asarray(pos, dtype=float)
    vel = np.asarray(vel, dtype=float)
    n = len(pos)
    dv = np.zeros((n, 3))
    cap = np.full(n, np.inf)
    rule = [""] * n
    if n < 2:
        return Resolution(dv, cap, rule)
    reach = settings.radius + settings.horizon * 2.0 * float(np.max(np.linalg.norm(vel, axis=1)))
    pairs = pairs_naive(pos, reach)
    keep = pairs.i < pairs.j  # one entry per unordered pair, row-major
    ii, jj = pairs.i[keep], pairs.j[keep]
    if len(ii) == 0:
        return Resolution(dv, cap, rule)
    r = pos[jj] - pos[ii]
    v = vel[jj] - vel[ii]
    vv = np.maximum((v * v).sum(1), 1e-12)
    t_cpa = np.clip(-(r * v).sum(1) / vv, 0.0, settings.horizon)
    miss = np.linalg.norm(r + v * t_cpa[:, None], axis=1)
    now = np.linalg.norm(r, axis=1)
    conflict = (miss < settings.radius) | (now < settings.radius)
    speed_i = np.linalg.norm(vel[ii], axis=1)
    speed_j = np.linalg.norm(vel[jj], axis=1)
    cos = (vel[ii] * vel[jj]).sum(1) / np.maximum(speed_i * speed_j, 1e-12)
    prio = np.asarray(priority, dtype=float)
    # the closer the predicted miss, the harder the turn (1x .. 3x right_fraction)
    urgency = np.clip(1.0 - np.minimum(miss, now) / settings.radius, 0.0, 1.0)
    for a, b, c, rel, closing, u in zip(
        ii[conflict],
        jj[conflict],
        cos[conflict],
        r[conflict],
        v[conflict],
        urgency[conflict],
        strict=True,
    ):
        a, b = int(a), int(b)
        first, second = (a, b) if _has_way(a, b, prio, ids) else (b, a)
        if c <= HEAD_ON_COS:
            blocked = [_right_blocked(x, pos, vel, threats, settings) for x in (a, b)]
            if not any(blocked):
                for x in (a, b):
                    dv[x] += _right_of(vel[x]) * settings.right_fraction * (1.0 + 2.0 * u)
                    rule[x] = _add(rule[x], "right-side")
                continue
            # no room on the right: above-passing by priority (the right-of-way one climbs)
            dv[first, 2] -= settings.climb_speed
            rule[first] = _add(rule[first], "above")
            rule[second] = _add(rule[second], "hold-level")
        elif c >= OVERTAKE_COS:
            # the one behind (relative position against its velocity) overtakes from above
            behind = a if float(rel @ vel[a]) > 0 else b
            if float(closing @ rel) < 0 or np.linalg.norm(rel) < settings.radius:
                dv[behind, 2] -= settings.climb_speed
                rule[behind] = _add(rule[behind], "above")
        else:
            # crossing / merging: right of way passes first and above, the other yields
            dv[first, 2] -= settings.climb_speed
            rule[first] = _add(rule[first], "above")
            cap[second] = min(cap[second], settings.v_min)
            rule[second] = _add(rule[second], "yield")
    return Resolution(dv, cap, rule)


def _has_way(a: int, b: int, prio: np.ndarray, ids: np.ndarray) -> bool:
    """True if row a has right of way over row b: higher priority, then lower id."""
    if prio[a] != prio[b]:
        return bool(prio[a] > prio[b])
    return bool(ids[a] < ids[b])


def _right_of(v: np.ndarray) -> np.ndarray:
    """Unit vector to the right of the horizontal velocity (NED: right of north is east)."""
    h = np.array([-v[1], v[0], 0.0])
    n = np.linalg.norm(h)
    return h / n * np.linalg.norm(v[:2]) if n > 1e-9 else h


def _right_blocked(
    x: int, pos: np.ndarray, vel: np.ndarray, threats: Threats | None, s: RuleSettings
) -> bool:
    if threats is None or len(threats) == 0:
        return False
    side = _right_of(vel[x])
    nrm = np.linalg.norm(side)
    if nrm < 1e-9:
        return False
    probe = pos[x, :2] + side[:2] / nrm * s.right_clearance
    return bool(np.any(threats.segment_clearance(pos[x, :2], probe)[0] < 0.0))


def _add(label: str, what: str) -> str:
    return what if not label else (label if what in label.split("+") else f"{label}+{what}")


# --- the law: an agent's own row equals that row of the fleet-wide compute -------------------


def _fleet(seed: int):
    """Four small fixed-wings crossing a field with two threats, goals close enough to arrive."""
    rng = np.random.default_rng(seed)
    starts = np.array([[0, 0, -100.0], [0, 3000, -110.0], [-1500, 1500, -90.0], [200, 200, -100]])
    goals = np.array([[0, 3000, -100.0], [0, 0, -100.0], [1500, 1500, -100.0], [2200, 1800, -95]])
    starts[:, :2] += rng.normal(0.0, 60.0, (4, 2))
    obstacles = Obstacles(
        cyl_centers=np.array([[700.0, 1500.0], [-600.0, 600.0]]) + rng.normal(0.0, 50.0, (2, 2)),
        cyl_radii=np.array([250.0, 200.0]),
        cyl_top_down=np.full(2, -np.inf),
    )
    law = make_law(
        "hvk",
        {
            "v_min": 15.0,
            "v_max": 30.0,
            "n_max": 2.0,
            "conflict_radius": 200.0,
            "conflict_horizon": 20.0,
            "climb_speed": 3.0,
            "min_separation": 0.0,
            "lookahead_time": 3.0,
            "time_keeping": bool(seed % 2),
        },
    )

    def state(t: float, pos: np.ndarray, vel: np.ndarray) -> FormationState:
        return FormationState(
            t=t,
            dt=0.1,
            ids=np.array([3, 1, 4, 2]),
            pos=pos,
            vel=vel,
            slot_pos=pos,
            slot_offset=np.zeros((4, 3)),
            goal=goals,
            obstacles=obstacles,
            priority=np.array([1.0, 2.0, 1.0, 1.0]),
        )

    return law, starts, state


@pytest.mark.parametrize("seed", range(4))
def test_own_row_fast_path_equals_the_general_path(seed, monkeypatch):
    """Closed loop: each agent's float path vs the array path (rules by masks) for its row."""
    from sitl_mock.dynamics import FixedWingModel, KinematicState

    fleet_law, starts, state = _fleet(seed)
    vel0 = np.tile([0.0, 20.0, 0.0], (4, 1))
    st_ = KinematicState.create(starts, vel0, np.full(4, math.pi / 2))
    fleet_law.make_plan(state(0.0, st_.pos, st_.vel))
    fast = [copy.deepcopy(fleet_law) for _ in range(4)]  # one planner per agent, same plan
    slow = [copy.deepcopy(fleet_law) for _ in range(4)]
    for law in slow:
        law.one_row_path = False
    model = FixedWingModel(v_min=15.0, v_max=30.0)
    rules_seen: set[str] = set()
    arrivals = 0
    for k in range(2000):
        fs = state(k * 0.1, st_.pos, st_.vel)
        fleet = fleet_law.compute(fs)
        for i in range(4):
            who = np.array([i])
            own = fast[i].compute(fs, who)
            with monkeypatch.context() as m:
                m.setattr(rules, "SCALAR_MAX", -1)
                ref = slow[i].compute(fs, who)
            assert np.allclose(own.velocity, ref.velocity, rtol=1e-12, atol=1e-12), (k, i)
            assert own.info["arrived"] == ref.info["arrived"]
            assert own.info["cross_track_m"] == pytest.approx(ref.info["cross_track_m"], abs=1e-9)
            assert own.info["rule"] == ref.info["rule"]
            rules_seen |= set(own.info["rule"])
            arrivals += int(own.info["arrived"][0])
        # the fleet-wide compute sees the others' commands, an agent their measured velocity
        model.step(st_, fleet.velocity, 0.1)
    assert arrivals > 0  # the orbit branch ran
    assert rules_seen - {""}  # and the traffic rules acted


def test_a_shared_plan_flies_like_the_planners_own():
    """use_plan: an agent following a plan made elsewhere commands what the planner does."""
    planner, starts, state = _fleet(0)
    fs = state(0.0, starts, np.tile([0.0, 20.0, 0.0], (4, 1)))
    plan = planner.make_plan(fs)
    follower = make_law("hvk", planner.params)
    follower.use_plan(copy.deepcopy(plan), Threats.from_obstacles(fs.obstacles))
    for k in range(5):
        fs.t = k * 0.1
        for i in range(4):
            a = planner.compute(fs, np.array([i]))
            b = follower.compute(fs, np.array([i]))
            assert np.array_equal(a.velocity, b.velocity)
            assert a.info["rule"] == b.info["rule"]
    assert follower.plan_result is not None and follower.plan_result.arrival_time > 0
