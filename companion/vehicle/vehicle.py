"""Async control of one PX4 vehicle over a MavLink, in the spirit of MAVSDK's Action/Offboard API.

Every command waits for its COMMAND_ACK with a timeout and retries (0.5 s x 10: more than
MAVSDK's 3, for the lossy links the fault campaign flies),
and any result other than ACCEPTED raises ``CommandDenied`` naming the result. Mode changes
take the LAST ACK (PX4 ACKs DO_SET_MODE twice: ACCEPTED, then the verdict) and are confirmed
from HEARTBEAT. Telemetry is the always-current ``vehicle.telemetry``.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import struct
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from companion.clock import Clock
from companion.dialect import mavlink
from companion.link.mavlink_link import MavLink
from companion.vehicle.arm_rule import mode_to_leave
from companion.vehicle.errors import (
    CommandDenied,
    CommandTimeout,
    ModeChangeFailed,
    NotConnected,
    ParamError,
)
from companion.vehicle.modes import FlightMode, main_sub, parse_mode
from companion.vehicle.reasons import Reasons
from companion.vehicle.telemetry import UPDATERS, Telemetry
from companion.vehicle.tries import REQUEST_RETRIES, Tries
from companion.vehicle.waiting import wait_future

log = logging.getLogger(__name__)

NAN = math.nan
# Parameters retry as every self-repeated request does (tries.REQUEST_RETRIES); windows in which
# the vehicle sent nothing at all are not counted. A state PX4 reports at 1 Hz (armed, the
# mode) is awaited 6 s: four HEARTBEATs lost in a row are not rare there.
PARAM_RETRIES = REQUEST_RETRIES
CONFIRM_S = 6.0
HEARTBEAT_PERIOD_S = 1.0  # PX4's HEARTBEAT rate on every link
# commands likewise: 10 attempts of 0.5 s (6 failed an ARM about once in 300 scenarios there)
COMMAND_RETRIES = 9
FORCE_MAGIC = 21196.0

# SET_POSITION_TARGET_LOCAL_NED type masks (the values MAVSDK sends)
MASK_POSITION = 0x9F8  # 2552, position + yaw
MASK_VELOCITY_YAW = 0x9C7  # 2503, velocity + yaw
MASK_VELOCITY_YAWRATE = 0x5C7  # 1479, velocity + yaw rate
MASK_POS_VEL = 0x9C0  # 2496, position + velocity + yaw

MAV_PARAM_TYPE_INT32 = mavlink.MAV_PARAM_TYPE_INT32
MAV_PARAM_TYPE_REAL32 = mavlink.MAV_PARAM_TYPE_REAL32


def int32_to_param_float(value: int) -> float:
    """PX4's byte-wise encoding: the int's 4 bytes copied into the float field."""
    return struct.unpack("<f", struct.pack("<i", int(value)))[0]


def param_float_to_int32(value: float) -> int:
    return struct.unpack("<i", struct.pack("<f", value))[0]


@dataclass
class _Waiter:
    msg_id: int
    predicate: Callable[[Any], bool]
    future: asyncio.Future[Any]


class Subscription:
    """Latest-first async iterator of messages; a slow reader loses old ones, never blocks the link."""

    def __init__(self, owner: Vehicle, msg_ids: set[int], maxsize: int) -> None:
        self._owner, self.msg_ids = owner, msg_ids
        self._queue: asyncio.Queue[Any] = asyncio.Queue(maxsize)
        self.dropped = 0

    def _put(self, msg: Any) -> None:
        if self._queue.full():
            self._queue.get_nowait()
            self.dropped += 1
        self._queue.put_nowait(msg)

    def __aiter__(self) -> Subscription:
        return self

    async def __anext__(self) -> Any:
        return await self._queue.get()

    async def get(self, timeout: float) -> Any:
        return await wait_future(
            asyncio.ensure_future(self._queue.get()), timeout, self._owner.clock
        )

    def close(self) -> None:
        self._owner._subs = [s for s in self._owner._subs if s is not self]

    def __enter__(self) -> Subscription:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Vehicle:
    """One autopilot (``sysid``, compid 1) reached through ``link``."""

    def __init__(
        self,
        link: MavLink,
        sysid: int,
        compid: int = 1,
        *,
        clock: Clock | None = None,
        command_timeout_s: float = 0.5,
        command_retries: int = COMMAND_RETRIES,
    ) -> None:
        self.link, self.sysid, self.compid = link, sysid, compid
        self.clock: Clock = clock or link.clock
        self.command_timeout_s, self.command_retries = command_timeout_s, command_retries
        self.telemetry = Telemetry(sysid)
        self.reasons = Reasons(self.clock)  # STATUSTEXT/EVENT words, for refusals
        self._waiters: list[_Waiter] = []
        self._subs: list[Subscription] = []
        self._listeners: list[Callable[[Any], None]] = []
        self._param_types: dict[str, int] = {}
        self._sp: Any = None  # last setpoint message (re-sent by the offboard keep-alive)
        self._sp_since = -math.inf  # start of the current uninterrupted setpoint stream
        self._sp_last = -math.inf
        self._stream_task: asyncio.Task[None] | None = None
        self.setpoints_sent = 0
        self.t_heard = -math.inf  # when this vehicle last sent anything (tries.Tries)
        self._remove = link.add_handler(self._on_message, sysid)

    def close(self) -> None:
        self._stop_stream()
        self._remove()
        for w in self._waiters:
            w.future.cancel()
        self._waiters.clear()

    # --- receive -----------------------------------------------------------------------
    def _on_message(self, msg: Any) -> None:
        now = self.clock.now()
        self.t_heard = now
        mid = msg.get_msgId()
        upd = UPDATERS.get(mid)
        if upd is not None:
            if mid == mavlink.MAVLINK_MSG_ID_HEARTBEAT and msg.get_srcComponent() != self.compid:
                pass  # other components of this system (cameras, companions) are not the vehicle
            else:
                upd(self.telemetry, msg, now)
        self.reasons.feed(msg)
        if self._waiters:
            for w in list(self._waiters):
                if w.msg_id == mid and not w.future.done() and w.predicate(msg):
                    w.future.set_result(msg)
        for s in self._subs:
            if mid in s.msg_ids:
                s._put(msg)
        for fn in self._listeners:
            fn(msg)

    def on_message(self, fn: Callable[[Any], None]) -> Callable[[], None]:
        """Call ``fn(msg)`` for every message from this vehicle; returns a remover."""
        self._listeners.append(fn)
        return lambda: self._listeners.remove(fn) if fn in self._listeners else None

    def subscribe(self, *names: str, maxsize: int = 16) -> Subscription:
        """Async iterator of messages of these types (``"HEARTBEAT"``, ``"GLOBAL_POSITION_INT"``...)."""
        ids = set()
        for n in names:
            mid = getattr(mavlink, f"MAVLINK_MSG_ID_{n.upper()}", None)
            if mid is None:
                raise ValueError(f"unknown MAVLink message name {n!r}")
            ids.add(mid)
        sub = Subscription(self, ids, maxsize)
        self._subs.append(sub)
        return sub

    def expect(
        self, msg_id: int, predicate: Callable[[Any], bool] = lambda m: True
    ) -> asyncio.Future[Any]:
        """A future for the next message ``msg_id`` satisfying ``predicate`` (register BEFORE sending)."""
        fut: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        w = _Waiter(msg_id, predicate, fut)
        self._waiters.append(w)
        fut.add_done_callback(lambda _f: self._waiters.remove(w) if w in self._waiters else None)
        return fut

    async def wait_until(
        self, condition: Callable[[Telemetry], bool], timeout: float, what: str = "condition"
    ) -> None:
        """Wait until ``condition(telemetry)`` holds (checked on every message)."""
        if condition(self.telemetry):
            return
        fut: asyncio.Future[None] = asyncio.get_running_loop().create_future()

        def check(_msg: Any) -> None:
            if not fut.done() and condition(self.telemetry):
                fut.set_result(None)

        remove = self.on_message(check)
        try:
            await wait_future(fut, timeout, self.clock)
        except TimeoutError:
            raise TimeoutError(
                f"sysid {self.sysid}: {what} not reached within {timeout:g} s"
            ) from None
        finally:
            remove()

    # --- connection / health -----------------------------------------------------------
    async def wait_connected(self, timeout: float = 10.0) -> None:
        try:
            await self.wait_until(
                lambda t: t.t_heartbeat > -math.inf, timeout, "HEARTBEAT from the autopilot"
            )
        except TimeoutError as exc:
            raise NotConnected(str(exc)) from None

    @property
    def connected(self) -> bool:
        return self.link.alive(self.sysid)

    async def wait_ready(self, timeout: float = 20.0) -> None:
        """Heartbeat, position, home and sensor health (asks for HOME_POSITION until it comes)."""
        await self.wait_connected(timeout)
        deadline = self.clock.now() + timeout
        while not self.telemetry.health.ready_to_fly:
            left = deadline - self.clock.now()
            if left <= 0:
                raise NotConnected(
                    f"sysid {self.sysid}: not healthy within {timeout:g} s; missing: "
                    + ", ".join(self.telemetry.health.missing())
                )
            if not self.telemetry.health.home_ok:
                self.request_message(mavlink.MAVLINK_MSG_ID_HOME_POSITION)
            with contextlib.suppress(TimeoutError):
                await self.wait_until(lambda t: t.health.ready_to_fly, min(1.0, left), "health")

    # --- commands ------------------------------------------------------------------------
    def _send_command_long(
        self, command: int, params: tuple[float, ...], confirmation: int
    ) -> None:
        p = tuple(params) + (0.0,) * (7 - len(params))
        self.link.send(
            self.link.codec.command_long_encode(self.sysid, self.compid, command, confirmation, *p)
        )

    def _ack_match(self, command: int) -> Callable[[Any], bool]:
        me_sys, me_comp = self.link.sysid, self.link.compid

        def match(m: Any) -> bool:
            ts = getattr(m, "target_system", 0)
            tc = getattr(m, "target_component", 0)
            return m.command == command and ts in (0, me_sys) and tc in (0, me_comp)

        return match

    async def command(
        self,
        command: int,
        *params: float,
        timeout_s: float | None = None,
        retries: int | None = None,
        settle_s: float = 0.0,
        send: Callable[[int], None] | None = None,
    ) -> int:
        """COMMAND_LONG with retries; returns ACCEPTED or raises CommandDenied/CommandTimeout.

        Every ACK for the command is collected from before the first send, so two ACKs that
        arrive together are both seen; ``settle_s`` > 0 waits that long after the first ACK
        and the LAST one decides (PX4's DO_SET_MODE: ACCEPTED, then the verdict).
        """
        timeout_s = self.command_timeout_s if timeout_s is None else timeout_s
        retries = self.command_retries if retries is None else retries
        match = self._ack_match(command)
        acks: list[Any] = []
        t_ack = [0.0]
        waiter: list[asyncio.Future[None]] = []
        loop = asyncio.get_running_loop()

        def collect(m: Any) -> None:
            if m.get_msgId() == mavlink.MAVLINK_MSG_ID_COMMAND_ACK and match(m):
                acks.append(m)
                t_ack[0] = self.clock.now()
                if waiter and not waiter[0].done():
                    waiter[0].set_result(None)

        async def next_ack(timeout: float) -> bool:
            waiter[:] = [loop.create_future()]
            try:
                await wait_future(waiter[0], timeout, self.clock)
                return True
            except TimeoutError:
                return False

        remove = self.on_message(collect)
        try:
            tries = self._tries(retries, timeout_s)
            while tries.more():
                attempt = tries.counted  # the confirmation field counts real tries only
                seen = len(acks)
                if send is not None:
                    send(attempt)
                else:
                    self._send_command_long(command, params, attempt)
                if len(acks) == seen and not await next_ack(timeout_s):
                    tries.timed_out()
                    continue
                while acks[-1].result == mavlink.MAV_RESULT_IN_PROGRESS:
                    if not await next_ack(10 * timeout_s):
                        raise CommandTimeout(command, self.sysid, attempt + 1, timeout_s)
                if settle_s > 0:
                    await self.clock.sleep(settle_s)
                result = acks[-1].result
                if result != mavlink.MAV_RESULT_ACCEPTED:
                    said = await self.reasons.around(t_ack[0])
                    mode = {"mode": self.telemetry.flight_mode.value}  # which hints apply
                    raise CommandDenied(command, self.sysid, result, said, context=mode)
                return result
            raise CommandTimeout(command, self.sysid, tries.sends, timeout_s, tries.silence())
        finally:
            remove()

    async def command_int(
        self,
        command: int,
        frame: int,
        params: tuple[float, float, float, float],
        x: int,
        y: int,
        z: float,
        **kw: Any,
    ) -> int:
        def send(_attempt: int) -> None:
            self.link.send(
                self.link.codec.command_int_encode(
                    self.sysid, self.compid, frame, command, 0, 0, *params, x, y, z
                )
            )

        return await self.command(command, send=send, **kw)

    def request_message(self, msg_id: int) -> None:
        """Fire-and-forget MAV_CMD_REQUEST_MESSAGE (the answer arrives as telemetry)."""
        self._send_command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, (float(msg_id),), 0)

    async def _command_or_effect(
        self,
        command: int,
        params: tuple[float, ...],
        effect: Callable[[Telemetry], bool],
        what: str,
    ) -> None:
        """A command whose effect shows in telemetry: if every ACK was lost (a bad link) but
        the effect is seen, it succeeded. A real refusal (CommandDenied) is never masked."""
        try:
            await self.command(command, *params)
        except CommandTimeout as exc:
            try:  # PX4 HEARTBEATs come at 1 Hz: 2.5 s at the default 0.5 s command timeout
                await self.wait_until(effect, 5 * self.command_timeout_s, what)
            except TimeoutError:
                raise exc from None
            log.info("sysid %d: %s seen although its ACK was lost", self.sysid, what)

    async def arm(self) -> None:
        """Arm from whatever state the vehicle was left in: a mode that cannot arm and take
        off (OFFBOARD without our stream, MISSION/RTL/LAND...) is left for Hold first."""
        leave = mode_to_leave(self.telemetry, self.streaming_for)
        if leave is not None:
            log.info("sysid %d: %s; switching to HOLD before arming", self.sysid, leave)
            await self.set_mode(FlightMode.HOLD)
        await self._command_or_effect(
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,) + (NAN,) * 6, lambda t: t.armed, "armed"
        )
        await self._confirm(lambda t: t.armed, CONFIRM_S, "armed")

    async def _confirm(
        self, effect: Callable[[Telemetry], bool], timeout: float, what: str
    ) -> None:
        """Wait for an ACCEPTED command's ``effect`` in the HEARTBEAT. A window in which no
        HEARTBEAT arrived after the first second (one sent before PX4 acted may still be on
        its way) is a link gap, not a refusal: nothing contradicts PX4's ACCEPTED, so it
        stands (logged). Campaign finding: 7 HEARTBEATs in a row lost after an ACCEPTED ARM
        on a 20 % loss link; waiting longer meets PX4's auto-disarm instead.
        TimeoutError when later HEARTBEATs came and showed otherwise."""
        t0 = self.clock.now()
        try:
            await self.wait_until(effect, timeout, what)
        except TimeoutError:
            if self.telemetry.t_heartbeat >= t0 + HEARTBEAT_PERIOD_S:
                raise
            log.warning(
                "sysid %d: no HEARTBEAT for %.1f s after PX4 ACCEPTED it: taken as %s",
                self.sysid,
                self.clock.now() - t0,
                what,
            )

    async def disarm(self) -> None:
        await self._command_or_effect(
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
            (0.0,) + (NAN,) * 6,
            lambda t: not t.armed,
            "disarmed",
        )

    async def kill(self) -> None:
        """Force-disarm, in the air too (motors stop)."""
        await self._command_or_effect(
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
            (0.0, FORCE_MAGIC) + (NAN,) * 5,
            lambda t: not t.armed,
            "disarmed (kill)",
        )

    async def takeoff(self, altitude_m: float | None = None) -> None:
        """AUTO.TAKEOFF to ``altitude_m`` above home (sets MIS_TAKEOFF_ALT first, as MAVSDK)."""
        if altitude_m is not None:
            if not (math.isfinite(altitude_m) and altitude_m > 0):
                raise ValueError(f"takeoff altitude must be a positive number, got {altitude_m}")
            await self.set_param("MIS_TAKEOFF_ALT", float(altitude_m))
        await self._command_or_effect(
            mavlink.MAV_CMD_NAV_TAKEOFF,
            (NAN,) * 7,
            lambda t: t.flight_mode is FlightMode.TAKEOFF,
            "mode TAKEOFF",
        )

    async def land(self) -> None:
        await self._command_or_effect(
            mavlink.MAV_CMD_NAV_LAND,
            (NAN,) * 7,
            lambda t: t.flight_mode is FlightMode.LAND,
            "mode LAND",
        )

    async def return_to_launch(self) -> None:
        await self._command_or_effect(
            mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
            (NAN,) * 7,
            lambda t: t.flight_mode is FlightMode.RTL,
            "mode RTL",
        )

    async def hold(self) -> None:
        await self.set_mode(FlightMode.HOLD)

    async def set_mode(
        self, mode: FlightMode | str, *, confirm_timeout_s: float = CONFIRM_S
    ) -> None:
        """DO_SET_MODE with PX4's custom mode; last ACK wins; confirmed from HEARTBEAT."""
        mode = parse_mode(mode)
        main, sub = main_sub(mode)
        t_sent = self.clock.now()
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.telemetry.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        try:
            await self.command(
                mavlink.MAV_CMD_DO_SET_MODE, float(base), float(main), float(sub), settle_s=0.05
            )
        except CommandTimeout as exc:
            # ACKs may all have been lost on a bad link: the heartbeat is the judge
            try:
                await self.wait_until(lambda t: t.flight_mode is mode, confirm_timeout_s)
            except TimeoutError:
                raise exc from None
            return
        try:
            await self._confirm(lambda t: t.flight_mode is mode, confirm_timeout_s, f"mode {mode}")
        except TimeoutError:
            raise ModeChangeFailed(
                self.sysid,
                mode.value,
                self.telemetry.flight_mode.value,
                confirm_timeout_s,
                self.reasons.between(t_sent, self.clock.now()),
            ) from None

    async def goto(
        self, lat_deg: float, lon_deg: float, alt_amsl_m: float, yaw_deg: float = NAN
    ) -> None:
        """DO_REPOSITION (as COMMAND_INT, for full lat/lon precision): Hold and fly there."""
        await self.command_int(
            mavlink.MAV_CMD_DO_REPOSITION,
            mavlink.MAV_FRAME_GLOBAL,
            (-1.0, 1.0, 0.0, math.radians(yaw_deg) if math.isfinite(yaw_deg) else NAN),
            int(round(lat_deg * 1e7)),
            int(round(lon_deg * 1e7)),
            float(alt_amsl_m),
        )

    async def start_mission(self) -> None:
        await self.set_mode(FlightMode.MISSION)

    async def set_message_rate(self, msg_id: int | str, rate_hz: float) -> None:
        """SET_MESSAGE_INTERVAL: rate_hz > 0 sets it, 0 stops the stream, < 0 restores the default."""
        if isinstance(msg_id, str):
            mid = getattr(mavlink, f"MAVLINK_MSG_ID_{msg_id.upper()}", None)
            if mid is None:
                raise ValueError(f"unknown MAVLink message name {msg_id!r}")
            msg_id = mid
        interval = 1e6 / rate_hz if rate_hz > 0 else (-1.0 if rate_hz == 0 else 0.0)
        await self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id), interval)

    # --- offboard ------------------------------------------------------------------------
    def _time_boot_ms(self) -> int:
        return int(self.clock.now() * 1000) & 0xFFFFFFFF

    def _send_setpoint(self, msg: Any) -> None:
        now = self.clock.now()
        if now - self._sp_last > 0.5:
            self._sp_since = now
        self._sp_last = now
        self._sp = msg
        self.setpoints_sent += 1
        self.link.send(msg)

    def setpoint_message(
        self,
        frame: int,
        mask: int,
        pos: tuple[float, float, float] = (0.0, 0.0, 0.0),
        vel: tuple[float, float, float] = (0.0, 0.0, 0.0),
        yaw: float = 0.0,
        yaw_rate: float = 0.0,
    ) -> Any:
        return self.link.codec.set_position_target_local_ned_encode(
            self._time_boot_ms(), self.sysid, self.compid, frame, mask,
            pos[0], pos[1], pos[2], vel[0], vel[1], vel[2], 0.0, 0.0, 0.0, yaw, yaw_rate,
        )  # fmt: skip

    def set_velocity_ned(
        self, vn: float, ve: float, vd: float, yaw_rad: float | None = None, yaw_rate: float = 0.0
    ) -> None:
        """One velocity setpoint in the local NED frame (stream it > 2 Hz in offboard)."""
        if yaw_rad is None:
            mask, yaw = MASK_VELOCITY_YAWRATE, 0.0
        else:
            mask, yaw = MASK_VELOCITY_YAW, yaw_rad
        self._send_setpoint(
            self.setpoint_message(
                mavlink.MAV_FRAME_LOCAL_NED, mask, vel=(vn, ve, vd), yaw=yaw, yaw_rate=yaw_rate
            )
        )

    def set_velocity_body(
        self, forward: float, right: float, down: float, yaw_rate: float = 0.0
    ) -> None:
        """Velocity in the body frame (BODY_NED: rotated by yaw), with a yaw rate in rad/s."""
        self._send_setpoint(
            self.setpoint_message(
                mavlink.MAV_FRAME_BODY_NED,
                MASK_VELOCITY_YAWRATE,
                vel=(forward, right, down),
                yaw_rate=yaw_rate,
            )
        )

    def set_position_ned(self, n: float, e: float, d: float, yaw_rad: float = 0.0) -> None:
        """Position setpoint in the vehicle's local NED frame (about its own origin)."""
        self._send_setpoint(
            self.setpoint_message(
                mavlink.MAV_FRAME_LOCAL_NED, MASK_POSITION, pos=(n, e, d), yaw=yaw_rad
            )
        )

    def set_position_velocity_ned(
        self, pos: tuple[float, float, float], vel: tuple[float, float, float], yaw_rad: float = 0.0
    ) -> None:
        self._send_setpoint(
            self.setpoint_message(
                mavlink.MAV_FRAME_LOCAL_NED, MASK_POS_VEL, pos=pos, vel=vel, yaw=yaw_rad
            )
        )

    @property
    def streaming_for(self) -> float:
        """How long setpoints have flowed without a gap > 0.5 s (0 when not streaming)."""
        now = self.clock.now()
        return now - self._sp_since if now - self._sp_last <= 0.5 else 0.0

    async def _keep_alive(self, period: float) -> None:
        deadline = self.clock.now()
        while True:
            if self._sp is None:
                self.set_velocity_ned(0.0, 0.0, 0.0)
            else:
                # refresh the timestamp of the last setpoint and re-send it
                self._sp.time_boot_ms = self._time_boot_ms()
                self._send_setpoint(self._sp)
            deadline += period
            await self.clock.sleep_until(max(deadline, self.clock.now()))

    def _start_stream(self, rate_hz: float) -> None:
        if self._stream_task is None or self._stream_task.done():
            self._stream_task = asyncio.get_running_loop().create_task(
                self._keep_alive(1.0 / rate_hz)
            )

    def _stop_stream(self) -> None:
        if self._stream_task is not None:
            self._stream_task.cancel()
            self._stream_task = None

    async def start_offboard(
        self, *, prestream_s: float = 1.0, rate_hz: float = 20.0, keep_alive: bool = False
    ) -> None:
        """Stream setpoints >= ``prestream_s`` (PX4 needs the stream first), then switch to OFFBOARD.

        With ``keep_alive`` the last setpoint keeps being re-sent at ``rate_hz`` until
        ``stop_offboard``; otherwise the caller must stream (the agent does, every tick).
        """
        self._sp = None
        self._start_stream(rate_hz)
        try:
            while self.streaming_for < prestream_s:
                await self.clock.sleep(1.0 / rate_hz)
            await self.set_mode(FlightMode.OFFBOARD)
        except BaseException:
            self._stop_stream()
            raise
        if not keep_alive:
            self._stop_stream()

    async def stop_offboard(self, then: FlightMode | str = FlightMode.HOLD) -> None:
        """Stop streaming and hand over to ``then`` (Hold, like MAVSDK's offboard.stop)."""
        self._stop_stream()
        await self.set_mode(then)

    # --- parameters ----------------------------------------------------------------------
    async def get_param(
        self, name: str, *, timeout_s: float = 0.5, retries: int = PARAM_RETRIES
    ) -> int | float:
        """PARAM_REQUEST_READ by name; INT32 values decoded byte-wise."""
        pid = name.encode()[:16]
        if not pid:
            raise ParamError("parameter name is empty")
        tries = self._tries(retries, timeout_s)
        while tries.more():
            fut = self.expect(mavlink.MAVLINK_MSG_ID_PARAM_VALUE, lambda m: _pid(m) == name)
            self.link.send(
                self.link.codec.param_request_read_encode(self.sysid, self.compid, pid, -1)
            )
            try:
                m = await wait_future(fut, timeout_s, self.clock)
            except TimeoutError:
                tries.timed_out()
                continue
            self._param_types[name] = m.param_type
            return _decode_param(m)
        raise ParamError(f"sysid {self.sysid}: no PARAM_VALUE for {name!r} {tries.why()}")

    async def set_param(
        self,
        name: str,
        value: int | float,
        *,
        param_type: int | None = None,
        timeout_s: float = 0.5,
        retries: int = PARAM_RETRIES,
    ) -> None:
        """PARAM_SET; succeeds when PX4 echoes the same type and value."""
        if param_type is None:
            param_type = self._param_types.get(name)
        if param_type is None:
            await self.get_param(name, timeout_s=timeout_s, retries=retries)
            param_type = self._param_types[name]
        if param_type == MAV_PARAM_TYPE_INT32:
            if isinstance(value, float) and not value.is_integer():
                raise ParamError(f"{name} is INT32; {value!r} is not an integer")
            wire = int32_to_param_float(int(value))
            want: int | float = int(value)
        elif param_type == MAV_PARAM_TYPE_REAL32:
            wire = float(value)
            want = struct.unpack("<f", struct.pack("<f", wire))[0]
        else:
            raise ParamError(f"{name}: parameter type {param_type} not supported (INT32 or REAL32)")
        pid = name.encode()[:16]

        def echoes(m: Any) -> bool:
            got = _decode_param(m)
            return m.param_type == param_type and (
                got == want or (math.isnan(want) and math.isnan(got))
            )

        # PARAM_VALUE carries no request id: a late reply to an earlier read (or a broadcast of
        # the old value) looks like a refusal. Only the echo of our value ends the wait; other
        # values are noted, and the set is resent after each window (the protocol's retry).
        others: list[int | float] = []

        def note(m: Any) -> None:
            if m.get_msgId() == mavlink.MAVLINK_MSG_ID_PARAM_VALUE and _pid(m) == name:
                if not echoes(m):
                    others.append(_decode_param(m))

        remove = self.on_message(note)
        try:
            tries = self._tries(retries, timeout_s)
            while tries.more():
                fut = self.expect(
                    mavlink.MAVLINK_MSG_ID_PARAM_VALUE, lambda m: _pid(m) == name and echoes(m)
                )
                self.link.send(
                    self.link.codec.param_set_encode(self.sysid, self.compid, pid, wire, param_type)
                )
                try:
                    await wait_future(fut, timeout_s, self.clock)
                    return
                except TimeoutError:
                    tries.timed_out()
                    continue
        finally:
            remove()
        if others:
            raise ParamError(
                f"sysid {self.sysid}: {name} set to {value!r} but the vehicle kept answering "
                f"{others[-1]!r} ({len(others)} PARAM_VALUE, {tries.why()}): refused or out "
                "of range"
            )
        raise ParamError(f"sysid {self.sysid}: no echo for PARAM_SET {name} {tries.why()}")

    def _tries(self, retries: int, window_s: float) -> Tries:
        return Tries(retries + 1, lambda: self.t_heard, self.clock, window_s)

    # --- missions (delegates to mission_transfer) ---------------------------------------
    async def upload_mission(self, items: Iterable[Any], mission_type: int = 0, **kw: Any) -> None:
        from companion.vehicle import mission_transfer

        await mission_transfer.upload(self, list(items), mission_type, **kw)

    async def download_mission(self, mission_type: int = 0, **kw: Any) -> list[Any]:
        from companion.vehicle import mission_transfer

        return await mission_transfer.download(self, mission_type, **kw)

    async def clear_mission(self, mission_type: int = 0, **kw: Any) -> None:
        from companion.vehicle import mission_transfer

        await mission_transfer.clear(self, mission_type, **kw)


def _pid(m: Any) -> str:
    pid = m.param_id
    if isinstance(pid, bytes):
        pid = pid.decode(errors="replace")
    return pid.rstrip("\x00")


def _decode_param(m: Any) -> int | float:
    if m.param_type == MAV_PARAM_TYPE_INT32:
        return param_float_to_int32(m.param_value)
    return float(m.param_value)
