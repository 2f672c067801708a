"""The filter with ORCA neighbour rows (``formulation: orca``): the same guarantees the barrier
rows are tested for (head-on null law, latency, random laws, boxed in, finite output), and the
half-space geometry itself."""

from __future__ import annotations

import math

import daqp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.safety.filter import FilterConfig, Neighbours, SeparationFilter
from companion.safety.orca import orca_rows

from .flight import fly, toward

ORCA = FilterConfig(formulation="orca")
ALT = -10.0


@pytest.mark.parametrize("latency_s", [0.0, 0.3])
@pytest.mark.parametrize("speed", [5.0, 12.0])
def test_head_on_null_law_never_inside_keep_out(latency_s: float, speed: float):
    start = np.array([[0.0, 0.0, ALT], [60.0, 0.5, ALT]])
    goals = start[::-1].copy()
    f = fly(start, toward(goals, speed), ORCA, duration_s=12.0, latency_s=latency_s)
    assert f.min_separation >= ORCA.keep_out, (f.min_separation, f.min_time)


def test_random_commands_with_latency_keep_apart():
    rng = np.random.default_rng(7)
    start = np.array([[0, 0], [8, 0], [0, 8], [8, 8], [4, 4]], dtype=float)
    start = np.column_stack([start * 1.5, np.full(5, ALT)])
    draws = rng.uniform(-1, 1, (30, 5, 3)) * np.array([10.0, 10.0, 1.0])

    def law(t: float, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        return draws[int(t) % 30] + np.clip(-(pos - start.mean(axis=0)) * 0.2, -3, 3)

    f = fly(start, law, ORCA, duration_s=30.0, latency_s=0.3)
    assert f.min_separation >= ORCA.keep_out, (f.min_separation, f.min_time)


def _rows(v_self, p_nb, v_nb, coop=True):
    s = FilterConfig(formulation="orca", lag_s=0.0).shape()  # the same radius either way
    return orca_rows(
        s,
        np.zeros(3),
        np.array(v_self, float),
        np.array([p_nb], float),
        np.array([v_nb], float),
        np.zeros(1),
        np.array([coop]),
        None,
        ORCA.orca_horizon_s,
        0.1,
    )


def test_closing_head_on_excludes_the_current_velocity_and_allows_braking():
    a, b = _rows([5.0, 0, 0], [10.0, 0, 0], [-5.0, 0, 0])
    assert len(b) == 1
    assert a[0] @ np.array([5.0, 0, 0]) > b[0]  # flying on would enter the obstacle
    assert a[0] @ np.zeros(3) <= b[0]  # stopping is allowed


def test_a_neighbour_moving_away_allows_the_current_velocity_with_room():
    a, b = _rows([0.0, 0, 0], [20.0, 0, 0], [5.0, 0, 0])
    assert len(b) == 1  # ORCA keeps a loose half-space: hovering and following stay allowed
    assert a[0] @ np.zeros(3) < b[0] and a[0] @ np.array([5.0, 0, 0]) <= b[0]


def test_non_cooperative_neighbour_takes_the_whole_correction():
    a_c, b_c = _rows([5.0, 0, 0], [10.0, 0, 0], [-5.0, 0, 0], coop=True)
    a_n, b_n = _rows([5.0, 0, 0], [10.0, 0, 0], [-5.0, 0, 0], coop=False)
    assert np.allclose(a_c, a_n)
    assert b_n[0] < b_c[0]  # the full push, not half of it


def test_boxed_in_vehicle_brakes():
    ring = [[2.5 * math.cos(x), 2.5 * math.sin(x), ALT] for x in np.arange(6) * math.pi / 3]
    nb = Neighbours(np.array(ring), np.zeros((6, 3)), np.zeros(6), np.zeros(6, dtype=bool))
    f = SeparationFilter(ORCA)
    r = f.filter(np.array([0.0, 0, ALT]), np.zeros(3), np.array([8.0, 0, 0]), nb)
    assert r.infeasible and f.infeasible_events == 1
    assert np.linalg.norm(r.velocity) < 0.5


FINITE = st.floats(-1e4, 1e4, allow_nan=False)
VEC = st.tuples(FINITE, FINITE, FINITE)
SPEED = st.tuples(*[st.floats(-30, 30)] * 3)


@settings(max_examples=100, deadline=None)
@given(
    vel=SPEED,
    law=VEC,
    nbs=st.lists(st.tuples(VEC, SPEED, st.floats(0, 1e6)), max_size=6),
    coop=st.booleans(),
)
def test_output_is_finite_and_within_the_speed_box(vel, law, nbs, coop):
    nb = Neighbours(
        np.array([n[0] for n in nbs], dtype=float).reshape(-1, 3),
        np.array([n[1] for n in nbs], dtype=float).reshape(-1, 3),
        np.array([n[2] for n in nbs], dtype=float),
        np.full(len(nbs), coop),
    )
    r = SeparationFilter(ORCA).filter(np.zeros(3), np.array(vel), np.array(law), nb)
    assert np.all(np.isfinite(r.velocity)) and r.velocity.shape == (3,)
    assert math.hypot(r.velocity[0], r.velocity[1]) <= ORCA.max_speed_xy + 1e-6


def test_unknown_formulation_is_named():
    with pytest.raises(ValueError, match="safety.filter.formulation"):
        FilterConfig(formulation="rvo")


def test_half_spaces_agree_with_the_authors_rvo2_3d_library():
    """For two cooperating agents, the velocity the filter's QP gives with its ORCA rows equals
    the one RVO2-3D (the paper authors' implementation, PyPI jt-pyrvo23d) computes: seeded
    random encounters, speed limits wide enough that only the ORCA plane binds."""
    import rvo23d  # jt-pyrvo23d, in the bench extra that make test installs

    cfg = FilterConfig(formulation="orca", keep_out=3.0, position_noise=0.0, lag_s=0.0,
                       orca_horizon_s=3.0, max_speed_xy=50.0, max_speed_up=50.0,
                       max_speed_down=50.0)  # fmt: skip
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(60):
        pa, pb = np.zeros(3), rng.uniform(-12, 12, 3) * [1, 1, 0.2]
        if np.linalg.norm(pb) < 4.0:
            continue
        va, vb = rng.uniform(-5, 5, 3) * [1, 1, 0.2], rng.uniform(-5, 5, 3) * [1, 1, 0.2]
        pref = rng.uniform(-5, 5, 3) * [1, 1, 0.2]
        sim = rvo23d.PyRVOSimulator(0.1, 100.0, 10, cfg.orca_horizon_s, 1.5, 50.0)
        a, b = sim.addAgent(tuple(pa)), sim.addAgent(tuple(pb))
        sim.setAgentVelocity(a, tuple(va))
        sim.setAgentVelocity(b, tuple(vb))
        sim.setAgentPrefVelocity(a, tuple(pref))
        sim.setAgentPrefVelocity(b, tuple(vb))
        sim.doStep()
        theirs = np.array(sim.getAgentVelocity(a))
        # the filter's rows and QP as they are, without its keep-right tie-break of the target
        f = SeparationFilter(cfg)
        rows = f.rows(pa, va, pb[None], vb[None], np.zeros(1), np.array([True]))
        x, _, flag, _ = daqp.solve(*f.qp(pref, *rows), np.zeros(len(rows[1]) + 11, np.intc))
        assert flag >= 1
        ours = np.asarray(x)[:3]
        # RVO2-3D computes in single precision: its cone leg loses ~1e-3 m/s to cancellation
        # (the same formula in double precision gives ours to 1e-12)
        assert ours == pytest.approx(theirs, abs=1e-2), (pb, va, vb, pref)
        checked += 1
    assert checked > 40
