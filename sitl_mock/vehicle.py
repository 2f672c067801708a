"""A sans-IO PX4-like vehicle: MAVLink bytes in, MAVLink datagrams out, physics by step.

``MockVehicle`` never reads a clock or sleeps. The caller passes ``now`` (seconds on a
monotonic timeline) to ``receive`` and ``step``; outgoing datagrams are collected per link
with ``drain(link)`` and go to ``destination(link)``. The asyncio fleet (``fleet.py``)
drives it in real time; a lockstep simulation can drive it with a manual clock.

Frames: the physics state ``pos`` is NED metres about the fleet's common origin
(``frame_origin``). Like a PX4 SITL instance, each vehicle's own EKF origin and home are
where it was spawned, so LOCAL_POSITION_NED starts at (0, 0, 0) for every vehicle;
``position_ned`` (fleet frame) is what tests assert on.

Behaviour follows /work/shared/reference/px4-mavlink-behaviour.md; the command handlers
are in ``commands.py``, the failsafes in ``failsafe.py``, the stream messages in
``telemetry.py`` and the mission wiring in ``mission_glue.py``, to keep this file readable.
"""

from __future__ import annotations

import logging
import math
import random
import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from companion.core.dynamics import FixedWingModel, KinematicState, MulticopterModel
from companion.core.geodesy import DEFAULT_HOME, GeoOrigin
from companion.core.geometry import wrap_pi
from companion.dialect import mavlink as mavlink2

from . import commands, failsafe, mission_glue
from .battery import Battery
from .control import Command, ControlMixin  # noqa: F401  (Command re-exported)
from .events import EventReporter
from .gcs_link import GcsLinkMonitor
from .geo import ScalarProjection
from .health import MODE_BIT, Facts, HealthChecks, evaluate
from .link import Address, VehicleLink
from .mode_memory import ModeAfterDisarm
from .modes import FlightMode
from .offboard import OffboardSetpoint, from_global_int, from_local_ned
from .params import (
    HASH_CHECK_INDEX,
    HASH_CHECK_NAME,
    MAV_PARAM_TYPE_UINT32,
    MULTICOPTER_DEFAULTS,
    ParamStore,
)
from .rtl import return_altitude
from .streams import NORMAL, ONBOARD
from .telemetry import (  # noqa: F401  (CAPABILITIES, PX4_VERSION, S_MISSION_CURRENT re-exported)
    CAPABILITIES,
    FIXED_WING,
    GCS_LINK,
    LANDED_IN_AIR,
    LANDED_LANDING,
    LANDED_ON_GROUND,
    LANDED_TAKEOFF,
    MULTICOPTER,
    ONBOARD_LINK,
    PX4_VERSION,
    S_COMMAND_ACK,
    S_MISSION_CURRENT,
    S_PARAM_VALUE,
    S_STATUSTEXT,
    S_TIMESYNC,
    SEV_INFO,
    TelemetryMixin,
    _clamp,
    param_value_payload,
)

log = logging.getLogger(__name__)
M = mavlink2

# arm_disarm_reason_t by the mock's reason words (companion.dialect.px4_events table).
ARM_DISARM_REASONS = {4: "external command", 5: "mission start"}
_DISARM_REASON = {
    "external command": 4,
    "landing": 6,
    "auto preflight disarming": 7,
    "kill switch": 8,
    "flight termination": 8,
    "failsafe": 3,
}


@dataclass
class VehicleConfig:
    """How one mock vehicle is set up (the fleet fills this in per vehicle)."""

    sysid: int = 1
    compid: int = 1
    airframe: str = MULTICOPTER
    frame_origin: GeoOrigin = DEFAULT_HOME
    start_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_yaw: float = 0.0
    params: Mapping[str, float | int | str] = field(default_factory=dict)
    onboard_peer: Address = ("127.0.0.1", 14540)
    gcs_peer: Address = ("127.0.0.1", 14550)
    sitl_gcs_rates: bool = True
    seed: int | None = None
    mission_max_items: int = 500


