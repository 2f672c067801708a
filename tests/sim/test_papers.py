"""The papers' qualitative claims, flown through the simulator and scored by its metrics.

Only missions present in ``missions/`` are collected (the law engineers add them). Each claim
is the paper's direction (collision without avoidance, none with it), with our own numbers
checked loosely, never the paper's exact values. The VVF law's own tests fly their own loop,
so these check the simulator + metrics path. The show APF and IAPF claims are tested through
``simulate`` by their law engineers (tests/guidance/); the long fixed-wing and planner missions
(VGR, HVK: tens of seconds each here) are covered by ``make reproduce``.
"""

from __future__ import annotations

import pytest

from companion.sim import simulate

from .conftest import MISSIONS


def present(*stems: str) -> list[str]:
    return [s for s in stems if (MISSIONS / f"{s}.yaml").exists()]


@pytest.mark.parametrize("stem", present("vvf_overlap", "vvf_line"))
def test_collision_without_avoidance_none_with_it(stem: str) -> None:
    path = MISSIONS / f"{stem}.yaml"
    without = simulate(path, avoidance=False, safety_filter=False).metrics
    with_ = simulate(path, avoidance=True, safety_filter=False).metrics
    assert without["collisions"] >= 1, without["min_separation_m"]
    assert without["first_collision_time_s"] is not None
    assert with_["collisions"] == 0
    assert with_["first_collision_time_s"] is None
    assert with_["min_separation_m"] > without["min_separation_m"]
    if stem.startswith("vvf"):
        # with avoidance nobody even enters another's warning zone (b = 20 m)
        assert with_["warning_intrusions"] == 0
    if stem == "vvf_overlap":
        # paper: 61 m at 138 s between the two followers; ours of that order, after the
        # 113 s command, and no collision before the command without avoidance either
        assert 40.0 < with_["min_separation_m"] < 80.0
        assert with_["min_separation_time_s"] > 113.0
        assert with_["min_separation_pair"] == "2-3"
        assert without["first_collision_time_s"] > 113.0
