"""show_apf: an agent's own row (``who=[row]``, the per-tick hot path) equals that row of the
fleet-wide compute, with and without graphs, priorities, stalled drones and obstacles."""

from __future__ import annotations

import numpy as np
import pytest

from companion.guidance import FormationState, Obstacles, make_law

OPTION_SETS = [
    {},
    {"attraction": "printed", "cutoff": "printed"},
    {"attraction": "none", "priority_gain": 0.5, "closing_speed": "obstacle"},
    {"feed_forward": False, "unlinked_weight": 0.3, "max_speed": 1.5},
]


def _state(seed: int, n: int, graph: bool, stalled: bool, obstacles: bool) -> FormationState:
    """A dense show block: ~0..15 neighbours within d_max (3 m), some inside d_min."""
    rng = np.random.default_rng(seed)
    span = 1.6 * max(1.0, n ** (1 / 3))
    pos = rng.uniform(-span, span, (n, 3))
    pos[:, 2] -= 10.0
    if n > 3:
        pos[1] = pos[0] + rng.normal(0.0, 0.4, 3)
    goal = pos + rng.normal(0.0, 1.5, (n, 3))
    adjacency = None
    if graph:
        adjacency = (rng.random((n, n)) < 0.4).astype(float) * rng.uniform(0.5, 2.0, (n, n))
        adjacency = np.maximum(adjacency, adjacency.T)
        np.fill_diagonal(adjacency, 0.0)
    health = None
    if stalled and n > 2:
        health = np.ones(n)
        health[2] = 0.2  # a failed drone: an obstacle to the others
    obs = Obstacles()
    if obstacles:
        obs = Obstacles(
            sphere_centers=pos[:2] + rng.normal(0.0, 2.0, (2, 3)),
            sphere_radii=np.array([0.8, 1.2]),
            sphere_vel=rng.normal(0.0, 1.0, (2, 3)),
        )
    return FormationState(
        t=0.0,
        dt=0.05,
        ids=rng.permutation(np.arange(1, n + 1)),
        pos=pos,
        vel=rng.normal(0.0, 1.0, (n, 3)),
        slot_pos=goal,
        slot_offset=goal - goal.mean(axis=0),
        goal=goal,
        ref_vel=np.array([0.5, 0.0, 0.0]),
        adjacency=adjacency,
        health=health,
        priority=rng.integers(0, 3, n).astype(float),
        obstacles=obs,
    )


@pytest.mark.parametrize("opts", OPTION_SETS)
@pytest.mark.parametrize("n", [2, 6, 11, 101])
@pytest.mark.parametrize("graph, stalled, obstacles", [(False, False, False), (True, True, True)])
def test_own_row_equals_the_fleet_row(opts, n, graph, stalled, obstacles):
    law = make_law("show_apf", opts)
    paired = 0
    for seed in range(3):
        state = _state(seed, n, graph, stalled, obstacles)
        fleet = law.compute(state)
        for i in range(n):
            own = law.compute(state, np.array([i]))
            assert np.allclose(own.velocity[0], fleet.velocity[i], rtol=1e-12, atol=1e-12)
            for key in ("v_form", "v_obs", "v_nominal", "closest_m"):
                assert np.allclose(own.info[key][0], fleet.info[key][i], rtol=1e-12, atol=1e-12)
            assert own.info["neighbours"][0] == fleet.info["neighbours"][i]
            assert own.info["avoiding"][0] == fleet.info["avoiding"][i]
            paired += int(own.info["neighbours"][0])
    assert paired > 0  # neighbour terms were exercised
