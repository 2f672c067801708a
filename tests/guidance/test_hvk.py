"""HVK planner: hand-computed formulas, K-path and window properties, errors, closed loop."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.guidance import FormationState, GuidanceError, Obstacles, make_law
from companion.guidance.hvk_graph import (
    Threats,
    build_corridor_graph,
    k_shortest_paths,
    min_turn_radius,
    path_is_loop_free,
    threat_cost,
)
from companion.guidance.hvk_plan import (
    PlanSettings,
    arrival_sets,
    cooperative_window,
    in_window,
    intersect_intervals,
    merge_intervals,
    plan,
    smooth_corners,
)
from companion.guidance.hvk_rules import RuleSettings, resolve_conflicts

MISSIONS = Path(__file__).resolve().parents[2] / "missions"

FIELD = Threats.circles(
    [
        (30e3, -20e3, 9e3),
        (32e3, 12e3, 10e3),
        (60e3, -5e3, 11e3),
        (62e3, 28e3, 8e3),
        (90e3, 10e3, 10e3),
        (88e3, -30e3, 9e3),
    ]
)


# --- task-management formulas -----------------------------------------------------------------


def test_arrival_set_by_hand() -> None:
    (s,) = arrival_sets([[1300e3]], 160.0, 220.0)
    assert s == [(pytest.approx(1300e3 / 220.0), pytest.approx(1300e3 / 160.0))]
    # two candidate paths whose intervals overlap merge into one
    (s2,) = arrival_sets([[1000.0, 1200.0]], 1.0, 2.0)
    assert s2 == [(500.0, 1200.0)]
    # far apart: a union of two intervals
    (s3,) = arrival_sets([[1000.0, 3000.0]], 1.0, 2.0)
    assert s3 == [(500.0, 1000.0), (1500.0, 3000.0)]


def test_window_is_the_intersection() -> None:
    a = [(500.0, 1000.0), (1500.0, 3000.0)]
    b = [(900.0, 1600.0)]
    assert cooperative_window([a, b]) == [(900.0, 1000.0), (1500.0, 1600.0)]
    assert intersect_intervals([(0.0, 1.0)], [(2.0, 3.0)]) == []
    assert merge_intervals([(3.0, 4.0), (0.0, 1.0), (0.5, 2.0)]) == [(0.0, 2.0), (3.0, 4.0)]
    assert in_window(950.0, [(900.0, 1000.0)]) and not in_window(1200.0, [(900.0, 1000.0)])


def test_min_turn_radius_by_hand() -> None:
    assert min_turn_radius(160.0, 3.0, 9.80665) == pytest.approx(160.0**2 / (9.80665 * 8**0.5))
    with pytest.raises(GuidanceError, match="n_max"):
        min_turn_radius(160.0, 1.0)


def test_threat_cost_forms_by_hand() -> None:
    length = np.array([100.0])
    clr = np.array([[50.0, 20.0]])
    w = np.array([1.0, 2.0])
    # printed: L*exp(min(d)/L) - 1
    assert threat_cost(length, clr, w, "printed")[0] == pytest.approx(100 * math.exp(0.2) - 1)
    # proximity: L*max_m w_m*exp(-d_m/L)
    expected = 100 * max(1.0 * math.exp(-0.5), 2.0 * math.exp(-0.2))
    assert threat_cost(length, clr, w, "proximity")[0] == pytest.approx(expected)


def test_smoothing_right_angle_by_hand() -> None:
    pts = np.array([[0.0, 0.0], [10e3, 0.0], [10e3, 10e3]])
    sm = smooth_corners(pts, 1000.0)
    # interior angle 90 deg: tangent length R/tan(45) = R; arc a quarter circle
    assert sm.length == pytest.approx(20e3 - 2 * 1000.0 + math.pi / 2 * 1000.0, rel=1e-9)
    assert sm.radius_ok and sm.radius_used == pytest.approx(1000.0)
    centre = np.array([9e3, 1e3])
    arc = sm.points[1:-1]
    assert np.allclose(np.linalg.norm(arc - centre, axis=1), 1000.0)
    # tangent points P1 = (1-l1)B + l1 A with l1 = |P1B|/|AB| = 0.1
    assert np.allclose(arc[0], 0.9 * pts[1] + 0.1 * pts[0])
    assert np.allclose(arc[-1], 0.9 * pts[1] + 0.1 * pts[2])


def test_smoothing_never_cuts_into_a_threat() -> None:
    pts = np.array([[0.0, 0.0], [10e3, 0.0], [10e3, 10e3]])
    # a threat just inside the corner: a 3 km arc would cut through it
    threat = Threats.circles([(9.3e3, 0.7e3, 300.0)])
    free = smooth_corners(pts, 3000.0)
    assert np.min(threat.segment_clearance(free.points[:-1], free.points[1:])) < 0
    sm = smooth_corners(pts, 3000.0, threats=threat)
    assert not sm.radius_ok and sm.radius_used < 3000.0
    assert np.min(threat.segment_clearance(sm.points[:-1], sm.points[1:])) >= 0


def test_smoothing_short_legs_reduce_radius_and_say_so() -> None:
    pts = np.array([[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0]])
    sm = smooth_corners(pts, 5000.0)
    assert not sm.radius_ok and sm.radius_used == pytest.approx(500.0)


# --- behaviour-control layer ------------------------------------------------------------------


def test_k_paths_loop_free_sorted_and_threat_free() -> None:
    cg = build_corridor_graph(FIELD, np.array([[0.0, 0.0], [120e3, 0.0]]))
    paths = k_shortest_paths(cg, np.array([0.0, 0.0]), np.array([120e3, 0.0]), 5)
    assert 1 <= len(paths) <= 5
    costs = [p.cost for p in paths]
    assert costs == sorted(costs)
    assert len({p.nodes for p in paths}) == len(paths)
    for p in paths:
        assert path_is_loop_free(p)
        seg = FIELD.segment_clearance(p.points[:-1], p.points[1:])
        assert np.all(seg >= -1e-6)
        assert p.length >= 120e3 - 1e-6  # never shorter than the straight line


@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    k_paths=st.integers(1, 4),
    v_min=st.floats(100.0, 180.0),
    extra=st.floats(10.0, 80.0),
)
def test_plan_properties_random_fields(seed: int, k_paths: int, v_min: float, extra: float) -> None:
    rng = np.random.default_rng(seed)
    circles = [
        (rng.uniform(20e3, 100e3), rng.uniform(-40e3, 40e3), rng.uniform(3e3, 9e3))
        for _ in range(7)
    ]
    threats = Threats.circles(circles)
    starts = np.array([[0.0, -1000.0, -500.0], [-5e3, 8e3, -500.0]])
    goals = np.array([[125e3, -1000.0, -500.0], [125e3, 3000.0, -500.0]])
    s = PlanSettings(k_paths=k_paths, v_min=v_min, v_max=v_min + extra, min_separation=200.0)
    try:
        p = plan(starts, goals, threats, s)
    except GuidanceError as exc:  # a random field may leave no common window; say so clearly
        assert "window" in str(exc) or "unreachable" in str(exc)
        return
    assert in_window(p.arrival_time, p.window)
    for v in p.vehicles:
        assert len(v.candidates) <= k_paths
        assert all(path_is_loop_free(c) for c in v.candidates)
        costs = [c.cost for c in v.candidates]
        assert costs == sorted(costs)
        assert s.v_min - 1e-6 <= v.speed <= s.v_max + 1e-6
        assert v.speed * p.arrival_time == pytest.approx(v.length, rel=1e-6)
        assert in_window(p.arrival_time, v.arrival_set)
        assert v.clearance_m >= -1e-6  # the smoothed arcs never cut into a threat
    # no T_a earlier in S could serve the chosen paths: the printed cost grows with T
    lengths = [v.planned_length for v in p.vehicles]
    assert p.arrival_time == pytest.approx(max(ln / s.v_max for ln in lengths), rel=1e-9)


def test_imposed_arrival_time_sets_speeds() -> None:
    starts = np.array([[0.0, 0.0, 0.0], [0.0, 4000.0, 0.0]])
    goals = np.array([[120e3, 0.0, 0.0], [120e3, 4000.0, 0.0]])
    free = plan(starts, goals, FIELD, PlanSettings(v_min=20.0, v_max=40.0, min_separation=500.0))
    lo, hi = free.window[0]
    ta = 0.5 * (lo + hi)
    json.dumps(free.summary(), allow_nan=False)  # the report stores it as JSON
    fixed = plan(
        starts,
        goals,
        FIELD,
        PlanSettings(v_min=20.0, v_max=40.0, arrival_time=ta, min_separation=500.0),
    )
    assert fixed.arrival_time == ta
    for v in fixed.vehicles:
        assert v.speed == pytest.approx(v.length / ta)
    assert free.arrival_time <= fixed.arrival_time
    with pytest.raises(GuidanceError, match="outside the cooperative window"):
        plan(starts, goals, FIELD, PlanSettings(v_min=20.0, v_max=40.0, arrival_time=hi * 2))


# --- errors -----------------------------------------------------------------------------------


def test_start_inside_threat_is_an_error() -> None:
    with pytest.raises(GuidanceError, match="start of vehicle 1.*inside threat 0"):
        plan(np.array([[30e3, -20e3, 0.0]]), np.array([[120e3, 0.0, 0.0]]), FIELD)


def test_unreachable_target_is_an_error() -> None:
    ang = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    ring = [(100e3 + 20e3 * math.cos(a), 20e3 * math.sin(a), 7e3) for a in ang]
    with pytest.raises(GuidanceError, match="unreachable"):
        plan(np.array([[0.0, 0.0, 0.0]]), np.array([[100e3, 0.0, 0.0]]), Threats.circles(ring))


def test_empty_graph_and_bad_k_are_errors() -> None:
    import networkx as nx

    from companion.guidance.hvk_graph import CorridorGraph

    empty = CorridorGraph(nx.Graph(), np.zeros((0, 2)), FIELD, (0.0, 1.0, 0.0, 1.0))
    with pytest.raises(GuidanceError, match="corridor graph is empty"):
        k_shortest_paths(empty, np.zeros(2), np.ones(2), 3)
    cg = build_corridor_graph(FIELD, np.array([[0.0, 0.0], [120e3, 0.0]]))
    with pytest.raises(GuidanceError, match="k_paths"):
        k_shortest_paths(cg, np.zeros(2), np.array([120e3, 0.0]), 0)


def test_empty_window_is_an_error() -> None:
    starts = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    goals = np.array([[10e3, 0.0, 0.0], [500e3, 0.0, 0.0]])
    with pytest.raises(GuidanceError, match="empty window S"):
        plan(
            starts, goals, Threats.circles([(250e3, 50e3, 5e3)]), PlanSettings(v_min=100, v_max=110)
        )


@pytest.mark.parametrize(
    "params, culprit",
    [
        ({"k_paths": 0}, "k_paths"),
        ({"v_min": 230.0}, "v_min"),
        ({"n_max": 1.0}, "n_max"),
        ({"k": 1.5}, "k"),
        ({"lam": -0.1}, "lam"),
        ({"turn_radius": -5.0}, "turn_radius"),
        ({"paths": 3}, "paths"),
    ],
)
def test_invalid_parameters_name_the_culprit(params, culprit) -> None:
    with pytest.raises(GuidanceError, match=culprit):
        make_law("hvk", params)


def test_law_without_goals_is_an_error() -> None:
    law = make_law("hvk")
    s = FormationState(
        t=0.0,
        dt=1.0,
        ids=np.array([1]),
        pos=np.zeros((1, 3)),
        vel=np.zeros((1, 3)),
        slot_pos=np.zeros((1, 3)),
        slot_offset=np.zeros((1, 3)),
    )
    with pytest.raises(GuidanceError, match="goal"):
        law.compute(s)


# --- traffic rules ----------------------------------------------------------------------------


def _rules(pos, vel, prio=(2.0, 1.0), threats=None):
    return resolve_conflicts(
        np.asarray(pos, dtype=float),
        np.asarray(vel, dtype=float),
        np.array([1, 2]),
        np.asarray(prio, dtype=float),
        RuleSettings(radius=1000.0, horizon=30.0, climb_speed=10.0, v_min=150.0),
        threats,
    )


def test_head_on_both_turn_right() -> None:
    r = _rules([[0, 0, 0], [4000, 0, 0]], [[200, 0, 0], [-200, 0, 0]])
    assert r.rule == ["right-side", "right-side"]
    assert r.dv[0, 1] > 0  # northbound turns east (its right)
    assert r.dv[1, 1] < 0  # southbound turns west (its right)


def test_head_on_without_room_on_the_right_climbs_by_priority() -> None:
    wall = Threats.circles([(0.0, 1500.0, 800.0), (4000.0, -1500.0, 800.0)])
    r = _rules([[0, 0, 0], [4000, 0, 0]], [[200, 0, 0], [-200, 0, 0]], threats=wall)
    assert r.dv[0, 2] < 0 and r.dv[1, 2] == 0  # the right-of-way vehicle passes above
    assert "above" in r.rule[0]


def test_overtaking_passes_above() -> None:
    r = _rules([[0, 0, 0], [800, 0, 0]], [[220, 0, 0], [160, 0, 0]])
    assert r.dv[0, 2] < 0 and r.dv[1, 2] == 0
    assert r.rule[0] == "above"


def test_crossing_priority_passes_first_and_the_other_yields() -> None:
    r = _rules([[0, -3000, 0], [-3000, 0, 0]], [[0, 200, 0], [200, 0, 0]], prio=(1.0, 5.0))
    assert r.rule[1] == "above" and r.rule[0] == "yield"
    assert r.speed_cap[0] == 150.0 and math.isinf(r.speed_cap[1])


def test_no_conflict_no_correction() -> None:
    r = _rules([[0, 0, 0], [0, 50e3, 0]], [[200, 0, 0], [200, 0, 0]])
    assert not r.dv.any() and r.rule == ["", ""]


# --- the law and the paper's experiments ---------------------------------------------------------


def _state(pos, vel, goals, t=0.0):
    pos = np.asarray(pos, dtype=float)
    obs = Obstacles(
        cyl_centers=FIELD.centers,
        cyl_radii=FIELD.radii,
        cyl_top_down=np.full(len(FIELD), -1e9),
        cyl_threat=FIELD.weights,
    )
    return FormationState(
        t=t,
        dt=1.0,
        ids=np.arange(1, len(pos) + 1),
        pos=pos,
        vel=np.asarray(vel, dtype=float),
        slot_pos=pos.copy(),
        slot_offset=np.zeros_like(pos),
        goal=np.asarray(goals, dtype=float),
        obstacles=obs,
    )


def test_compute_follows_the_plan_at_the_assigned_speed() -> None:
    law = make_law("hvk", {"v_min": 20.0, "v_max": 40.0, "time_keeping": False})
    s = _state([[0, 0, -100.0]], [[30.0, 0, 0]], [[120e3, 0, -100.0]])
    out = law.compute(s)
    vp = law.plan_result.vehicles[0]
    assert np.linalg.norm(out.velocity[0]) == pytest.approx(vp.speed)
    # it heads for the path: the command points at a point on the polyline ahead
    ahead = vp.path[1] - vp.path[0]
    assert float(out.velocity[0] @ ahead) > 0


@pytest.mark.parametrize("mission", ["hvk_same_start.yaml", "hvk_different_start.yaml"])
def test_experiment_synchronised_arrival_without_collision(mission: str) -> None:
    from companion.sim import simulate

    res = simulate(MISSIONS / mission, duration=7300.0, safety_filter=False)
    m = res.metrics
    p = res.law_object.plan_result
    assert in_window(p.arrival_time, p.window)
    arrivals = [t for t in m["arrival_time_s"].values() if t is not None]
    assert len(arrivals) == 2
    for t in arrivals:
        assert abs(t - p.arrival_time) < 30.0  # both within 30 s of T_a after ~2 h
    assert m["arrival_time_spread_s"] < 10.0
    assert m["collisions"] == 0 and m["obstacle_violations"] == 0
    for v in p.vehicles:
        assert 1100e3 < v.length < 1500e3  # the paper's scale (~1300 km)
        assert 160.0 <= v.speed <= 220.0
        assert v.radius_ok and v.turn_radius >= min_turn_radius(160.0, 3.0)
        assert v.clearance_m > 0.0


def _encounter(avoidance: bool, starts, goals) -> tuple[float, set[str]]:
    """Two small fixed-wings planned through open sky toward crossing goals; min distance."""
    from companion.core.dynamics import FixedWingModel, KinematicState

    law = make_law(
        "hvk",
        {
            "v_min": 15.0,
            "v_max": 30.0,
            "n_max": 2.0,
            "avoidance": avoidance,
            "conflict_radius": 150.0,
            "conflict_horizon": 20.0,
            "climb_speed": 3.0,
            "min_separation": 0.0,  # let the plan conflict: the rules must resolve it
            "lookahead_time": 3.0,
        },
    )
    pos0, goals = np.asarray(starts, dtype=float), np.asarray(goals, dtype=float)
    head = np.arctan2(goals[:, 1] - pos0[:, 1], goals[:, 0] - pos0[:, 0])
    v0 = np.column_stack([20 * np.cos(head), 20 * np.sin(head), np.zeros(2)])
    st_ = KinematicState.create(pos0, v0, head)
    model = FixedWingModel(v_min=15.0, v_max=30.0)
    dmin, rules = math.inf, set()
    for k in range(1400):
        fs = FormationState(
            t=k * 0.1,
            dt=0.1,
            ids=np.array([1, 2]),
            pos=st_.pos,
            vel=st_.vel,
            slot_pos=st_.pos,
            slot_offset=np.zeros((2, 3)),
            goal=goals,
            priority=np.array([2.0, 1.0]),
        )
        out = law.compute(fs)
        rules |= set(out.info["rule"])
        model.step(st_, out.velocity, 0.1)
        dmin = min(dmin, float(np.linalg.norm(st_.pos[0] - st_.pos[1])))
    return dmin, rules


@pytest.mark.parametrize(
    "starts, goals, rule",
    [
        # head-on along one line: right-side passing
        ([[0, 0, -100.0], [0, 4000, -100.0]], [[0, 4000, -100.0], [0, 0, -100.0]], "right-side"),
        # crossing at right angles: priority passes above, the other yields
        (
            [[0, 0, -100.0], [-2000, 2000, -100.0]],
            [[0, 4000, -100.0], [2000, 2000, -100.0]],
            "yield",
        ),
    ],
)
def test_traffic_rules_resolve_planned_conflicts(starts, goals, rule) -> None:
    without, _ = _encounter(False, starts, goals)
    assert without < 10.0  # the plans meet: a collision without the rules
    with_, rules = _encounter(True, starts, goals)
    assert rule in "+".join(rules)
    assert with_ > 100.0  # resolved to the order of the 150 m conflict radius


def test_smoothing_a_path_that_doubles_back_keeps_the_corner() -> None:
    # found by tests/guidance/test_one_row.py: a planned path reversing on itself divided by
    # tan(0) = 0; no arc fits a 180 deg turn, so the sharp corner stays and it says so
    pts = np.array([[0.0, 0.0], [1000.0, 0.0], [400.0, 0.0]])
    sm = smooth_corners(pts, 200.0)
    assert not sm.radius_ok and sm.radius_used == 0.0
    assert np.allclose(sm.points, pts)
    assert sm.length == pytest.approx(1600.0)
