"""vvf: an agent's own row (``who=[row]``, the per-tick hot path) equals that row of the
fleet-wide compute, and the one-row neighbour search equals the dense pairwise one."""

from __future__ import annotations

import numpy as np
import pytest

from companion.guidance import FormationState, make_law
from companion.guidance.neighbours import pairs_naive, pairs_within

OPTION_SETS = [
    {},
    {"leader_traction": "printed", "follower_traction": "printed"},
    {"priority_scaling": "printed", "priority_factor": 2.0, "planar": True},
    {"priority_scaling": "none", "feed_forward": False, "guidance_gain": 0.5},
    {"max_speed": 3.0, "k3": 6.0, "k4": 8.0},
]


def _state(seed: int, n: int, leader: int) -> FormationState:
    """Vehicles packed so each has 0..~15 within R_max (80 m), some inside b1/b2 (20 m)."""
    rng = np.random.default_rng(seed)
    span = 40.0 * max(1.0, n ** (1 / 3))
    pos = rng.uniform(-span, span, (n, 3))
    pos[:, 2] -= 60.0
    if n > 3:
        pos[1] = pos[0] + rng.normal(0.0, 8.0, 3)  # inside the warning radius
        pos[3] = pos[2]  # coincident pair
    slot = pos + rng.normal(0.0, 30.0, (n, 3))
    return FormationState(
        t=0.0,
        dt=0.05,
        ids=rng.permutation(np.arange(1, n + 1)),
        pos=pos,
        vel=rng.normal(0.0, 2.0, (n, 3)),
        slot_pos=slot,
        slot_offset=slot - pos.mean(axis=0),
        leader=leader,
        ref_vel=np.array([1.5, -0.5, 0.0]),
        waypoint=pos[max(leader, 0)] + rng.normal(0.0, 200.0, 3),
        priority=rng.integers(0, 3, n).astype(float) if seed % 2 else None,
    )


@pytest.mark.parametrize("opts", OPTION_SETS)
@pytest.mark.parametrize("n", [1, 2, 6, 11, 101])
@pytest.mark.parametrize("leader", [-1, 0, 3])
def test_own_row_equals_the_fleet_row(opts, n, leader):
    law = make_law("vvf", opts)
    active = 0
    for seed in range(4):
        state = _state(seed, n, leader if leader < n else -1)
        fleet = law.compute(state)
        for i in range(n):
            own = law.compute(state, np.array([i]))
            assert np.allclose(own.velocity[0], fleet.velocity[i], rtol=1e-12, atol=1e-12)
            for key in ("v_avoid", "v_leader_avoid", "v_traction", "nearest_m"):
                assert np.allclose(own.info[key][0], fleet.info[key][i], rtol=1e-12, atol=1e-12)
            assert own.info["avoiding"][0] == fleet.info["avoiding"][i]
            active += int(own.info["avoiding"][0])
    assert active > 0 or n == 1  # avoidance ran on some rows


@pytest.mark.parametrize("n", [2, 12, 150])
def test_one_row_pairs_equal_the_dense_search(n):
    rng = np.random.default_rng(n)
    pos = rng.uniform(-50.0, 50.0, (n, 3))
    pos[1] = pos[0]
    ref = pairs_naive(pos, 30.0)
    for w in range(n):
        got = pairs_within(pos, 30.0, np.array([w]))
        sel = ref.i == w
        assert np.array_equal(got.i, ref.i[sel]) and np.array_equal(got.j, ref.j[sel])
        assert np.array_equal(got.diff, ref.diff[sel]) and np.allclose(got.dist, ref.dist[sel])
