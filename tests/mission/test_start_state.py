"""MissionRuntime.start_state and GuidanceLaw.prepare: planners plan from the mission's
declared start, so agents with different live snapshots share one plan."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from companion.mission.loader import load_mission
from companion.mission.runtime import MissionRuntime

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def test_start_state_is_the_declared_start_and_leaves_the_run_untouched():
    mission = load_mission(MISSIONS / "demo.yaml")
    rt = MissionRuntime(mission)
    before = rt.formation_state(0.0, 0.05, mission.start_ned(), np.zeros((len(mission.ids), 3)))
    fresh = MissionRuntime(mission)
    start = fresh.start_state(0.05)
    assert np.array_equal(start.pos, mission.start_ned())
    assert np.array_equal(start.slot_pos, before.slot_pos)
    # the probe ran on a copy: the runtime's own first state is what it would have been
    again = fresh.formation_state(0.0, 0.05, mission.start_ned(), np.zeros((len(mission.ids), 3)))
    assert np.array_equal(again.slot_pos, before.slot_pos)
    assert np.array_equal(again.ref_pos, before.ref_pos)


def test_agents_with_different_snapshots_share_one_hvk_plan():
    mission = load_mission(MISSIONS / "hvk_same_start.yaml")
    plans = []
    for seed in range(2):  # two agents: each hears the other a little differently
        rt = MissionRuntime(mission)
        rt.law.prepare(rt.start_state(0.1))
        rng = np.random.default_rng(seed)
        live = mission.start_ned() + rng.normal(0.0, 30.0, (len(mission.ids), 3))
        vel = np.tile([180.0, 0.0, 0.0], (len(mission.ids), 1))
        out = rt.law.compute(rt.formation_state(0.3, 0.1, live, vel), np.array([seed]))
        assert np.all(np.isfinite(out.velocity))
        plans.append(rt.law.plan_result)
    a, b = plans
    assert a is not None and b is not None
    assert a.arrival_time == b.arrival_time and a.t0 == b.t0 == 0.0
    for va, vb in zip(a.vehicles, b.vehicles, strict=True):
        assert va.id == vb.id and va.speed == vb.speed
        assert np.array_equal(va.path, vb.path)
    # without prepare, the first live snapshot is planned from: the plans would differ
    rt = MissionRuntime(mission)
    live = mission.start_ned() + np.random.default_rng(9).normal(0.0, 30.0, (2, 3))
    rt.law.compute(rt.formation_state(0.3, 0.1, live, np.tile([180.0, 0, 0], (2, 1))))
    assert not np.array_equal(rt.law.plan_result.vehicles[0].path, a.vehicles[0].path)
