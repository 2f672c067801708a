"""``Framer.pack`` (the agent's send path) is byte-identical to pymavlink's ``pack`` for every
message type of the dialect, unsigned and signed, and advances the same sequence counter and
signing timestamp."""

from __future__ import annotations

import random

import pytest

from companion.dialect import mavlink as M
from companion.dialect.framing import Framer, spec_for
from tests.fuzz.frames import hostile

ALL_TYPES = sorted(M.mavlink_map.values(), key=lambda c: c.msgname)
KEY = bytes(range(7, 39))


def channel(sign: bool) -> M.MAVLink:
    mav = M.MAVLink(None, srcSystem=12, srcComponent=191)
    mav.seq = 250  # wraps within the test
    if sign:
        mav.signing.secret_key = KEY
        mav.signing.sign_outgoing = True
        mav.signing.link_id = 2
        mav.signing.timestamp = 987_654
    return mav


def reference(msg: M.MAVLink_message, mav: M.MAVLink) -> bytes:
    """What ``MavLink.send`` sent before ``Framer.pack``: pymavlink's pack, then seq + 1."""
    buf = msg.pack(mav)
    mav.seq = (mav.seq + 1) % 256
    return buf


@pytest.mark.parametrize("sign", [False, True], ids=["unsigned", "signed"])
@pytest.mark.parametrize("cls", ALL_TYPES, ids=lambda c: c.msgname)
def test_pack_equals_pymavlink(cls, sign: bool) -> None:
    rng = random.Random(cls.id * 2 + sign)
    mine, ref = channel(sign), channel(sign)
    framer = Framer(mine)
    for _ in range(8):
        msg = hostile(rng, [cls])
        assert framer.pack(msg) == reference(msg, ref)
        assert (mine.seq, mine.signing.timestamp) == (ref.seq, ref.signing.timestamp)


def test_plain_types_are_the_ones_without_arrays_or_strings() -> None:
    """The fast path covers the agent's hot messages; the others keep pymavlink's pack."""
    plain = {c.msgname for c in ALL_TYPES if spec_for(c).plain}
    assert {
        "SET_POSITION_TARGET_LOCAL_NED",
        "HEARTBEAT",
        "COMMAND_LONG",
        "MISSION_ITEM_INT",
    } <= plain
    assert not {"PARAM_SET", "STATUSTEXT", "ATTITUDE_QUATERNION", "ODOMETRY"} & plain


def test_pack_leaves_the_message_as_it_was() -> None:
    """A setpoint kept for re-sending (the offboard stream) is framed afresh each time."""
    mav = channel(False)
    msg = M.MAVLink_set_position_target_local_ned_message(
        5, 1, 1, 1, 0x0DC7, 0, 0, 0, 1.0, 2.0, 0.5, 0, 0, 0, 0, 0
    )
    before = repr(sorted(vars(msg).items(), key=lambda kv: kv[0]))
    framer = Framer(mav)
    first, second = framer.pack(msg), framer.pack(msg)
    assert repr(sorted(vars(msg).items(), key=lambda kv: kv[0])) == before
    # the sequence byte (and so the CRC) differs, nothing else
    assert (first[4], second[4]) == (250, 251) and first[5:-2] == second[5:-2]


@pytest.mark.parametrize("cls", ALL_TYPES, ids=lambda c: c.msgname)
def test_payload_from_values_equals_pymavlink(cls) -> None:
    """The mock's path: values in constructor order (strings as their raw bytes)."""
    rng = random.Random(cls.id + 7)
    mine, ref = channel(False), channel(False)
    framer, spec = Framer(mine), spec_for(cls)
    for _ in range(4):
        msg = hostile(rng, [cls])
        values = tuple(getattr(msg, "_" + n + "_raw", getattr(msg, n)) for n in msg.fieldnames)
        assert framer.frame(spec, spec.payload(values)) == reference(msg, ref)
