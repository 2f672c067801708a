"""Mission and fence uploads over the campaign's worst links, in lockstep (issue 18).

Campaign finding: with 300 ms latency and 100 ms jitter the round trip outlasts the client's
0.6 s window, so it repeats its MISSION_COUNT; jitter lets that copy overtake item 0, and PX4
answers a COUNT past item 0 with 'WPM: REJ. CMD: Busy' and an ERROR ACK while it goes on
receiving (mavlink_mission.cpp). The mock used to end the transfer there and the client took
the ERROR as final: 10 of the first 46 incomplete agent-engine scenarios. Now the mock keeps
the transfer as PX4 does, and the client takes a generic ERROR as final only if no request
follows within one window.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from companion.launch.lockstep import LinkFaults
from companion.mission.items import vehicle_items
from companion.mission.loader import load_mission
from companion.vehicle import mission_transfer

from .test_param_late_replies import _run, _vehicle

DEMO = Path(__file__).resolve().parents[2] / "missions" / "demo.yaml"


@pytest.mark.parametrize("seed", range(12))
async def test_mission_and_fence_upload_over_late_duplicating_links(seed):
    """Both uploads complete over loss, latency, reordering jitter and duplicates (these seeds
    also passed before the fix: the failing sequence is the ghost transfer below)."""
    items = vehicle_items(load_mission(DEMO), 2)
    faults = LinkFaults(loss=0.2, latency_s=0.3, jitter_s=0.1, duplicate=0.1, seed=seed)
    v, sim, clock = await _vehicle(faults)
    for mtype, lst in ((0, items.mission), (1, items.fence)):
        await _run(clock, sim, mission_transfer.upload(v, lst, mtype))
    srv = sim.mock.mission_glue.server
    assert len(srv.items(0)) == len(items.mission) and len(srv.items(1)) == len(items.fence)


async def test_a_real_item_rejection_is_still_an_error():
    """An ERROR the vehicle means (it stops requesting) still ends the upload, one window on."""
    items = vehicle_items(load_mission(DEMO), 2)
    v, sim, clock = await _vehicle(LinkFaults(latency_s=0.05, seed=1))
    vertex = next(i for i in items.fence if i.command == 5001)  # a polygon inclusion vertex
    bad = [dataclasses.replace(vertex, seq=0, param1=2.0)]  # vertex count 2: PX4 refuses it
    with pytest.raises(mission_transfer.MissionTransferError, match="rejected at item 0"):
        await _run(clock, sim, mission_transfer.upload(v, bad, 1))


async def test_a_transfer_started_by_a_late_count_is_cancelled_and_the_upload_goes_through():
    """Campaign finding (scenarios 22, 65, 129 of campaigns/agent.yaml): a late duplicate of
    the mission upload's COUNT reached the vehicle after that upload had finished, and started
    a transfer nobody was sending. PX4 answers the next COUNT (the fence's) by requesting that
    transfer's item 0 again; the client cancels it (MISSION_ACK OPERATION_CANCELLED, as PX4
    honours in GETLIST) and sends its COUNT again."""
    items = vehicle_items(load_mission(DEMO), 2)
    v, sim, clock = await _vehicle(LinkFaults(latency_s=0.05, seed=1))
    await _run(clock, sim, mission_transfer.upload(v, items.mission, 0))
    late = v.link.codec.mission_count_encode(1, 1, len(items.mission), 0)
    v.link.send(late)  # the late copy of that upload's COUNT
    await _run(clock, sim, mission_transfer.upload(v, items.fence, 1))
    srv = sim.mock.mission_glue.server
    assert len(srv.items(1)) == len(items.fence)
    assert len(srv.items(0)) == len(items.mission)  # the mission is untouched
    assert srv.state == "idle"  # no transfer left hanging
