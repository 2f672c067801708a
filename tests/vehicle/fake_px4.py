"""A tiny PX4-like peer written straight on pymavlink + asyncio UDP, for testing our client.

Deliberately independent of ``companion.link`` so the client is not tested against itself.
It answers the few things the tests need, with PX4's quirks: DO_SET_MODE ACKed twice (the
verdict last), OFFBOARD refused while armed without a setpoint stream, byte-wise INT32 params,
the mission protocol with per-direction loss, and the second-sortie trap of reference 10/10.1:
the mode after disarming is the last commanded armable mode (OFFBOARD included), and arming in
OFFBOARD without a stream is refused with a chunked STATUSTEXT and EVENT messages.
"""

from __future__ import annotations

import asyncio
import math
import random
import struct
from typing import Any

from companion.dialect import mavlink

HOLD = 3 << 24 | 4 << 16
OFFBOARD = 6 << 16
TAKEOFF = 2 << 24 | 4 << 16
LAND = 6 << 24 | 4 << 16
MISSION = 4 << 24 | 4 << 16
RTL = 5 << 24 | 4 << 16
EV_RESOLVE = 0x102089D  # commander_arm_denied_resolve_failures
EV_NO_OFFBOARD = 0x12F1DC7  # check_modes_offboard_signal
RESOLVE_TEXT = "Arming denied: Resolve system health failures first"


