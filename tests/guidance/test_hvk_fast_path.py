"""hvk traffic rules: the one-agent path (only pairs touching ``who``) equals the full one."""

from __future__ import annotations

import numpy as np
import pytest

from companion.guidance.hvk_rules import RuleSettings, resolve_conflicts


@pytest.mark.parametrize("seed", range(6))
def test_rules_for_who_match_the_all_pairs_resolution(seed):
    rng = np.random.default_rng(seed)
    n = 12
    pos = rng.uniform(-1500.0, 1500.0, (n, 3))
    pos[1] = pos[0] + [300.0, 50.0, 10.0]
    vel = np.column_stack([rng.normal(170.0, 40.0, n), rng.normal(0.0, 90.0, n), np.zeros(n)])
    vel[1] = -vel[0]  # head-on
    vel[2] = 1.1 * vel[3]  # overtaking
    ids = np.arange(1, n + 1)
    prio = rng.integers(0, 3, n).astype(float)  # ties: right of way by id
    s = RuleSettings(radius=1000.0, horizon=30.0, climb_speed=15.0, v_min=160.0)
    full = resolve_conflicts(pos, vel, ids, prio, s)
    assert any(full.rule)  # the rules acted
    for who in ([0], [1], [7], [2, 3], [5, 0, 11]):
        w = np.array(who)
        part = resolve_conflicts(pos, vel, ids, prio, s, who=w)
        assert np.allclose(part.dv[w], full.dv[w], rtol=1e-12, atol=1e-12)
        assert np.array_equal(part.speed_cap[w], full.speed_cap[w])
        assert [part.rule[i] for i in who] == [full.rule[i] for i in who]
