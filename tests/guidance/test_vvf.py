"""Velocity vector field law: formulas against hand values, properties, errors, closed loop."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.guidance import FormationState, GuidanceError, make_law
from companion.guidance.vvf import (
    VelocityVectorField,
    follower_traction,
    guidance_velocity,
    leader_traction,
    omega,
    rotate_quarter,
)

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
ORIGIN = np.zeros((1, 3))


def _mag(v: np.ndarray) -> float:
    return float(np.linalg.norm(v))


# --- traction -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "d, expected",
    [
        (50.0, 4 * 300**2 / 100),  # (0, S1]: k1*Sm^2/S1 (3600 m/s, the erratum)
        (100.0, 4 * 300**2 / 100),  # S1 belongs to the first piece
        (200.0, 4 * 300**2 / 200**2),  # (S1, Sm]: k1*Sm^2/d^2 = 9
        (300.0, 4.0),  # Sm: second piece, continuous with the third
        (400.0, 4.0),  # beyond Sm: k1
    ],
)
def test_leader_traction_printed_pieces(d: float, expected: float) -> None:
    target = np.array([[d, 0.0, 0.0]])
    v = leader_traction(target, ORIGIN, 4.0, 100.0, 300.0, printed=True)
    assert _mag(v) == pytest.approx(expected)
    assert v[0, 0] > 0 and abs(v[0, 1]) < 1e-12


@pytest.mark.parametrize("d, expected", [(0.0, 0.0), (50.0, 2.0), (100.0, 4.0), (1000.0, 4.0)])
def test_leader_traction_smooth(d: float, expected: float) -> None:
    target = np.array([[0.0, d, 0.0]])
    v = leader_traction(target, ORIGIN, 4.0, 100.0, 300.0, printed=False)
    assert _mag(v) == pytest.approx(expected)


@pytest.mark.parametrize("d", [1.0, 25.0, 50.0, 51.0, 500.0])
def test_follower_traction_printed_is_constant_speed(d: float) -> None:
    v = follower_traction(np.array([[0.0, -d, 0.0]]), ORIGIN, 4.0, 50.0, printed=True)
    assert _mag(v) == pytest.approx(4.0)
    assert v[0, 1] < 0


@pytest.mark.parametrize("d, expected", [(0.0, 0.0), (25.0, 2.0), (50.0, 4.0), (120.0, 4.0)])
def test_follower_traction_proportional(d: float, expected: float) -> None:
    ref = np.array([3.0, 0.0, 0.0])
    v = follower_traction(np.array([[0.0, d, 0.0]]), ORIGIN, 4.0, 50.0, False, ref)
    assert v[0, 0] == pytest.approx(3.0)  # leader velocity fed forward
    assert v[0, 1] == pytest.approx(expected)


# --- threat field ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "d, expected",
    [
        (5.0, 2 * (80 / 20) ** 2),  # inside b1: capped at k3*(Rmax/b1)^2 = 32
        (20.0, 32.0),
        (40.0, 2 * (80 / 40) ** 2),  # 8
        (80.0, 2.0),  # at Rmax: k3
        (80.001, 0.0),
    ],
)
def test_omega_pieces(d: float, expected: float) -> None:
    assert float(omega(np.array(d), 2.0, 80.0, 20.0)) == pytest.approx(expected)


@settings(max_examples=60, deadline=None)
@given(
    d1=st.floats(0.1, 200.0),
    d2=st.floats(0.1, 200.0),
    k=st.floats(0.1, 10.0),
)
def test_omega_zero_beyond_range_and_growing_inward(d1: float, d2: float, k: float) -> None:
    near, far = sorted((d1, d2))
    w_near = float(omega(np.array(near), k, 80.0, 20.0))
    w_far = float(omega(np.array(far), k, 80.0, 20.0))
    assert w_near >= w_far
    if far > 80.0:
        assert w_far == 0.0
    if near <= 80.0:
        assert w_near >= k - 1e-12


def test_rotation_matches_printed_matrix() -> None:
    v = np.array([1.0, 0.0, 0.0])  # north
    # R(-pi/2) (n, e) = (e, -n); R(+pi/2) (n, e) = (-e, n)
    assert np.allclose(rotate_quarter(v, -1.0), [0.0, -1.0, 0.0])
    assert np.allclose(rotate_quarter(v, +1.0), [0.0, 1.0, 0.0])
    th = -math.pi / 2
    r = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    w = np.array([0.3, -2.0, 0.0])
    assert np.allclose(rotate_quarter(w, -1.0)[:2], r @ w[:2])


@settings(max_examples=80, deadline=None)
@given(
    vp=st.tuples(st.floats(-50, 50), st.floats(-50, 50)),
    vt=st.tuples(st.floats(-10, 10), st.floats(-10, 10)),
)
def test_guidance_perpendicular_and_toward_traction(vp, vt) -> None:
    v_p = np.array([vp[0], vp[1], 0.0])
    v_t = np.array([vt[0], vt[1], 0.0])
    v_g = guidance_velocity(v_p, v_t)
    assert abs(float(v_g @ v_p)) <= 1e-9 * (1 + _mag(v_p) ** 2)
    assert _mag(v_g) == pytest.approx(_mag(v_p), abs=1e-9)
    assert float(v_g @ v_t) >= -1e-9 * (1 + _mag(v_p) * _mag(v_t))


# --- the law on hand-built states -----------------------------------------------------------


def _state(pos, slot=None, leader=-1, priority=None, ref_vel=(0.0, 0.0, 0.0), waypoint=None):
    pos = np.asarray(pos, dtype=float)
    n = len(pos)
    return FormationState(
        t=0.0,
        dt=0.1,
        ids=np.arange(1, n + 1),
        pos=pos,
        vel=np.zeros((n, 3)),
        slot_pos=pos.copy() if slot is None else np.asarray(slot, dtype=float),
        slot_offset=np.zeros((n, 3)),
        leader=leader,
        ref_vel=np.asarray(ref_vel, dtype=float),
        waypoint=None if waypoint is None else np.asarray(waypoint, dtype=float),
        priority=None if priority is None else np.asarray(priority, dtype=float),
        max_speed=100.0,
    )


def test_two_vehicle_total_by_hand() -> None:
    law = make_law("vvf", {"priority_scaling": "none"})
    s = _state([[0.0, 0.0, 0.0], [40.0, 0.0, 0.0]])
    out = law.compute(s)
    # V_p on row 0 from row 1: omega(40) = 8 along (p0 - p1) = south; traction zero -> tie ->
    # R(-pi/2)(-8, 0) = (0, 8): east.
    assert np.allclose(out.velocity[0], [-8.0, 8.0, 0.0])
    assert np.allclose(out.velocity[1], [8.0, -8.0, 0.0])
    # symmetric pair: the repulsions are equal and opposite
    assert np.allclose(out.info["v_avoid"][0] + out.info["v_avoid"][1], 0.0)


def test_no_avoidance_is_traction_only() -> None:
    law = make_law("vvf", {"avoidance": False})
    s = _state([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]], slot=[[0.0, 25.0, 0.0], [10.0, 0.0, 0.0]])
    out = law.compute(s)
    assert np.allclose(out.velocity, [[0.0, 2.0, 0.0], [0.0, 0.0, 0.0]])
    assert not out.info["avoiding"].any()


def test_beyond_threat_radius_no_avoidance() -> None:
    law = make_law("vvf")
    s = _state([[0.0, 0.0, 0.0], [80.5, 0.0, 0.0]])
    out = law.compute(s)
    assert np.allclose(out.velocity, 0.0)


def test_leader_avoidance_only_on_followers() -> None:
    law = make_law("vvf", {"priority_scaling": "none"})
    # row 0 leader at the origin with its waypoint right where it is; follower 40 m east
    s = _state([[0.0, 0.0, 0.0], [0.0, 40.0, 0.0]], leader=0, waypoint=[0.0, 0.0, 0.0])
    out = law.compute(s)
    # V_LF = k4*(80/40)^2 = 12 m/s east on the follower, none on the leader
    assert np.allclose(out.info["v_leader_avoid"][1], [0.0, 12.0, 0.0])
    assert np.allclose(out.info["v_leader_avoid"][0], 0.0)
    # the leader still feels the follower's threat field (8 m/s west plus its rotation)
    assert _mag(out.info["v_avoid"][0]) == pytest.approx(8.0 * math.sqrt(2))


@settings(max_examples=40, deadline=None)
@given(d=st.floats(1.0, 79.0), p_low=st.floats(0.0, 5.0), gap=st.floats(0.1, 5.0))
def test_lower_priority_avoids_more(d: float, p_low: float, gap: float) -> None:
    law = make_law("vvf")
    s = _state([[0.0, 0.0, 0.0], [d, 0.0, 0.0]], priority=[p_low, p_low + gap])
    v = law.compute(s).info["v_avoid"]
    assert _mag(v[0]) > _mag(v[1])
    assert _mag(v[0]) / _mag(v[1]) == pytest.approx(1.5**2)
    printed = make_law("vvf", {"priority_scaling": "printed"}).compute(s).info["v_avoid"]
    assert _mag(printed[0]) < _mag(printed[1])


def test_leader_has_right_of_way_even_with_equal_mission_priorities() -> None:
    law = make_law("vvf")
    s = _state(
        [[0.0, 0.0, 0.0], [0.0, 40.0, 0.0]],
        leader=0,
        waypoint=[0.0, 0.0, 0.0],
        priority=[1.0, 1.0],
    )
    v = law.compute(s).info["v_avoid"]
    assert _mag(v[0]) == pytest.approx(_mag(v[1]) / 1.5**2)


def test_subset_rows_match_full_computation() -> None:
    rng = np.random.default_rng(3)
    pos = rng.uniform(-100, 100, size=(12, 3))
    slot = pos + rng.uniform(-30, 30, size=(12, 3))
    s = _state(pos, slot=slot, leader=2, waypoint=[500.0, 0.0, 0.0])
    law = VelocityVectorField()
    full = law.compute(s).velocity
    part = law.compute(s, np.array([2, 7])).velocity
    assert np.allclose(part, full[[2, 7]])


def test_large_fleet_uses_tree_and_matches_dense() -> None:
    rng = np.random.default_rng(1)
    pos = rng.uniform(0, 1500, size=(300, 3))
    s = _state(pos)
    law = VelocityVectorField()
    full = law.compute(s).velocity
    part = law.compute(s, np.arange(0, 300, 37)).velocity
    assert np.allclose(part, full[np.arange(0, 300, 37)])
    assert np.isfinite(full).all()


@pytest.mark.parametrize(
    "params, culprit",
    [
        ({"s1": 400.0}, "s1"),
        ({"b1": 90.0}, "b1"),
        ({"b2": -1.0}, "b2"),
        ({"r_max": 0.0}, "r_max"),
        ({"priority_factor": 0.5}, "priority_factor"),
        ({"k5": 1.0}, "k5"),
        ({"follower_traction": "magic"}, "follower_traction"),
    ],
)
def test_invalid_parameters_name_the_culprit(params, culprit) -> None:
    with pytest.raises(GuidanceError, match=culprit):
        make_law("vvf", params)


# The paper's two experiments run through companion.sim in test_vvf_experiments.py.
