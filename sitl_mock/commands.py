"""COMMAND_LONG / COMMAND_INT handling with PX4's addressing and ACK semantics.

Mis-addressed commands are ignored without an ACK; every answer goes to the sender's
sysid/compid; NaN parameters mean "unset" (MAVSDK sends them) and are never used in
arithmetic; DO_SET_MODE is ACKed twice (ACCEPTED at once, the verdict ~10 ms later), as
measured on PX4 SITL. ``Commands`` holds the parts a command acts on; the handlers are one
table keyed by MAV_CMD (``_HANDLERS``). The other messages a commander answers (legacy
SET_MODE, FTP) are here too.
"""

from __future__ import annotations

import logging
import math
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from companion.dialect import mavlink as mavlink2

from . import input_checks
from .commander import Commander
from .encoder import MessageSpec
from .link import VehicleLink
from .messages import CAPABILITIES, PX4_VERSION
from .mission_glue import MissionGlue
from .modes import FlightMode
from .reporting import Reporter
from .state import ParamReader, Vec3, VehicleState
from .telemetry import Telemetry

log = logging.getLogger(__name__)
M = mavlink2

ACCEPTED = M.MAV_RESULT_ACCEPTED
TEMP_REJECTED = M.MAV_RESULT_TEMPORARILY_REJECTED
DENIED = M.MAV_RESULT_DENIED
UNSUPPORTED = M.MAV_RESULT_UNSUPPORTED
FAILED = M.MAV_RESULT_FAILED

KILL_MAGIC = 21196
MODE_ACK_DELAY_S = 0.01

# PROTOCOL_VERSION (300) is not in pymavlink's common dialect; layout from common.xml.
S_PROTOCOL_VERSION = MessageSpec(
    msgid=300,
    name="PROTOCOL_VERSION",
    packer=struct.Struct("<HHH8B8B"),
    crc_extra_byte=bytes((217,)),
    order=(0, 1, 2, 3, 4),
    flatten=(False, False, False, True, True),
)

_NO_ACK = -1


def _finite(x: float) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


@dataclass
class Commands:
    """The parts a command acts on, and the COMMAND_LONG/_INT, SET_MODE and FTP entries."""

    sysid: int
    compid: int
    s: VehicleState
    params: ParamReader
    commander: Commander
    reporter: Reporter
    telemetry: Telemetry
    mission: MissionGlue
    links: Mapping[str, VehicleLink]
    after: Callable[[float, float, Callable[[float], None]], None]
    begin_reboot: Callable[[float], None]

    def p(self, name: str) -> float:
        return self.params.p(name)

    def on_command(self, msg: Any, link: VehicleLink, now: float) -> None:
        """COMMAND_LONG or COMMAND_INT."""
        cmd = msg.command
        ts, tc = msg.target_system, msg.target_component
        if cmd in (
            M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
            M.MAV_CMD_REQUEST_PROTOCOL_VERSION,
        ):
            if ts not in (0, self.sysid):
                return
        elif ts != self.sysid:
            return
        if tc not in (self.compid, 0):
            return
        if msg.get_type() == "COMMAND_INT":
            params = [msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z]
            frame = msg.frame
            is_int = True
        else:
            params = [
                msg.param1,
                msg.param2,
                msg.param3,
                msg.param4,
                msg.param5,
                msg.param6,
                msg.param7,
            ]
            frame = M.MAV_FRAME_GLOBAL
            is_int = False
        handler = _HANDLERS.get(cmd)
        if handler is None:
            self.reporter.ack(link, msg, cmd, UNSUPPORTED)
            return
        if input_checks.deny_command(self.reporter, link, msg, params, is_int, now):
            return
        result = handler(self, msg, link, now, params, frame, is_int)
        if result != _NO_ACK:
            self.reporter.ack(link, msg, cmd, result)

    def on_set_mode(self, msg: Any, link: VehicleLink, now: float) -> None:
        """Legacy SET_MODE (11): same as DO_SET_MODE without an ACK."""
        if msg.target_system != self.sysid:
            return
        if not msg.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return
        mode = FlightMode.from_custom_mode(msg.custom_mode)
        if mode is not None:
            request_mode(self, mode, now)

    def on_ftp(self, msg: Any, link: VehicleLink, now: float) -> None:
        if msg.target_system in (self.sysid, 0):
            ftp_nak(msg, link)