class FakePx4(asyncio.DatagramProtocol):
    def __init__(self, port: int, *, sysid: int = 1, loss: float = 0.0, seed: int = 1) -> None:
        self.port, self.sysid, self.loss = port, sysid, loss
        self.codec = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.codec.robust_parsing = True
        self.rng = random.Random(seed)
        self.peer: Any = None
        self.tr: asyncio.DatagramTransport | None = None
        self.armed = False
        self.custom_mode = HOLD
        self.params: dict[str, tuple[float, int]] = {
            "MIS_TAKEOFF_ALT": (2.5, mavlink.MAV_PARAM_TYPE_REAL32),
            "COM_OBL_RC_ACT": (struct.unpack("<f", struct.pack("<i", 0))[0], 6),
        }
        self.mission: dict[int, list[Any]] = {0: [], 1: [], 2: []}
        self._upload: tuple[int, int, list[Any]] | None = None  # (type, count, items)
        self.last_setpoint = -math.inf
        self.setpoints = 0
        self.commands: list[int] = []
        self.last_params: dict[int, tuple[float, ...]] = {}
        self.silent_commands: set[int] = set()
        self.stale_before_echo = 0  # PARAM_VALUEs of the old value sent before a set's echo
        self.refuse_params: set[str] = set()  # PARAM_SET answered with the unchanged value
        self.deny_arm = False
        # one entry per coming arm request: the words to say before refusing it
        # (("text", severity, text) / ("event", id, argument bytes, log_levels)); [] = silent
        self.arm_denials: list[list[tuple[Any, ...]]] = []
        self.reject_words: list[tuple[Any, ...]] = []  # said when an upload is rejected
        self.after_disarm = HOLD  # PX4's "mode after disarming"
        self._text_id = 0
        self._event_seq = 0
        self.heartbeats_to: set[Any] = set()
        self.gcs_heartbeats = 0
        self.mute_until = -math.inf  # loop time: sends nothing before it (a telemetry freeze)
        self.drop: dict[str, int] = {}  # message name -> how many of its next sends are lost
        self._task: asyncio.Task[None] | None = None

    async def start(self) -> FakePx4:
        loop = asyncio.get_running_loop()
        self.tr, _ = await loop.create_datagram_endpoint(
            lambda: self, local_addr=("127.0.0.1", self.port)
        )
        self._task = loop.create_task(self._stream())
        return self

    def close(self) -> None:
        if self._task:
            self._task.cancel()
        if self.tr:
            self.tr.close()

    # --- io --------------------------------------------------------------------------
    def send(self, msg: Any) -> None:
        if self.peer is None or self.tr is None:
            return
        if asyncio.get_running_loop().time() < self.mute_until:
            return
        if self.loss and self.rng.random() < self.loss:
            return
        name = msg.get_type()
        if self.drop.get(name, 0) > 0:
            self.drop[name] -= 1
            return
        buf = msg.pack(self.codec)
        self.codec.seq = (self.codec.seq + 1) % 256
        self.tr.sendto(buf, self.peer)

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.peer = addr
        if self.loss and self.rng.random() < self.loss:
            return
        for m in self.codec.parse_buffer(data) or []:
            if m.get_type() != "BAD_DATA":
                self.handle(m)

    async def _stream(self) -> None:
        t = 0
        while True:
            base = 1 | (128 if self.armed else 0)
            self.send(
                self.codec.heartbeat_encode(2, 12, base, self.custom_mode, 4 if self.armed else 3)
            )
            self.send(self.codec.local_position_ned_encode(t, 1.0, 2.0, -3.0, 0.1, 0.2, 0.3))
            self.send(
                self.codec.global_position_int_encode(
                    t, 473977420, 85455940, 491000, 3000, 10, 20, 30, 0
                )
            )
            self.send(
                self.codec.sys_status_encode(
                    0, 0xFFFF | 0x10000000, 0xFFFF | 0x10000000, 0, 12000, -1, 80, 0, 0, 0, 0, 0, 0
                )
            )
            self.send(self.codec.extended_sys_state_encode(0, 2 if self.armed else 1))
            t += 200
            await asyncio.sleep(0.2)

    def ack(self, m: Any, result: int) -> None:
        self.send(
            self.codec.command_ack_encode(
                m.command, result, 0, 0, m.get_srcSystem(), m.get_srcComponent()
            )
        )

    # --- behaviour -------------------------------------------------------------------
    def handle(self, m: Any) -> None:
        t = m.get_type()
        if t == "HEARTBEAT":
            if m.type == mavlink.MAV_TYPE_ONBOARD_CONTROLLER:
                self.gcs_heartbeats += 1
            return
        if t == "COMMAND_LONG":
            if m.target_system != self.sysid:
                return
            self.commands.append(m.command)
            self.last_params[m.command] = (
                m.param1,
                m.param2,
                m.param3,
                m.param4,
                m.param5,
                m.param6,
                m.param7,
            )
            if m.command in self.silent_commands:
                return
            self.on_command(m)
        elif t == "COMMAND_INT" and m.command == mavlink.MAV_CMD_DO_REPOSITION:
            self.commands.append(m.command)
            self.ack(m, 0 if m.param2 == 1 else mavlink.MAV_RESULT_UNSUPPORTED)
        elif t == "SET_POSITION_TARGET_LOCAL_NED":
            self.last_setpoint = asyncio.get_running_loop().time()
            self.setpoints += 1
        elif t == "PARAM_REQUEST_READ":
            name = m.param_id.rstrip("\x00")
            if name in self.params:
                v, ty = self.params[name]
                self.send(self.codec.param_value_encode(name.encode(), v, ty, len(self.params), 0))
        elif t == "PARAM_SET":
            name = m.param_id.rstrip("\x00")
            if name in self.params and self.params[name][1] == m.param_type:
                old, ty = self.params[name]
                for _ in range(self.stale_before_echo):  # a late reply to an earlier read
                    self.send(self.codec.param_value_encode(name.encode(), old, ty, 1, 0))
                if name not in self.refuse_params:
                    self.params[name] = (m.param_value, m.param_type)
                m.param_value = self.params[name][0]
                self.send(
                    self.codec.param_value_encode(
                        name.encode(), m.param_value, m.param_type, len(self.params), 0
                    )
                )
        else:
            self.on_mission(m, t)

    # --- what PX4 says around a refusal -------------------------------------------------
    def statustext(self, severity: int, text: str) -> None:
        raw = (text + "\t").encode()
        if len(raw) <= 50:
            self.send(self.codec.statustext_encode(severity, raw.ljust(50, b"\0"), 0, 0))
            return
        self._text_id += 1
        for k in range(0, len(raw), 50):
            self.send(
                self.codec.statustext_encode(severity, raw[k : k + 50], self._text_id, k // 50)
            )

    def event(self, event_id: int, args: bytes = b"", log_levels: int = 0x33) -> None:
        self._event_seq += 1
        self.send(
            self.codec.event_encode(
                0, 0, event_id, 0, self._event_seq, log_levels, list(args.ljust(40, b"\0"))
            )
        )

    def say(self, words: list[tuple[Any, ...]]) -> None:
        for w in words:
            if w[0] == "text":
                self.statustext(w[1], w[2])
            else:
                self.event(*w[1:])

    def deny(self, m: Any, before: list[tuple[Any, ...]], after: list[tuple[Any, ...]]) -> None:
        """PX4's order: the text first, the ACK, then the events a few ms later."""
        self.say(before)
        self.ack(m, mavlink.MAV_RESULT_TEMPORARILY_REJECTED)
        asyncio.get_running_loop().call_later(0.05, self.say, after)

    def streaming(self) -> bool:
        return asyncio.get_running_loop().time() - self.last_setpoint < 0.5

    def on_command(self, m: Any) -> None:
        c = m.command
        if c == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            if m.param1 == 1:
                if self.deny_arm:
                    self.send(self.codec.statustext_encode(4, b"Preflight Fail: test\t", 0, 0))
                    self.ack(m, mavlink.MAV_RESULT_TEMPORARILY_REJECTED)
                    return
                if self.arm_denials:
                    self.deny(m, [], self.arm_denials.pop(0))
                    return
                if self.custom_mode == OFFBOARD and not self.streaming():
                    mode_bits = struct.pack("<IB", 1 << 3, 6)
                    self.deny(
                        m,
                        [("text", 2, RESOLVE_TEXT)],
                        [("event", EV_RESOLVE, b"", 0x62), ("event", EV_NO_OFFBOARD, mode_bits)],
                    )
                    return
                self.armed = True
            else:
                if self.armed:
                    self.custom_mode = self.after_disarm
                self.armed = False
            self.ack(m, 0)
        elif c == mavlink.MAV_CMD_DO_SET_MODE:
            main, sub = int(m.param2), int(m.param3)
            self.ack(m, 0)  # PX4: first ACCEPTED ...
            streaming = asyncio.get_running_loop().time() - self.last_setpoint < 0.5
            if main == 6 and self.armed and not streaming:
                verdict = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
            else:
                verdict = 0
                self.custom_mode = main << 16 | sub << 24
                if self.custom_mode not in (LAND, TAKEOFF):  # PX4 never keeps these
                    self.after_disarm = self.custom_mode
            asyncio.get_running_loop().call_later(
                0.01, self.ack, m, verdict
            )  # ... then the verdict
        elif c == mavlink.MAV_CMD_NAV_TAKEOFF:
            self.custom_mode = TAKEOFF
            self.ack(m, 0)
        elif c == mavlink.MAV_CMD_NAV_LAND:
            self.custom_mode = LAND
            self.ack(m, 0)
        elif c == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self.custom_mode = 5 << 24 | 4 << 16
            self.ack(m, 0)
        elif c == mavlink.MAV_CMD_REQUEST_MESSAGE:
            self.ack(m, 0)
            if int(m.param1) == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
                self.send(
                    self.codec.home_position_encode(
                        473977420, 85455940, 488000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0
                    )
                )
        elif c == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            self.ack(m, 0)
        else:
            self.ack(m, mavlink.MAV_RESULT_UNSUPPORTED)

    def on_mission(self, m: Any, t: str) -> None:
        mt = getattr(m, "mission_type", 0)
        src = (m.get_srcSystem(), m.get_srcComponent())
        if t == "MISSION_COUNT":
            self._upload = (mt, m.count, [])
            if m.count == 0:
                self.mission[mt] = []
                self._upload = None
                self.send(self.codec.mission_ack_encode(*src, 0, mt))
            else:
                self.send(self.codec.mission_request_int_encode(*src, 0, mt))
        elif t == "MISSION_ITEM_INT" and self._upload is not None:
            umt, count, items = self._upload
            if m.seq != len(items):
                self.send(self.codec.mission_request_int_encode(*src, len(items), umt))
                return
            if m.frame not in (0, 2, 3, 5, 6):
                self._upload = None
                self.say(self.reject_words)
                self.send(
                    self.codec.mission_ack_encode(*src, mavlink.MAV_MISSION_UNSUPPORTED_FRAME, umt)
                )
                return
            items.append(m)
            if len(items) == count:
                self.mission[umt] = items
                self._upload = None
                self.send(self.codec.mission_ack_encode(*src, 0, umt))
            else:
                self.send(self.codec.mission_request_int_encode(*src, len(items), umt))
        elif t == "MISSION_REQUEST_LIST":
            self.send(self.codec.mission_count_encode(*src, len(self.mission[mt]), mt))
        elif t == "MISSION_REQUEST_INT":
            items = self.mission[mt]
            if 0 <= m.seq < len(items):
                it = items[m.seq]
                self.send(
                    self.codec.mission_item_int_encode(
                        *src, it.seq, it.frame, it.command, it.current, it.autocontinue,
                        it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, mt,
                    )
                )  # fmt: skip
        elif t == "MISSION_CLEAR_ALL":
            self.mission[mt] = []
            self.send(self.codec.mission_ack_encode(*src, 0, mt))
