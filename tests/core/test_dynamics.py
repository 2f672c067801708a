"""The shared dynamics: limits hold, states converge, fixed-wing obeys its envelope."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.core.dynamics import FixedWingModel, KinematicState, MulticopterModel, make_model


def test_multicopter_tracks_velocity_within_px4_limits():
    m = MulticopterModel()
    s = KinematicState.create(np.array([[0.0, 0.0, -10.0]]))
    for _ in range(400):
        m.step(s, np.array([[30.0, 0.0, -10.0]]), 0.02)
    # MPC_XY_VEL_MAX 12, MPC_Z_VEL_MAX_UP 3
    assert s.vel[0, 0] == np.float64(s.vel[0, 0])
    assert abs(s.vel[0, 0] - 12.0) < 1e-3 and abs(s.vel[0, 2] + 3.0) < 1e-3


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-50, 50), min_size=3, max_size=3),
    st.floats(0.005, 0.05),
)
def test_multicopter_acceleration_bounded(cmd, dt):
    m = MulticopterModel(max_acc=4.0)
    s = KinematicState.create(np.array([[0.0, 0.0, -20.0]]))
    prev = s.vel.copy()
    for _ in range(20):
        m.step(s, np.array([cmd]), dt)
        acc = np.linalg.norm(s.vel - prev) / dt
        assert acc <= 4.0 + 1e-6
        prev = s.vel.copy()


def test_multicopter_stops_at_ground():
    m = MulticopterModel()
    s = KinematicState.create(np.array([[0.0, 0.0, -0.2]]))
    for _ in range(100):
        m.step(s, np.array([[0.0, 0.0, 1.5]]), 0.02)
    assert s.pos[0, 2] == 0.0 and s.vel[0, 2] <= 0.0


def test_fixed_wing_envelope_and_turn_rate():
    m = FixedWingModel(v_min=15, v_max=25, psi_dot_max=math.radians(10))
    s = KinematicState.create(np.array([[0.0, 0.0, -100.0]]), vel=np.array([[20.0, 0, 0]]))
    track0 = s.track.copy()
    dt = 0.05
    for _ in range(20):  # command a hard turn to the east at a speed below v_min
        m.step(s, np.array([[0.0, 5.0, 0.0]]), dt)
    assert 15.0 - 1e-9 <= s.airspeed[0] <= 25.0
    turned = abs(float(s.track[0] - track0[0]))
    assert turned <= math.radians(10) * 20 * dt + 1e-9
    assert turned > 0.1


def test_fixed_wing_converges_to_commanded_heading():
    m = FixedWingModel()
    s = KinematicState.create(np.array([[0.0, 0.0, -100.0]]), vel=np.array([[20.0, 0, 0]]))
    for _ in range(1000):
        m.step(s, np.array([[0.0, -20.0, 0.0]]), 0.05)
    assert abs(s.track[0] + math.pi / 2) < 1e-3
    assert abs(s.vel[0, 1] + 20.0) < 0.05


def test_min_turn_radius_formula():
    m = FixedWingModel(v_min=160.0)
    # R_min = V_min^2 / (g sqrt(n^2 - 1))
    assert math.isclose(m.min_turn_radius(3.0), 160.0**2 / (9.80665 * math.sqrt(8.0)))


def test_make_model_rejects_unknown_airframe():
    try:
        make_model("blimp")
    except ValueError as exc:
        assert "blimp" in str(exc)
    else:
        raise AssertionError("unknown airframe accepted")


def test_multicopter_holds_position_in_a_steady_wind():
    """PX4's velocity loop tracks the command over ground: in a steady 4 m/s wind a vehicle
    commanded to hover is pushed off by a transient and then holds (it used to drift at the
    full wind speed), and the velocity it reports is over ground."""

    m = MulticopterModel()
    st = KinematicState.create(np.zeros((1, 3)))
    wind = np.array([[4.0, 0.0, 0.0]])
    dt = 0.02
    trace = []
    for _ in range(int(60 / dt)):
        before = st.pos.copy()
        m.step(st, np.zeros((1, 3)), dt, wind=wind)
        assert np.allclose((st.pos - before) / dt, st.vel)  # reported velocity = ground
        trace.append(st.pos[0, 0])
    assert max(trace) < 4.0 * m.wind_tau  # bounded: the integrator learnt the wind
    assert abs(st.vel[0, 0]) < 0.05  # and the vehicle holds
    assert trace[-1] - trace[int(50 / dt)] < 0.5


def test_multicopter_without_wind_is_unchanged_by_the_wind_loop():

    m = MulticopterModel()
    a = KinematicState.create(np.full((2, 3), -50.0))
    b = KinematicState.create(np.full((2, 3), -50.0))
    cmd = np.array([[3.0, 1.0, -0.5], [0.0, -2.0, 0.5]])
    for _ in range(200):
        m.step(a, cmd, 0.05)
        m.step(b, cmd, 0.05, wind=np.zeros((1, 3)))
    assert np.allclose(a.pos, b.pos) and np.allclose(a.vel, b.vel)
    assert np.allclose(a.vel, cmd, atol=1e-3)
