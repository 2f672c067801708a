"""Requests a vehicle answers with a message: REQUEST_MESSAGE, capabilities, protocol
version, home, message intervals (entries of the command table in ``commands.py``), and the
MAVLink FTP NAK. They need only the telemetry and the vehicle's id (``Requested``).
"""

from __future__ import annotations

import math
import struct
from typing import Any, Protocol

from companion.dialect import mavlink as M
from companion.dialect.framing import MessageSpec

from .link import VehicleLink
from .messages import CAPABILITIES, PX4_VERSION
from .telemetry import Telemetry

ACCEPTED = M.MAV_RESULT_ACCEPTED
DENIED = M.MAV_RESULT_DENIED

# PROTOCOL_VERSION (300) is not in pymavlink's common dialect; layout from common.xml.
S_PROTOCOL_VERSION = MessageSpec(
    msgid=300,
    name="PROTOCOL_VERSION",
    packer=struct.Struct("<HHH8B8B"),
    crc_extra_byte=bytes((217,)),
    order=(0, 1, 2, 3, 4),
    flatten=(False, False, False, True, True),
)


class Requested(Protocol):
    """What a request handler reads from the vehicle."""

    sysid: int
    telemetry: Telemetry


def _finite(x: float) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def autopilot_version(v: Requested) -> M.MAVLink_message:
    uid = (0x4D4F434B << 16) | v.sysid
    uid2 = list((uid.to_bytes(8, "little") + bytes(10))[:18])
    return M.MAVLink_autopilot_version_message(
        CAPABILITIES,
        PX4_VERSION,
        PX4_VERSION,
        0x050000FF,
        0x00000001,
        [0x31, 0x2E, 0x31, 0x35, 0, 0, 0, 0],
        [0] * 8,
        [0] * 8,
        0x26AC,
        0x0011,
        uid,
        uid2,
    )


def _send_requested(v: Requested, link: VehicleLink, msgid: int, now: float) -> bool:
    if msgid == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        link.send_message(autopilot_version(v))
        return True
    if msgid == S_PROTOCOL_VERSION.msgid:
        link.send_payload(
            S_PROTOCOL_VERSION, S_PROTOCOL_VERSION.payload((200, 100, 200, [0] * 8, [0] * 8))
        )
        return True
    out = v.telemetry.generate(msgid, now, force=True)
    if out is None:
        return False
    link.send_payload(*out)
    return True


def request_message(
    v: Requested, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    if not _finite(p[0]):
        return DENIED
    return ACCEPTED if _send_requested(v, link, int(p[0]), now) else DENIED


def request_capabilities(
    v: Requested, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    link.send_message(autopilot_version(v))
    return ACCEPTED


def request_protocol(
    v: Requested, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    _send_requested(v, link, S_PROTOCOL_VERSION.msgid, now)
    return ACCEPTED


def get_home(
    v: Requested, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    _send_requested(v, link, M.MAVLINK_MSG_ID_HOME_POSITION, now)
    return ACCEPTED


def set_message_interval(
    v: Requested, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    # MESSAGE_INTERVAL reports the interval as an int32 of µs: a longer one cannot be read back
    if not (_finite(p[0]) and _finite(p[1])) or p[1] > 2**31 - 1:
        return DENIED
    msgid = int(p[0])
    if msgid not in v.telemetry.generators:
        return DENIED
    link.streams.set_interval(msgid, float(p[1]), now)
    return ACCEPTED


def get_message_interval(
    v: Requested, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    # MESSAGE_INTERVAL.message_id is a uint16: an id it cannot carry gets no answer but DENIED
    if not _finite(p[0]) or not 0 <= p[0] <= 65535:
        return DENIED
    msgid = int(p[0])
    interval = link.streams.interval_us(msgid) if msgid in v.telemetry.generators else 0
    link.send_message(M.MAVLink_message_interval_message(msgid, interval))
    return ACCEPTED


def ftp_nak(msg: Any, link: VehicleLink) -> None:
    """MAVLink FTP is advertised (as PX4 does) but no file system is simulated: NAK."""
    payload = bytes(msg.payload)
    if len(payload) < 12:
        return
    seq = int.from_bytes(payload[0:2], "little")
    opcode = payload[3]
    # header: seq(2) session(1) opcode(1) size(1) req_opcode(1) burst(1) pad(1) offset(4)
    reply = bytearray(251)
    reply[0:2] = ((seq + 1) & 0xFFFF).to_bytes(2, "little")
    reply[2] = payload[2]
    reply[3] = 129  # NAK
    reply[4] = 1
    reply[5] = opcode
    reply[12] = (
        10 if opcode in (3, 4, 5, 6, 7, 8, 9, 10, 13, 14, 15, 16) else 9
    )  # FileNotFound/UnknownCommand
    if opcode in (0, 1):  # terminate session / reset sessions: ACK
        reply[3] = 128
        reply[4] = 0
        reply[12] = 0
    link.send_message(
        M.MAVLink_file_transfer_protocol_message(
            0, msg.get_srcSystem(), msg.get_srcComponent(), list(reply)
        )
    )
