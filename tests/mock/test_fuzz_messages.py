"""Fuzz: well-framed MAVLink messages with hostile field values, and damaged frames, into a
mock vehicle. Nothing may raise in a handler (``handler_errors`` stays 0), physics must keep
stepping and stay finite, and a clean command still works afterwards.

Seeded, so a failure reproduces; the count comes from ``FUZZ_EXAMPLES`` (``make test-long``
raises it, the suite runs a short version). A failure names the seed and the message.
"""

from __future__ import annotations

import math
import os
import random

import numpy as np
import pytest

from companion.dialect import mavlink as M
from sitl_mock import commands
from sitl_mock.testing import VehicleHarness

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "300"))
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
FLOATS = [0.0, -0.0, 1.0, -1.0, 1e-40, 3.4e38, -3.4e38, math.nan, math.inf, -math.inf]
INT_RANGE = {
    "uint8_t": (0, 255),
    "int8_t": (-128, 127),
    "uint16_t": (0, 65535),
    "int16_t": (-32768, 32767),
    "uint32_t": (0, 2**32 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint64_t": (0, 2**64 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
}
PARAM_NAMES = ["COM_OF_LOSS_T", "MPC_XY_VEL_MAX", "MAV_SYS_ID", "NAV_DLL_ACT", "_HASH_CHECK"]


def _scalar(rng: random.Random, name: str, ftype: str):
    if name == "target_system":
        return rng.choice([1, 1, 1, 0, 2, 255])
    if name == "target_component":
        return rng.choice([1, 1, 0, 190])
    if name == "command":
        return rng.choice(COMMANDS) if rng.random() < 0.9 else rng.randrange(65536)
    if ftype in ("float", "double"):
        return rng.choice(FLOATS) if rng.random() < 0.5 else rng.uniform(-1e4, 1e4)
    lo, hi = INT_RANGE[ftype]
    return rng.choice([lo, hi, 0, 1]) if rng.random() < 0.5 else rng.randint(lo, hi)


def _value(rng: random.Random, name: str, ftype: str, length: int):
    if ftype == "char":
        if name == "param_id" and rng.random() < 0.5:
            return rng.choice(PARAM_NAMES).encode()
        return bytes(rng.randrange(256) for _ in range(rng.randrange(length + 1)))
    if length:
        return [_scalar(rng, name, ftype) for _ in range(length)]
    return _scalar(rng, name, ftype)


def hostile(rng: random.Random):
    cls = rng.choice(TYPES)
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))  # wire order
    types = dict(zip(cls.fieldnames, cls.fieldtypes, strict=True))
    return cls(*(_value(rng, f, types[f], lengths[f]) for f in cls.fieldnames))


def damaged(rng: random.Random, frame: bytes) -> bytes:
    data = bytearray(frame)
    how = rng.randrange(4)
    if how == 0:  # flipped bits
        for _ in range(rng.randint(1, 4)):
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
    elif how == 1:  # cut short
        del data[rng.randrange(1, len(data)) :]
    elif how == 2:  # junk around it
        data = bytearray(rng.randbytes(rng.randrange(8))) + data + rng.randbytes(rng.randrange(8))
    else:  # a length byte that lies
        data[1] = rng.randrange(256)
    return bytes(data)


@pytest.mark.parametrize("seed", [1, 2])
def test_hostile_messages_never_break_a_handler(seed: int) -> None:
    rng = random.Random(seed)
    h = VehicleHarness()
    h.advance(1.0)
    for i in range(EXAMPLES):
        msg = hostile(rng)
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
