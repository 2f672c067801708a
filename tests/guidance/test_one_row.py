"""Every registered law: an agent's own row, ``compute(s, who=[i])``, is row i of the fleet's
``compute(s)``, on states where every neighbour is inside the law's conflict range and closing
(the avoidance acts: checked against the same law with ``avoidance=False``).

One implementation serves both calls, so the two may differ only by float rounding (sums
taken in another order, a row slice instead of the whole array): velocities agree to
``RTOL`` relative plus ``ATOL`` m/s absolute. A law added to ``LAW_REGISTRY`` is tested here
with no change to this file (tests/guidance/test_minimal_law.py shows it). Hypothesis is
derandomized: every run draws the same states.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from companion.guidance import LAW_REGISTRY, FormationState, make_law

RTOL = 1e-9  # relative: a few hundred ulps of a velocity, far below any physical effect
ATOL = 1e-9  # m/s: where a component is (near) zero
CLOSING_S = 5.0  # s: neighbours reach the agent's point ahead in about this time

one_row_settings = settings(
    derandomize=True,
    max_examples=12,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


@st.composite
def live_states(draw: st.DrawFn, name: str) -> tuple[FormationState, int]:
    """A formation of 2-7 vehicles around the agent row ``i``, all within the law's
    ``conflict_range`` of it and closing on it; a real or virtual leader."""
    r_c = make_law(name).params.conflict_range or 3.0
    n = draw(st.integers(2, 7))
    i = draw(st.integers(0, n - 1))
    unit = st.floats(-1.0, 1.0, allow_nan=False)
    dirs = np.array(draw(st.lists(st.tuples(unit, unit, unit), min_size=n, max_size=n)))
    dirs[:, 2] *= 0.2  # mostly level (fixed-wing laws)
    dirs /= np.maximum(np.linalg.norm(dirs, axis=1, keepdims=True), 1e-3)
    dist = np.array(draw(st.lists(st.floats(0.3, 0.95), min_size=n, max_size=n)))
    pos = dirs * (dist * r_c)[:, None]
    pos[i] = 0.0
    pos[:, 2] -= 50.0 + 2.0 * r_c  # airborne (NED z down)
    speed = r_c / CLOSING_S
    ahead = pos[i] + np.array([0.5 * r_c, 0.0, 0.0])
    toward = ahead - pos
    vel = speed * toward / np.maximum(np.linalg.norm(toward, axis=1, keepdims=True), 1e-9)
    jitter = np.array(draw(st.lists(st.tuples(unit, unit, unit), min_size=n, max_size=n)))
    vel = vel + 0.2 * speed * jitter
    vel[i] = [speed, 0.0, 0.0]
    slot = pos + 0.1 * r_c * jitter
    leader = draw(st.sampled_from([0, -1]))
    ref = pos[0] if leader == 0 else pos.mean(axis=0)
    ids = np.array(draw(st.permutations(range(1, n + 1))))  # ids need not follow rows
    state = FormationState(
        t=1.0,
        dt=0.02,
        ids=ids,
        pos=pos,
        vel=vel,
        slot_pos=slot,
        slot_offset=slot - ref,
        leader=leader,
        ref_pos=ref.copy(),
        ref_vel=vel[0].copy() if leader == 0 else np.array([speed, 0.0, 0.0]),
        waypoint=ref + np.array([100.0 * r_c, 0.0, 0.0]),
        goal=pos + np.array([200.0 * r_c, 0.0, 0.0]),
        priority=np.array(draw(st.permutations(range(n))), dtype=float),
        health=np.ones(n),
    )
    return state, i


def _copy(state: FormationState) -> FormationState:
    """Each law gets its own copy: a law must not depend on another's call mutating it."""
    return FormationState(
        **{k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in vars(state).items()}
    )


@pytest.mark.parametrize("name", sorted(LAW_REGISTRY))
@one_row_settings
@given(data=st.data())
def test_own_row_is_that_row_of_the_fleet(name: str, data: st.DataObject) -> None:
    state, i = data.draw(live_states(name))
    who = np.array([i])
    own = make_law(name).compute(_copy(state), who)
    calm = make_law(name, {"avoidance": False}).compute(_copy(state), who)
    assume(not np.allclose(own.velocity, calm.velocity, rtol=1e-6, atol=1e-6))  # live
    fleet = make_law(name).compute(_copy(state))
    assert own.velocity.shape == (1, 3) and fleet.velocity.shape == (state.n, 3)
    np.testing.assert_allclose(own.velocity[0], fleet.velocity[i], rtol=RTOL, atol=ATOL)
    if fleet.slots is not None:
        assert own.slots is not None
        np.testing.assert_allclose(own.slots[0], fleet.slots[i], rtol=RTOL, atol=1e-9)
    if fleet.leader_pos is not None:
        np.testing.assert_allclose(own.leader_pos, fleet.leader_pos, rtol=RTOL, atol=1e-9)
