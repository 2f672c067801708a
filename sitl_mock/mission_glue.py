"""Wiring between the vehicle and the mission engineer's server, executor and fence checker.

Kept apart from ``vehicle.py`` because it adapts to ``mission_server.MissionServer``,
``mission_executor.MissionExecutor`` and ``geofence.FenceChecker`` (see MISSIONS.md):

- Mission mode builds an executor from the stored mission (rebuilt when an upload
  changes it) in the fleet frame, steps it every tick and flies its ``MissionTarget``.
- The server's current item and the executor's are kept in step both ways
  (MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT in, progress out).
- Executor events become MISSION_CURRENT (at once, besides the 1 Hz stream) and
  MISSION_ITEM_REACHED (at once, then ~1 Hz up to 10 more times), DO_SET_HOME moves home.
- An uploaded fence is turned into a ``FenceChecker`` in the fleet frame; the failsafe
  module tests it every tick and applies GF_ACTION.
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING

from companion.core.geodesy import GeoOrigin

from .modes import FlightMode
from .rtl import land_speed

if TYPE_CHECKING:
    from .control import Command
    from .vehicle import MockVehicle

log = logging.getLogger(__name__)

REACHED_REPEATS = 10
REACHED_REPEAT_PERIOD = 1.0


def _executor_cls():
    try:
        from .mission_executor import MissionExecutor
    except ImportError:  # pragma: no cover - module of another engineer
        return None
    return MissionExecutor


def build_executor(v: MockVehicle, now: float) -> bool:
    """(Re)build the executor from the stored mission; False if there is none to fly."""
    cls = _executor_cls()
    if cls is None or v.mission is None or not v.mission.has_valid_mission:
        v.mission_executor = None
        return False
    try:
        v.mission_executor = cls(
            v.mission.items(0),
            v.home,
            v.params,
            airframe=v.airframe,
            frame_origin=v.frame_origin,
        )
    except ValueError as exc:
        log.warning("vehicle %d: mission not flyable: %s", v.sysid, exc)
        v.mission_executor = None
        return False
    v._mission_version = v.mission.version_of(0)
    v._server_seq_seen = v.mission.current_seq
    return True


def start(v: MockVehicle, now: float) -> None:
    """Mission mode entered: start/resume at the server's current item."""
    if v.mission is None:
        return
    if v.mission_executor is None or v.mission.version_of(0) != getattr(v, "_mission_version", -1):
        if not build_executor(v, now):
            return
    ex = v.mission_executor
    seq = v.mission.current_seq
    if ex.state == 5 and seq == ex.current_seq:  # finished: start over
        ex.start(now, v.position_ned)
    else:
        ex.start(now, v.position_ned, seq=seq)
    v._mission_started = True
    _step(v, now)


def pause(v: MockVehicle) -> None:
    ex = v.mission_executor
    if ex is not None:
        ex.pause()


def update(v: MockVehicle, now: float) -> None:
    """Per-tick mission work: executor step, MISSION_* messages, fence refresh."""
    ms = v.mission
    if ms is None:
        return
    _refresh_fence(v)
    version = ms.version_of(0)
    if version != getattr(v, "_mission_version", -1):
        had = v.mission_executor is not None
        v.mission_executor = None
        v._mission_version = version
        v._mission_target = None
        if v.mode == FlightMode.MISSION:
            if ms.has_valid_mission and build_executor(v, now):
                v.mission_executor.start(now, v.position_ned, seq=ms.current_seq)
            elif had or not ms.has_valid_mission:
                v.set_mode(FlightMode.HOLD, now, reason="mission changed")
    ex = v.mission_executor
    if ex is not None:
        if ms.current_seq != getattr(v, "_server_seq_seen", ms.current_seq):
            try:
                ex.set_current(ms.current_seq, now, v.position_ned)
            except ValueError:
                pass
        if v.mode == FlightMode.MISSION and v.armed:
            _step(v, now)
        if ex.current_seq != ms.current_seq:
            ms.set_current(ex.current_seq)
        ms.mission_state = ex.state
        _events(v, now)
    else:
        ms.mission_state = None
    v._server_seq_seen = ms.current_seq
    rep = v._reached_repeat
    if rep is not None and now >= rep[2]:
        seq, left, _ = rep
        _send_reached(v, seq)
        v._reached_repeat = (seq, left - 1, now + REACHED_REPEAT_PERIOD) if left > 1 else None


