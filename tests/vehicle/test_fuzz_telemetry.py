"""Fuzz, the companion's side: hostile telemetry from "the autopilot" (every message type the
vehicle's telemetry reads, plus the replies it waits for) and damaged frames into a real
``MavLink`` + ``Vehicle``. No handler may raise; a clean heartbeat is still read afterwards.

Seeded, so a failure reproduces; the count comes from ``FUZZ_EXAMPLES`` (tests/fuzz/frames.py).
"""

from __future__ import annotations

import random

import pytest

from companion.clock import ManualClock
from companion.dialect import mavlink as M
from companion.link import MavLink, MemoryTransport
from companion.vehicle import Vehicle
from companion.vehicle.telemetry import UPDATERS
from tests.fuzz.frames import EXAMPLES, damaged, hostile

TYPES = [M.mavlink_map[mid] for mid in sorted(UPDATERS)] + [
    M.MAVLink_command_ack_message,
    M.MAVLink_param_value_message,
    M.MAVLink_mission_count_message,
    M.MAVLink_mission_item_int_message,
    M.MAVLink_mission_request_int_message,
    M.MAVLink_mission_ack_message,
    M.MAVLink_autopilot_version_message,
]


@pytest.mark.parametrize("seed", [1, 2])
async def test_hostile_telemetry_never_breaks_the_vehicle_state(seed: int) -> None:
    rng = random.Random(seed)
    ours, _theirs = MemoryTransport.pair("fuzz")
    link = MavLink(ours, sysid=2, clock=ManualClock())
    vehicle = Vehicle(link, sysid=1)
    px4 = M.MAVLink(None, srcSystem=1, srcComponent=1)
    for i in range(EXAMPLES):
        msg = hostile(rng, TYPES)
        frame = msg.pack(px4)
        try:
            # what the transport hands over; called directly, so a raise names its input
            ours.on_receive(frame if rng.random() < 0.8 else damaged(rng, frame), None)
        except Exception as exc:
            raise AssertionError(f"seed {seed}, message {i}: {msg} -> {exc!r}") from exc
    assert link.stats.rx_packets > EXAMPLES // 2  # most got through the parser
    hb = M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 128 | 1, 0, 3, 3)
    ours.on_receive(hb.pack(px4), None)
    assert vehicle.telemetry.armed and vehicle.telemetry.mav_type == M.MAV_TYPE_QUADROTOR