Handler = Callable[[Commands, Any, VehicleLink, float, list[float], int, bool], int]


# ---------------------------------------------------------------------------- arming
def _arm_disarm(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    p1, p2 = p[0], p[1]
    if not _finite(p1):
        return DENIED
    if p1 >= 0.5:
        # PX4 ignores the force flag when arming over MAVLink: the checks always run.
        ok, _ = v.commander.arm(now)  # a refusal sends PX4's texts and events itself
        if not ok:
            return TEMP_REJECTED
        if v.s.mode == FlightMode.TAKEOFF:
            v.commander.start_takeoff(now)
        return ACCEPTED
    if _finite(p2) and int(p2) == KILL_MAGIC:
        v.commander.disarm(now, "kill switch" if not v.s.landed else "external command", force=True)
        return ACCEPTED
    if not v.s.armed:
        return ACCEPTED
    if not v.s.landed:
        v.reporter.statustext("Disarming denied: not landed", 2, now)
        return TEMP_REJECTED
    v.commander.disarm(now, "external command")
    return ACCEPTED


def _terminate(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    if _finite(p[0]) and p[0] > 0.5:
        v.reporter.statustext("Flight termination active", 0, now)
        v.commander.disarm(now, "flight termination", force=True)
    return ACCEPTED


# ---------------------------------------------------------------------------- modes
def request_mode(v: Commands, mode: FlightMode, now: float) -> int:
    """Apply PX4's mode gate; returns the verdict."""
    return ACCEPTED if v.commander.request_mode(mode, now) else TEMP_REJECTED


def _do_set_mode(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    base = p[0]
    if not _finite(base):
        return DENIED
    if not int(base) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        # Base-mode-only requests: PX4 maps the AUTO flag to mission, else keeps the mode.
        verdict = ACCEPTED
        if int(base) & M.MAV_MODE_FLAG_AUTO_ENABLED:
            verdict = request_mode(v, FlightMode.MISSION, now)
        _second_ack(v, msg, link, now, verdict)
        return ACCEPTED
    main = int(p[1]) if _finite(p[1]) else 0
    sub = int(p[2]) if _finite(p[2]) else 0
    mode = FlightMode.from_main_sub(main, sub)
    verdict = DENIED if mode is None else request_mode(v, mode, now)
    _second_ack(v, msg, link, now, verdict)
    return ACCEPTED


def _second_ack(v: Commands, msg: Any, link: VehicleLink, now: float, verdict: int) -> None:
    src = (msg.get_srcSystem(), msg.get_srcComponent())

    def send(t: float) -> None:
        payload_msg = M.MAVLink_command_ack_message(
            M.MAV_CMD_DO_SET_MODE, verdict, 0, 0, src[0], src[1]
        )
        link.send_message(payload_msg)

    v.after(now, MODE_ACK_DELAY_S, send)


def _takeoff(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    alt = p[6]
    if is_int and frame in (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
        alt = alt + v.s.home.alt_m if _finite(alt) else alt
    if v.s.armed and not v.s.landed and v.s.mode == FlightMode.TAKEOFF:
        v.commander.start_takeoff(now, alt if _finite(alt) else None)
        return ACCEPTED
    v.s.failsafe = False
    v.commander.set_mode(FlightMode.TAKEOFF, now, reason="takeoff command")
    v.commander.start_takeoff(now, alt if _finite(alt) else None)
    if not _finite(alt):
        v.commander.events.emit("navigator_takeoff_default_alt", v.p("MIS_TAKEOFF_ALT"), now=now)
    v.s.takeoff_yaw = math.radians(p[3]) if _finite(p[3]) else None  # p4: yaw, degrees
    return ACCEPTED


def _land(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    return request_mode(v, FlightMode.LAND, now)


def _rtl(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    return request_mode(v, FlightMode.RTL, now)


def _mission_start(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    if not v.mission.has_valid_mission:
        v.reporter.statustext("Mission start denied: no valid mission", 2, now)
        return DENIED
    first = p[0]
    if _finite(first) and first > 0:
        v.mission.server.set_current(int(first))
    if v.s.armed and not v.s.landed:
        request_mode(v, FlightMode.MISSION, now)
        return ACCEPTED
    prev = v.s.mode
    v.s.mode = FlightMode.MISSION  # the arming checks judge the mode we are going to
    ok, _ = v.commander.arm(now, reason=5)
    v.s.mode = prev
    if not ok:
        return TEMP_REJECTED
    v.commander.set_mode(FlightMode.MISSION, now, reason="mission start")
    v.commander.mode_memory.user_selected(FlightMode.MISSION)
    return ACCEPTED


def _pause_continue(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    if not _finite(p[0]):
        return DENIED
    if int(p[0]) == 0:
        return request_mode(v, FlightMode.HOLD, now)
    return request_mode(v, FlightMode.MISSION, now)


# telemetry carries altitude as int32 millimetres (GLOBAL_POSITION_INT): +-2147 km at most
MAX_ABS_ALT_M = 1.0e6


def _target_from_params(v: Commands, p: list[float], frame: int, is_int: bool) -> Vec3 | None:
    """(north, east, down) fleet frame from lat/lon/alt params; NaN components keep the
    current value. None for a place that is not on Earth (the command is then denied)."""
    lat, lon, alt = p[4], p[5], p[6]
    if is_int:
        lat = lat * 1e-7 if lat not in (0, None) else float("nan")
        lon = lon * 1e-7 if lon not in (0, None) else float("nan")
    if (
        (_finite(lat) and abs(lat) > 90.0)
        or (_finite(lon) and abs(lon) > 180.0)
        or (_finite(alt) and abs(alt) > MAX_ABS_ALT_M)
    ):
        return None
    if _finite(alt) and frame in (
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    ):
        alt = alt + v.s.home.alt_m
    if _finite(lat) and _finite(lon):
        n, e, d = v.s.proj.to_ned(lat, lon, alt if _finite(alt) else 0.0)
    else:
        n, e, d = v.s.pos[0], v.s.pos[1], 0.0
    if not _finite(alt):
        d = v.s.pos[2]
    return (n, e, d)


def _reposition(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    flags = p[1]
    if not _finite(flags) or int(flags) & M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE == 0:
        return UNSUPPORTED
    if not v.s.armed:
        return TEMP_REJECTED
    target = _target_from_params(v, p, frame, is_int)
    if target is None:
        return DENIED
    if _finite(p[0]) and p[0] > 0:
        v.s.speed_override = float(p[0])
    v.s.failsafe = False
    v.commander.set_mode(FlightMode.HOLD, now, reason="reposition")
    v.commander.mode_memory.user_selected(FlightMode.HOLD)
    v.s.hold_target = (target[0], target[1], min(target[2], -0.5 if v.s.landed else target[2]))
    return ACCEPTED


def _change_speed(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    speed = p[1]
    if not _finite(speed):
        return DENIED
    v.s.speed_override = None if speed < 0 else float(speed)
    return ACCEPTED


def _set_home(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    ned: Vec3 | None = v.s.position_ned
    if not (_finite(p[0]) and p[0] >= 0.5):
        ned = _target_from_params(v, p, frame, is_int)
    if ned is None:
        return DENIED
    v.s.set_home(ned)
    return ACCEPTED


def _set_mission_current(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    if not _finite(p[0]):
        return DENIED
    if not v.mission.server.set_current(int(p[0])):
        return DENIED
    return ACCEPTED  # the executor follows on the next tick (mission_glue.update)


# ---------------------------------------------------------------------------- messages
def autopilot_version(v: Commands) -> M.MAVLink_message:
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


def _send_requested(v: Commands, link: VehicleLink, msgid: int, now: float) -> bool:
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


def _request_message(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    if not _finite(p[0]):
        return DENIED
    return ACCEPTED if _send_requested(v, link, int(p[0]), now) else DENIED


def _request_capabilities(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    link.send_message(autopilot_version(v))
    return ACCEPTED


def _request_protocol(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    _send_requested(v, link, S_PROTOCOL_VERSION.msgid, now)
    return ACCEPTED


def _get_home(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    _send_requested(v, link, M.MAVLINK_MSG_ID_HOME_POSITION, now)
    return ACCEPTED


def _set_message_interval(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    # MESSAGE_INTERVAL reports the interval as an int32 of µs: a longer one cannot be read back
    if not (_finite(p[0]) and _finite(p[1])) or p[1] > 2**31 - 1:
        return DENIED
    msgid = int(p[0])
    if msgid not in v.telemetry.generators:
        return DENIED
    link.streams.set_interval(msgid, float(p[1]), now)
    return ACCEPTED


def _get_message_interval(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    # MESSAGE_INTERVAL.message_id is a uint16: an id it cannot carry gets no answer but DENIED
    if not _finite(p[0]) or not 0 <= p[0] <= 65535:
        return DENIED
    msgid = int(p[0])
    interval = link.streams.interval_us(msgid) if msgid in v.telemetry.generators else 0
    link.send_message(M.MAVLink_message_interval_message(msgid, interval))
    return ACCEPTED


def _reboot(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    if not _finite(p[0]) or int(p[0]) not in (1, 3):
        return ACCEPTED if _finite(p[0]) and int(p[0]) == 0 else UNSUPPORTED
    if v.s.armed:
        return DENIED
    v.reporter.ack(link, msg, msg.command, ACCEPTED)
    v.begin_reboot(now)  # the ACK leaves before the vehicle goes silent
    return _NO_ACK


def _prearm(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    if v.s.arming_failure:
        v.reporter.statustext(v.s.arming_failure, 2, now)
    return ACCEPTED


_HANDLERS: dict[int, Handler] = {
    M.MAV_CMD_COMPONENT_ARM_DISARM: _arm_disarm,
    M.MAV_CMD_DO_FLIGHTTERMINATION: _terminate,
    M.MAV_CMD_DO_SET_MODE: _do_set_mode,
    M.MAV_CMD_NAV_TAKEOFF: _takeoff,
    M.MAV_CMD_NAV_LAND: _land,
    M.MAV_CMD_NAV_RETURN_TO_LAUNCH: _rtl,
    M.MAV_CMD_MISSION_START: _mission_start,
    M.MAV_CMD_DO_PAUSE_CONTINUE: _pause_continue,
    M.MAV_CMD_DO_REPOSITION: _reposition,
    M.MAV_CMD_DO_CHANGE_SPEED: _change_speed,
    M.MAV_CMD_DO_SET_HOME: _set_home,
    M.MAV_CMD_DO_SET_MISSION_CURRENT: _set_mission_current,
    M.MAV_CMD_REQUEST_MESSAGE: _request_message,
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _request_capabilities,
    M.MAV_CMD_REQUEST_PROTOCOL_VERSION: _request_protocol,
    M.MAV_CMD_GET_HOME_POSITION: _get_home,
    M.MAV_CMD_SET_MESSAGE_INTERVAL: _set_message_interval,
    M.MAV_CMD_GET_MESSAGE_INTERVAL: _get_message_interval,
    M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: _reboot,
    M.MAV_CMD_RUN_PREARM_CHECKS: _prearm,
}


# ---------------------------------------------------------------------------- FTP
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
