"""COMMAND_LONG / COMMAND_INT handling with PX4's addressing and ACK semantics.

Mis-addressed commands are ignored without an ACK; every answer goes to the sender's
sysid/compid; NaN parameters mean "unset" (MAVSDK sends them) and are never used in
arithmetic; DO_SET_MODE is ACKed twice (ACCEPTED at once, the verdict ~10 ms later), as
measured on PX4 SITL. Mission-mode glue (MISSION_START, MISSION_CURRENT, the executor)
lives here too so ``vehicle.py`` stays about state, control and telemetry.
"""

from __future__ import annotations

import logging
import math
import struct
from typing import TYPE_CHECKING

from companion.dialect import mavlink as mavlink2

from . import input_checks
from .encoder import MessageSpec
from .modes import FlightMode

if TYPE_CHECKING:
    from .link import VehicleLink
    from .vehicle import MockVehicle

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


def handle_command(v: MockVehicle, msg, link: VehicleLink, now: float) -> None:
    cmd = msg.command
    ts, tc = msg.target_system, msg.target_component
    if cmd in (
        M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
        M.MAV_CMD_REQUEST_PROTOCOL_VERSION,
    ):
        if ts not in (0, v.sysid):
            return
    elif ts != v.sysid:
        return
    if tc not in (v.compid, 0):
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
        v.ack(link, msg, cmd, UNSUPPORTED)
        return
    if input_checks.deny_command(v, link, msg, params, is_int, now):
        return
    result = handler(v, msg, link, now, params, frame, is_int)
    if result != _NO_ACK:
        v.ack(link, msg, cmd, result)


# ---------------------------------------------------------------------------- arming
def _arm_disarm(v, msg, link, now, p, frame, is_int) -> int:
    p1, p2 = p[0], p[1]
    if not _finite(p1):
        return DENIED
    if p1 >= 0.5:
        # PX4 ignores the force flag when arming over MAVLink: the checks always run.
        ok, _ = v.arm(now)  # a refusal sends PX4's texts and events itself
        if not ok:
            return TEMP_REJECTED
        if v.mode == FlightMode.TAKEOFF:
            v._start_takeoff(now)
        return ACCEPTED
    if _finite(p2) and int(p2) == KILL_MAGIC:
        v.disarm(now, "kill switch" if not v.landed else "external command", force=True)
        return ACCEPTED
    if not v.armed:
        return ACCEPTED
    if not v.landed:
        v.statustext("Disarming denied: not landed", 2, now)
        return TEMP_REJECTED
    v.disarm(now, "external command")
    return ACCEPTED


def _terminate(v, msg, link, now, p, frame, is_int) -> int:
    if _finite(p[0]) and p[0] > 0.5:
        v.statustext("Flight termination active", 0, now)
        v.disarm(now, "flight termination", force=True)
    return ACCEPTED


# ---------------------------------------------------------------------------- modes
def request_mode(v: MockVehicle, mode: FlightMode, now: float) -> int:
    """Apply PX4's mode gate; returns the verdict."""
    if v.armed and not v.can_run(mode, now):
        if mode == FlightMode.OFFBOARD:
            v.statustext("Switching to Offboard is currently not available", 2, now)
        return TEMP_REJECTED
    v.failsafe = False
    v.failsafe_reason = ""
    v.set_mode(mode, now, reason="commanded")
    v.mode_memory.user_selected(mode)
    return ACCEPTED


def _do_set_mode(v, msg, link, now, p, frame, is_int) -> int:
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


def _second_ack(v, msg, link, now, verdict: int) -> None:
    src = (msg.get_srcSystem(), msg.get_srcComponent())

    def send(t: float) -> None:
        payload_msg = M.MAVLink_command_ack_message(
            M.MAV_CMD_DO_SET_MODE, verdict, 0, 0, src[0], src[1]
        )
        link.send_message(payload_msg)

    v.after(now, MODE_ACK_DELAY_S, send)


def set_mode_message(v: MockVehicle, msg, now: float) -> None:
    """Legacy SET_MODE (11): same as DO_SET_MODE without an ACK."""
    if not msg.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return
    mode = FlightMode.from_custom_mode(msg.custom_mode)
    if mode is not None:
        request_mode(v, mode, now)


