"""Fast MAVLink 2 framing for the mock's hot telemetry path.

pymavlink builds a message object per send; at ~400 messages/s per vehicle and 100+
vehicles that object churn dominates. ``Framer`` packs the same bytes from plain value
tuples: payload with the dialect's own ``struct`` (trailing zeros trimmed as MAVLink 2
requires), header, and the X.25 CRC with crc_extra through pymavlink's CRC (fastcrc).
``tests/mock/test_encoder.py`` checks byte-identity with ``MAVLink_message.pack``.
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import dataclass
from typing import Any

from pymavlink.generator import mavcrc

from companion.dialect import mavlink as mavlink2

if mavcrc.mcrf4xx is None:  # pragma: no cover - fastcrc is a hard dependency
    raise ImportError("pymavlink's fastcrc speed-up is not available; install 'fastcrc'")

_crc16 = mavcrc.mcrf4xx
_CRC = struct.Struct("<H")


@dataclass(frozen=True)
class MessageSpec:
    """Wire layout of one message type, taken from the pymavlink dialect class."""

    msgid: int
    name: str
    packer: struct.Struct
    crc_extra_byte: bytes
    order: tuple[int, ...]  # index into constructor order for each wire field
    flatten: tuple[bool, ...]  # wire field is a numeric array to splat

    @property
    def msgid_bytes(self) -> bytes:
        return _MSGID_BYTES.setdefault(self.msgid, self.msgid.to_bytes(3, "little"))

    def payload(self, values: tuple[Any, ...]) -> bytes:
        """Pack values given in constructor (``fieldnames``) order; trailing zeros trimmed."""
        if not any(self.flatten):
            raw = self.packer.pack(*[values[i] for i in self.order])
        else:
            args: list[Any] = []
            for i, flat in zip(self.order, self.flatten, strict=True):
                if flat:
                    args.extend(values[i])
                else:
                    args.append(values[i])
            raw = self.packer.pack(*args)
        trimmed = raw.rstrip(b"\x00")
        return trimmed if trimmed else raw[:1]


_SPECS: dict[type[mavlink2.MAVLink_message], MessageSpec] = {}
_MSGID_BYTES: dict[int, bytes] = {}


def spec_for(cls: type[mavlink2.MAVLink_message]) -> MessageSpec:
    spec = _SPECS.get(cls)
    if spec is None:
        fieldnames = list(cls.fieldnames)
        order = tuple(fieldnames.index(n) for n in cls.ordered_fieldnames)
        # array_lengths is in wire order, fieldtypes in constructor order
        flatten = tuple(
            cls.array_lengths[j] > 0 and cls.fieldtypes[i] != "char" for j, i in enumerate(order)
        )
        spec = MessageSpec(
            msgid=cls.id,
            name=cls.msgname,
            packer=cls.unpacker,
            crc_extra_byte=bytes((cls.crc_extra,)),
            order=order,
            flatten=flatten,
        )
        _SPECS[cls] = spec
    return spec


class Framer:
    """Frames payloads for one MAVLink channel; shares the sequence number with ``mav``."""

    __slots__ = ("mav", "_ids")

    def __init__(self, mav: mavlink2.MAVLink) -> None:
        self.mav = mav
        self._ids = bytes((mav.srcSystem & 0xFF, mav.srcComponent & 0xFF))

    def frame(self, spec: MessageSpec, payload: bytes) -> bytes:
        mav = self.mav
        seq = mav.seq
        mav.seq = (seq + 1) & 0xFF
        signing = mav.signing
        if signing.sign_outgoing:
            return self._signed(spec, payload, seq, signing)
        # header without the 0xFD magic: len, incompat, compat, seq, sysid, compid, msgid[3]
        body = bytes((len(payload), 0, 0, seq)) + self._ids + spec.msgid_bytes + payload
        return b"\xfd" + body + _CRC.pack(_crc16(body + spec.crc_extra_byte, 0xFFFF))

    def _signed(self, spec: MessageSpec, payload: bytes, seq: int, signing) -> bytes:
        """MAVLink 2 signed frame, as pymavlink's sign_packet builds it."""
        body = bytes((len(payload), 1, 0, seq)) + self._ids + spec.msgid_bytes + payload
        frame = b"\xfd" + body + _CRC.pack(_crc16(body + spec.crc_extra_byte, 0xFFFF))
        tail = bytes((signing.link_id & 0xFF,)) + (signing.timestamp & 0xFFFFFFFFFFFF).to_bytes(
            6, "little"
        )
        signing.timestamp += 1
        sig = hashlib.sha256(signing.secret_key + frame + tail).digest()[:6]
        return frame + tail + sig

    def pack_message(self, msg: mavlink2.MAVLink_message) -> bytes:
        """Slow path for rare messages: pymavlink's own pack, same sequence counter."""
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        return buf
