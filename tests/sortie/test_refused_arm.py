"""A refused arm, in lockstep: PX4's words in pilot terms, the uploaded mission, fence and rally
points left in place, the vehicle on the ground (issue 11)."""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.launch.lockstep import LockstepFleet, fly_lockstep
from companion.mission.items import vehicle_items
from companion.mission.loader import load_mission_text
from companion.vehicle.mission_transfer import verify

pytestmark = pytest.mark.px4("§10")
QUICK_LINE = Path(__file__).parents[1] / "agent" / "quick_line.yaml"


def solo_with_rally():
    text = QUICK_LINE.read_text() + "rally_points: [[0.0, 10.0, 12.0], [-5.0, -5.0, 8.0]]\n"
    return load_mission_text(text, "quick_line_rally.yaml")


@pytest.mark.logged_errors  # each agent logs PX4's arming refusal: on purpose here
async def test_refused_arm_keeps_items_and_vehicle_on_the_ground(no_logged_errors) -> None:
    mission = solo_with_rally()
    fleet = LockstepFleet(mission)
    for vid in fleet.ids:
        fleet.mock(vid).fail_arming_check("Preflight Fail: GPS fix too low")
    report = await fly_lockstep(mission, fleet=fleet, max_time_s=30.0, ready_timeout_s=6.0)
    assert [r.outcome for r in report.results] == ["error"] * 3
    # the errors logged are the three refusals, nothing else (the suite fails on any other)
    got = sorted(r.getMessage().split(":")[0] for r in no_logged_errors)
    assert got == [f"vehicle {v}" for v in (1, 2, 3)], got
    assert all("PX4 refuses to arm" in r.getMessage() for r in no_logged_errors)
    for r in report.results:
        assert r.reason.startswith("PX4 refuses to arm"), r.reason
        assert "GPS not ready" in r.reason  # pilot words
        assert '"Preflight Fail: GPS fix too low" (STATUSTEXT critical)' in r.reason  # its words
        assert "gave up after" in r.reason and r.ticks == 0 and r.landed
    for vid in fleet.ids:
        mock = fleet.mock(vid)
        assert not mock.armed and mock.landed and mock.position_ned[2] > -0.05
        want = vehicle_items(mission, vid).lists()
        assert len(want[2]) == 2 and want[1]  # the mission has a fence and rally points
        for mtype, items in want.items():
            assert verify(items, mock.mission.items(mtype)) == [], (vid, mtype)