class MockVehicle(ControlMixin, TelemetryMixin):
    """One PX4-like vehicle with an "onboard" and a "gcs" MAVLink link."""

    def __init__(self, config: VehicleConfig, now: float) -> None:
        if config.airframe in ("fixed_wing", "fixedwing", "fw", "plane"):
            airframe = FIXED_WING
        elif config.airframe in ("multicopter", "quadrotor", "mc"):
            airframe = MULTICOPTER
        else:
            raise ValueError(f"unknown airframe {config.airframe!r} (multicopter or fixed_wing)")
        if not 1 <= config.sysid <= 254:
            raise ValueError(f"sysid must be 1..254, got {config.sysid}")
        self.config = config
        self.sysid = config.sysid
        self.compid = config.compid
        self.airframe = airframe
        self.mav_type = M.MAV_TYPE_FIXED_WING if airframe == FIXED_WING else M.MAV_TYPE_QUADROTOR
        overrides = dict(config.params)
        overrides.setdefault("MAV_SYS_ID", config.sysid)
        overrides["MAV_TYPE"] = self.mav_type
        if airframe == FIXED_WING:
            overrides.setdefault("SYS_AUTOSTART", 2100)
            overrides.setdefault("CA_AIRFRAME", 1)
        else:
            for name, value in MULTICOPTER_DEFAULTS.items():
                overrides.setdefault(name, value)
        self.params = ParamStore(overrides)
        self._pvals = self.params.values
        self.boot_time = now
        self._unix_offset = time.time() - now
        self.rng = random.Random(config.seed if config.seed is not None else config.sysid)

        # geometry
        self.frame_origin = config.frame_origin
        self._proj = ScalarProjection(config.frame_origin)
        sx, sy, sz = (float(c) for c in config.start_ned)
        self.origin_ned = (sx, sy, 0.0)  # EKF origin: spawn point on the ground
        lat, lon, alt = self._proj.to_geodetic(sx, sy, 0.0)
        self.origin = GeoOrigin(lat, lon, alt)
        self.home_ned = self.origin_ned
        self.home = self.origin

        # kinematics (fleet frame, plain floats for cheap encoding)
        self.pos = [sx, sy, min(sz, 0.0)]
        self.vel = [0.0, 0.0, 0.0]
        self.acc = [0.0, 0.0, 0.0]
        self.yaw = float(wrap_pi(config.start_yaw))
        self.yaw_rate = 0.0
        self.airspeed = 0.0
        self.track = self.yaw
        self.gamma = 0.0
        self.roll = 0.0
        self.pitch = 0.0
        self.model: MulticopterModel | FixedWingModel = self._make_model()

        # vehicle state
        self.armed = False
        self.mode = FlightMode.HOLD
        self.landed = True
        self.landed_state = LANDED_ON_GROUND
        self.failsafe = False
        self.failsafe_reason = ""
        self.arming_failure: str | None = None
        self.armed_at = 0.0
        self.landed_at = now
        self.took_off_since_arming = False
        self._ground_since: float | None = None
        self.battery = Battery(
            capacity_mah=float(self.params["BAT1_CAPACITY"]),
            cells=int(self.params["BAT1_N_CELLS"]),
            v_empty=float(self.params["BAT1_V_EMPTY"]),
            v_charged=float(self.params["BAT1_V_CHARGED"]),
        )
        self.battery_warning = 0
        self.speed_override: float | None = None

        # targets
        self.hold_target: tuple[float, float, float] = tuple(self.pos)  # type: ignore[assignment]
        self.takeoff_target: tuple[float, float, float] | None = None
        self.takeoff_yaw: float | None = None
        self.takeoff_started = now
        self.rtl_phase = ""
        self.rtl_phase_since = now
        self._rtl_climb_xy = (sx, sy)
        self.rtl_return_z = 0.0
        self.land_xy: tuple[float, float] = (sx, sy)
        self.offboard_sp: OffboardSetpoint | None = None
        self.last_setpoint_time = -1e9
        self.gcs_link = GcsLinkMonitor()
        self.position_target: tuple[float, float, float] | None = None
        self.velocity_target: tuple[float, float, float] = (0.0, 0.0, 0.0)

        # bookkeeping
        self._timers: list[tuple[float, Callable[[float], None]]] = []
        self.statustexts: deque[tuple[float, int, str]] = deque(maxlen=200)
        self._statustext_id = 0
        self._ping_seq = 0
        self._tick = 0
        self._payload_cache: dict[int, tuple[tuple[int, float], bytes | None]] = {}
        self._last_update = now
        self.gps_offset = [0.0, 0.0, 0.0]  # injected GPS error (faults), fleet frame m
        self.gps_noise_std = 0.0
        self.silent = False  # freeze fault: the vehicle sends nothing
        self.reboot_until: float | None = None
        self.handler_errors = 0  # messages whose handler raised (logged; tests require 0)
        self.reboot_flush: set[str] = set()  # links still to send what was queued before reboot

        self.links: dict[str, VehicleLink] = {
            ONBOARD_LINK: VehicleLink(
                ONBOARD_LINK, ONBOARD, self.sysid, self.compid, config.onboard_peer, now
            ),
            GCS_LINK: VehicleLink(
                GCS_LINK,
                NORMAL,
                self.sysid,
                self.compid,
                config.gcs_peer,
                now,
                sitl_gcs_rates=config.sitl_gcs_rates,
            ),
        }
        self._generators = self._make_generators()

        # parts that own their state: events protocol, health/arming checks, mode memory
        self.events = EventReporter(self._broadcast, self._boot_ms)
        self.health = HealthChecks(self.events)
        self.mode_memory = ModeAfterDisarm()

        # mission seam (sitl_mock.mission_server / mission_executor, wired when present)
        self.mission = None
        self.mission_executor = None
        self._mission_link: VehicleLink | None = None
        self.fence = None
        self._fence_version = -1
        self._reached_repeat: tuple[int, int, float] | None = None  # seq, left, next time
        self._mission_target: tuple[float, float, float] | None = None
        self._mission_action = ""
        self._mission_speed: float | None = None
        self._mission_yaw: float | None = None
        self._mission_loiter_radius = 0.0
        self._mission_version = -1
        self._server_seq_seen = 0
        self._mission_started = False
        self._setup_mission()

        if sz < -0.5:  # spawned in the air: armed and holding there
            self.armed = True
            self.landed = False
            self.landed_state = LANDED_IN_AIR
            self.took_off_since_arming = True
            self.hold_target = (sx, sy, sz)
            if self.airframe == FIXED_WING:
                trim = float(self.params["FW_AIRSPD_TRIM"])
                self.airspeed = trim
                self.vel = [trim * math.cos(self.yaw), trim * math.sin(self.yaw), 0.0]

    # ------------------------------------------------------------------ construction
    def _make_model(self) -> MulticopterModel | FixedWingModel:
        if self.airframe == FIXED_WING:
            return FixedWingModel(
                v_min=float(self.params["FW_AIRSPD_MIN"]),
                v_max=float(self.params["FW_AIRSPD_MAX"]),
            )
        # The vehicle applies PX4's MPC_* limits itself (they are per-vehicle parameters);
        # the model's own limits are the airframe's physical ones.
        return MulticopterModel(max_xy_speed=25.0, max_up_speed=10.0, max_down_speed=15.0)

    def _setup_mission(self) -> None:
        try:
            from .mission_server import MissionServer
        except ImportError:  # pragma: no cover - mission engineer's module not present
            return
        self.mission = MissionServer(
            self._mission_send,
            self.sysid,
            self.compid,
            max_items=self.config.mission_max_items,
        )

    def _broadcast(self, msg: M.MAVLink_message) -> None:
        for lk in self.links.values():
            lk.send_message(msg)

    def _mission_send(self, msg: M.MAVLink_message) -> None:
        link = self._mission_link or self.links[GCS_LINK]
        if msg.get_type() == "STATUSTEXT":
            self.statustexts.append((self._last_update, msg.severity, str(msg.text)))
        link.send_message(msg)

    # ------------------------------------------------------------------ public state
    @property
    def position_ned(self) -> tuple[float, float, float]:
        """Position in the fleet frame (NED about the fleet's home)."""
        return (self.pos[0], self.pos[1], self.pos[2])

    @property
    def local_position_ned(self) -> tuple[float, float, float]:
        """Position as LOCAL_POSITION_NED reports it (about this vehicle's EKF origin)."""
        o = self.origin_ned
        return (self.pos[0] - o[0], self.pos[1] - o[1], self.pos[2] - o[2])

    @property
    def velocity_ned(self) -> tuple[float, float, float]:
        return (self.vel[0], self.vel[1], self.vel[2])

    @property
    def altitude(self) -> float:
        """Metres above the ground (home level)."""
        return -self.pos[2]

    @property
    def in_air(self) -> bool:
        return not self.landed

    @property
    def geodetic(self) -> tuple[float, float, float]:
        return self._proj.to_geodetic(*self.pos)

    def destination(self, link: str) -> Address:
        return self.links[link].destination

    def drain(self, link: str) -> list[bytes]:
        """Datagrams waiting on ``link`` (empty while frozen/rebooting)."""
        lk = self.links[link]
        if self.reboot_until is not None and link in self.reboot_flush:
            # the reboot command's ACK (queued before the reboot began) still goes out
            self.reboot_flush.discard(link)
            return [] if self.silent else lk.drain()
        if self.silent or self.reboot_until is not None:
            lk.discard()
            return []
        return lk.drain()

    def outgoing(self) -> list[tuple[str, Address, bytes]]:
        out = []
        for name, lk in self.links.items():
            for d in self.drain(name):
                out.append((name, lk.destination, d))
        return out

    def fail_arming_check(
        self, text: str | None = "Preflight Fail: simulated sensor failure"
    ) -> None:
        """Switch on (text) or off (None) a failing pre-arm check."""
        self.arming_failure = text

    def set_position(self, ned: tuple[float, float, float]) -> None:
        """Teleport (tests/simulator): fleet-frame NED, velocity zeroed."""
        self.pos = [float(ned[0]), float(ned[1]), min(float(ned[2]), 0.0)]
        self.vel = [0.0, 0.0, 0.0]
        self.hold_target = self.position_ned

    # ------------------------------------------------------------------ param helpers
    def p(self, name: str) -> float:
        return self._pvals[name]  # type: ignore[return-value]  # int params are exact ints

    # ------------------------------------------------------------------ text & acks
    def statustext(self, text: str, severity: int = SEV_INFO, now: float | None = None) -> None:
        """PX4 STATUSTEXT on every link: trailing tab, chunked (same id) when long."""
        t = self._last_update if now is None else now
        self.statustexts.append((t, severity, text))
        log.info("vehicle %d: %s", self.sysid, text)
        raw = (text + "\t").encode("utf-8", "replace")
        if len(raw) <= 50:
            chunks, sid = [raw], 0
        else:
            self._statustext_id = (self._statustext_id % 65535) + 1
            sid = self._statustext_id
            chunks = [raw[i : i + 50] for i in range(0, len(raw), 50)]
        for i, chunk in enumerate(chunks):
            payload = S_STATUSTEXT.payload((severity, chunk, sid, i))
            for lk in self.links.values():
                lk.send_payload(S_STATUSTEXT, payload)

    def ack(self, link: VehicleLink, msg, command: int, result: int, progress: int = 0) -> None:
        payload = S_COMMAND_ACK.payload(
            (command, result, progress, 0, msg.get_srcSystem(), msg.get_srcComponent())
        )
        link.send_payload(S_COMMAND_ACK, payload)

    def after(self, now: float, delay: float, fn: Callable[[float], None]) -> None:
        self._timers.append((now + delay, fn))

    # ------------------------------------------------------------------ receive
    def receive(self, data: bytes, link_id: str, addr: Address | None, now: float) -> None:
        """Handle one datagram that arrived on ``link_id`` from ``addr``. Never raises."""
        link = self.links[link_id]
        if self.reboot_until is not None:
            return
        for msg in link.parse(data, addr):
            try:
                self._dispatch(msg, link, now)
            except Exception:  # a handler bug must not take the vehicle down
                link.stats.rx_bad += 1
                self.handler_errors += 1
                log.exception("vehicle %d: error handling %s", self.sysid, msg.get_type())

    def _dispatch(self, msg, link: VehicleLink, now: float) -> None:
        name = msg.get_type()
        if name == "HEARTBEAT":
            if msg.type == M.MAV_TYPE_GCS and self.gcs_link.heartbeat(now):
                failsafe.datalink_regained(self, now)
            return
        if name == "REQUEST_EVENT":
            if self._addressed(msg):
                self.events.handle_request(msg, link.send_message)
            return
        if name == "SET_POSITION_TARGET_LOCAL_NED":
            if self._addressed(msg):
                sp = from_local_ned(msg, now, self.yaw)
                if sp is not None:
                    if sp.pos is not None:
                        o = self.origin_ned
                        sp.pos = (sp.pos[0] + o[0], sp.pos[1] + o[1], sp.pos[2] + o[2])
                    self._offboard_signal(sp, now)
            return
        if name == "SET_POSITION_TARGET_GLOBAL_INT":
            if self._addressed(msg):
                sp = from_global_int(msg, now, self._proj.to_ned, self.home.alt_m)
                if sp is not None:
                    self._offboard_signal(sp, now)
            return
        if name == "SET_ATTITUDE_TARGET":
            if self._addressed(msg):
                # proof of life only; attitude control is not simulated: hold velocity 0
                self.last_setpoint_time = now
                if self.offboard_sp is None:
                    self.offboard_sp = OffboardSetpoint(
                        None, (0.0, 0.0, 0.0), None, None, None, 1, 0, now
                    )
            return
        if name in ("COMMAND_LONG", "COMMAND_INT"):
            commands.handle_command(self, msg, link, now)
            return
        if name == "PARAM_REQUEST_LIST":
            if msg.target_system == self.sysid and msg.target_component in (self.compid, 0):
                self._send_param_list(link)
            return
        if name == "PARAM_REQUEST_READ":
            if msg.target_system == self.sysid and msg.target_component in (self.compid, 0):
                self._param_read(msg, link)
            return
        if name == "PARAM_SET":
            if msg.target_system == self.sysid and msg.target_component in (self.compid, 0):
                self._param_set(msg)
            return
        if name == "PING":
            if msg.target_system == 0 and msg.target_component == 0:
                link.send_message(
                    M.MAVLink_ping_message(
                        msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()
                    )
                )
            return
        if name == "TIMESYNC":
            if msg.tc1 == 0:
                now_ns = int((now - self.boot_time) * 1e9)
                link.send_payload(S_TIMESYNC, S_TIMESYNC.payload((now_ns, msg.ts1)))
            return
        if name == "SET_MODE":
            if msg.target_system == self.sysid:
                commands.set_mode_message(self, msg, now)
            return
        if name == "FILE_TRANSFER_PROTOCOL":
            if msg.target_system in (self.sysid, 0):
                commands.ftp_nak(self, msg, link)
            return
        if name == "SETUP_SIGNING":
            if msg.target_system == self.sysid and msg.target_component in (self.compid, 0):
                key = bytes(msg.secret_key)
                for i, lk in enumerate(self.links.values()):
                    lk.set_signing(key, msg.initial_timestamp, link_id=i)
                state = "enabled" if any(key) else "disabled"
                log.info("vehicle %d: MAVLink signing %s", self.sysid, state)
            return
        if name.startswith("MISSION_") and self.mission is not None:
            self._mission_link = link
            self.mission.handle(msg, now)
            return

    def _addressed(self, msg) -> bool:
        return msg.target_system == self.sysid and msg.target_component in (self.compid, 0)

    def _offboard_signal(self, sp: OffboardSetpoint, now: float) -> None:
        self.offboard_sp = sp
        self.last_setpoint_time = now

    def offboard_signal_ok(self, now: float) -> bool:
        return now - self.last_setpoint_time < self.p("COM_OF_LOSS_T")

    # ------------------------------------------------------------------ parameters
    def _param_msg_payload(self, name: str) -> bytes | None:
        p = self.params.param(name)
        if p is None:
            return None
        return param_value_payload(
            name, p.value, p.ptype, len(self.params), self.params.index_of(name)
        )

    def _hash_payload(self) -> bytes:
        return param_value_payload(
            HASH_CHECK_NAME,
            self.params.hash(),
            MAV_PARAM_TYPE_UINT32,
            len(self.params),
            HASH_CHECK_INDEX,
        )

    def _send_param_list(self, link: VehicleLink) -> None:
        link.send_payload(S_PARAM_VALUE, self._hash_payload())
        for name in self.params.names():
            payload = self._param_msg_payload(name)
            assert payload is not None
            link.send_payload(S_PARAM_VALUE, payload)

    def _param_read(self, msg, link: VehicleLink) -> None:
        if msg.param_index == -1 or msg.param_index >= 65535:
            name = msg.param_id
            if name == HASH_CHECK_NAME:
                link.send_payload(S_PARAM_VALUE, self._hash_payload())
                return
        else:
            p = self.params.by_index(msg.param_index)
            if p is None:
                return
            name = p.name
        payload = self._param_msg_payload(name)
        if payload is not None:
            link.send_payload(S_PARAM_VALUE, payload)

    def _param_set(self, msg) -> None:
        buf = bytes(msg.get_msgbuf())
        hdr = 10 if buf[:1] == b"\xfd" else 6
        raw = (buf[hdr : hdr + 4] + bytes(4))[:4]
        p = self.params.set_from_wire(msg.param_id, msg.param_value, msg.param_type, raw)
        if p is None:
            return
        self._param_changed(p.name)
        payload = self._param_msg_payload(p.name)
        assert payload is not None
        for lk in self.links.values():  # PX4 broadcasts a changed value on every link
            lk.send_payload(S_PARAM_VALUE, payload)

    def _param_changed(self, name: str) -> None:
        if name.startswith("FW_AIRSPD") and self.airframe == FIXED_WING:
            self.model = self._make_model()
        if name in ("BAT1_CAPACITY", "BAT_CAPACITY"):
            self.battery.capacity_mah = self.p(name)

    # ------------------------------------------------------------------ mode changes
    def set_mode(self, mode: FlightMode, now: float, reason: str = "") -> None:
        """Enter ``mode`` (no checks: callers run the mode gate)."""
        prev = self.mode
        if prev == mode:
            return  # re-requesting the current mode changes nothing (no RTL restart)
        self.mode = mode
        if prev == FlightMode.MISSION and mode != FlightMode.MISSION:
            mission_glue.pause(self)
        if mode == FlightMode.HOLD:
            self.hold_target = self._hold_point()
        elif mode == FlightMode.TAKEOFF:
            self._start_takeoff(now)
        elif mode == FlightMode.LAND:
            self.land_xy = (self.pos[0], self.pos[1])
            if not self.landed:
                self.events.emit("commander_landing_current_pos", now=now)
        elif mode == FlightMode.RTL:
            self._start_rtl(now)
        elif mode == FlightMode.POSCTL or mode == FlightMode.ALTCTL:
            self.hold_target = self._hold_point()
        elif mode == FlightMode.MISSION:
            self._start_mission(now)
        if prev != mode:
            log.debug("vehicle %d: %s -> %s %s", self.sysid, prev.name, mode.name, reason)

    def _hold_point(self) -> tuple[float, float, float]:
        if self.landed:
            return (self.pos[0], self.pos[1], 0.0)
        return (self.pos[0], self.pos[1], self.pos[2])

    def _start_takeoff(self, now: float, alt_amsl: float | None = None) -> None:
        if alt_amsl is not None and math.isfinite(alt_amsl):
            z = self.frame_origin.alt_m - alt_amsl
        else:
            z = self.home_ned[2] - self.p("MIS_TAKEOFF_ALT")
        z = min(z, self.pos[2] if not self.landed else 0.0)
        self.takeoff_target = (self.pos[0], self.pos[1], min(z, -0.5))
        self.takeoff_started = now

    def _start_rtl(self, now: float) -> None:
        self.rtl_phase = "climb"
        self.rtl_phase_since = now
        self._rtl_climb_xy = (self.pos[0], self.pos[1])
        home = self.home_ned
        dist = math.hypot(self.pos[0] - home[0], self.pos[1] - home[1])
        rel = return_altitude(
            dist, home[2] - self.pos[2], self.params, fixed_wing=self.airframe == FIXED_WING
        )
        self.rtl_return_z = home[2] - rel  # NED z of PX4's return altitude (rtl.py)
        self.statustext(
            f"RTL: start return at {int(round(self.home.alt_m + rel))} m "
            f"({int(round(rel))} m above destination)",
            SEV_INFO,
            now,
        )

    def _start_mission(self, now: float) -> None:
        mission_glue.start(self, now)

    def can_run(self, mode: FlightMode, now: float) -> bool:
        """PX4's mode gate while armed: the health checks' can_run modes (health.py)."""
        bit = MODE_BIT.get(mode, 0)
        return not bit or bool(evaluate(self.facts(now), mode).can_run & bit)

    # ------------------------------------------------------------------ arming
    def facts(self, now: float) -> Facts:
        """What PX4's health and arming checks look at right now."""
        outside = False
        if self.fence is not None and int(self.p("GF_ACTION")) != 0 and not self.armed:
            try:
                outside = self.fence.enabled and self.fence.breached(self.pos)
            except ValueError:
                outside = False
        return Facts(
            offboard_signal=self.offboard_signal_ok(now),
            mission_valid=self.mission is not None and self.mission.has_valid_mission,
            gcs_lost_blocks=self.gcs_link.lost and int(self.p("NAV_DLL_ACT")) > 0,
            sensor_failure=self.arming_failure,
            battery_low=self.battery.remaining < self.p("BAT_EMERGEN_THR"),
            outside_fence=outside,
        )

    def can_arm_in_mode(self) -> bool:
        """False while the last checks refuse arming in the current mode (HEARTBEAT shows
        system_status UNINIT then, as PX4 does)."""
        out = self.health.last
        return out is None or not out.blocking(self.mode)

    def arm(self, now: float, reason: int = 4) -> tuple[bool, str]:
        """Run PX4's arming checks; on success arm (home set here, as PX4 does). A refusal
        sends PX4's texts and events itself; ``reason`` is arm_disarm_reason_t."""
        if self.armed:
            return True, ""
        out = self.health.refresh(self.facts(now), self.mode, now)
        if out.blocking(self.mode):
            why = self.health.deny(
                out, self.mode, now, lambda text: self.statustext(text, failsafe.SEV_CRITICAL, now)
            )
            return False, why
        self.armed = True
        self.armed_at = now
        self.took_off_since_arming = False
        self.failsafe = False
        self.failsafe_reason = ""
        if self.landed:
            self.home_ned = (self.pos[0], self.pos[1], 0.0)
            lat, lon, alt = self._proj.to_geodetic(*self.home_ned)
            self.home = GeoOrigin(lat, lon, alt)
            self.hold_target = self.home_ned
            out_home = self.generate(M.MAVLINK_MSG_ID_HOME_POSITION, now, force=True)
            if out_home is not None:  # PX4 publishes a new home at once
                for lk in self.links.values():
                    lk.send_payload(*out_home)
        text = ARM_DISARM_REASONS.get(reason, "external command")
        self.statustext(f"Armed by {text}", SEV_INFO, now)
        self.events.emit("commander_armed_by", reason, now=now)
        return True, ""

    def disarm(self, now: float, reason: str = "external command", force: bool = False) -> bool:
        if not self.armed:
            return True
        if not force and not self.landed:
            return False
        self.armed = False
        self.failsafe = False
        self.failsafe_reason = ""
        self.statustext(f"Disarmed by {reason}", SEV_INFO, now)
        self.events.emit("commander_disarmed_by", _DISARM_REASON.get(reason, 3), now=now)
        self._enter_mode_after_disarm(now)
        return True

    def _enter_mode_after_disarm(self, now: float) -> None:
        """PX4 switches into the remembered user mode on every disarm (mode_memory.py).
        Quietly: no RTL announcement or mission restart on the ground."""
        target = self.mode_memory.mode
        if target == self.mode:
            return
        if self.mode == FlightMode.MISSION:
            mission_glue.pause(self)
        log.debug("vehicle %d: %s -> %s after disarm", self.sysid, self.mode.name, target.name)
        self.mode = target
        self.hold_target = self._hold_point()

    # ------------------------------------------------------------------ physics
    def set_kinematics(self, state: KinematicState, row: int = 0) -> None:
        """Copy one row of a batch state back into the vehicle (fleet batch stepping)."""
        self.pos = state.pos[row].tolist()
        self.vel = state.vel[row].tolist()
        self.acc = state.acc[row].tolist()
        self.yaw = float(state.yaw[row])
        self.airspeed = float(state.airspeed[row])
        self.track = float(state.track[row])
        self.gamma = float(state.gamma[row])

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
        if dt > 0:
            self.yaw_rate = float(wrap_pi(yaw - self.yaw)) / dt
        self.pos, self.vel, self.acc = pos, vel, acc
        self.yaw, self.airspeed, self.track, self.gamma = yaw, airspeed, track, gamma
        if self.airframe == FIXED_WING:
            self.roll = (
                math.atan2(self.airspeed * self.yaw_rate, 9.80665) if not self.landed else 0.0
            )
            self.pitch = gamma
        else:
            c, s = math.cos(yaw), math.sin(yaw)
            a_fwd = c * acc[0] + s * acc[1]
            a_right = -s * acc[0] + c * acc[1]
            self.pitch = -math.atan2(a_fwd, 9.80665)
            self.roll = math.atan2(a_right, 9.80665)

    def freeze(self) -> None:
        self.vel = [0.0, 0.0, 0.0]
        self.acc = [0.0, 0.0, 0.0]
        self.yaw_rate = 0.0
        self.roll = self.pitch = 0.0
        if self.airframe == FIXED_WING:
            self.airspeed = 0.0
            self.gamma = 0.0

    def state_row(self) -> tuple[list[float], list[float], float, float, float, float]:
        return self.pos, self.vel, self.yaw, self.airspeed, self.track, self.gamma

    def step(self, now: float) -> None:
        """Advance everything to ``now`` on its own (no fleet): control, physics, logic."""
        dt = now - self._last_update
        if dt > 0:
            cmd = self.control(now)
            if cmd.frozen:
                self.freeze()
            else:
                st = KinematicState(
                    pos=np.array([self.pos]),
                    vel=np.array([self.vel]),
                    yaw=np.array([self.yaw]),
                    airspeed=np.array([self.airspeed]),
                    track=np.array([self.track]),
                    gamma=np.array([self.gamma]),
                )
                self.model.step(
                    st,
                    np.array([cmd.vel]),
                    dt,
                    yaw_cmd=None if cmd.yaw is None else np.array([cmd.yaw]),
                    yaw_rate_cmd=None if cmd.yaw_rate is None else np.array([cmd.yaw_rate]),
                )
                self.apply_kinematics(
                    st.pos[0].tolist(),
                    st.vel[0].tolist(),
                    st.acc[0].tolist(),
                    float(st.yaw[0]),
                    float(st.airspeed[0]),
                    float(st.track[0]),
                    float(st.gamma[0]),
                    dt,
                )
        self.update(now)

    # ------------------------------------------------------------------ logic & streams
    def update(self, now: float) -> None:
        """Everything after physics: timers, detectors, failsafes, battery, streams."""
        dt = max(0.0, now - self._last_update)
        self._last_update = now
        self._tick += 1
        if self.reboot_until is not None:
            if now < self.reboot_until:
                return
            commands.finish_reboot(self, now)
        if self._timers:
            due = [t for t in self._timers if t[0] <= now]
            if due:
                self._timers = [t for t in self._timers if t[0] > now]
                for _, fn in sorted(due, key=lambda t: t[0]):
                    fn(now)
        self._detect_landing(now)
        self._mode_logic(now)
        if self.gcs_link.update(now, self.p("COM_DL_LOSS_T")):
            failsafe.datalink_lost(self, now)
        failsafe.check(self, now)
        if now >= self.health.next_eval:
            self.health.update(self.facts(now), self.mode, now)
        moving = self.armed and not self.landed
        effort = 1.0 + 0.05 * math.hypot(self.vel[0], self.vel[1]) + 0.2 * max(0.0, -self.vel[2])
        self.battery.step(
            dt, self.armed, effort, self.p("SIM_BAT_DRAIN"), self.p("SIM_BAT_MIN_PCT")
        )
        if self.gps_noise_std > 0 and moving is not None:
            a = math.exp(-dt / 5.0) if dt > 0 else 1.0
            for i in range(3):
                self.gps_offset[i] = a * self.gps_offset[i] + self.rng.gauss(
                    0.0, self.gps_noise_std
                ) * math.sqrt(max(0.0, 1 - a * a))
        if self.mission is not None:
            self._mission_link = self._mission_link or self.links[GCS_LINK]
            self.mission.poll(now)
            mission_glue.update(self, now)
        self._emit_streams(now)

    def _detect_landing(self, now: float) -> None:
        on_ground = self.pos[2] >= -0.05 and self.vel[2] >= -0.1
        if self.landed:
            if self.pos[2] < -0.1:  # climbing clear of the ground (PX4 ~0.7 s after spool-up)
                self.landed = False
                self._ground_since = None
                if self.armed:
                    self.took_off_since_arming = True
                self.statustext("Takeoff detected", SEV_INFO, now)
                self.events.emit("commander_takeoff_detected", now=now)
            return
        if on_ground:
            if self._ground_since is None:
                self._ground_since = now
            elif now - self._ground_since >= 0.3 or not self.armed:
                self.landed = True
                self.landed_at = now
                self._ground_since = None
                self.pos[2] = 0.0
                self.freeze()
                self.statustext("Landing detected", SEV_INFO, now)
                self.events.emit("commander_landing_detected", now=now)
        else:
            self._ground_since = None

    def _mode_logic(self, now: float) -> None:
        mode = self.mode
        if self.landed:
            self.landed_state = LANDED_ON_GROUND
        elif mode == FlightMode.TAKEOFF:
            self.landed_state = LANDED_TAKEOFF
        elif mode == FlightMode.LAND or (mode == FlightMode.RTL and self.rtl_phase == "land"):
            self.landed_state = LANDED_LANDING
        else:
            self.landed_state = LANDED_IN_AIR
        if not self.armed:
            return
        if mode == FlightMode.TAKEOFF and self.takeoff_target is not None and not self.landed:
            if self.airframe == FIXED_WING:
                reached = self.pos[2] <= self.takeoff_target[2]
            else:
                reached = abs(self.pos[2] - self.takeoff_target[2]) < 0.1
            if reached:
                self.mode = FlightMode.HOLD
                self.hold_target = (
                    self.pos[0] if self.airframe == FIXED_WING else self.takeoff_target[0],
                    self.pos[1] if self.airframe == FIXED_WING else self.takeoff_target[1],
                    self.takeoff_target[2],
                )
        # auto-disarm timers
        if self.landed:
            if self.took_off_since_arming:
                t = self.p("COM_DISARM_LAND")
                if t >= 0 and now - self.landed_at >= t:
                    self.disarm(now, "landing")
            else:
                t = self.p("COM_DISARM_PRFLT")
                if t > 0 and now - self.armed_at >= t and not self._wants_to_fly(now):
                    self.disarm(now, "auto preflight disarming")
