"""A sans-IO PX4-like vehicle: MAVLink bytes in, MAVLink datagrams out, physics by step.

``MockVehicle`` never reads a clock or sleeps. The caller passes ``now`` (seconds on a
monotonic timeline) to ``receive`` and ``step``; outgoing datagrams are collected per link
with ``drain(link)`` and go to ``destination(link)``. The asyncio fleet (``fleet.py``)
drives it in real time; a lockstep simulation can drive it with a manual clock. The one
wall-clock reading (SYSTEM_TIME's Unix time) comes from ``VehicleConfig.wall_clock``.

Frames: the physics state ``pos`` is NED metres about the fleet's common origin
(``frame_origin``). Like a PX4 SITL instance, each vehicle's own EKF origin and home are
where it was spawned, so LOCAL_POSITION_NED starts at (0, 0, 0) for every vehicle;
``position_ned`` (fleet frame) is what tests assert on.

The vehicle is composed of parts that each own their state (see README "Parts"): the
shared ``VehicleState``, ``Reporter``, ``EventReporter``, ``ParamProtocol``,
``OffboardInput``, ``MissionGlue``, ``Controller``, ``Commander``, ``Failsafes``,
``Telemetry`` and ``Commands``. This module builds and wires them, routes each incoming
message through one handler table keyed by message id, and runs the per-tick order.
"""

from __future__ import annotations

import logging
import math
import random
from collections import deque
from collections.abc import Callable
from typing import Any

from companion.core.dynamics import FixedWingModel, MulticopterModel
from companion.core.geodesy import GeoOrigin
from companion.dialect import mavlink as mavlink2

from .commander import Commander
from .commands import Commands
from .config import (
    VehicleConfig,
    initial_state,
    make_battery,
    make_links,
    make_model,
    mav_type,
    param_overrides,
    resolve_airframe,
)
from .control import Command, Controller
from .events import EventReporter
from .failsafe import Failsafes
from .gcs_link import GcsLinkMonitor
from .geofence import FenceChecker
from .health import HealthChecks
from .link import Address, VehicleLink
from .messages import param_value_payload
from .mission_executor import MissionExecutor
from .mission_glue import MISSION_MESSAGE_IDS, MissionGlue
from .mission_server import MissionServer
from .mode_memory import ModeAfterDisarm
from .modes import FlightMode
from .offboard import OffboardInput, OffboardSetpoint
from .outbox import Outbox
from .param_protocol import ParamProtocol
from .params import ParamStore
from .physics import step_physics
from .reporting import Reporter
from .services import LinkServices
from .state import (
    FIXED_WING,
    GCS_LINK,
    MULTICOPTER,
    ONBOARD_LINK,
    SEV_INFO,
    ParamReader,
    StateField,
    TimeBase,
    Vec3,
)
from .telemetry import Telemetry

__all__ = [
    "FIXED_WING",
    "GCS_LINK",
    "MULTICOPTER",
    "ONBOARD_LINK",
    "Command",
    "MockVehicle",
    "VehicleConfig",
    "param_value_payload",
]

log = logging.getLogger(__name__)
M = mavlink2

MessageHandler = Callable[[Any, VehicleLink, float], None]


