"""Fly, land, fly again on the same mock vehicles in lockstep (virtual time, seconds of wall
time): the restored OFFBOARD and an operator's Land or Mission between the sorties (issue
11; Mission, RTL and OFFBOARD through the real CLIs are in test_sorties.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.launch.lockstep import LockstepFleet, fly_lockstep
from companion.mission.loader import load_mission
from sitl_mock.modes import FlightMode

pytestmark = pytest.mark.px4("§10")
QUICK_LINE = Path(__file__).parents[1] / "agent" / "quick_line.yaml"


def completed(report) -> bool:
    return [r.outcome for r in report.results] == ["completed"] * 3 and all(
        r.landed and r.ticks > 100 for r in report.results
    )


async def test_fly_land_fly_again_from_the_modes_left_behind() -> None:
    mission = load_mission(QUICK_LINE)
    fleet = LockstepFleet(mission)
    first = await fly_lockstep(mission, fleet=fleet, max_time_s=120.0)
    assert completed(first), [r.reason for r in first.results]
    await fleet.run_for(3.0)  # auto-disarm after the landing
    # PX4 restored the mode it had before LAND, OFFBOARD (reference 10.1)
    assert [fleet.mock(v).mode for v in fleet.ids] == [FlightMode.OFFBOARD] * 3
    assert all(not fleet.mock(v).armed for v in fleet.ids)
    # an operator switches vehicles 2 and 3 on the ground; vehicle 1 stays in OFFBOARD
    for vid, mode in zip(fleet.ids[1:], (FlightMode.LAND, FlightMode.MISSION), strict=True):
        fleet.mock(vid).set_mode(mode, fleet.clock.now(), reason="operator")
    second = await fly_lockstep(mission, fleet=fleet, max_time_s=120.0, upload=False)
    assert completed(second), [r.reason for r in second.results]


async def test_a_kept_fleet_with_other_params_is_a_clear_error() -> None:
    mission = load_mission(QUICK_LINE)
    fleet = LockstepFleet(mission)
    with pytest.raises(ValueError, match="belong to the LockstepFleet given"):
        await fly_lockstep(mission, fleet=fleet, params={"NAV_DLL_ACT": 2})
    assert fleet.clock.now() == 0.0  # nothing flew
