"""TTCA collision risk U_ij: hand values from the printed formula and its properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.guidance.vgr_risk import (
    U_CAP,
    alignment_side,
    avoidance_side,
    collision_risk,
    conflict_times,
    vertical_side,
)

K = {"k_t": 1.0, "k_tij": 100.0, "k_d": 0.0278}


def _one(p_i, v_i, p_j, v_j, **kw):
    u, ct = collision_risk(
        np.array([p_i], float), np.array([v_i], float), np.array([p_j], float),
        np.array([v_j], float), **{**K, **kw},
    )  # fmt: skip
    return float(u[0]), ct


def test_crossing_tracks_times_and_risk_by_hand():
    # i north at 100 m/s from the origin, j east at 100 m/s from (1000, -1000): both reach
    # (1000, 0) at t = 10 s, same altitude -> U = 1 / (K_t * 10^2)
    u, ct = _one((0, 0, -3000), (100, 0, 0), (1000, -1000, -3000), (0, 100, 0))
    assert ct.t_i[0] == pytest.approx(10.0)
    assert ct.t_j[0] == pytest.approx(10.0)
    assert ct.d_z[0] == pytest.approx(0.0)
    assert u == pytest.approx(1.0 / 100.0)
    # j 500 m further back: t_j = 15 s -> U = 1 / (10^2 + 100 * 5^2)
    u, ct = _one((0, 0, -3000), (100, 0, 0), (1000, -1500, -3000), (0, 100, 0))
    assert ct.t_j[0] == pytest.approx(15.0)
    assert u == pytest.approx(1.0 / 2600.0)
    # the printed first term uses the own time: U_ji = 1 / (15^2 + 100 * 5^2)
    u_ji, _ = _one((1000, -1500, -3000), (0, 100, 0), (0, 0, -3000), (100, 0, 0), risk_time="own")
    assert u_ji == pytest.approx(1.0 / 2725.0)
    # 100 m vertical separation: + K_d * 100^2
    u, ct = _one((0, 0, -3000), (100, 0, 0), (1000, -1000, -3100), (0, 100, 0))
    assert ct.d_z[0] == pytest.approx(100.0)
    assert u == pytest.approx(1.0 / (100.0 + 0.0278 * 100.0**2))


def test_no_risk_when_diverging_or_crossing_point_behind():
    u, _ = _one((0, 0, 0), (100, 0, 0), (-1000, -1000, 0), (0, -100, 0))
    assert u == 0.0
    # tracks cross at (-500, 0), behind i: t_i < 0
    u, ct = _one((0, 0, 0), (100, 0, 0), (-500, -1000, 0), (0, 100, 0))
    assert ct.t_i[0] < 0 and u == 0.0


def test_parallel_tracks_use_closest_approach():
    # in-trail overtaking: tau = 1000 / 50 = 20 s -> U = 1 / 20^2
    u, ct = _one((0, 0, 0), (200, 0, 0), (1000, 0, 0), (150, 0, 0))
    assert ct.t_i[0] == pytest.approx(20.0) and ct.t_j[0] == pytest.approx(20.0)
    assert u == pytest.approx(1.0 / 400.0)
    # same, 200 m to the side (> parallel_miss 150 m): no conflict
    u, _ = _one((0, 0, 0), (200, 0, 0), (1000, 200, 0), (150, 0, 0))
    assert u == 0.0


def test_protected_zone_keeps_side_by_side_pairs_in_conflict():
    # 100 m apart, same velocity, 50 m vertical: not closing, but inside the zone
    u, ct = _one((0, 0, 0), (170, 0, 0), (0, 86.6, -50), (170, 0, 0), protect_radius=150.0)
    assert ct.t_i[0] == 0.0
    assert u == pytest.approx(1.0 / (0.0278 * 50.0**2))
    u0, _ = _one((0, 0, 0), (170, 0, 0), (0, 86.6, -50), (170, 0, 0), protect_radius=0.0)
    assert u0 == 0.0
    same, _ = _one((0, 0, 0), (170, 0, 0), (0, 50, 0), (170, 0, 0), protect_radius=150.0)
    assert same == U_CAP


vec = st.tuples(st.floats(-3000, 3000), st.floats(-3000, 3000), st.floats(-300, 300))
vel = st.tuples(st.floats(-250, 250), st.floats(-250, 250), st.floats(-30, 30))


@settings(max_examples=150, deadline=None)
@given(vec, vel, vec, vel)
def test_risk_symmetric_in_i_and_j(p_i, v_i, p_j, v_j):
    u_ij, _ = _one(p_i, v_i, p_j, v_j, protect_radius=150.0)
    u_ji, _ = _one(p_j, v_j, p_i, v_i, protect_radius=150.0)
    assert u_ij == pytest.approx(u_ji, rel=1e-9, abs=1e-15)
    assert u_ij >= 0.0


@settings(max_examples=150, deadline=None)
@given(vec, vel, vel)
def test_zero_risk_for_diverging_vehicles(p_i, v_i, v_j):
    p_i = np.array(p_i)
    w = np.array(v_j) - np.array(v_i)
    if np.linalg.norm(w) < 1e-3:
        return
    # place j so the range is opening: r = p_j - p_i along +w, beyond the protected zone
    p_j = p_i + 500.0 * w / np.linalg.norm(w)
    u, _ = _one(p_i, v_i, p_j, v_j, protect_radius=150.0)
    assert u == 0.0


@settings(max_examples=60, deadline=None)
@given(st.floats(200, 5000), st.floats(50, 250))
def test_risk_grows_as_a_head_on_pair_closes(dist, speed):
    near, _ = _one((0, 0, 0), (speed, 0, 0), (dist, 0, 0), (-speed, 0, 0))
    far, _ = _one((0, 0, 0), (speed, 0, 0), (dist * 1.5, 0, 0), (-speed, 0, 0))
    assert near > far > 0.0


def test_conflict_times_vectorised():
    ct = conflict_times(np.zeros((3, 3)), np.tile([100.0, 0, 0], (3, 1)),
                        np.array([[1000.0, -1000, 0], [1000, -1500, 0], [-1, -1, 0]]),
                        np.array([[0.0, 100, 0], [0, 100, 0], [0, -100, 0]]))  # fmt: skip
    assert ct.t_i[:2] == pytest.approx([10.0, 10.0])
    assert ct.t_j[:2] == pytest.approx([10.0, 15.0])
    assert list(ct.valid) == [True, True, False]


def test_avoidance_sides():
    v = np.array([[100.0, 0.0, 0.0]])
    # the other passes on our right (east): turn left; on the left: turn right; dead ahead: right
    assert avoidance_side(v, np.array([[0.0, 50.0, 0.0]]))[0] == -1.0
    assert avoidance_side(v, np.array([[0.0, -50.0, 0.0]]))[0] == 1.0
    assert avoidance_side(v, np.zeros((1, 3)))[0] == 1.0
    # crossing tracks: turn toward the other's track so they become parallel
    assert alignment_side(v, np.array([[0.0, 100.0, 0.0]]), np.zeros((1, 3)))[0] == 1.0
    assert alignment_side(v, np.array([[0.0, -100.0, 0.0]]), np.zeros((1, 3)))[0] == -1.0
    # near parallel: falls back to growing the miss
    assert alignment_side(v, np.array([[100.0, 1.0, 0.0]]), np.array([[0.0, 50.0, 0]]))[0] == -1
    assert vertical_side(np.array([-3100.0]), np.array([-3000.0]))[0] == 1.0  # above: climb
    assert vertical_side(np.array([-2900.0]), np.array([-3000.0]))[0] == -1.0