def _step(v: MockVehicle, now: float) -> None:
    ex = v.mission_executor
    if ex is None:
        return
    tgt = ex.step(now, v.position_ned, v.velocity_ned, landed=v.landed)
    p = tgt.position_ned
    v._mission_target = (float(p[0]), float(p[1]), float(p[2]))
    v._mission_action = tgt.action
    v._mission_speed = tgt.speed
    v._mission_yaw = None if not math.isfinite(tgt.yaw) else float(tgt.yaw)
    v._mission_loiter_radius = float(tgt.loiter_radius)


def _events(v: MockVehicle, now: float) -> None:
    from . import commands

    ex = v.mission_executor
    for ev in ex.pop_events():
        if ev.kind in ("current", "complete"):
            out = commands.mission_current_payload(v, force=True)
            if out is not None:
                for lk in v.links.values():
                    lk.send_payload(*out)
        elif ev.kind == "reached":
            _send_reached(v, ev.seq)
            v._reached_repeat = (ev.seq, REACHED_REPEATS, now + REACHED_REPEAT_PERIOD)
        elif ev.kind == "home" and ev.position_ned is not None:
            n, e, d = (float(c) for c in ev.position_ned)
            v.home_ned = (n, e, d)
            lat, lon, alt = v._proj.to_geodetic(n, e, d)
            v.home = GeoOrigin(lat, lon, alt)
            out = v.generate(242, now, force=True)
            if out is not None:
                for lk in v.links.values():
                    lk.send_payload(*out)
        if ev.kind == "complete":
            v.statustext("Mission finished, loitering", 6, now)


def _send_reached(v: MockVehicle, seq: int) -> None:
    from companion.dialect import mavlink as mavlink2

    for lk in v.links.values():
        lk.send_message(mavlink2.MAVLink_mission_item_reached_message(seq))


def _refresh_fence(v: MockVehicle) -> None:
    ms = v.mission
    version = ms.version_of(1)
    if version == getattr(v, "_fence_version", -1):
        return
    v._fence_version = version
    items = ms.items(1)
    if not items:
        v.fence = None
        return
    try:
        from .geofence import FenceChecker

        v.fence = FenceChecker.from_items(items, v.frame_origin)
    except Exception as exc:  # the server validated it; be defensive anyway
        log.warning("vehicle %d: fence not usable: %s", v.sysid, exc)
        v.fence = None


def control(v: MockVehicle, now: float) -> Command:
    """Fly the executor's current target (hold until it has given one)."""
    from .control import Command
    from .telemetry import FIXED_WING

    target = getattr(v, "_mission_target", None)
    if target is None:
        v.position_target = v.hold_target
        if v.airframe == FIXED_WING:
            return Command(v._fw_loiter(v.hold_target))
        return Command(v._limit_mc(v._goto_velocity(v.hold_target, v._cruise(), 3.0, 1.5)))
    action = getattr(v, "_mission_action", "fly")
    speed = getattr(v, "_mission_speed", None)
    yaw = getattr(v, "_mission_yaw", None)
    v.position_target = target
    if v.airframe == FIXED_WING:
        if action in ("loiter", "done"):
            r = getattr(v, "_mission_loiter_radius", 0.0) or None
            return Command(v._fw_loiter(target, r))
        if action == "land":
            vx, vy, _ = v._fw_loiter((target[0], target[1], 0.0))
            return Command((vx, vy, v.p("FW_T_SINK_MIN")))
        if action == "takeoff" and v.landed:
            s = v._fw_speed()
            return Command((s * math.cos(v.yaw), s * math.sin(v.yaw), -v.p("FW_T_CLMB_MAX")))
        return Command(v._fw_goto(target, loiter_near=False))
    up, down = v.p("MPC_Z_V_AUTO_UP"), v.p("MPC_Z_V_AUTO_DN")
    cruise = speed if speed is not None and speed > 0 else v._cruise()
    if action == "land":
        sink = land_speed(v.altitude, v.params)
        vx, vy, _ = v._goto_velocity((target[0], target[1], 0.0), cruise, up, down)
        return Command(v._limit_mc((vx, vy, sink)), yaw=yaw)
    if action == "takeoff":
        up = v.p("MPC_TKO_SPEED")
    vel = v._goto_velocity(target, cruise, up, down)
    if yaw is None and math.hypot(vel[0], vel[1]) > 1.0:
        yaw = math.atan2(vel[1], vel[0])  # PX4: face the direction of travel
    return Command(v._limit_mc(vel, xy_max=min(cruise, v.p("MPC_XY_VEL_MAX"))), yaw=yaw)
