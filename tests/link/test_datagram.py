"""``companion.dialect.datagram.parse_buffer`` equals pymavlink's ``parse_buffer``: the same
messages (every attribute, header included) and the same parser state afterwards, on whole
datagrams of every message type, on damaged ones and on streams cut anywhere."""

from __future__ import annotations

import random

import pytest

from companion.dialect import datagram
from companion.dialect import mavlink as M
from tests.fuzz.frames import damaged, hostile

ALL_TYPES = sorted(M.mavlink_map.values(), key=lambda c: c.msgname)
STATE = (
    "buf", "buf_index", "expected_length", "have_prefix_error", "total_bytes_received",
    "total_packets_received", "total_receive_errors",
)  # fmt: skip


def parser() -> M.MAVLink:
    p = M.MAVLink(None, 255, 190)
    p.robust_parsing = True
    return p


def sender(sysid: int = 1, key: bytes | None = None) -> M.MAVLink:
    s = M.MAVLink(None, sysid, 1)
    if key is not None:
        s.signing.secret_key = key
        s.signing.sign_outgoing = True
        s.signing.link_id = 1
        s.signing.timestamp = 1
    return s


def view(msgs) -> list:
    """Everything a consumer can read of each message; repr so NaN equals NaN."""
    if msgs is None:
        return ["None"]
    out = []
    for m in msgs:
        attrs = {k: v for k, v in vars(m).items() if k != "_header"}
        out.append((type(m).__name__, repr(sorted(attrs.items())), repr(vars(m.get_header()))))
    return out


def state(p: M.MAVLink) -> tuple:
    return tuple(getattr(p, k) for k in STATE)


def check_same(chunks: list[bytes]) -> int:
    """Feeds ``chunks`` to both parsers in turn; returns how many took the fast path."""
    ours, theirs = parser(), parser()
    fast = 0
    for c in chunks:
        fast += datagram._frames(parser_copy(ours), c) is not None
        assert view(datagram.parse_buffer(ours, c)) == view(theirs.parse_buffer(c))
        assert state(ours) == state(theirs)
    return fast


def parser_copy(p: M.MAVLink) -> M.MAVLink:
    """A parser in the same state, to ask whether the fast path applies without using it."""
    q = parser()
    for k in STATE:
        v = getattr(p, k)
        setattr(q, k, bytearray(v) if isinstance(v, bytearray) else v)
    return q


@pytest.mark.parametrize("cls", ALL_TYPES, ids=lambda c: c.msgname)
def test_every_message_type_takes_the_fast_path_and_decodes_the_same(cls) -> None:
    rng = random.Random(cls.id)
    s = sender()
    frames = [hostile(rng, [cls]).pack(s) for _ in range(6)]
    chunks = [frames[0], b"".join(frames[1:3]), b"".join(frames[3:])]
    assert check_same(chunks) == len(chunks)


def test_datagrams_of_mixed_types_from_several_senders() -> None:
    rng = random.Random(7)
    senders = [sender(i) for i in (1, 2, 200)]
    chunks = [
        b"".join(
            hostile(rng, ALL_TYPES).pack(rng.choice(senders)) for _ in range(rng.randint(1, 5))
        )
        for _ in range(400)
    ]
    assert check_same(chunks) == len(chunks)


def test_damaged_datagrams_fall_back_to_pymavlink() -> None:
    """Flipped bits, cut frames, junk, lying lengths: pymavlink's answers, bad data included."""
    rng = random.Random(11)
    s = sender()
    chunks = []
    for _ in range(1500):
        frames = [hostile(rng, ALL_TYPES).pack(s) for _ in range(rng.randint(1, 3))]
        k = rng.randrange(len(frames))
        frames[k] = damaged(rng, frames[k])
        chunks.append(b"".join(frames))
    fast = check_same(chunks)
    assert fast < len(chunks)  # most damage is seen; some (a bit flip in a field) is not


def test_other_framings_fall_back() -> None:
    """MAVLink 1, signed frames, unknown ids and an empty datagram: never the fast path."""
    rng = random.Random(3)
    msg = M.MAVLink_heartbeat_message(2, 12, 157, 0x04040000, 4, 3)
    v1 = msg.pack(sender(), force_mavlink1=True)
    signed = msg.pack(sender(key=b"k" * 32))
    unknown = bytearray(msg.pack(sender()))
    unknown[7:10] = (0xFF, 0xFF, 0x00)
    for chunk in (v1, signed, bytes(unknown), b"", b"\xfd"):
        assert datagram._frames(parser(), chunk) is None
        assert check_same([chunk]) == 0
    good = hostile(rng, ALL_TYPES).pack(sender())
    assert datagram._frames(parser(), good + v1) is None  # one odd frame: the whole datagram


def test_a_stream_cut_anywhere_is_parsed_the_same() -> None:
    """A serial link's chunks split frames: the pending bytes go to pymavlink, and a chunk that
    starts clean again takes the fast path."""
    rng = random.Random(5)
    s = sender()
    stream = b"".join(hostile(rng, ALL_TYPES).pack(s) for _ in range(300))
    cuts = sorted(rng.sample(range(1, len(stream)), 120))
    chunks = [stream[a:b] for a, b in zip([0, *cuts], [*cuts, len(stream)], strict=True)]
    check_same(chunks)


def test_a_parser_with_a_signing_key_or_a_callback_is_left_to_pymavlink() -> None:
    frame = M.MAVLink_heartbeat_message(2, 12, 157, 0, 4, 3).pack(sender())
    keyed = parser()
    keyed.signing.secret_key = b"k" * 32
    assert datagram._frames(keyed, frame) is None
    hooked = parser()
    hooked.callback, hooked.callback_args, hooked.callback_kwargs = (lambda m: None), (), {}
    assert datagram._frames(hooked, frame) is None
