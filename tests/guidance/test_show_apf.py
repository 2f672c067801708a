"""Drone-show consensus APF: formulas against hand values, properties, errors, closed loop."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.guidance import FormationState, GuidanceError, Obstacles, make_law
from companion.guidance.fence_walls import fence_walls, fence_walls_from_geofence
from companion.guidance.show_apf import (
    ConsensusShowAPF,
    barrier_potential,
    barrier_speed,
    kappa,
)
from companion.mission.loader import load_mission
from companion.mission.schema import Geofence

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
B, C, DMIN, DMAX = 20.0, 0.25, 1.0, 3.0


def _state(pos, vel=None, target=None, **kw) -> FormationState:
    pos = np.asarray(pos, dtype=float).reshape(-1, 3)
    n = len(pos)
    vel = np.zeros((n, 3)) if vel is None else np.asarray(vel, dtype=float).reshape(n, 3)
    slot = pos.copy() if target is None else np.asarray(target, dtype=float).reshape(n, 3)
    return FormationState(
        t=0.0,
        dt=0.05,
        ids=np.arange(1, n + 1),
        pos=pos,
        vel=vel,
        slot_pos=slot,
        slot_offset=np.zeros((n, 3)),
        **kw,
    )


def _law(**params) -> ConsensusShowAPF:
    return ConsensusShowAPF(params)


# --- the printed formulas -------------------------------------------------------------------


@pytest.mark.parametrize("d", [1.05, 1.5, 2.0, 2.9])
def test_barrier_matches_hand_values(d: float) -> None:
    e, e0 = math.exp(d / C), math.exp(DMIN / C)
    assert barrier_potential(d, B, C, DMIN) == pytest.approx(B / (e - e0))
    assert barrier_speed(d, B, C, DMIN) == pytest.approx((B / C) * e / (e - e0) ** 2)


@given(st.floats(1.02, 2.95))
def test_barrier_speed_is_minus_the_potential_gradient(d: float) -> None:
    h = 1e-6
    num = -(barrier_potential(d + h, B, C, DMIN) - barrier_potential(d - h, B, C, DMIN)) / (2 * h)
    assert barrier_speed(d, B, C, DMIN) == pytest.approx(num, rel=1e-4)


def test_kappa_piecewise() -> None:
    k = kappa(np.array([-2.0, 0.0, 0.5, 1.0, 2.0]))
    assert k[0] == 0.0 and k[1] == 0.0
    assert k[2] == pytest.approx(math.exp(-2.0))
    assert k[3] == pytest.approx(math.exp(-1.0))
    assert k[4] == pytest.approx(math.exp(-0.5))


@given(st.floats(0.01, 50.0), st.floats(0.01, 50.0))
def test_kappa_grows_with_closing_speed(v1: float, v2: float) -> None:
    lo, hi = sorted((v1, v2))
    k = kappa(np.array([lo, hi]))
    assert 0.0 < k[0] <= k[1] < 1.0


# --- the law on two drones --------------------------------------------------------------------


@pytest.mark.parametrize("d", [1.2, 1.8, 2.5])
def test_printed_gradient_velocity_for_a_pair(d: float) -> None:
    """V_form = a_ij(-k|rho| + (b/c) e^{|rho|/c} / (e^{|rho|/c} - e^{dmin/c})^2) rho/|rho|."""
    law = _law(attraction="printed", cutoff="printed", k=0.7, feed_forward=False)
    out = law.compute(_state([[0, 0, -10], [d, 0, -10]]))
    e, e0 = math.exp(d / C), math.exp(DMIN / C)
    expected = -0.7 * d + (B / C) * e / (e - e0) ** 2  # along rho_01 = -x
    np.testing.assert_allclose(out.info["v_form"][0], [-expected, 0, 0], rtol=1e-9)
    np.testing.assert_allclose(out.info["v_form"][1], [expected, 0, 0], rtol=1e-9)
    assert np.allclose(out.info["v_nominal"], 0.0)  # both sit on their targets


def test_consensus_attraction_pulls_toward_the_choreographed_offset() -> None:
    law = _law(attraction="consensus", k=0.5, feed_forward=False, avoidance=False)
    pos = [[0, 0, -10], [4, 0, -10]]
    target = [[0, 0, -10], [5, 0, -10]]  # drone 2 should be 1 m farther
    out = law.compute(_state(pos, target=target))
    # -k (rho_ij - rho*_ij): rho_01 = -4, rho*_01 = -5 -> -0.5 * 1 = -0.5 (4 m > d_max: none)
    assert np.allclose(out.info["v_form"], 0.0)
    pos = [[0, 0, -10], [2.0, 0, -10]]
    target = [[0, 0, -10], [2.5, 0, -10]]
    out = law.compute(_state(pos, target=target))
    np.testing.assert_allclose(out.info["v_form"][0], [-0.25, 0, 0])
    np.testing.assert_allclose(out.info["v_form"][1], [0.25, 0, 0])


@given(
    st.floats(0.5, 6.0),
    st.floats(-1, 1),
    st.floats(-1, 1),
    st.floats(-1, 1),
)
@settings(max_examples=60, deadline=None)
def test_pair_terms_are_symmetric_and_vanish_beyond_range(d, ux, uy, uz) -> None:
    u = np.array([ux, uy, uz])
    if np.linalg.norm(u) < 1e-3:
        u = np.array([1.0, 0, 0])
    u = u / np.linalg.norm(u)
    pos = np.array([[0, 0, -10.0], (np.array([0, 0, -10.0]) + d * u)])
    out = _law(attraction="printed", feed_forward=False).compute(_state(pos))
    vf = out.info["v_form"]
    np.testing.assert_allclose(vf[0], -vf[1], atol=1e-9)
    d_actual = float(np.linalg.norm(pos[1] - pos[0]))  # d*u rounds: d = DMAX may land inside
    if d_actual >= DMAX:
        assert np.allclose(vf, 0.0)
    else:
        # along the line joining them
        assert np.linalg.norm(np.cross(vf[0], u)) <= 1e-9 * max(1.0, np.linalg.norm(vf[0]))


@given(st.floats(1.01, 2.99), st.floats(1.01, 2.99))
@settings(max_examples=60, deadline=None)
def test_repulsion_grows_toward_the_barrier(d1: float, d2: float) -> None:
    law = _law(attraction="none", feed_forward=False)
    speeds = []
    for d in (d1, d2):
        out = law.compute(_state([[0, 0, -10], [d, 0, -10]]))
        speeds.append(-out.info["v_form"][0, 0])
    # each is the barrier speed (distance floored just above D_MIN) less its value at D_MAX
    # (the shifted cutoff): pointing away, never zero inside D_MAX
    shift = float(barrier_speed(DMAX, B, C, DMIN))
    for d, s in zip((d1, d2), speeds, strict=True):
        floored = max(d, DMIN + law.FLOOR * C)
        assert s == pytest.approx(float(barrier_speed(floored, B, C, DMIN)) - shift, rel=1e-9)
        assert s > 0.0
    if d1 < d2 - 1e-6:
        assert speeds[0] > speeds[1]
    elif d2 < d1 - 1e-6:
        assert speeds[1] > speeds[0]


def test_shifted_cutoff_is_continuous_at_d_max() -> None:
    law = _law(attraction="none", feed_forward=False)
    near = law.compute(_state([[0, 0, -10], [DMAX - 1e-6, 0, -10]])).info["v_form"][0, 0]
    assert abs(near) < 1e-6
    printed = _law(attraction="none", cutoff="printed", feed_forward=False)
    jump = printed.compute(_state([[0, 0, -10], [DMAX - 1e-6, 0, -10]])).info["v_form"][0, 0]
    assert -jump == pytest.approx(float(barrier_speed(DMAX, B, C, DMIN)), rel=1e-3)


def test_barrier_is_finite_inside_d_min_and_points_away() -> None:
    out = _law(feed_forward=False).compute(_state([[0, 0, -10], [0.3, 0, -10]]))
    assert np.all(np.isfinite(out.velocity))
    assert out.velocity[0, 0] < 0 < out.velocity[1, 0]
    assert np.linalg.norm(out.velocity, axis=1).max() <= 6.0 + 1e-9


def test_without_avoidance_only_attraction_and_nominal_remain() -> None:
    out = _law(avoidance=False, attraction="none").compute(_state([[0, 0, -10], [1.1, 0, -10]]))
    assert np.allclose(out.velocity, 0.0)


# --- weights, priority, subsets -----------------------------------------------------------------


def test_adjacency_weights_scale_and_unlinked_pairs_still_repel() -> None:
    pos = [[0, 0, -10], [1.5, 0, -10]]
    base = _law(attraction="none").compute(_state(pos)).info["v_form"][0, 0]
    adj = np.array([[0, 2.0], [2.0, 0]])
    doubled = _law(attraction="none").compute(_state(pos, adjacency=adj)).info["v_form"][0, 0]
    assert doubled == pytest.approx(2 * base)
    unlinked = np.zeros((2, 2))
    half = _law(attraction="none", unlinked_weight=0.5).compute(_state(pos, adjacency=unlinked))
    assert half.info["v_form"][0, 0] == pytest.approx(0.5 * base)


@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(1.05, 2.9), st.floats(0.05, 2.0))
@settings(max_examples=50, deadline=None)
def test_higher_priority_drone_is_pushed_less(p0, p1, d, gain) -> None:
    st_ = _state([[0, 0, -10], [d, 0, -10]], priority=np.array([p0, p1]))
    out = _law(attraction="none", priority_gain=gain).compute(st_)
    push = np.linalg.norm(out.info["v_form"], axis=1)
    if p0 > p1 + 1e-9:
        assert push[0] < push[1]
    elif p1 > p0 + 1e-9:
        assert push[1] < push[0]
    else:
        assert push[0] == pytest.approx(push[1])


def test_subset_rows_equal_the_full_computation() -> None:
    rng = np.random.default_rng(3)
    n = 400  # above the KD-tree threshold
    pos = rng.uniform(-12, 12, (n, 3)) + [0, 0, -30]
    vel = rng.normal(0, 1, (n, 3))
    target = pos + rng.normal(0, 2, (n, 3))
    st_ = _state(pos, vel, target, obstacles=_one_sphere())
    law = _law()
    full = law.compute(st_).velocity
    who = np.array([0, 7, 123, 399])
    part = law.compute(st_, who).velocity
    np.testing.assert_allclose(part, full[who], atol=1e-12)


# --- obstacles, stalled drones, fence -------------------------------------------------------------


def _one_sphere(vel=(0.0, 0.0, 0.0)) -> Obstacles:
    return Obstacles(
        sphere_centers=np.array([[10.0, 0.0, -30.0]]),
        sphere_radii=np.array([1.0]),
        sphere_vel=np.array([vel]),
    )


@pytest.mark.parametrize("speed", [0.5, 1.0, 3.0])
def test_closing_speed_amplifies_obstacle_repulsion(speed: float) -> None:
    law = _law(feed_forward=False)
    pos = [[7.5, 0, -30]]  # 1.5 m from the sphere's surface
    still = law.compute(_state(pos, obstacles=_one_sphere())).info["v_obs"][0]
    closing = law.compute(_state(pos, [[speed, 0, 0]], obstacles=_one_sphere())).info["v_obs"][0]
    leaving = law.compute(_state(pos, [[-speed, 0, 0]], obstacles=_one_sphere())).info["v_obs"][0]
    assert still[0] < 0  # away from the obstacle (it is north of the drone)
    np.testing.assert_allclose(closing, still * (1 + math.exp(-1 / speed)))
    np.testing.assert_allclose(leaving, still)
    # obstacle moving toward a still drone: the same closing speed
    moving = law.compute(_state(pos, obstacles=_one_sphere((-speed, 0, 0)))).info["v_obs"][0]
    np.testing.assert_allclose(moving, closing)


def test_obstacle_repulsion_zero_beyond_range() -> None:
    out = _law().compute(_state([[4.9, 0, -30]], obstacles=_one_sphere()))  # 4.1 m > d_max_o
    assert np.allclose(out.info["v_obs"], 0.0)


def test_stalled_drone_is_an_obstacle_with_closing_speed() -> None:
    law = _law(feed_forward=False)
    pos = [[0, 0, -10], [2.0, 0, -10]]
    health = np.array([1.0, 0.0])
    still = law.compute(_state(pos, health=health))
    fast = law.compute(_state(pos, [[2.0, 0, 0], [0, 0, 0]], health=health))
    assert np.allclose(still.info["v_form"], 0.0)  # no neighbour terms with a failed drone
    assert still.info["v_obs"][0, 0] < 0
    assert fast.info["v_obs"][0, 0] == pytest.approx(
        still.info["v_obs"][0, 0] * (1 + math.exp(-0.5))
    )
    assert np.allclose(still.velocity[1], 0.0)  # the failed drone is told to hold


def test_fence_walls_push_inward_down_and_up() -> None:
    walls = fence_walls(inclusion_circles=[((0.0, 0.0), 20.0)], min_alt=5.0, max_alt=40.0)
    law = _law(feed_forward=False)
    pos = [[18.5, 0, -20], [0, 0, -38.5], [0, 0, -6.5], [0, 0, -20]]
    out = law.compute(_state(pos, fence_walls=walls))
    v = out.info["v_obs"]
    # toward the centre, within the 48-gon's facet angle (7.5 deg)
    assert v[0, 0] < 0 and abs(v[0, 1]) < math.tan(math.radians(7.5)) * abs(v[0, 0])
    assert v[1, 2] > 0  # down, away from the ceiling (NED z down)
    assert v[2, 2] < 0  # up, away from the floor
    assert np.allclose(v[3], 0.0)


def test_fence_walls_from_a_mission_geofence() -> None:
    g = Geofence.model_validate(
        {
            "inclusion": [{"polygon": [[-10, -10], [10, -10], [10, 10], [-10, 10]]}],
            "exclusion": [{"circle": {"center": [0, 0], "radius": 2.0}}],
            "max_alt": 30.0,
        }
    )
    walls = fence_walls_from_geofence(g)
    assert walls is not None
    d, _, _ = walls.nearest(np.array([[9.0, 0.0, -10.0], [3.0, 0.0, -10.0]]))
    assert d[0].min() == pytest.approx(1.0, abs=1e-2)  # the north wall
    assert d[1].min() == pytest.approx(1.0, abs=1e-6)  # the exclusion circle
    assert fence_walls_from_geofence(None) is None


def test_prefiltered_walls_match_the_exact_sum() -> None:
    rng = np.random.default_rng(1)
    n = 300
    pos = np.c_[rng.uniform(-19, 19, (n, 2)), rng.uniform(-39, -6, n)]
    keep = np.hypot(pos[:, 0], pos[:, 1]) < 19.5
    pos = pos[keep]
    walls = fence_walls(inclusion_circles=[((0.0, 0.0), 20.0)], min_alt=5.0, max_alt=40.0)
    law = _law(avoidance=True)
    fast = law.compute(_state(pos, fence_walls=walls)).info["v_obs"]
    exact = np.zeros_like(fast)
    for k in range(0, len(pos), 50):  # below 64 rows the prefilter is off
        sub = pos[k : k + 50]
        exact[k : k + 50] = _law().compute(_state(sub, fence_walls=walls)).info["v_obs"]
    np.testing.assert_allclose(fast, exact, atol=1e-9)


# --- parameters -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "params, culprit",
    [
        ({"d_min": 3.0, "d_max": 3.0}, "d_min"),
        ({"d_min": 4.0}, "d_min"),
        ({"b": -1.0}, "b"),
        ({"c": 0.0}, "c"),
        ({"d_min_o": 5.0}, "d_min_o"),
        ({"nominal_speed": -2.0}, "nominal_speed"),
        ({"attraction": "gravity"}, "attraction"),
        ({"radius": 2.0}, "radius"),
    ],
)
def test_invalid_parameters_name_the_culprit(params: dict, culprit: str) -> None:
    with pytest.raises(GuidanceError, match=culprit):
        make_law("show_apf", params)


def test_bad_state_shapes_are_reported() -> None:
    st_ = _state([[0, 0, -10], [2, 0, -10]], adjacency=np.zeros((3, 3)))
    with pytest.raises(GuidanceError, match="adjacency"):
        _law().compute(st_)


# --- the experiment ---------------------------------------------------------------------------


def test_sphere_to_ring_with_a_stalled_drone() -> None:
    """Zero collisions with avoidance; the stalled drone is hit without it; ring reached."""
    from companion.sim import simulate

    mission = load_mission(MISSIONS / "show_sphere_ring.yaml")
    with_av = simulate(mission, duration=25.0, safety_filter=False)
    without = simulate(mission, duration=25.0, avoidance=False, safety_filter=False)
    m, m0 = with_av.metrics, without.metrics
    radius = mission.safety.collision_radius
    assert m["collisions"] == 0
    assert m["min_separation_m"] > radius
    assert m["geofence_violations"] == 0
    assert m0["collisions"] >= 1
    assert m0["min_separation_m"] < radius
    assert m["formation_error_final_m"] < 0.1  # every healthy drone on its ring slot


def test_non_finite_positions_name_the_vehicle() -> None:
    st_ = _state([[0, 0, -10], [np.nan, 0, -10], [3, 0, -10]])
    with pytest.raises(GuidanceError, match=r"vehicle ids \[2\]"):
        _law().compute(st_)


def test_only_a_law_that_repels_from_the_fence_gets_walls() -> None:
    """MissionRuntime builds fence walls for show_apf only; other laws never read them."""
    from companion.guidance import LAW_REGISTRY
    from companion.mission.runtime import MissionRuntime

    m = load_mission(MISSIONS / "demo.yaml")
    assert m.geofence is not None
    for name in LAW_REGISTRY:
        rt = MissionRuntime(m, law=name)
        assert (rt.fence_walls is not None) == (name == "show_apf"), name
