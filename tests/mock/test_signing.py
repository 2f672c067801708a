"""MAVLink 2 signing as PX4 v1.17+ does it: SETUP_SIGNING sets the key, then unsigned input
is rejected (RADIO_STATUS excepted) and everything the vehicle sends is signed."""

from __future__ import annotations

import pytest

from companion.dialect import mavlink as M
from companion.dialect.framing import Framer, spec_for
from sitl_mock.testing import VehicleHarness

KEY = bytes(range(1, 33))
TS = 123_456_789


def _sign(mav: M.MAVLink, key: bytes, ts: int, link_id: int = 7) -> None:
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    mav.signing.timestamp = ts


def test_signed_framing_is_byte_identical_to_pymavlink():
    mine, ref = M.MAVLink(None, 4, 1), M.MAVLink(None, 4, 1)
    _sign(mine, KEY, TS, 3)
    _sign(ref, KEY, TS, 3)
    msg = M.MAVLink_attitude_message(10, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0)
    spec = spec_for(type(msg))
    vals = tuple(getattr(msg, n) for n in msg.fieldnames)
    assert Framer(mine).frame(spec, spec.payload(vals)) == msg.pack(ref)
    assert mine.signing.timestamp == ref.signing.timestamp == TS + 1


@pytest.mark.px4(
    "§10",
    differs="PX4 of the measured build has no MAVLink 2 signing; the mock signs after "
    "SETUP_SIGNING (kept for the links this project owns, such as the swarm bus)",
)
def test_setup_signing_rejects_unsigned_and_signs_replies():
    h = VehicleHarness()
    h.send(M.MAVLink_setup_signing_message(1, 1, list(KEY), TS))
    assert all(lk.signing for lk in h.v.links.values())
    # unsigned command: rejected, counted, no ACK
    bad_before = h.v.links["onboard"].stats.rx_bad
    assert h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == []
    assert not h.v.armed and h.v.links["onboard"].stats.rx_bad > bad_before
    # signed with the right key: accepted; the reply is signed and verifies
    _sign(h.mav, KEY, TS + 1000)
    for p in h.parsers.values():
        p.signing.secret_key = KEY
    acks = h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert acks and acks[-1].result == M.MAV_RESULT_ACCEPTED and h.v.armed
    assert acks[-1].get_signed()
    # a wrong key is rejected too
    _sign(h.mav, bytes(32 * [9]), TS + 2000)
    assert h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == []
    assert h.v.armed
    # an all-zero key switches signing off again (sent signed with the current key)
    _sign(h.mav, KEY, TS + 3000)
    h.send(M.MAVLink_setup_signing_message(1, 1, [0] * 32, 0))
    assert not any(lk.signing for lk in h.v.links.values())
