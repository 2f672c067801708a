"""The VGR law as a GuidanceLaw: parameters, commands, who-avoids, and the printed options."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.guidance import FormationState, GuidanceError, make_law
from companion.guidance.vgr import VirtualGuidanceRoute


def state(
    pos,
    vel,
    slots,
    ids=None,
    *,
    leader=-1,
    ref_pos=None,
    ref_vel=(170.0, 0.0, 0.0),
    ref_yaw=0.0,
    health=None,
    priority=None,
    t=0.0,
) -> FormationState:
    pos = np.asarray(pos, dtype=float)
    n = len(pos)
    slots = np.asarray(slots, dtype=float)
    ref = np.zeros(3) if ref_pos is None else np.asarray(ref_pos, dtype=float)
    return FormationState(
        t=t,
        dt=0.05,
        ids=np.arange(1, n + 1) if ids is None else np.asarray(ids),
        pos=pos,
        vel=np.asarray(vel, dtype=float),
        slot_pos=slots,
        slot_offset=slots - ref,
        leader=leader,
        ref_pos=ref,
        ref_vel=np.asarray(ref_vel, dtype=float),
        ref_yaw=ref_yaw,
        health=None if health is None else np.asarray(health, dtype=float),
        priority=None if priority is None else np.asarray(priority, dtype=float),
        airframe="fixed_wing",
        max_speed=250.0,
    )


def heading(v: np.ndarray) -> float:
    return math.atan2(v[1], v[0])


@pytest.mark.parametrize(
    ("params", "culprit"),
    [
        ({"delta": -5.0}, "delta"),
        ({"inner_ellipse": (2500.0, 100.0)}, "inner_ellipse"),
        ({"outer_ellipse": (0.0, 100.0)}, "outer_ellipse"),
        ({"v_min": 260.0}, "v_min"),
        ({"k1": -0.1}, "k1"),
        ({"risk_threshold": 0.0}, "risk_threshold"),
        ({"risk_full": 1.0}, "risk_full"),
        ({"leader_speed": 400.0}, "leader_speed"),
        ({"morph_long_step": -1.0}, "morph_long_step"),
        ({"blend": "smooth"}, "blend"),
        ({"k_pth": 1.0}, "k_pth"),
    ],
)
def test_invalid_parameters_name_the_culprit(params, culprit):
    with pytest.raises(GuidanceError, match=culprit):
        make_law("vgr", params)


def test_registry_builds_the_law_with_defaults():
    law = make_law("vgr")
    assert isinstance(law, VirtualGuidanceRoute)
    assert law.params.avoidance and law.params.route_form == "blended"


def test_on_slot_and_aligned_commands_the_leader_velocity():
    s = state([[0.0, 300.0, -3000.0]], [[170.0, 0.0, 0.0]], [[0.0, 300.0, -3000.0]])
    out = make_law("vgr").compute(s)
    assert out.velocity[0] == pytest.approx([170.0, 0.0, 0.0], abs=1e-9)
    assert out.info["d_k"][0] == 1.0


def test_behind_and_left_of_slot_speeds_up_and_turns_right():
    # slot 200 m ahead and 100 m right (east) of the wingman, leader heading north
    s = state([[0.0, 0.0, -3000.0]], [[170.0, 0.0, 0.0]], [[200.0, 100.0, -3000.0]])
    v = make_law("vgr").compute(s).velocity[0]
    assert np.linalg.norm(v) > 170.0
    assert heading(v) > 0.0  # right turn
    low = state([[0.0, 0.0, -2900.0]], [[170.0, 0.0, 0.0]], [[0.0, 0.0, -3000.0]])
    assert make_law("vgr").compute(low).velocity[0, 2] < 0.0  # 100 m low: climb (NED -z)


def test_printed_route_form_cannot_direct_a_far_wingman():
    # 2 km to the side, outside the outer ellipse: d_k = 0
    s = state([[0.0, -2000.0, -3000.0]], [[170.0, 0.0, 0.0]], [[0.0, 0.0, -3000.0]])
    printed = make_law("vgr", {"route_form": "printed"}).compute(s)
    blended = make_law("vgr").compute(s)
    assert printed.info["d_k"][0] == 0.0
    assert heading(printed.velocity[0]) == pytest.approx(0.0, abs=1e-9)  # just flies parallel
    assert heading(blended.velocity[0]) > math.radians(5)  # heads for the slot


def test_subset_rows_match_the_full_computation():
    pos = [[0.0, 0.0, -3000.0], [-500.0, 400.0, -3000.0], [-800.0, -700.0, -3050.0]]
    vel = [[170.0, 0.0, 0.0], [180.0, -10.0, 0.0], [175.0, 15.0, 0.0]]
    slots = [[0.0, 0.0, -3000.0], [0.0, 300.0, -3000.0], [0.0, -300.0, -3000.0]]
    full = make_law("vgr").compute(state(pos, vel, slots, leader=0)).velocity
    one = make_law("vgr").compute(state(pos, vel, slots, leader=0), who=np.array([2])).velocity
    assert one[0] == pytest.approx(full[2])


def crossing(health=(1.0, 1.0), priority=(1.0, 1.0), params=None):
    """Two wingmen whose straight tracks meet at (1000, 0) in 5 s, slots straight ahead."""
    pos = np.array([[0.0, 0.0, -3000.0], [1000.0, -850.0, -3000.0]])
    vel = np.array([[200.0, 0.0, 0.0], [0.0, 170.0, 0.0]])
    slots = pos + 3.0 * vel  # each slot ahead on its own track
    s = state(pos, vel, slots, health=health, priority=priority)
    law = make_law("vgr", params or {})
    return law.compute(s), make_law("vgr", {**(params or {}), "avoidance": False}).compute(s)


def test_lower_priority_vehicle_is_the_one_that_avoids():
    out, base = crossing(health=(1.0, 0.2))
    # vehicle 2 is in poor health: higher table value = lower priority -> it avoids
    assert list(out.info["avoiding"]) == [False, True]
    assert out.info["priority_value"][1] > out.info["priority_value"][0]
    assert out.velocity[0] == pytest.approx(base.velocity[0])  # the other holds its course
    assert not np.allclose(out.velocity[1], base.velocity[1])
    swapped, _ = crossing(health=(0.2, 1.0))
    assert list(swapped.info["avoiding"]) == [True, False]
    inverted, _ = crossing(health=(1.0, 0.2), params={"priority_rule": "inverted"})
    assert list(inverted.info["avoiding"]) == [True, False]


def test_ties_are_broken_by_the_hierarchy():
    out, _ = crossing(priority=(1.0, 5.0), params={"tie_tolerance": 1.0})
    assert list(out.info["avoiding"]) == [True, False]  # vehicle 1 has the lower priority
    out, _ = crossing(priority=(5.0, 1.0), params={"tie_tolerance": 1.0})
    assert list(out.info["avoiding"]) == [False, True]
    out, _ = crossing(priority=(1.0, 1.0), params={"tie_tolerance": 1.0})
    assert list(out.info["avoiding"]) == [False, True]  # equal: the higher id gives way


def test_without_avoidance_nobody_avoids():
    _, base = crossing(health=(1.0, 0.2))
    assert not base.info["avoiding"].any()
    assert base.info["risk_max"] == pytest.approx([0.0, 0.0])


def test_avoider_gives_way_by_slowing_and_changing_altitude():
    out, base = crossing(health=(1.0, 0.2))
    # the other is ahead of vehicle 2's beam: it slows to pass behind, and it climbs or
    # descends (same altitude: the avoider climbs)
    assert np.linalg.norm(out.velocity[1]) < np.linalg.norm(base.velocity[1]) - 5.0
    assert out.velocity[1, 2] < -1.0


def crossing_state(health, t=0.0):
    pos = np.array([[0.0, 0.0, -3000.0], [1000.0, -850.0, -3000.0]])
    vel = np.array([[200.0, 0.0, 0.0], [0.0, 170.0, 0.0]])
    return state(pos, vel, pos + 3.0 * vel, health=health, t=t)


def test_conflict_decision_is_latched_until_the_risk_subsides():
    latched = make_law("vgr")
    fresh = make_law("vgr", {"latch_decisions": False})
    for law in (latched, fresh):
        assert list(law.compute(crossing_state((1.0, 0.2))).info["avoiding"]) == [False, True]
    # health flips a moment later: the latched law keeps vehicle 2 avoiding
    later = crossing_state((0.2, 1.0), t=0.05)
    assert list(latched.compute(later).info["avoiding"]) == [False, True]
    assert list(fresh.compute(later).info["avoiding"]) == [True, False]
    # once the pair is no longer in conflict the decision is forgotten
    apart = state([[0.0, 0.0, -3000.0], [0.0, 2000.0, -3000.0]],
                  [[170.0, 0.0, 0.0], [170.0, 0.0, 0.0]],
                  [[600.0, 0.0, -3000.0], [600.0, 2000.0, -3000.0]], t=0.1)  # fmt: skip
    assert not latched.compute(apart).info["avoiding"].any()
    assert list(latched.compute(crossing_state((0.2, 1.0), t=0.15)).info["avoiding"]) == [
        True,
        False,
    ]


def test_two_agents_computing_their_own_rows_agree_who_avoids():
    s = crossing_state((0.6, 0.6))
    a = make_law("vgr").compute(s, who=np.array([0])).info["avoiding"][0]
    b = make_law("vgr").compute(s, who=np.array([1])).info["avoiding"][0]
    assert a != b  # exactly one of them gives way


def test_side_by_side_inside_the_protected_zone_is_a_conflict():
    pos = [[0.0, 0.0, -3000.0], [0.0, 80.0, -3000.0]]
    vel = [[170.0, 0.0, 0.0], [170.0, 0.0, 0.0]]
    slots = [[0.0, 0.0, -3000.0], [0.0, 80.0, -3000.0]]
    on = make_law("vgr").compute(state(pos, vel, slots))
    off = make_law("vgr", {"protect_radius": 0.0}).compute(state(pos, vel, slots))
    assert on.info["avoiding"].sum() == 1
    assert not off.info["avoiding"].any()  # the printed TTCA alone sees no closing, no risk


@pytest.mark.parametrize(
    "params",
    [
        {"route_form": "printed", "route_direction": "printed"},
        {"slot_form": "printed"},
        {"blend": "switch"},
        {"climb_law": "printed_rate"},
        {"speed_feedforward": "leader", "turn_feedforward": False, "cross_track_sat": 0.0},
        {"risk_time": "own", "latch_decisions": False, "avoid_side_rule": "miss"},
    ],
)
def test_printed_options_run(params):
    pos = [[0.0, 0.0, -3000.0], [-900.0, 700.0, -2900.0], [-400.0, -500.0, -3000.0]]
    vel = [[170.0, 0.0, 0.0], [190.0, -20.0, 2.0], [160.0, 30.0, 0.0]]
    slots = [[0.0, 0.0, -3000.0], [0.0, 300.0, -3000.0], [0.0, -300.0, -3000.0]]
    law = make_law("vgr", {**params, "leader_speed": 170.0})
    for k in range(3):
        s = state(pos, vel, slots, leader=0, t=0.05 * k)
        s.waypoint = np.array([20000.0, 0.0, -3000.0])
        out = law.compute(s)
        assert np.all(np.isfinite(out.velocity))
        speed = np.linalg.norm(out.velocity, axis=1)
        assert np.all((speed >= 120.0 - 1e-6) & (speed <= 250.0 + 1e-6))


def test_params_for_speed_rescales_distances_and_gains():
    from companion.guidance.vgr import params_for_speed

    p = params_for_speed(17.0)
    assert p["delta"] == pytest.approx(50.0)
    assert p["v_min"] == pytest.approx(12.0) and p["v_max"] == pytest.approx(25.0)
    assert p["k_path"] * 17.0 == pytest.approx(0.0015 * 170.0)  # same lateral dynamics
    assert p["protect_radius"] == pytest.approx(15.0)
    law = make_law("vgr", p)
    assert law.params.outer_ellipse == pytest.approx((200.0, 60.0))
    assert params_for_speed(17.0, leader_speed=17.0)["leader_speed"] == 17.0
    with pytest.raises(ValueError, match="cruise_speed"):
        params_for_speed(0.0)
    with pytest.raises(ValueError, match="v_min"):
        params_for_speed(17.0, v_min=30.0)