def _takeoff(v, msg, link, now, p, frame, is_int) -> int:
    alt = p[6]
    if is_int and frame in (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
        alt = alt + v.home.alt_m if _finite(alt) else alt
    if v.armed and not v.landed and v.mode == FlightMode.TAKEOFF:
        v._start_takeoff(now, alt if _finite(alt) else None)
        return ACCEPTED
    v.failsafe = False
    v.set_mode(FlightMode.TAKEOFF, now, reason="takeoff command")
    v._start_takeoff(now, alt if _finite(alt) else None)
    if not _finite(alt):
        v.events.emit("navigator_takeoff_default_alt", v.p("MIS_TAKEOFF_ALT"), now=now)
    v.takeoff_yaw = math.radians(p[3]) if _finite(p[3]) else None  # p4: yaw, degrees
    return ACCEPTED


def _land(v, msg, link, now, p, frame, is_int) -> int:
    return request_mode(v, FlightMode.LAND, now)


def _rtl(v, msg, link, now, p, frame, is_int) -> int:
    return request_mode(v, FlightMode.RTL, now)


def _mission_start(v, msg, link, now, p, frame, is_int) -> int:
    if v.mission is None or not v.mission.has_valid_mission:
        v.statustext("Mission start denied: no valid mission", 2, now)
        return DENIED
    first = p[0]
    if _finite(first) and first > 0:
        v.mission.set_current(int(first))
    if v.armed and not v.landed:
        request_mode(v, FlightMode.MISSION, now)
        return ACCEPTED
    prev = v.mode
    v.mode = FlightMode.MISSION  # the arming checks judge the mode we are going to
    ok, _ = v.arm(now, reason=5)
    v.mode = prev
    if not ok:
        return TEMP_REJECTED
    v.set_mode(FlightMode.MISSION, now, reason="mission start")
    v.mode_memory.user_selected(FlightMode.MISSION)
    return ACCEPTED


def _pause_continue(v, msg, link, now, p, frame, is_int) -> int:
    if not _finite(p[0]):
        return DENIED
    if int(p[0]) == 0:
        return request_mode(v, FlightMode.HOLD, now)
    return request_mode(v, FlightMode.MISSION, now)


# telemetry carries altitude as int32 millimetres (GLOBAL_POSITION_INT): +-2147 km at most
MAX_ABS_ALT_M = 1.0e6


def _target_from_params(v: MockVehicle, p, frame: int, is_int: bool):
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
        alt = alt + v.home.alt_m
    if _finite(lat) and _finite(lon):
        n, e, d = v._proj.to_ned(lat, lon, alt if _finite(alt) else 0.0)
    else:
        n, e, d = v.pos[0], v.pos[1], 0.0
    if not _finite(alt):
        d = v.pos[2]
    return (n, e, d)


def _reposition(v, msg, link, now, p, frame, is_int) -> int:
    flags = p[1]
    if not _finite(flags) or int(flags) & M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE == 0:
        return UNSUPPORTED
    if not v.armed:
        return TEMP_REJECTED
    target = _target_from_params(v, p, frame, is_int)
    if target is None:
        return DENIED
    if _finite(p[0]) and p[0] > 0:
        v.speed_override = float(p[0])
    v.failsafe = False
    v.set_mode(FlightMode.HOLD, now, reason="reposition")
    v.mode_memory.user_selected(FlightMode.HOLD)
    v.hold_target = (target[0], target[1], min(target[2], -0.5 if v.landed else target[2]))
    return ACCEPTED


def _change_speed(v, msg, link, now, p, frame, is_int) -> int:
    speed = p[1]
    if not _finite(speed):
        return DENIED
    v.speed_override = None if speed < 0 else float(speed)
    return ACCEPTED


def _set_home(v, msg, link, now, p, frame, is_int) -> int:
    from companion.core.geodesy import GeoOrigin

    if _finite(p[0]) and p[0] >= 0.5:
        ned = (v.pos[0], v.pos[1], v.pos[2])
    else:
        ned = _target_from_params(v, p, frame, is_int)
        if ned is None:
            return DENIED
    v.home_ned = ned
    lat, lon, alt = v._proj.to_geodetic(*ned)
    v.home = GeoOrigin(lat, lon, alt)
    return ACCEPTED


def _set_mission_current(v, msg, link, now, p, frame, is_int) -> int:
    if v.mission is None or not _finite(p[0]):
        return DENIED
    if not v.mission.set_current(int(p[0])):
        return DENIED
    return ACCEPTED  # the executor follows on the next tick (mission_glue.update)


# ---------------------------------------------------------------------------- messages
def autopilot_version(v: MockVehicle) -> M.MAVLink_message:
    uid = (0x4D4F434B << 16) | v.sysid
    uid2 = list((uid.to_bytes(8, "little") + bytes(10))[:18])
    return M.MAVLink_autopilot_version_message(
        v_capabilities(),
        _px4_version(),
        _px4_version(),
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


def v_capabilities() -> int:
    from .vehicle import CAPABILITIES

    return CAPABILITIES


def _px4_version() -> int:
    from .vehicle import PX4_VERSION

    return PX4_VERSION


def _send_requested(v: MockVehicle, link: VehicleLink, msgid: int, now: float) -> bool:
    if msgid == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        link.send_message(autopilot_version(v))
        return True
    if msgid == S_PROTOCOL_VERSION.msgid:
        link.send_payload(
            S_PROTOCOL_VERSION, S_PROTOCOL_VERSION.payload((200, 100, 200, [0] * 8, [0] * 8))
        )
        return True
    out = v.generate(msgid, now, force=True)
    if out is None:
        return False
    link.send_payload(*out)
    return True


def _request_message(v, msg, link, now, p, frame, is_int) -> int:
    if not _finite(p[0]):
        return DENIED
    return ACCEPTED if _send_requested(v, link, int(p[0]), now) else DENIED


def _request_capabilities(v, msg, link, now, p, frame, is_int) -> int:
    link.send_message(autopilot_version(v))
    return ACCEPTED


def _request_protocol(v, msg, link, now, p, frame, is_int) -> int:
    _send_requested(v, link, S_PROTOCOL_VERSION.msgid, now)
    return ACCEPTED


def _get_home(v, msg, link, now, p, frame, is_int) -> int:
    _send_requested(v, link, M.MAVLINK_MSG_ID_HOME_POSITION, now)
    return ACCEPTED


def _set_message_interval(v, msg, link, now, p, frame, is_int) -> int:
    # MESSAGE_INTERVAL reports the interval as an int32 of µs: a longer one cannot be read back
    if not (_finite(p[0]) and _finite(p[1])) or p[1] > 2**31 - 1:
        return DENIED
    msgid = int(p[0])
    if msgid not in v._generators:
        return DENIED
    link.streams.set_interval(msgid, float(p[1]), now)
    return ACCEPTED


def _get_message_interval(v, msg, link, now, p, frame, is_int) -> int:
    # MESSAGE_INTERVAL.message_id is a uint16: an id it cannot carry gets no answer but DENIED
    if not _finite(p[0]) or not 0 <= p[0] <= 65535:
        return DENIED
    msgid = int(p[0])
    interval = link.streams.interval_us(msgid) if msgid in v._generators else 0
    link.send_message(M.MAVLink_message_interval_message(msgid, interval))
    return ACCEPTED


def _reboot(v, msg, link, now, p, frame, is_int) -> int:
    if not _finite(p[0]) or int(p[0]) not in (1, 3):
        return ACCEPTED if _finite(p[0]) and int(p[0]) == 0 else UNSUPPORTED
    if v.armed:
        return DENIED
    v.ack(link, msg, msg.command, ACCEPTED)
    v.reboot_until = now + 2.0
    v.reboot_flush = set(v.links)  # the ACK leaves before the vehicle goes silent
    return _NO_ACK


def finish_reboot(v: MockVehicle, now: float) -> None:
    """Back after a reboot: same parameters, disarmed, fresh boot time and streams."""
    v.reboot_until = None
    v.boot_time = now
    v.mode = FlightMode.HOLD
    v.mode_memory.reset()
    v.offboard_sp = None
    v.last_setpoint_time = -1e9
    for lk in v.links.values():
        lk.discard()
        lk.streams.__init__(lk.streams.kind, now, lk.streams.sitl_gcs)  # type: ignore[misc]


def _prearm(v, msg, link, now, p, frame, is_int) -> int:
    if v.arming_failure:
        v.statustext(v.arming_failure, 2, now)
    return ACCEPTED


_HANDLERS = {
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
def ftp_nak(v: MockVehicle, msg, link: VehicleLink) -> None:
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


# ---------------------------------------------------------------------------- mission
MISSION_STATE_NO_MISSION = 1
MISSION_STATE_NOT_STARTED = 2
MISSION_STATE_ACTIVE = 3
MISSION_STATE_PAUSED = 4
MISSION_STATE_COMPLETE = 5


def mission_current_payload(v: MockVehicle, force: bool = False):
    from .vehicle import S_MISSION_CURRENT

    ms = v.mission
    if ms is None:
        return None
    # Streamed with or without a mission: PX4 publishes mission_result from boot, and
    # reports "no mission" as seq 0 / total 65535 / state NO_MISSION (reference section 9).
    state = mission_state(v)
    msg = ms.mission_current_msg(state)
    return S_MISSION_CURRENT, S_MISSION_CURRENT.payload(
        (msg.seq, msg.total, msg.mission_state, getattr(msg, "mission_mode", 0))
    )


def mission_state(v: MockVehicle) -> int:
    ms = v.mission
    if ms is None or not ms.items(0):
        return MISSION_STATE_NO_MISSION
    ex = v.mission_executor
    if ex is not None:
        return int(ex.state)
    return MISSION_STATE_NOT_STARTED
