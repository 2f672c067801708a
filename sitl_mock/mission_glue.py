"""Wiring between the vehicle and the mission engineer's server, executor and fence checker.

``MissionGlue`` is the vehicle part that owns the mission executor, the fence checker and
what the executor last asked for (see MISSIONS.md for the server and executor themselves):

- Mission mode builds an executor from the stored mission (rebuilt when an upload
  changes it) in the fleet frame, steps it every tick; ``control.Controller`` flies its
  target.
- The server's current item and the executor's are kept in step both ways
  (MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT in, progress out).
- Executor events become MISSION_CURRENT (at once, besides the 1 Hz stream) and
  MISSION_ITEM_REACHED (at once, then ~1 Hz up to 10 more times), DO_SET_HOME moves home.
- An uploaded fence is turned into a ``FenceChecker`` in the fleet frame; the failsafes
  test it every tick and apply GF_ACTION.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

from companion.dialect import mavlink as M
from companion.dialect.framing import MessageSpec

from .geofence import FenceChecker
from .link import VehicleLink
from .messages import S_MISSION_CURRENT
from .mission_executor import MissionExecutor
from .mission_server import MissionServer
from .modes import FlightMode
from .params import ParamStore
from .reporting import Reporter
from .state import GCS_LINK, Vec3, VehicleState

log = logging.getLogger("sitl_mock.vehicle")

REACHED_REPEATS = 10
REACHED_REPEAT_PERIOD = 1.0

MISSION_STATE_NO_MISSION = 1
MISSION_STATE_NOT_STARTED = 2
MISSION_STATE_ACTIVE = 3
MISSION_STATE_PAUSED = 4
MISSION_STATE_COMPLETE = 5

# every MISSION_* message goes to the mission server (it ignores what it does not serve)
MISSION_MESSAGE_IDS = frozenset(
    msgid for msgid, cls in M.mavlink_map.items() if cls.msgname.startswith("MISSION_")
)

SetMode = Callable[[FlightMode, float, str], None]
Publish = Callable[[float], None]


class MissionGlue:
    """The mission server, its executor and the fence, as one part of the vehicle."""

    def __init__(
        self,
        state: VehicleState,
        params: ParamStore,
        reporter: Reporter,
        compid: int,
        max_items: int,
        set_mode: SetMode,
        publish_home: Publish,
    ) -> None:
        self._state = state
        self._params = params
        self._reporter = reporter
        self._set_mode = set_mode
        self._publish_home = publish_home
        self.server = MissionServer(reporter.mission_send, state.sysid, compid, max_items=max_items)
        self.executor: MissionExecutor | None = None
        self.fence: FenceChecker | None = None
        self._fence_version = -1
        self._reached_repeat: tuple[int, int, float] | None = None  # seq, left, next time
        self.target: Vec3 | None = None
        self.action = "fly"
        self.speed: float | None = None
        self.yaw: float | None = None
        self.loiter_radius = 0.0
        self._version = -1
        self._server_seq_seen = 0
        self.started = False

    @property
    def has_valid_mission(self) -> bool:
        return self.server.has_valid_mission

    def on_message(self, msg: Any, link: VehicleLink, now: float) -> None:
        """A MISSION_* message: answers go back on the link it came in on."""
        self._reporter.mission_link = link
        self.server.handle(msg, now)

    def build_executor(self, now: float) -> bool:
        """(Re)build the executor from the stored mission; False if there is none to fly."""
        st, ms = self._state, self.server
        if not ms.has_valid_mission:
            self.executor = None
            return False
        try:
            self.executor = MissionExecutor(
                ms.items(0),
                st.home,
                self._params.values,
                airframe=st.airframe,
                frame_origin=st.frame_origin,
            )
        except ValueError as exc:
            log.warning("vehicle %d: mission not flyable: %s", st.sysid, exc)
            self.executor = None
            return False
        self._version = ms.version_of(0)
        self._server_seq_seen = ms.current_seq
        return True

    def start(self, now: float) -> None:
        """Mission mode entered: start/resume at the server's current item."""
        ms = self.server
        if self.executor is None or ms.version_of(0) != self._version:
            if not self.build_executor(now):
                return
        ex = self.executor
        assert ex is not None
        seq = ms.current_seq
        pos = self._state.position_ned
        if ex.state == 5 and seq == ex.current_seq:  # finished: start over
            ex.start(now, pos)
        else:
            ex.start(now, pos, seq=seq)
        self.started = True
        self._step(now)

    def pause(self) -> None:
        if self.executor is not None:
            self.executor.pause()

    def update(self, now: float) -> None:
        """Per-tick mission work: server timeouts, executor step, MISSION_* messages, fence."""
        st, ms = self._state, self.server
        reporter = self._reporter
        reporter.mission_link = reporter.mission_link or reporter.links[GCS_LINK]
        ms.poll(now)
        self._refresh_fence()
        version = ms.version_of(0)
        if version != self._version:
            had = self.executor is not None
            self.executor = None
            self._version = version
            self.target = None
            if st.mode == FlightMode.MISSION:
                if ms.has_valid_mission and self.build_executor(now):
                    assert self.executor is not None
                    self.executor.start(now, st.position_ned, seq=ms.current_seq)
                elif had or not ms.has_valid_mission:
                    self._set_mode(FlightMode.HOLD, now, "mission changed")
        ex = self.executor
        if ex is not None:
            if ms.current_seq != self._server_seq_seen:
                try:
                    ex.set_current(ms.current_seq, now, st.position_ned)
                except ValueError:
                    pass
            if st.mode == FlightMode.MISSION and st.armed:
                self._step(now)
            if ex.current_seq != ms.current_seq:
                ms.set_current(ex.current_seq)
            ms.mission_state = ex.state
            self._events(ex, now)
        else:
            ms.mission_state = None
        self._server_seq_seen = ms.current_seq
        rep = self._reached_repeat
        if rep is not None and now >= rep[2]:
            seq, left, _ = rep
            self._send_reached(seq)
            self._reached_repeat = (
                (seq, left - 1, now + REACHED_REPEAT_PERIOD) if left > 1 else None
            )

    def _step(self, now: float) -> None:
        ex = self.executor
        if ex is None:
            return
        st = self._state
        tgt = ex.step(now, st.position_ned, st.velocity_ned, landed=st.landed)
        p = tgt.position_ned
        self.target = (float(p[0]), float(p[1]), float(p[2]))
        self.action = tgt.action
        self.speed = tgt.speed
        self.yaw = None if not math.isfinite(tgt.yaw) else float(tgt.yaw)
        self.loiter_radius = float(tgt.loiter_radius)

    def _events(self, ex: MissionExecutor, now: float) -> None:
        for ev in ex.pop_events():
            if ev.kind in ("current", "complete"):
                self._reporter.broadcast_payload(self.current_payload(force=True))
            elif ev.kind == "reached":
                self._send_reached(ev.seq)
                self._reached_repeat = (ev.seq, REACHED_REPEATS, now + REACHED_REPEAT_PERIOD)
            elif ev.kind == "home" and ev.position_ned is not None:
                n, e, d = (float(c) for c in ev.position_ned)
                self._state.set_home((n, e, d))
                self._publish_home(now)
            if ev.kind == "complete":
                self._reporter.statustext("Mission finished, loitering", 6, now)

    def _send_reached(self, seq: int) -> None:
        self._reporter.broadcast(M.MAVLink_mission_item_reached_message(seq))

    def _refresh_fence(self) -> None:
        ms = self.server
        version = ms.version_of(1)
        if version == self._fence_version:
            return
        self._fence_version = version
        items = ms.items(1)
        if not items:
            self.fence = None
            return
        try:
            self.fence = FenceChecker.from_items(items, self._state.frame_origin)
        except Exception as exc:  # the server validated it; be defensive anyway
            log.warning("vehicle %d: fence not usable: %s", self._state.sysid, exc)
            self.fence = None

    # ------------------------------------------------------------------ MISSION_CURRENT
    def state(self) -> int:
        if not self.server.items(0):
            return MISSION_STATE_NO_MISSION
        if self.executor is not None:
            return int(self.executor.state)
        return MISSION_STATE_NOT_STARTED

    def current_payload(self, force: bool = False) -> tuple[MessageSpec, bytes]:
        # Streamed with or without a mission: PX4 publishes mission_result from boot, and
        # reports "no mission" as seq 0 / total 65535 / state NO_MISSION (reference section 9).
        msg = self.server.mission_current_msg(self.state())
        return S_MISSION_CURRENT, S_MISSION_CURRENT.payload(
            (msg.seq, msg.total, msg.mission_state, getattr(msg, "mission_mode", 0))
        )
