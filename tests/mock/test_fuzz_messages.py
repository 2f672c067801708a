"""Fuzz: well-framed MAVLink messages with hostile field values, and damaged frames, into a
mock vehicle. Nothing may raise in a handler (``handler_errors`` stays 0), physics must keep
stepping and stay finite, and a clean command still works afterwards.

Seeded, so a failure reproduces; the count comes from ``FUZZ_EXAMPLES`` (tests/fuzz/frames.py). A
failure names the seed and the message.
"""

from __future__ import annotations

import random

import numpy as np
import pytest

from companion.dialect import mavlink as M
from sitl_mock import commands
from sitl_mock.testing import VehicleHarness
from tests.fuzz.frames import EXAMPLES, damaged, hostile

# every message type the mock's dispatch handles (SETUP_SIGNING left out: a random key turns
# signing on and every later unsigned message is then rejected before any handler)
TYPES = [
    M.MAVLink_heartbeat_message,
    M.MAVLink_set_position_target_local_ned_message,
    M.MAVLink_set_position_target_global_int_message,
    M.MAVLink_set_attitude_target_message,
    M.MAVLink_command_long_message,
    M.MAVLink_command_int_message,
    M.MAVLink_param_request_list_message,
    M.MAVLink_param_request_read_message,
    M.MAVLink_param_set_message,
    M.MAVLink_ping_message,
    M.MAVLink_timesync_message,
    M.MAVLink_set_mode_message,
    M.MAVLink_file_transfer_protocol_message,
    M.MAVLink_mission_count_message,
    M.MAVLink_mission_item_int_message,
    M.MAVLink_mission_request_int_message,
    M.MAVLink_mission_request_list_message,
    M.MAVLink_mission_ack_message,
    M.MAVLink_mission_clear_all_message,
    M.MAVLink_mission_set_current_message,
]
COMMANDS = sorted(commands._HANDLERS)


@pytest.mark.parametrize("seed", [1, 2])
def test_hostile_messages_never_break_a_handler(seed: int) -> None:
    rng = random.Random(seed)
    h = VehicleHarness()
    h.advance(1.0)
    for i in range(EXAMPLES):
        msg = hostile(rng, TYPES, COMMANDS)
        frame = h.pack(msg)
        try:
            h.send_bytes(frame if rng.random() < 0.8 else damaged(rng, frame))
            if i % 10 == 9:
                h.advance(0.2)  # physics under whatever was accepted
        except Exception as exc:  # a raise out of step(): name the input that caused it
            raise AssertionError(f"seed {seed}, message {i}: {msg} -> {exc!r}") from exc
        assert h.v.handler_errors == 0, f"seed {seed}, message {i}: a handler raised on {msg}"
        state = np.concatenate([h.v.position_ned, h.v.velocity_ned])
        assert np.isfinite(state).all(), f"seed {seed}, message {i}: state {state} after {msg}"
    # the vehicle still answers a plain request
    h.inbox["onboard"].clear()
    h.send(
        M.MAVLink_command_long_message(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
    )
    acks = [m for m in h.inbox["onboard"] if m.get_type() == "COMMAND_ACK"]
    assert acks and acks[-1].command == M.MAV_CMD_REQUEST_MESSAGE
