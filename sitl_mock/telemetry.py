"""Telemetry of the mock vehicle: the message streams PX4 sends, built from its state.

``Telemetry`` owns one generator per stream message (each turns the plain-float
``VehicleState`` into an encoded payload, ``framing.MessageSpec``; the navigation ones are
in ``position_streams.PositionStreams``), the per-tick payload cache both links share and
the stream emission per link. What it reads from other parts
(battery, event sequence, the arming verdict, MISSION_CURRENT) is passed in.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Mapping

from companion.dialect import mavlink as mavlink2
from companion.dialect.framing import MessageSpec

from .battery import Battery
from .events import EventReporter
from .link import VehicleLink
from .messages import (
    S_BATTERY,
    S_ESTIMATOR,
    S_EVENT_SEQUENCE,
    S_EXT_STATE,
    S_HEARTBEAT,
    S_PING,
    S_SYS_STATUS,
    S_SYSTEM_TIME,
    S_TIMESYNC,
    S_VFR,
    SYS_BATTERY,
    SYS_CONTROL,
    SYS_LOGGING,
    SYS_PREARM,
    SYS_RC,
    SYS_SENSORS,
)
from .position_streams import Out, PositionStreams
from .state import FIXED_WING, MULTICOPTER, ParamReader, TimeBase, VehicleState

M = mavlink2

_NAN = float("nan")
_NAN21 = [_NAN] * 21
_ZERO4 = [0.0, 0.0, 0.0, 0.0]


class Telemetry:
    """Stream generators and their emission on the vehicle's links."""

    def __init__(
        self,
        state: VehicleState,
        params: ParamReader,
        time: TimeBase,
        links: Mapping[str, VehicleLink],
        battery: Battery,
        events: EventReporter,
        rng: random.Random,
        mav_type: int,
        can_arm_in_mode: Callable[[], bool],
        mission_current: Callable[[bool], Out],
    ) -> None:
        self.s = state
        self.p = params.p
        self.time = time
        self.links = links
        self._battery = battery
        self._events = events
        self._rng = rng
        self.mav_type = mav_type
        self._can_arm_in_mode = can_arm_in_mode
        self._mission_current = mission_current
        self._tick = 0
        self._force = False
        self._ping_seq = 0
        self._payload_cache: dict[int, tuple[tuple[int, float], Out]] = {}
        self.position = PositionStreams(state, time, rng)
        self.generators = self._make_generators()

    def answer_timesync(self, link: VehicleLink, ts1: int, now: float) -> None:
        """TIMESYNC request (tc1 == 0): our boot-relative nanoseconds and theirs back."""
        link.send_payload(S_TIMESYNC, S_TIMESYNC.payload((self.time.boot_ns(now), ts1)))

    def tick(self) -> None:
        """A new physics tick: cached payloads are stale from now on."""
        self._tick += 1

    def _make_generators(self) -> dict[int, Callable[[float], Out]]:
        return {
            **self.position.generators(),
            M.MAVLINK_MSG_ID_HEARTBEAT: self._g_heartbeat,
            M.MAVLINK_MSG_ID_VFR_HUD: self._g_vfr,
            M.MAVLINK_MSG_ID_SYS_STATUS: self._g_sys_status,
            M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self._g_ext_state,
            M.MAVLINK_MSG_ID_BATTERY_STATUS: self._g_battery,
            M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: self._g_estimator,
            M.MAVLINK_MSG_ID_TIMESYNC: self._g_timesync,
            M.MAVLINK_MSG_ID_PING: self._g_ping,
            M.MAVLINK_MSG_ID_SYSTEM_TIME: self._g_system_time,
            M.MAVLINK_MSG_ID_MISSION_CURRENT: self._g_mission_current,
            M.MAVLINK_MSG_ID_CURRENT_EVENT_SEQUENCE: self._g_event_sequence,
        }

    def can_generate(self, msgid: int) -> bool:
        return msgid in self.generators or msgid == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION

    def generate(
        self, msgid: int, now: float, force: bool = False
    ) -> tuple[MessageSpec, bytes] | None:
        """Encoded payload for a stream message (cached per tick and sample time, so both
        links share one encoding of the same sample)."""
        key = (self._tick, now)
        cached = self._payload_cache.get(msgid)
        if cached is not None and cached[0] == key and not force:
            return cached[1]
        gen = self.generators.get(msgid)
        if gen is None:
            return None
        self._force = self.position.force = force
        out = gen(now)
        self._payload_cache[msgid] = (key, out)
        return out

    def emit_streams(self, now: float) -> None:
        for lk in self.links.values():
            if not lk.streaming:
                continue
            for msgid, count in lk.streams.due(now):
                if count == 1:
                    out = self.generate(msgid, now)
                    if out is not None:
                        lk.send_payload(*out)
                    continue
                # A stream faster than the physics tick (ATTITUDE at 100 Hz on 50 Hz physics)
                # sends each message as its own sample, time-stamped at its slot in the tick,
                # as PX4 emits a stream per estimator update, never the same sample twice.
                interval = lk.streams.streams[msgid].interval
                for k in range(count - 1, -1, -1):
                    out = self.generate(msgid, now - k * interval)
                    if out is None:
                        break
                    lk.send_payload(*out)

    def system_status(self) -> int:
        if self.s.failsafe:
            return M.MAV_STATE_CRITICAL
        if self.s.armed:
            return M.MAV_STATE_ACTIVE
        # PX4 reports UNINIT while its checks refuse arming in the current mode (10.1)
        return M.MAV_STATE_STANDBY if self._can_arm_in_mode() else M.MAV_STATE_UNINIT

    def _g_heartbeat(self, now: float) -> Out:
        return S_HEARTBEAT, S_HEARTBEAT.payload(
            (
                self.mav_type,
                M.MAV_AUTOPILOT_PX4,
                self.s.mode.base_mode(self.s.armed),
                self.s.mode.custom_mode,
                self.system_status(),
                3,
            )
        )

    def _g_vfr(self, now: float) -> Out:
        v = self.s.vel
        gs = math.hypot(v[0], v[1])
        airspeed = (
            self.s.airspeed if self.s.airframe == FIXED_WING else math.sqrt(gs * gs + v[2] * v[2])
        )
        heading = int(math.degrees(self.s.yaw)) % 360
        throttle = 0
        if self.s.armed:
            throttle = 50 if self.s.airframe == MULTICOPTER else 65
            if self.s.landed:
                throttle = 0 if self.s.airframe == FIXED_WING else 10
        return S_VFR, S_VFR.payload(
            (airspeed, gs, heading, throttle, self.s.frame_origin.alt_m - self.s.pos[2], -v[2])
        )

    def _g_sys_status(self, now: float) -> Out:
        present = SYS_SENSORS | SYS_CONTROL | SYS_RC | SYS_BATTERY | SYS_PREARM | SYS_LOGGING
        enabled = SYS_SENSORS | SYS_BATTERY | SYS_PREARM | SYS_LOGGING
        if self.s.armed:
            enabled |= SYS_CONTROL
        health = SYS_SENSORS | SYS_CONTROL | SYS_BATTERY | SYS_PREARM | SYS_LOGGING
        if self.s.arming_failure:
            health &= ~SYS_PREARM
        if self._battery.remaining < self.p("BAT_CRIT_THR"):
            health &= ~SYS_BATTERY
        b = self._battery
        return S_SYS_STATUS, S_SYS_STATUS.payload(
            (
                present,
                enabled,
                health,
                250,
                int(b.voltage * 1000),
                int(b.current_a * 100),
                int(round(b.remaining * 100)),
                0,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
            )
        )

    def _g_ext_state(self, now: float) -> Out:
        return S_EXT_STATE, S_EXT_STATE.payload((0, self.s.landed_state))

    def _g_battery(self, now: float) -> Out:
        b = self._battery
        cells = [int(b.cell_voltage * 1000)] * b.cells + [65535] * (10 - b.cells)
        rem = b.remaining
        if rem < self.p("BAT_EMERGEN_THR"):
            charge = M.MAV_BATTERY_CHARGE_STATE_EMERGENCY
        elif rem < self.p("BAT_CRIT_THR"):
            charge = M.MAV_BATTERY_CHARGE_STATE_CRITICAL
        elif rem < self.p("BAT_LOW_THR"):
            charge = M.MAV_BATTERY_CHARGE_STATE_LOW
        else:
            charge = M.MAV_BATTERY_CHARGE_STATE_OK
        time_left = int(rem * b.capacity_mah * 3.6 / max(b.current_a, 0.1)) if self.s.armed else 0
        return S_BATTERY, S_BATTERY.payload(
            (
                0,
                M.MAV_BATTERY_FUNCTION_ALL,
                M.MAV_BATTERY_TYPE_LIPO,
                32767,
                cells[:10],
                int(b.current_a * 100),
                int(b.consumed_mah),
                -1,
                int(round(rem * 100)),
                time_left,
                charge,
                [0, 0, 0, 0],
                0,
                0,
            )
        )

    def _g_estimator(self, now: float) -> Out:
        """ESTIMATOR_STATUS; the horizontal accuracy is the simulated GPS error's 1-std per
        axis (``--gps-noise``), at least 0.1 m (a modelling choice, not a PX4 figure)."""
        acc = max(0.1, self.s.gps_noise_std)
        flags = (
            M.ESTIMATOR_ATTITUDE
            | M.ESTIMATOR_VELOCITY_HORIZ
            | M.ESTIMATOR_VELOCITY_VERT
            | M.ESTIMATOR_POS_HORIZ_REL
            | M.ESTIMATOR_POS_HORIZ_ABS
            | M.ESTIMATOR_POS_VERT_ABS
            | M.ESTIMATOR_PRED_POS_HORIZ_REL
            | M.ESTIMATOR_PRED_POS_HORIZ_ABS
        )
        return S_ESTIMATOR, S_ESTIMATOR.payload(
            (self.time.boot_us(now), flags, 0.05, 0.05, 0.05, 0.05, 0.0, 0.0, acc, 0.8)
        )

    def _g_timesync(self, now: float) -> Out:
        return S_TIMESYNC, S_TIMESYNC.payload((0, self.time.boot_ns(now)))

    def _g_ping(self, now: float) -> Out:
        self._ping_seq = (self._ping_seq + 1) & 0xFFFFFFFF
        return S_PING, S_PING.payload((self.time.unix_us(now), self._ping_seq, 0, 0))

    def _g_system_time(self, now: float) -> Out:
        return S_SYSTEM_TIME, S_SYSTEM_TIME.payload(
            (self.time.unix_us(now), self.time.boot_ms(now))
        )

    def _g_mission_current(self, now: float) -> Out:
        return self._mission_current(self._force)

    def _g_event_sequence(self, now: float) -> Out:
        """CURRENT_EVENT_SEQUENCE: the newest EVENT's sequence, so clients see gaps."""
        return S_EVENT_SEQUENCE, S_EVENT_SEQUENCE.payload((self._events.latest_sequence, 0))