class MockVehicle:
    """One PX4-like vehicle with an "onboard" and a "gcs" MAVLink link."""

    # attributes the parts own (read and set by the fleet, tests and launchers)
    pos = StateField[list[float]]()
    vel = StateField[list[float]]()
    yaw = StateField[float]()
    armed = StateField[bool]()
    mode = StateField[FlightMode]()
    landed = StateField[bool]()
    landed_state = StateField[int]()
    failsafe = StateField[bool]()
    hold_target = StateField[Vec3]()
    rtl_phase = StateField[str]()
    gps_noise_std = StateField[float]()
    home_ned = StateField[Vec3]()
    home = StateField[GeoOrigin]()
    frame_origin = StateField[GeoOrigin]()
    position_ned = StateField[Vec3]()  # fleet frame (NED about the fleet's home), read-only
    velocity_ned = StateField[Vec3]()  # read-only
    altitude = StateField[float]()  # metres above the ground (home level), read-only
    # what the parts own
    statustexts = StateField[deque[tuple[float, int, str]]]("reporter")
    health = StateField[HealthChecks]("commander")
    mode_memory = StateField[ModeAfterDisarm]("commander")
    mission = StateField[MissionServer]("mission_glue", "server")  # uploads, current item
    mission_executor = StateField[MissionExecutor | None]("mission_glue", "executor")
    fence = StateField[FenceChecker | None]("mission_glue")
    offboard_sp = StateField[OffboardSetpoint | None]("offboard", "sp")
    last_setpoint_time = StateField[float]("offboard")
    silent = StateField[bool]("outbox")  # freeze fault: flies and listens, sends nothing
    reboot_until = StateField[float | None]("outbox")

    def __init__(self, config: VehicleConfig, now: float) -> None:
        airframe = resolve_airframe(config.airframe)
        if not 1 <= config.sysid <= 254:
            raise ValueError(f"sysid must be 1..254, got {config.sysid}")
        self.config = config
        self.sysid = config.sysid
        self.compid = config.compid
        self.airframe = airframe
        self.mav_type = mav_type(airframe)
        self.params = ParamStore(param_overrides(config, airframe))
        self._reader = ParamReader(self.params)
        self.time = TimeBase.at_boot(now, config.wall_clock)
        self.rng = random.Random(config.seed if config.seed is not None else config.sysid)
        self.state = initial_state(config, airframe, self.params, now)
        self.model: MulticopterModel | FixedWingModel = make_model(airframe, self.params)
        self.gcs_link = GcsLinkMonitor()
        self.battery = make_battery(self.params)
        self.links = make_links(config, self.sysid, now)
        self.outbox = Outbox(self.links)
        self._timers: list[tuple[float, Callable[[float], None]]] = []
        self.handler_errors = 0  # messages whose handler raised (logged; tests require 0)
        self.unhandled_messages = 0  # messages of an id no part handles (ignored, as PX4 does)
        self._build_parts(config)
        self._handlers = self._handler_table()

    # ------------------------------------------------------------------ construction
    def _build_parts(self, config: VehicleConfig) -> None:
        st, rd = self.state, self._reader
        self.reporter = Reporter(self.sysid, self.links, st)
        self.events = EventReporter(self.reporter.broadcast, self.time.boot_ms)
        self.param_protocol = ParamProtocol(
            self.params, self.links, self.sysid, self.compid, self._param_changed
        )
        self.offboard = OffboardInput(st, rd, self.compid)
        self.mission_glue = MissionGlue(
            st,
            self.params,
            self.reporter,
            self.compid,
            config.mission_max_items,
            set_mode=self.set_mode,
            publish_home=self._publish_home,
        )
        self.controller = Controller(st, rd, self.offboard, self.mission_glue, self.reporter)
        self.commander = Commander(
            st,
            rd,
            self.reporter,
            self.events,
            self.offboard,
            self.mission_glue,
            self.battery,
            self.gcs_link,
            publish_home=self._publish_home,
            wants_to_fly=self.controller.wants_to_fly,
        )
        self.failsafes = Failsafes(
            st,
            rd,
            self.reporter,
            self.events,
            self.battery,
            self.mission_glue,
            self.commander,
            self.offboard.signal_ok,
        )
        self.telemetry = Telemetry(
            st,
            rd,
            self.time,
            self.links,
            self.battery,
            self.events,
            self.rng,
            self.mav_type,
            self.commander.can_arm_in_mode,
            self.mission_glue.current_payload,
        )
        self.services = LinkServices(
            self.sysid,
            self.compid,
            self.links,
            self.time,
            self.events,
            self.gcs_link,
            self.failsafes.datalink_regained,
        )
        self.commands = Commands(
            self.sysid,
            self.compid,
            st,
            rd,
            self.commander,
            self.reporter,
            self.telemetry,
            self.mission_glue,
            self.links,
            self._after,
            self.outbox.begin_reboot,
        )

    def _handler_table(self) -> dict[int, MessageHandler]:
        """Which part handles each incoming message id (anything else is ignored)."""
        sv = self.services
        table: dict[int, MessageHandler] = {
            M.MAVLINK_MSG_ID_HEARTBEAT: sv.on_heartbeat,
            M.MAVLINK_MSG_ID_REQUEST_EVENT: sv.on_request_event,
            M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: self.offboard.on_local_ned,
            M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT: self.offboard.on_global_int,
            M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET: self.offboard.on_attitude_target,
            M.MAVLINK_MSG_ID_COMMAND_LONG: self.commands.on_command,
            M.MAVLINK_MSG_ID_COMMAND_INT: self.commands.on_command,
            M.MAVLINK_MSG_ID_SET_MODE: self.commands.on_set_mode,
            M.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL: self.commands.on_ftp,
            M.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: self.param_protocol.on_request_list,
            M.MAVLINK_MSG_ID_PARAM_REQUEST_READ: self.param_protocol.on_request_read,
            M.MAVLINK_MSG_ID_PARAM_SET: self.param_protocol.on_set,
            M.MAVLINK_MSG_ID_PING: sv.on_ping,
            M.MAVLINK_MSG_ID_TIMESYNC: sv.on_timesync,
            M.MAVLINK_MSG_ID_SETUP_SIGNING: sv.on_setup_signing,
        }
        for msgid in MISSION_MESSAGE_IDS:
            table[msgid] = self.mission_glue.on_message
        return table

    def _param_changed(self, name: str) -> None:
        if name.startswith("FW_AIRSPD") and self.airframe == FIXED_WING:
            self.model = make_model(self.airframe, self.params)
        if name in ("BAT1_CAPACITY", "BAT_CAPACITY"):
            self.battery.capacity_mah = self.p(name)

    def _publish_home(self, now: float) -> None:
        """HOME_POSITION on every link at once (PX4 publishes a new home immediately)."""
        self.reporter.broadcast_payload(
            self.telemetry.generate(M.MAVLINK_MSG_ID_HOME_POSITION, now, force=True)
        )

    # ------------------------------------------------------------------ public state
    @property
    def local_position_ned(self) -> Vec3:
        """Position as LOCAL_POSITION_NED reports it (about this vehicle's EKF origin)."""
        p, o = self.state.pos, self.state.origin_ned
        return (p[0] - o[0], p[1] - o[1], p[2] - o[2])

    @property
    def in_air(self) -> bool:
        return not self.state.landed

    def destination(self, link: str) -> Address:
        return self.links[link].destination

    def drain(self, link: str) -> list[bytes]:
        """Datagrams waiting on ``link`` (empty while frozen/rebooting)."""
        return self.outbox.drain(link)

    def outgoing(self) -> list[tuple[str, Address, bytes]]:
        return self.outbox.outgoing()

    def fail_arming_check(
        self, text: str | None = "Preflight Fail: simulated sensor failure"
    ) -> None:
        """Switch on (text) or off (None) a failing pre-arm check."""
        self.state.arming_failure = text

    def set_position(self, ned: Vec3) -> None:
        """Teleport (tests/simulator): fleet-frame NED, velocity zeroed."""
        self.state.pos = [float(ned[0]), float(ned[1]), min(float(ned[2]), 0.0)]
        self.state.vel = [0.0, 0.0, 0.0]
        self.state.hold_target = self.position_ned

    def p(self, name: str) -> float:
        return self._reader.p(name)

    # ------------------------------------------------------------------ the parts' verbs
    def statustext(self, text: str, severity: int = SEV_INFO, now: float | None = None) -> None:
        self.reporter.statustext(text, severity, now)

    def _after(self, now: float, delay: float, fn: Callable[[float], None]) -> None:
        self._timers.append((now + delay, fn))

    def arm(self, now: float, reason: int = 4) -> tuple[bool, str]:
        return self.commander.arm(now, reason)

    def disarm(self, now: float, reason: str = "external command", force: bool = False) -> bool:
        return self.commander.disarm(now, reason, force)

    def set_mode(self, mode: FlightMode, now: float, reason: str = "") -> None:
        self.commander.set_mode(mode, now, reason)

    def system_status(self) -> int:
        return self.telemetry.system_status()

    def control(self, now: float) -> Command:
        """Velocity command for the dynamics model for the current mode and state."""
        return self.controller.control(now)

    # ------------------------------------------------------------------ receive
    def receive(self, data: bytes, link_id: str, addr: Address | None, now: float) -> None:
        """Handle one datagram that arrived on ``link_id`` from ``addr``. Never raises."""
        link = self.links[link_id]
        if self.outbox.reboot_until is not None:
            return
        for msg in link.parse(data, addr):
            try:
                self._dispatch(msg, link, now)
            except Exception:  # a handler bug must not take the vehicle down
                link.stats.rx_bad += 1
                self.handler_errors += 1
                log.exception("vehicle %d: error handling %s", self.sysid, msg.get_type())

    def _dispatch(self, msg: Any, link: VehicleLink, now: float) -> None:
        """Route ``msg`` to its part by message id; an id no part handles is counted."""
        handler = self._handlers.get(msg.get_msgId())
        if handler is None:
            self.unhandled_messages += 1
            return
        handler(msg, link, now)

    # ------------------------------------------------------------------ reboot
    def _finish_reboot(self, now: float) -> None:
        """Back after a reboot: same parameters, disarmed, fresh boot time and streams."""
        self.outbox.reboot_until = None
        self.time.boot_time = now
        self.state.mode = FlightMode.HOLD
        self.commander.mode_memory.reset()
        self.offboard.reset()
        for lk in self.links.values():
            lk.discard()
            lk.streams.restart(now)

    # ------------------------------------------------------------------ physics
    def apply_kinematics(
        self,
        pos: list[float],
        vel: list[float],
        acc: list[float],
        yaw: float,
        airspeed: float,
        track: float,
        gamma: float,
        dt: float,
    ) -> None:
        """Take the stepped state (plain floats); derives attitude for the telemetry."""
        self.state.apply_kinematics(pos, vel, acc, yaw, airspeed, track, gamma, dt)

    def freeze(self) -> None:
        self.state.freeze()

    def step(self, now: float) -> None:
        """Advance everything to ``now`` on its own (no fleet): control, physics, logic."""
        step_physics([self], now)
        self.update(now)

    # ------------------------------------------------------------------ logic & streams
    def update(self, now: float) -> None:
        """Everything after physics: timers, detectors, failsafes, battery, streams."""
        st = self.state
        dt = max(0.0, now - st.now)
        st.now = now
        self.telemetry.tick()
        reboot_until = self.outbox.reboot_until
        if reboot_until is not None:
            if now < reboot_until:
                return
            self._finish_reboot(now)
        if self._timers:
            due = [t for t in self._timers if t[0] <= now]
            if due:
                self._timers = [t for t in self._timers if t[0] > now]
                for _, fn in sorted(due, key=lambda t: t[0]):
                    fn(now)
        self.commander.detect_landing(now)
        self.commander.mode_logic(now)
        if self.gcs_link.update(now, self.p("COM_DL_LOSS_T")):
            self.failsafes.datalink_lost(now)
        self.failsafes.check(now)
        self.commander.update_health(now)
        effort = 1.0 + 0.05 * math.hypot(st.vel[0], st.vel[1]) + 0.2 * max(0.0, -st.vel[2])
        self.battery.step(dt, st.armed, effort, self.p("SIM_BAT_DRAIN"), self.p("SIM_BAT_MIN_PCT"))
        if st.gps_noise_std > 0:
            a = math.exp(-dt / 5.0) if dt > 0 else 1.0
            for i in range(3):
                st.gps_offset[i] = a * st.gps_offset[i] + self.rng.gauss(
                    0.0, st.gps_noise_std
                ) * math.sqrt(max(0.0, 1 - a * a))
        self.mission_glue.update(now)
        if not self.outbox.silent:
            self.telemetry.emit_streams(now)
