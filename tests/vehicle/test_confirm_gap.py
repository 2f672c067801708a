"""A command PX4 ACCEPTED is confirmed from the HEARTBEAT; a window in which no HEARTBEAT
arrives at all (a lossy link's gap) does not overrule the ACK, one that shows otherwise does.
Campaign finding (campaigns/agent.yaml, scenario 896): 7 HEARTBEATs in a row lost after an
ACCEPTED ARM on a 20 % loss link ended the sortie with "armed not reached"."""

from __future__ import annotations

import pytest

from companion.vehicle.vehicle import CONFIRM_S

from .test_vehicle_on_mock import mock  # noqa: F401  (the lockstep mock fixture)


async def test_arm_accepted_then_no_heartbeat_stands(mock, caplog) -> None:  # noqa: F811
    sim, v, clock = mock
    await v.wait_ready(timeout=10.0)
    await v.arm()
    assert sim.mock.state.armed
    sim.mock.silent = True  # from here on the vehicle's every message is lost
    t0 = clock.now()
    await v._confirm(lambda t: t.armed is False, CONFIRM_S, "disarmed")  # never seen
    assert clock.now() - t0 >= CONFIRM_S  # it did wait the whole window
    assert "no HEARTBEAT" in caplog.text and "taken as disarmed" in caplog.text


async def test_heartbeats_that_show_otherwise_still_fail(mock) -> None:  # noqa: F811
    sim, v, clock = mock
    await v.wait_ready(timeout=10.0)
    assert not v.telemetry.armed  # HEARTBEATs keep coming, disarmed
    with pytest.raises(TimeoutError, match="armed not reached within 2 s"):
        await v._confirm(lambda t: t.armed, 2.0, "armed")
