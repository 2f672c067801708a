"""Parse a datagram of whole MAVLink 2 frames without pymavlink's byte-level state machine.

``parse_buffer(mav, data)`` returns what ``mav.parse_buffer(data)`` returns and leaves ``mav``
in the same state. pymavlink's parser re-enters its state machine once per frame and then
once more to find the buffer empty, copying the buffer each time; that costs about two
thirds of a telemetry datagram's decoding (``bench/bench_link.py``), and every vehicle link
and every mock vehicle parses tens of datagrams per second. Here the frames are split by
their length bytes and built as pymavlink's ``decode`` builds them.

Only the plain case takes this path: an empty parser buffer, no signing key, no callback,
and a datagram that is exactly a run of complete, unsigned MAVLink 2 frames of known ids with
good checksums. Anything else (a partial frame, MAVLink 1, a signed frame, a bad CRC, an
unknown id, garbage) goes to pymavlink's own ``parse_buffer`` untouched, so its error
handling stays the one implementation. ``tests/link/test_datagram.py`` checks the equality
of messages and parser state against pymavlink on valid, corrupted and fuzzed datagrams.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Any

from companion.dialect import formation as M
from companion.dialect.framing import crc16, spec_for

_MAGIC = M.PROTOCOL_MARKER_V2
_HEAD = M.HEADER_LEN_V2  # 10: magic, len, incompat, compat, seq, sysid, compid, msgid[3]
_FRAME_MIN = _HEAD + 2  # header and CRC, empty payload


@dataclass(frozen=True)
class _Plan:
    """How one message type is decoded (from the dialect class, as ``decode`` reads it)."""

    cls: type[M.MAVLink_message]
    crc_extra: bytes
    unpacker: struct.Struct
    size: int
    order: tuple[int, ...]
    plain: bool  # no arrays and no strings (``MessageSpec.plain``): fields are the unpacked
    # values in ``order``


_PLANS: dict[int, _Plan | None] = {}


def _plan(msgid: int) -> _Plan | None:
    cls = M.mavlink_map.get(msgid)
    if cls is None:
        _PLANS[msgid] = None
        return None
    spec = spec_for(cls)  # the wire layout the framer packs with: one definition of plain
    p = _Plan(
        cls, spec.crc_extra_byte, spec.packer, spec.packer.size, tuple(cls.orders), spec.plain
    )
    _PLANS[msgid] = p
    return p


def _frames(mav: M.MAVLink, data: bytes) -> list[M.MAVLink_message] | None:
    """The messages of ``data`` if it is the plain case, else None (nothing changed)."""
    n = len(data)
    if n < _FRAME_MIN or len(mav.buf) != mav.buf_index:
        return None
    if mav.signing.secret_key is not None or mav.callback is not None:
        return None
    out: list[M.MAVLink_message] = []
    i = 0
    while i < n:
        if data[i] != _MAGIC or n - i < _FRAME_MIN or data[i + 2] != 0:
            return None
        mlen = data[i + 1]
        end = i + _FRAME_MIN + mlen
        if end > n:
            return None
        msgid = data[i + 7] | (data[i + 8] << 8) | (data[i + 9] << 16)
        p = _PLANS[msgid] if msgid in _PLANS else _plan(msgid)
        if p is None:
            return None
        crc = data[end - 2] | (data[end - 1] << 8)
        if crc16(data[i + 1 : end - 2] + p.crc_extra, 0xFFFF) != crc:
            return None
        msgbuf = bytearray(data[i:end])
        if p.plain:
            payload = data[i + _HEAD : end - 2]
            if mlen < p.size:  # MAVLink 2 trims trailing zeros
                payload += bytes(p.size - mlen)
            elif mlen > p.size:
                payload = payload[: p.size]
            t = p.unpacker.unpack(payload)
            m: Any = p.cls(*[t[k] for k in p.order])
            m._signed = False
            m._msgbuf = msgbuf
            m._payload = msgbuf[6:-2]  # as pymavlink's decode slices it
            m._crc = crc
            m._header = M.MAVLink_header(
                msgid, 0, data[i + 3], mlen, data[i + 4], data[i + 5], data[i + 6]
            )
        else:  # arrays or strings: pymavlink's decode (no side effects without signing)
            try:
                m = mav.decode(msgbuf)
            except M.MAVError:
                return None
        out.append(m)
        i = end
    # the parser's state after pymavlink's parse_buffer consumed the same frames
    mav.total_bytes_received += n
    mav.total_packets_received += len(out)
    mav.buf = bytearray()
    mav.buf_index = 0
    mav.expected_length = _FRAME_MIN
    mav.have_prefix_error = False
    return out


def parse_buffer(mav: M.MAVLink, data: bytes) -> list[M.MAVLink_message] | None:
    """``mav.parse_buffer(data)``, without its per-frame state machine in the plain case."""
    msgs = _frames(mav, data)
    return msgs if msgs is not None else mav.parse_buffer(data)
