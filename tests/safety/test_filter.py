"""The separation filter on its own: head-on and random laws on the shared multicopter
dynamics (with link latency), boxed-in braking, cooperative vs non-cooperative neighbours,
geofence and altitude barriers, and input hardening."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.core.dynamics import KinematicState, MulticopterModel
from companion.core.geometry import Polygon
from companion.safety.fence import FenceZones
from companion.safety.filter import FilterConfig, FilterInputError, Neighbours, SeparationFilter

from .flight import fly, toward

CFG = FilterConfig()  # keep_out 3 m, lag 1 s: covers tau 0.35 s + 2 x 300 ms of link latency
ALT = -10.0


@pytest.mark.parametrize("latency_s", [0.0, 0.3])
@pytest.mark.parametrize("speed", [5.0, 12.0])
@pytest.mark.parametrize("offset", [0.0, 0.5])
def test_head_on_null_law_never_inside_keep_out(latency_s: float, speed: float, offset: float):
    start = np.array([[0.0, 0.0, ALT], [60.0, offset, ALT]])
    goals = start[::-1].copy()
    f = fly(start, toward(goals, speed), CFG, duration_s=12.0, latency_s=latency_s)
    assert f.min_separation >= CFG.keep_out, (f.min_separation, f.min_time)
    assert sum(x.infeasible_events for x in f.filters) == 0
    if latency_s == 0.0:  # without the filter the same flight collides: the test could fail
        raw = fly(start, toward(goals, speed), CFG, duration_s=12.0, filtered=[False, False])
        assert raw.min_separation < 1.0


def test_exact_head_on_swap_passes_right_to_right():
    """Perfect symmetry deadlocks a plain barrier filter; the keep-right target lets both
    vehicles past each other to their goals, still never inside keep_out."""
    start = np.array([[0.0, 0.0, ALT], [40.0, 0.0, ALT]])
    goals = start[::-1].copy()
    f = fly(start, toward(goals, 5.0), CFG, duration_s=20.0)
    assert f.min_separation >= CFG.keep_out
    assert np.linalg.norm(f.positions[-1] - goals, axis=1).max() < 1.5
    mid = f.positions[len(f.positions) // 3]
    assert mid[0, 1] > 0.5 and mid[1, 1] < -0.5  # each swerved to its own right (east / west)


def test_any_law_random_commands_keep_apart():
    """Five vehicles, each commanded a fresh random velocity every second (seeded), with
    300 ms latency: no pair ever closer than keep_out."""
    rng = np.random.default_rng(7)
    start = np.array([[0, 0], [8, 0], [0, 8], [8, 8], [4, 4]], dtype=float)
    start = np.column_stack([start * 1.5, np.full(5, ALT)])
    draws = rng.uniform(-1, 1, (30, 5, 3)) * np.array([10.0, 10.0, 1.0])

    def law(t: float, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        pull = np.clip(-(pos - start.mean(axis=0)) * 0.2, -3, 3)  # stay in the area
        return draws[int(t) % 30] + pull

    f = fly(start, law, CFG, duration_s=30.0, latency_s=0.3)
    assert f.min_separation >= CFG.keep_out, (f.min_separation, f.min_time)


def test_non_cooperative_neighbour_is_avoided_alone():
    """An intruder without the filter flies straight through; the filtered vehicle (which
    marks it non-cooperative) takes all the avoidance."""
    start = np.array([[0.0, 0.0, ALT], [40.0, 0.3, ALT]])
    goals = np.array([[0.0, 0.0, ALT], [-40.0, 0.3, ALT]])
    f = fly(start, toward(goals, 6.0), CFG, duration_s=15.0, filtered=[True, False])
    assert f.min_separation >= CFG.keep_out
    assert f.filters[0].interventions > 0


def test_cooperative_neighbour_shares_the_avoidance():
    """Same geometry, one tick: a cooperative neighbour is given half the approach budget, a
    non-cooperative one none of it (and its own approach speed is absorbed)."""
    f = SeparationFilter(CFG)
    me, my_v, law = np.array([0.0, 0, ALT]), np.array([4.0, 0, 0]), np.array([4.0, 0, 0])
    nb = dict(pos=np.array([[12.0, 0, ALT]]), vel=np.array([[-4.0, 0, 0]]), age=np.zeros(1))
    coop = f.filter(me, my_v, law, Neighbours(**nb, cooperative=np.array([True])))
    alone = f.filter(me, my_v, law, Neighbours(**nb, cooperative=np.array([False])))
    assert coop.intervened and alone.intervened
    assert alone.velocity[0] < coop.velocity[0] < law[0]
    # the non-cooperative row: our approach + theirs within the full budget
    assert alone.velocity[0] + 4.0 <= 2 * coop.velocity[0] + 1e-6


def test_boxed_in_vehicle_brakes_and_counts(caplog: pytest.LogCaptureFixture):
    ring = [[2.5 * math.cos(a), 2.5 * math.sin(a), ALT] for a in np.arange(6) * math.pi / 3]
    nb = Neighbours(np.array(ring), np.zeros((6, 3)), np.zeros(6), np.zeros(6, dtype=bool))
    f = SeparationFilter(CFG)
    me, law = np.array([0.0, 0, ALT]), np.array([8.0, 0, 0])
    with caplog.at_level(logging.WARNING, logger="companion.safety.filter"):
        hover = f.filter(me, np.zeros(3), law, nb)
        moving = f.filter(me, np.array([5.0, 0, 0]), law, nb, now=2.0)
    assert hover.infeasible and hover.slack > 0
    assert np.linalg.norm(hover.velocity) < 0.1  # the most clearance here is standing still
    # flying north at 5 m/s, the northern ones are closing: it brakes (commands backwards)
    assert moving.infeasible and moving.velocity[0] <= 0.0
    assert f.infeasible_events == 2
    assert caplog.text.count("boxed in") == 2


def test_blocked_ahead_brakes_to_a_stop_on_the_dynamics():
    """A wall of stationary non-cooperative vehicles across the path: the null law flies at
    it, the filtered vehicle stops short of keep_out."""
    start = np.array([[0.0, 0.0, ALT]] + [[30.0, e, ALT] for e in (-6, -3, 0, 3, 6)])
    goals = start.copy()
    goals[0] = [60.0, 0.0, ALT]
    f = fly(start, toward(goals, 10.0), CFG, duration_s=15.0, filtered=[True] + [False] * 5)
    assert f.min_separation >= CFG.keep_out
    final = f.positions[-1, 0]
    assert final[0] < 30.0 - CFG.keep_out


def test_stale_neighbour_grows_its_keep_out():
    """The same neighbour 7 m away: fresh, it allows approach; 2 s old, its reach bubble
    covers us and the filter moves away; the bubble stops growing at uncertainty_max."""
    f = SeparationFilter(CFG)
    me, law = np.array([0.0, 0, ALT]), np.array([3.0, 0, 0])
    fresh = Neighbours(np.array([[7.0, 0, ALT]]), np.zeros((1, 3)), np.zeros(1), np.ones(1, bool))
    stale = Neighbours(fresh.pos, fresh.vel, np.array([2.0]), np.zeros(1, bool))
    ancient = Neighbours(fresh.pos, fresh.vel, np.array([300.0]), np.zeros(1, bool))
    assert f.filter(me, np.zeros(3), law, fresh).velocity[0] > 1.0
    away = f.filter(me, np.zeros(3), law, stale).velocity[0]
    assert away < 0.0
    assert f.filter(me, np.zeros(3), law, ancient).velocity[0] == pytest.approx(away)


@pytest.mark.parametrize("formulation", ["cbf", "orca"])
@pytest.mark.parametrize("last_speed", [4.0, 8.0, 12.0])
def test_stale_neighbour_last_moving_away_is_not_trusted_to_go_on(
    last_speed: float, formulation: str
):
    """A neighbour last heard receding fast, then silent (it stopped where it was, as PX4 holds
    when offboard stops): its old velocity must not keep opening the bubble. A vehicle
    commanded at it, on the shared dynamics, stops outside keep_out whatever that velocity
    was (before the fix: 0.01 m at 12 m/s)."""
    model = MulticopterModel()
    nb_pos = np.array([[12.0, 0.0, ALT]])
    nb_vel = np.array([[last_speed, 0.0, 0.0]])  # last heard flying north, away from us
    f = SeparationFilter(FilterConfig(formulation=formulation))
    state = KinematicState.create(np.array([[0.0, 0.0, ALT]]))
    closest, dt, age = math.inf, 0.01, 5.0  # silent 5 s when this vehicle sets off
    cmd = np.zeros((1, 3))
    for k in range(int(20.0 / dt)):
        if k % 5 == 0:  # 20 Hz control
            nbs = Neighbours(nb_pos, nb_vel, np.array([age]), np.zeros(1, bool))
            law = np.array([6.0, 0.0, 0.0])
            cmd[0] = f.filter(state.pos[0], state.vel[0], law, nbs).velocity
        model.step(state, cmd, dt)
        age += dt
        closest = min(closest, float(np.linalg.norm(state.pos[0] - nb_pos[0])))
    assert closest >= CFG.keep_out


def _square_fence(half: float) -> FenceZones:
    sq = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    return FenceZones(inclusion_polys=[Polygon.of(sq)], max_alt=20.0)


@pytest.mark.parametrize("heading", [0.0, 45.0, 100.0])
def test_geofence_barrier_keeps_the_vehicle_inside(heading: float):
    fence = _square_fence(25.0)
    start = np.array([[0.0, 0.0, ALT]])
    a = math.radians(heading)
    goal = np.array([[80 * math.cos(a), 80 * math.sin(a), -30.0]])  # out and above the ceiling
    f = fly(start, toward(goal, 12.0), CFG, duration_s=20.0, fence=fence)
    margin, _ = fence.horizontal_margin(f.positions)
    assert margin.min() >= 0.0
    assert (-f.positions[..., 2]).max() <= 20.0
    raw = fly(start, toward(goal, 12.0), CFG, duration_s=20.0, fence=fence, filtered=[False])
    assert fence.horizontal_margin(raw.positions)[0].min() < 0  # it would have left


def test_exclusion_zone_is_flown_around_not_through():
    fence = FenceZones(exclusion_circles=[(np.array([20.0, 0.3]), 5.0)])
    start = np.array([[0.0, 0.0, ALT]])
    f = fly(start, toward(np.array([[45.0, 0.0, ALT]]), 8.0), CFG, duration_s=25.0, fence=fence)
    d = np.linalg.norm(f.positions[:, 0, :2] - [20.0, 0.3], axis=1)
    assert d.min() >= 5.0
    assert f.positions[-1, 0, 0] > 30.0  # got past it


def test_obstacle_is_kept_clear():
    from companion.guidance.base import Obstacles

    obs = Obstacles(
        sphere_centers=np.array([[20.0, 0.4, ALT]]),
        sphere_radii=np.array([4.0]),
        sphere_vel=np.zeros((1, 3)),
    )
    start = np.array([[0.0, 0.0, ALT]])
    f = fly(start, toward(np.array([[45.0, 0.0, ALT]]), 10.0), CFG, duration_s=20.0, obstacles=obs)
    surface = np.linalg.norm(f.positions[:, 0] - [20.0, 0.4, ALT], axis=1) - 4.0
    assert surface.min() >= 0.0
    raw = fly(
        start, toward(np.array([[45.0, 0.0, ALT]]), 10.0), CFG, duration_s=20.0, filtered=[False]
    )
    assert (np.linalg.norm(raw.positions[:, 0] - [20.0, 0.4, ALT], axis=1) < 4.0).any()


FINITE = st.floats(-1e4, 1e4, allow_nan=False)
VEC = st.tuples(FINITE, FINITE, FINITE)


@settings(max_examples=150, deadline=None)
@given(
    pos=VEC,
    vel=st.tuples(*[st.floats(-30, 30)] * 3),
    law=VEC,
    nbs=st.lists(
        st.tuples(VEC, st.tuples(*[st.floats(-30, 30)] * 3), st.floats(0, 1e6)), max_size=6
    ),
    coop=st.booleans(),
    fenced=st.booleans(),
)
def test_output_is_finite_and_within_the_speed_box(pos, vel, law, nbs, coop, fenced):
    f = SeparationFilter(CFG, _square_fence(50.0) if fenced else None)
    nb = Neighbours(
        np.array([n[0] for n in nbs], dtype=float).reshape(-1, 3),
        np.array([n[1] for n in nbs], dtype=float).reshape(-1, 3),
        np.array([n[2] for n in nbs], dtype=float),
        np.full(len(nbs), coop),
    )
    r = f.filter(np.array(pos), np.array(vel), np.array(law), nb)
    assert np.all(np.isfinite(r.velocity)) and r.velocity.shape == (3,)
    assert math.hypot(r.velocity[0], r.velocity[1]) <= CFG.max_speed_xy + 1e-6
    assert -CFG.max_speed_up - 1e-6 <= r.velocity[2] <= CFG.max_speed_down + 1e-6


@pytest.mark.parametrize(
    "field, kwargs",
    [
        ("position", {"pos": [np.nan, 0, 0]}),
        ("velocity", {"vel": [0, np.inf, 0]}),
        ("law command", {"u_law": [0, 0, -np.inf]}),
        ("neighbour positions", {"neighbours": Neighbours(np.array([[np.nan, 0, 0]]), np.zeros((1, 3)), np.zeros(1), np.ones(1, bool))}),
        ("neighbour ages", {"neighbours": Neighbours(np.zeros((1, 3)), np.zeros((1, 3)), np.array([np.nan]), np.ones(1, bool))}),
    ],
)  # fmt: skip
def test_non_finite_input_is_a_clear_error(field: str, kwargs: dict):
    args = {"pos": np.zeros(3), "vel": np.zeros(3), "u_law": np.zeros(3), **kwargs}
    with pytest.raises(FilterInputError, match=field):
        SeparationFilter(CFG).filter(**args)


def test_config_rejects_bad_parameters():
    with pytest.raises(ValueError, match="safety.filter.keep_out"):
        FilterConfig(keep_out=0.0)
    with pytest.raises(ValueError, match="safety.filter.lag_s"):
        FilterConfig(lag_s=math.nan)
