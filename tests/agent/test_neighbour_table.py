"""The neighbour table one tick builds from swarm-bus states (companion/agent/neighbour_table)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from companion.agent.neighbour_table import NeighbourTable, TableRules, build_table
from companion.agent.phase import Phase

RULES = TableRules(
    stale_s=1.0,
    keep_s=5.0,
    forget_s=60.0,
    guard_r=2.0,
    widened_r=4.0,
    known=frozenset({1, 2, 3, 4}),
    filters_too=frozenset({1, 2, 3}),
    leader_id=1,
)
OWN = (np.zeros(3), np.zeros(3), 0.0)


@dataclass
class State:
    pos: np.ndarray
    vel: np.ndarray
    t_pos: float
    phase: int = Phase.FORMATION
    health: float = 1.0
    t_refused: float = -1e9
    accuracy: float = 0.0


def st(n: float, age: float, now: float = 100.0, **kw) -> State:
    return State(np.array([n, 0.0, -5.0]), np.array([1.0, 0.0, 0.0]), now - age, **kw)


def test_fresh_stale_lost_and_forgotten_neighbours() -> None:
    nbs = {1: st(5, 0.1), 2: st(10, 2.0), 3: st(15, 6.0), 4: st(20, 61.0), 9: st(30, 0.1)}
    tab = build_table(7, OWN, nbs, 100.0, RULES)
    assert sorted(tab.rows) == [1, 2, 3, 7]  # 4 forgotten by the law, 9 not in the mission
    assert np.array_equal(tab.rows[1][1], [1.0, 0.0, 0.0])
    assert np.array_equal(tab.rows[2][1], np.zeros(3))  # stale: last state, not extrapolated
    assert tab.guard_r == [2.0, 2.0, 4.0]  # lost after keep_s: the widened guard
    assert tab.leader_lost is None and tab.leader_done is None
    nb = tab.filter_neighbours()
    assert len(nb.age) == 4  # every mission neighbour, the forgotten one too
    assert list(nb.cooperative) == [True, False, False, False]
    assert np.allclose(nb.pos[3], [20.0, 0.0, -5.0]) and nb.age[3] == 61.0


def test_a_neighbour_that_does_not_filter_or_is_distrusted_is_not_cooperative() -> None:
    rules = TableRules(**{**RULES.__dict__, "known": frozenset({1, 2, 3, 4, 5, 6})})
    nbs = {
        1: st(5, 0.1),
        4: st(10, 0.1),  # not a multicopter: does not run the filter
        2: st(15, 0.1, health=0.0),  # announces it does not track its setpoints
        3: st(20, 0.1, t_refused=99.5),  # a position refused by the plausibility gate lately
        5: st(25, 0.1, phase=Phase.TAKEOFF),
    }
    nb = build_table(7, OWN, nbs, 100.0, rules).filter_neighbours()
    assert list(nb.cooperative) == [True, False, False, False, False]


def test_the_leader_lost_or_done() -> None:
    lost = build_table(7, OWN, {1: st(5, 6.0)}, 100.0, RULES)
    assert lost.leader_lost == "leader 1 lost for 6.0 s"
    done = build_table(7, OWN, {1: st(5, 0.1, phase=Phase.ENDING)}, 100.0, RULES)
    assert done.leader_done == "leader 1 finished the route"


def test_no_neighbours() -> None:
    assert NeighbourTable(rows={7: OWN}).filter_neighbours().age.shape == (0,)
