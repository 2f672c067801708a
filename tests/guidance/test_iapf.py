"""Improved APF + consistency and the traditional APF: formulas, law, properties, experiment."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.guidance import FormationState, GuidanceError, Obstacles, make_law
from companion.guidance.iapf import ImprovedAPF, TraditionalAPF
from companion.guidance.iapf_forces import (
    balance_force,
    damping_force,
    loop_force,
    obstacle_magnitude,
    repulsion_magnitude,
    sal,
    target_force,
)
from companion.guidance.iapf_metrics import excursions, recovery_time
from companion.mission.loader import load_mission
from companion.mission.schema import Sphere

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
O3 = np.zeros((1, 3))


# --- sal ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "x, expected",
    [
        (0.5, 10 * 0.5**0.1),  # |x| > sqrt(b): p |x|^a sign(x)
        (-0.5, -10 * 0.5**0.1),
        (3.0, 10 * 3.0**0.1),
        (0.05, 10 * 0.05 * 0.01 ** (-0.45)),  # x^2 <= b: linear, p x b^((a-1)/2)
        (0.1, 10 * 0.1 * 0.01 ** (-0.45)),  # the boundary belongs to the linear piece
        (0.0, 0.0),
    ],
)
def test_sal_fal_pieces(x: float, expected: float) -> None:
    assert float(sal(np.array(x), 10.0, 0.1, 0.01)) == pytest.approx(expected)


def test_sal_pieces_meet_at_the_boundary() -> None:
    edge = math.sqrt(0.01)
    inside = float(sal(np.array(edge), 10.0, 0.1, 0.01))
    outside = float(sal(np.array(edge * (1 + 1e-9)), 10.0, 0.1, 0.01))
    assert inside == pytest.approx(outside, rel=1e-6)


@given(st.floats(-50, 50), st.floats(-50, 50), st.floats(0.05, 1.0), st.floats(1e-3, 1.0))
def test_sal_is_odd_restoring_and_monotone(x1, x2, a, b) -> None:
    s1, s2 = sal(np.array([x1, x2]), 7.0, a, b)
    assert float(sal(np.array(-x1), 7.0, a, b)) == pytest.approx(-s1, abs=1e-12)
    assert s1 * x1 >= 0.0
    if x1 < x2:
        assert s1 <= s2 + 1e-12


def test_sal_printed_is_not_restoring() -> None:
    x = np.array([-0.5, 0.5])
    s = sal(x, 10.0, 0.1, 0.01, form="printed")
    # x^a / (2 p x) with sign-preserving powers: |x|^(a-1) / (2p) > 0 on both sides
    np.testing.assert_allclose(s, 0.5 ** (0.1 - 1) / 20.0)
    assert float(sal(np.array(0.05), 10.0, 0.1, 0.01, form="printed")) == pytest.approx(
        0.05 * 10 * 0.05**2 / 0.01**0.9
    )


# --- forces ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "d, printed, saturated",
    [(12.0, 12.0, 10.0), (10.0, 10.0, 10.0), (5.0, 10.0, 5.0), (0.5, 10.0, 0.5)],
)
def test_target_force_pieces(d: float, printed: float, saturated: float) -> None:
    tgt = np.array([[0.0, d, 0.0]])
    fp = target_force(O3, tgt, 1.0, 10.0, "printed")
    fs = target_force(O3, tgt, 1.0, 10.0, "saturated")
    np.testing.assert_allclose(fp, [[0, printed, 0]])
    np.testing.assert_allclose(fs, [[0, saturated, 0]])
    f2 = target_force(O3, tgt, 2.0, 10.0, "printed")  # alpha1 only on the far piece
    assert np.linalg.norm(f2) == pytest.approx(2 * d if d >= 10 else 10.0)


def test_balance_force_threshold() -> None:
    np.testing.assert_allclose(balance_force(O3, [[0.004, 0, 0]], 1.0, 0.005), 0.0)
    np.testing.assert_allclose(balance_force(O3, [[0, 0, 3.0]], 2.0, 0.005), [[0, 0, 6.0]])


@given(st.floats(0.01, 0.0499), st.floats(0.01, 0.0499))
def test_repulsion_zero_beyond_range_growing_inside(d1: float, d2: float) -> None:
    m = repulsion_magnitude(np.array([d1, d2, 0.05, 0.2]), 10.0, 0.05)
    assert m[2] == 0.0 and m[3] == 0.0
    assert m[0] > 0 and m[1] > 0
    if d1 < d2:
        assert m[0] >= m[1]
    assert m[0] == pytest.approx(10.0 * (1 / d1 - 1 / 0.05) / d1**2)


def test_repulsion_printed_is_attractive() -> None:
    d = 0.03
    m = repulsion_magnitude(np.array([d]), 10.0, 0.05, "printed")[0]
    assert m == pytest.approx(10.0 * math.exp(d) / (math.exp(d) - math.exp(0.05)))
    assert m < 0


@pytest.mark.parametrize("d", [0.3, 1.0, 1.9])
def test_obstacle_force_is_the_negative_gradient(d: float) -> None:
    def u(r: float) -> float:
        return 0.5 * 400.0 * (1 / r - 1 / 2.0) ** 2

    h = 1e-6
    numeric = -(u(d + h) - u(d - h)) / (2 * h)
    assert obstacle_magnitude(np.array([d]), 400.0, 2.0)[0] == pytest.approx(numeric, rel=1e-5)
    printed = obstacle_magnitude(np.array([d]), 400.0, 2.0, "printed")[0]
    assert printed == pytest.approx(400.0 * (d - 2.0) / d**2)
    assert printed < 0  # toward the obstacle, the erratum
    assert obstacle_magnitude(np.array([2.0, 3.0]), 400.0, 2.0).tolist() == [0.0, 0.0]


def test_damping_force() -> None:
    np.testing.assert_allclose(damping_force(np.array([[1.0, -2.0, 0.5]]), 50.0), [[-50, 100, -25]])


@given(
    st.lists(st.floats(-20, 20), min_size=3, max_size=3),
    st.lists(st.floats(-20, 20), min_size=3, max_size=3),
)
@settings(max_examples=60)
def test_loop_force_is_normal_to_the_obstacle_force(ft, fo) -> None:
    ft, fo = np.array(ft), np.array(fo)
    m = np.array([0.3, 0.6, 0.9])
    fh = loop_force(ft, fo, 2.0, m)
    assert np.linalg.norm(fh) <= 2.0 + 1e-9
    if fo @ fo > 1e-6:
        assert abs(fh @ fo) <= 1e-6 * max(1.0, np.linalg.norm(fo))
    h1 = ft + 0.01 * m * (ft @ ft)
    if fo @ fo > 0:
        h1 = h1 - fo * (h1 @ fo) / (fo @ fo)
    np.testing.assert_allclose(fh, 2.0 * h1 / np.sqrt(h1 @ h1 + 1e-6), atol=1e-9)


# --- the law ----------------------------------------------------------------------------------


def _state(pos, t=0.0, dt=0.005, vel=None, ref=(0.0, 0.0, -10.0), offsets=None, **kw):
    pos = np.asarray(pos, dtype=float).reshape(-1, 3)
    n = len(pos)
    ref = np.asarray(ref, dtype=float)
    off = np.zeros((n, 3)) if offsets is None else np.asarray(offsets, dtype=float)
    return FormationState(
        t=t,
        dt=dt,
        ids=kw.pop("ids", np.arange(1, n + 1)),
        pos=pos,
        vel=np.zeros((n, 3)) if vel is None else np.asarray(vel, dtype=float),
        slot_pos=ref + off,
        slot_offset=off,
        ref_pos=ref,
        **kw,
    )


def test_one_tick_matches_the_protocol_by_hand() -> None:
    """u_i = v_d' - sal(E_x) - sal(E_v) - sum a_ij{...} + k1 F_b + k4 F_k; v = v0 + u dt."""
    ref = np.array([0.0, 0.0, -10.0])
    off = np.array([[2.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    pos = ref + off + np.array([[0.3, -0.02, 0.0], [0.0, 0.4, 0.1]])
    vel = np.array([[0.1, 0.0, 0.0], [0.0, -0.2, 0.0]])
    wp = np.array([30.0, 0.0, -10.0])
    law = ImprovedAPF({"topology": "all", "target_form": "saturated"})  # the hand sum's F_t
    out = law.compute(_state(pos, vel=vel, offsets=off, waypoint=wp))
    # leader at t=0: at ref_pos, at rest; v_d' = F_t (20 m > d_tmin: alpha1 d_tmin toward +x)
    a_d = np.array([10.0, 0.0, 0.0])
    np.testing.assert_allclose(out.leader_pos, ref)
    z = pos - off
    s = z + 3.0 * vel
    u = np.zeros((2, 3))
    for i in range(2):
        e_x = pos[i] - off[i] - ref
        e_v = vel[i]
        coupling = (s[i] - s[1 - i]) + (e_x + 3.0 * e_v)  # the other follower + the leader
        f_b = 1.0 * (ref + off[i] - pos[i])  # alpha2 d n
        u[i] = (
            a_d
            - np.array([float(sal(np.array(x), 10, 0.1, 0.01)) for x in e_x])
            - np.array([float(sal(np.array(x), 30, 0.1, 0.01)) for x in e_v])
            - coupling
            + 500.0 * f_b
            - 1.0 * 50.0 * vel[i]
        )
    np.testing.assert_allclose(out.velocity, vel + u * 0.005, rtol=1e-9, atol=1e-12)


def test_memory_is_by_vehicle_id_and_a_repeated_tick_is_idempotent() -> None:
    off = np.array([[2.0, 0, 0], [-2.0, 0, 0], [0, 2.0, 0]])
    pos = np.array([0, 0, -10.0]) + off + 0.2
    law = ImprovedAPF()
    a = law.compute(_state(pos, offsets=off, t=0.0)).velocity
    again = law.compute(_state(pos, offsets=off, t=0.0)).velocity
    np.testing.assert_allclose(a, again)
    b = law.compute(_state(pos, offsets=off, t=0.005)).velocity
    # the same vehicles in another row order give the same per-id commands
    law2 = ImprovedAPF()
    perm = np.array([2, 0, 1])
    law2.compute(_state(pos[perm], offsets=off[perm], t=0.0, ids=np.array([3, 1, 2])))
    b2 = law2.compute(_state(pos[perm], offsets=off[perm], t=0.005, ids=np.array([3, 1, 2])))
    np.testing.assert_allclose(b2.velocity, b[perm], atol=1e-12)


def test_substeps_bound_the_internal_step() -> None:
    """At 20 Hz (dt = 0.05) the law sub-steps to 0.01 s and stays bounded; one raw step
    of Table 2's stiff damping (alpha5 * dt = 2.5) would overshoot."""
    off = np.array([[2.0, 0, 0]])
    pos = np.array([[2.5, 0.0, -10.0]])
    law = ImprovedAPF()
    v = law.compute(_state(pos, offsets=off, dt=0.05, vel=np.array([[1.0, 0, 0]]))).velocity
    raw = ImprovedAPF({"max_dt": 0.05})
    vr = raw.compute(_state(pos, offsets=off, dt=0.05, vel=np.array([[1.0, 0, 0]]))).velocity
    assert np.linalg.norm(v) < np.linalg.norm(vr)


def test_rows_subset_match_the_full_computation() -> None:
    rng = np.random.default_rng(0)
    n = 150
    off = rng.uniform(-20, 20, (n, 3))
    pos = np.array([0, 0, -30.0]) + off + rng.normal(0, 0.3, (n, 3))
    obs = Obstacles(sphere_centers=np.array([[5.0, 5.0, -30.0]]), sphere_radii=np.array([1.0]))
    for cls in (ImprovedAPF, TraditionalAPF):
        full = cls({"d_safe": 1.5} if cls is ImprovedAPF else {"d_safe": 1.5})
        part = cls({"d_safe": 1.5})
        st_ = _state(pos, offsets=off, obstacles=obs)
        vf = full.compute(st_).velocity
        who = np.array([3, 77, 149])
        np.testing.assert_allclose(part.compute(st_, who).velocity, vf[who], atol=1e-9)


def test_avoidance_off_ignores_obstacles() -> None:
    obs = Obstacles(sphere_centers=np.array([[1.0, 0.0, -10.0]]), sphere_radii=np.array([0.5]))
    pos = np.array([[0.0, 0.0, -10.0]])
    on = TraditionalAPF().compute(_state(pos, obstacles=obs)).velocity
    off = TraditionalAPF({"avoidance": False}).compute(_state(pos, obstacles=obs)).velocity
    assert on[0, 0] < 0  # pushed away from the obstacle north of it
    np.testing.assert_allclose(off, 0.0)


def test_traditional_apf_is_first_order_attraction() -> None:
    off = np.array([[0.0, 3.0, 0.0]])
    pos = np.array([[0.0, 1.0, -10.0]])
    out = TraditionalAPF({"k_att": 0.5}).compute(_state(pos, offsets=off))
    np.testing.assert_allclose(out.velocity, [[0.0, 1.0, 0.0]])  # 0.5 * (3 - 1)


def _leader_run(law, obstacles, target, seconds: float, dt: float = 0.01) -> np.ndarray:
    st_ = _state(np.zeros((1, 3)), ref=(0.0, 0.0, 0.0), obstacles=obstacles, waypoint=target)
    for k in range(int(seconds / dt)):
        st_.t = k * dt
        led = law.leader_state(st_)
    return led.x


def test_loop_force_escapes_the_local_minimum_the_baseline_keeps() -> None:
    """An obstacle straight on the leader's path: F_t and F_o cancel. IAPF's loop force
    slides the leader around it; the traditional APF stays at the balance point."""
    target = np.array([12.0, 0.0, 0.0])
    obs = Obstacles(sphere_centers=np.array([[5.0, 0.0, 0.0]]), sphere_radii=np.array([1.0]))
    iapf = ImprovedAPF()
    x_i = _leader_run(iapf, obs, target, 105.0)
    x_a = _leader_run(TraditionalAPF(), obs, target, 40.0)
    assert x_a[0] < 4.0  # stuck in front of the obstacle
    assert np.linalg.norm(x_a[1:]) < 1e-9  # exactly on the line: no sideways force at all
    assert x_i[0] > 6.0  # past the obstacle
    assert iapf.loop_activations > 0


# --- parameters -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, params, culprit",
    [
        ("iapf", {"alpha": -1.0}, "alpha"),
        ("iapf", {"d_bmin": 20.0}, "d_bmin"),
        ("iapf", {"d_safe": 0.0}, "d_safe"),
        ("iapf", {"max_dt": 0.5}, "max_dt"),
        ("iapf", {"sal_form": "tanh"}, "sal_form"),
        ("iapf", {"k5": 1.0}, "k5"),
        ("apf", {"k_att": 0.0}, "k_att"),
        ("apf", {"alpha": 10.0}, "alpha"),  # not a baseline parameter
    ],
)
def test_invalid_parameters_name_the_culprit(name: str, params: dict, culprit: str) -> None:
    with pytest.raises(GuidanceError, match=culprit):
        make_law(name, params)


def test_bad_dt_and_shapes_are_reported() -> None:
    with pytest.raises(GuidanceError, match="dt"):
        ImprovedAPF().compute(_state(np.zeros((2, 3)), dt=0.0))
    with pytest.raises(GuidanceError, match="adjacency"):
        ImprovedAPF().compute(_state(np.zeros((2, 3)), adjacency=np.zeros((3, 3))))


# --- metrics -----------------------------------------------------------------------------------


def test_excursions_and_recovery() -> None:
    t = np.arange(10.0)
    e = np.array([0, 0.5, 1.0, 0.4, 0.1, 0, 0.6, 0.7, 0.8, 0.9])
    ex = excursions(t, e, 0.3)
    assert ex[0] == (1.0, 1.0, 2.0)  # starts at 1, peaks at 2, below again at 4
    assert ex[1][0] == 6.0 and math.isinf(ex[1][2])
    assert math.isinf(recovery_time(t, e, 0.3))
    assert recovery_time(t, np.zeros(10), 0.3) == 0.0
    with pytest.raises(ValueError, match="threshold"):
        excursions(t, e, 0.0)


# --- the experiment ------------------------------------------------------------------------------


def test_iapf_beats_traditional_apf_around_an_obstacle() -> None:
    """The paper's claim in our own numbers: lower average position error than the
    traditional APF, both collision-free (a short variant of missions/iapf_target.yaml:
    one obstacle in a follower's way, 100 Hz, 45 s)."""
    from companion.sim import simulate

    m = load_mission(MISSIONS / "iapf_target.yaml")
    obs = [Sphere(type="sphere", center=(4.414, 4.864, 3.0), radius=0.6)]
    m = m.model_copy(
        update={
            "obstacles": obs,
            "guidance": m.guidance.model_copy(update={"rate_hz": 100.0}),
        }
    )
    err, rec = {}, {}
    for law in ("iapf", "apf"):
        r = simulate(m, law=law, duration=45.0, safety_filter=False)
        assert r.metrics["collisions"] == 0
        assert r.metrics["obstacle_violations"] == 0
        e = np.linalg.norm(r.positions - r.slot_positions, axis=2)
        err[law] = float(e.mean())
        rec[law] = max(recovery_time(r.times, e[:, k], 0.3) for k in range(4))
        assert e[:, 0].max() > 0.5  # the follower really had to avoid
    assert err["iapf"] < err["apf"]
    assert math.isfinite(rec["iapf"]) and math.isfinite(rec["apf"])


@pytest.mark.parametrize("cls", [ImprovedAPF, TraditionalAPF])
def test_non_finite_state_names_the_vehicle(cls) -> None:
    vel = np.zeros((2, 3))
    vel[0, 1] = np.inf
    with pytest.raises(GuidanceError, match=r"vehicle ids \[1\]"):
        cls().compute(_state(np.zeros((2, 3)), vel=vel))
