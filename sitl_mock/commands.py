"""COMMAND_LONG / COMMAND_INT handling with PX4's addressing and ACK semantics.

Mis-addressed commands are ignored without an ACK; every answer goes to the sender's
sysid/compid; NaN parameters mean "unset" (MAVSDK sends them) and are never used in
arithmetic; DO_SET_MODE is ACKed twice (ACCEPTED at once, the verdict ~10 ms later), as
measured on PX4 SITL. ``Commands`` holds the parts a command acts on; the handlers are one
table keyed by MAV_CMD (``_HANDLERS``). The other messages a commander answers (legacy
SET_MODE, FTP) are here too; the requests answered with a message are in ``replies``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from companion.dialect import mavlink as mavlink2

from . import input_checks, replies
from .commander import Commander
from .link import VehicleLink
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
_NO_ACK = -1  # the handler sent its ACK itself


def _finite(x: float) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


@dataclass
class Commands:
    """The parts a command acts on, and the COMMAND_LONG/_INT, SET_MODE and FTP entries."""

    sysid: int
    compid: int
    state: VehicleState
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
            replies.ftp_nak(msg, link)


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
        if v.state.mode == FlightMode.TAKEOFF:
            v.commander.start_takeoff(now)
        return ACCEPTED
    if _finite(p2) and int(p2) == KILL_MAGIC:
        v.commander.disarm(
            now, "kill switch" if not v.state.landed else "external command", force=True
        )
        return ACCEPTED
    if not v.state.armed:
        return ACCEPTED
    if not v.state.landed:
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
        alt = alt + v.state.home.alt_m if _finite(alt) else alt
    if v.state.armed and not v.state.landed and v.state.mode == FlightMode.TAKEOFF:
        v.commander.start_takeoff(now, alt if _finite(alt) else None)
        return ACCEPTED
    v.state.failsafe = False
    v.commander.set_mode(FlightMode.TAKEOFF, now, reason="takeoff command")
    v.commander.start_takeoff(now, alt if _finite(alt) else None)
    if not _finite(alt):
        v.commander.events.emit("navigator_takeoff_default_alt", v.p("MIS_TAKEOFF_ALT"), now=now)
    v.state.takeoff_yaw = math.radians(p[3]) if _finite(p[3]) else None  # p4: yaw, degrees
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
    if v.state.armed and not v.state.landed:
        request_mode(v, FlightMode.MISSION, now)
        return ACCEPTED
    prev = v.state.mode
    v.state.mode = FlightMode.MISSION  # the arming checks judge the mode we are going to
    ok, _ = v.commander.arm(now, reason=5)
    v.state.mode = prev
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
        alt = alt + v.state.home.alt_m
    if _finite(lat) and _finite(lon):
        n, e, d = v.state.proj.to_ned(lat, lon, alt if _finite(alt) else 0.0)
    else:
        n, e, d = v.state.pos[0], v.state.pos[1], 0.0
    if not _finite(alt):
        d = v.state.pos[2]
    return (n, e, d)


def _reposition(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    flags = p[1]
    if not _finite(flags) or int(flags) & M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE == 0:
        return UNSUPPORTED
    if not v.state.armed:
        return TEMP_REJECTED
    target = _target_from_params(v, p, frame, is_int)
    if target is None:
        return DENIED
    if _finite(p[0]) and p[0] > 0:
        v.state.speed_override = float(p[0])
    v.state.failsafe = False
    v.commander.set_mode(FlightMode.HOLD, now, reason="reposition")
    v.commander.mode_memory.user_selected(FlightMode.HOLD)
    v.state.hold_target = (
        target[0],
        target[1],
        min(target[2], -0.5 if v.state.landed else target[2]),
    )
    return ACCEPTED


def _change_speed(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    speed = p[1]
    if not _finite(speed):
        return DENIED
    v.state.speed_override = None if speed < 0 else float(speed)
    return ACCEPTED


def _set_home(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    ned: Vec3 | None = v.state.position_ned
    if not (_finite(p[0]) and p[0] >= 0.5):
        ned = _target_from_params(v, p, frame, is_int)
    if ned is None:
        return DENIED
    v.state.set_home(ned)
    return ACCEPTED


def _set_mission_current(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    if not _finite(p[0]):
        return DENIED
    if not v.mission.server.set_current(int(p[0])):
        return DENIED
    return ACCEPTED  # the executor follows on the next tick (mission_glue.update)


def _reboot(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    if not _finite(p[0]) or int(p[0]) not in (1, 3):
        return ACCEPTED if _finite(p[0]) and int(p[0]) == 0 else UNSUPPORTED
    if v.state.armed:
        return DENIED
    v.reporter.ack(link, msg, msg.command, ACCEPTED)
    v.begin_reboot(now)  # the ACK leaves before the vehicle goes silent
    return _NO_ACK


def _prearm(
    v: Commands, msg: Any, link: VehicleLink, now: float, p: list[float], frame: int, is_int: bool
) -> int:
    if v.state.arming_failure:
        v.reporter.statustext(v.state.arming_failure, 2, now)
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
    M.MAV_CMD_REQUEST_MESSAGE: replies.request_message,
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: replies.request_capabilities,
    M.MAV_CMD_REQUEST_PROTOCOL_VERSION: replies.request_protocol,
    M.MAV_CMD_GET_HOME_POSITION: replies.get_home,
    M.MAV_CMD_SET_MESSAGE_INTERVAL: replies.set_message_interval,
    M.MAV_CMD_GET_MESSAGE_INTERVAL: replies.get_message_interval,
    M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: _reboot,
    M.MAV_CMD_RUN_PREARM_CHECKS: _prearm,
}
