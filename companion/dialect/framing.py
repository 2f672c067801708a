"""Fast MAVLink 2 framing for the hot send paths: the mock's telemetry, the agent's setpoints.

pymavlink's ``pack`` builds a header object, a bytearray and a CRC object per message; at
~400 messages/s per mock vehicle, and a setpoint per agent tick, that churn dominates.
``Framer`` packs the same bytes from plain value tuples: payload with the dialect's own
``struct`` (trailing zeros trimmed as MAVLink 2 requires), header, and the X.25 CRC with
crc_extra through pymavlink's CRC (fastcrc). ``Framer.pack`` frames a message object of a
plain type (no arrays, no strings) that way and leaves the others to pymavlink.
``tests/mock/test_encoding_params.py`` and ``tests/link/test_framing.py`` check byte
identity with ``MAVLink_message.pack``, signed frames included.
"""

from __future__ import annotations

import hashlib
import operator
import struct
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

from pymavlink.generator import mavcrc

from companion.dialect import mavlink as mavlink2

if mavcrc.mcrf4xx is None:  # pragma: no cover - fastcrc is a hard dependency
    raise ImportError("pymavlink's fastcrc speed-up is not available; install 'fastcrc'")

crc16 = mavcrc.mcrf4xx  # MAVLink's CRC-16/MCRF4XX (fastcrc): (data, init) -> crc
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
    wire_names: tuple[str, ...] = ()  # field names in wire order (``spec_for`` fills them)
    plain: bool = False  # no arrays, no strings: the wire fields are the attributes as they are

    @cached_property
    def msgid_bytes(self) -> bytes:
        """The id's 3 wire bytes (little-endian)."""
        return self.msgid.to_bytes(3, "little")

    @cached_property
    def _wire_values(self) -> Callable[[Any], tuple[Any, ...]]:
        """The attributes in wire order as a tuple, in one C call (attrgetter)."""
        if len(self.wire_names) == 1:  # attrgetter of one name returns the value itself
            name = self.wire_names[0]
            return lambda msg: (getattr(msg, name),)
        return operator.attrgetter(*self.wire_names)

    def message_payload(self, msg: mavlink2.MAVLink_message) -> bytes:
        """The payload of a message object of a plain type (its attributes in wire order)."""
        raw = self.packer.pack(*self._wire_values(msg))
        trimmed = raw.rstrip(b"\x00")
        return trimmed if trimmed else raw[:1]

    @cached_property
    def _in_wire_order(self) -> Callable[[tuple[Any, ...]], tuple[Any, ...]]:
        """Constructor-order values in wire order, in one C call (itemgetter)."""
        if len(self.order) == 1:  # itemgetter of one index returns the value itself
            i = self.order[0]
            return lambda values: (values[i],)
        return operator.itemgetter(*self.order)

    def payload(self, values: tuple[Any, ...]) -> bytes:
        """Pack values given in constructor (``fieldnames``) order; trailing zeros trimmed."""
        if not any(self.flatten):
            raw = self.packer.pack(*self._in_wire_order(values))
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
            wire_names=tuple(cls.ordered_fieldnames),
            plain=sum(cls.lengths) == len(cls.lengths) and "char" not in cls.fieldtypes,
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
        return b"\xfd" + body + _CRC.pack(crc16(body + spec.crc_extra_byte, 0xFFFF))

    def _signed(self, spec: MessageSpec, payload: bytes, seq: int, signing) -> bytes:
        """MAVLink 2 signed frame, as pymavlink's sign_packet builds it."""
        body = bytes((len(payload), 1, 0, seq)) + self._ids + spec.msgid_bytes + payload
        frame = b"\xfd" + body + _CRC.pack(crc16(body + spec.crc_extra_byte, 0xFFFF))
        tail = bytes((signing.link_id & 0xFF,)) + (signing.timestamp & 0xFFFFFFFFFFFF).to_bytes(
            6, "little"
        )
        signing.timestamp += 1
        sig = hashlib.sha256(signing.secret_key + frame + tail).digest()[:6]
        return frame + tail + sig

    def pack(self, msg: mavlink2.MAVLink_message) -> bytes:
        """``msg`` framed with this channel's ids and sequence: a plain type here, others by
        pymavlink (``pack_message``). The message object is not modified."""
        spec = spec_for(type(msg))
        if spec.plain:
            return self.frame(spec, spec.message_payload(msg))
        return self.pack_message(msg)

    def pack_message(self, msg: mavlink2.MAVLink_message) -> bytes:
        """Slow path for rare messages: pymavlink's own pack, same sequence counter."""
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        return buf
