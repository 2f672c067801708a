"""The watch core: one model fed by live links or a replay, ticked at ``rate_hz`` into frames.

``Watch`` owns the model, the mission tracker, the separation readout and the action desk, and
hands each frame (one JSON string for every page) to ``on_frame``. The web server is separate
(``server.py``), so tests and the benchmark can drive the core without HTTP.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import secrets
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from companion.clock import Clock, MonotonicClock
from companion.mission.schema import Mission
from companion.watch.actions import ActionDesk, ActionRequest
from companion.watch.model import FleetModel
from companion.watch.replay import Player, Recording
from companion.watch.scene import MissionTracker, Separation, mission_json
from companion.watch.sources import GcsSource, SwarmSource

log = logging.getLogger(__name__)

DEFAULT_GCS = "udpin://127.0.0.1:14551"
Probe = Callable[[], dict[int, dict[str, Any]]]


@dataclass
class WatchOptions:
    gcs: str | None = DEFAULT_GCS
    swarm: str | None = None
    swarm_key: str | None = None
    mission: Mission | None = None
    replay: list[Path] | None = None
    http_host: str = "127.0.0.1"
    http_port: int = 8080
    heartbeat: bool = False
    sysid: int = 250
    token: str = field(default_factory=lambda: secrets.token_urlsafe(18))
    rate_hz: float = 10.0


class Watch:
    def __init__(self, o: WatchOptions, clock: Clock | None = None) -> None:
        self.o = o
        self.clock: Clock = clock or MonotonicClock()
        m = o.mission
        self.model = FleetModel(m.origin.geo() if m else None, own_sysid=o.sysid)
        self.tracker = MissionTracker(m) if m and m.leader_id() is not None else None
        self.sep = self._new_separation()
        self.gcs: GcsSource | None = None
        self.swarm: SwarmSource | None = None
        self.player: Player | None = None
        self.desk: ActionDesk | None = None
        self.probe: Probe | None = None
        self.on_frame: Callable[[str], None] = lambda frame: None
        self.frames = 0
        self._applied = 0  # replay: messages folded into the model
        self._reset_trails = self._clear_events = False
        self._sent_seq = 0
        self._task: asyncio.Task[None] | None = None
        self.problems: list[str] = []

    def _new_separation(self) -> Separation:
        s = self.o.mission.safety if self.o.mission else None
        return Separation(s.warning_radius, s.collision_radius) if s else Separation()

    # --- lifecycle -----------------------------------------------------------------------
    async def start(self) -> Watch:
        o = self.o
        if o.replay:
            rec = Recording(o.replay)
            self.player = Player(rec)
            self.problems += rec.problems
        else:
            if o.gcs:
                gcs = self.gcs = await GcsSource(
                    o.gcs, self.model, self.clock, o.sysid, o.heartbeat
                ).start()
                if gcs.link is None:  # start() opens the link or raises
                    raise RuntimeError("watch: the GCS link did not open")
                self.desk = ActionDesk(gcs.link.codec, gcs.send, self._log)
                self.model.ack_listeners.append(self.desk.on_ack)
            if o.swarm:
                self.swarm = await SwarmSource(o.swarm, self.model, self.clock, o.swarm_key).start()
        if self.player is None:
            self.model.t0 = self.clock.now()
        self._task = asyncio.get_running_loop().create_task(self._run())
        return self

    async def close(self) -> None:
        """Stop listening; nothing is sent to any vehicle on the way out."""
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
        for s in (self.gcs, self.swarm):
            if s is not None:
                await s.close()

    def _log(self, t: float, sysid: int, kind: str, text: str, level: str) -> None:
        self.model.event(t, sysid, kind, text, level)

    def now(self) -> float:
        return self.player.t if self.player else self.clock.now()

    # --- the tick --------------------------------------------------------------------------
    async def _run(self) -> None:
        period = 1.0 / self.o.rate_hz
        deadline = last = self.clock.now()
        while True:
            deadline += period
            await self.clock.sleep_until(max(deadline, self.clock.now()))
            now = self.clock.now()
            try:
                self.tick(now - last)
            except Exception:  # a bad frame must not stop the view
                log.exception("watch tick failed")
            last = now

    def tick(self, dt: float) -> None:
        if self.player is not None:
            self._replay_step(dt)
        now = self.now()
        self.model.settle()
        if self.desk is not None:
            self.desk.tick(now)
        if self.probe is not None:
            self._apply_probe(now)
        self.model.check_links(now)
        if self.tracker is not None:
            self.tracker.update(self.model, now)
        ids, pos = self.model.positions()
        self.sep.update(ids, pos, now)
        self.frames += 1
        self.on_frame(json.dumps(self.frame(now), separators=(",", ":")))

    def _replay_step(self, dt: float) -> None:
        p = self.player
        assert p is not None
        rec = p.recording
        p.advance(dt)
        target = rec.index_at(p.t)
        if target < self._applied:  # seek back: fold again from the start
            self.model = FleetModel(self.model.origin, own_sysid=self.o.sysid)
            if self.desk is not None:
                self.model.ack_listeners.append(self.desk.on_ack)
            self.sep = self._new_separation()
            if self.tracker is not None:
                self.tracker.reset()
            self._applied, self._sent_seq = 0, 0
            self._reset_trails = self._clear_events = True
        elif target - self._applied > 2000:
            self._reset_trails = True  # a long jump forward: send trails whole
        for k in range(self._applied, target):
            self.model.on_message(rec.messages[k], rec.times[k])
        self._applied = target

    def _apply_probe(self, now: float) -> None:
        assert self.probe is not None
        for sid, info in self.probe().items():
            v = self.model.vehicles.get(sid)
            if v is None:
                continue
            if "phase" in info:
                self.model.set_phase(v, int(info["phase"]), now)
            v.neighbour_ages = dict(info.get("neighbour_ages", {}))

    # --- output ---------------------------------------------------------------------------
    def trails(self) -> dict[str, list[tuple[float, float, float]]]:
        return {str(k): list(v.trail) for k, v in self.model.vehicles.items()}

    def frame(self, now: float) -> dict[str, Any]:
        m = self.model
        out: dict[str, Any] = {
            "type": "state",
            "t": round(now - m.t0, 2),
            "vehicles": [m.vehicles[k].json(now) for k in sorted(m.vehicles)],
            "sep": self.sep.json(m.t0),
            "events": [e.json(m.t0) for e in m.events_after(self._sent_seq)],
            "acks": {str(k): v for k, v in self.desk.last_ack.items()} if self.desk else {},
        }
        self._sent_seq = m.last_seq
        if self.tracker is not None:
            out["progress"] = self.tracker.progress_json(m)
            out["warnings"] = list(self.tracker.warnings.values())
        if self.player is not None:
            out["replay"] = self.player.json()
        if self._reset_trails:
            out["trails"] = self.trails()
            out["clear_events"] = self._clear_events
            self._reset_trails = self._clear_events = False
        return out

    def hello(self, authorized: bool) -> dict[str, Any]:
        """The first message to a page: static layers, backlog, trails, and its rights."""
        return {
            "type": "hello",
            "authorized": authorized,
            "mode": "replay" if self.player else "live",
            "mission": mission_json(self.o.mission) if self.o.mission else None,
            "events": [e.json(self.model.t0) for e in self.model.events],
            "trails": self.trails(),
            "problems": self.problems,
            "rate_hz": self.o.rate_hz,
            "heartbeat": self.o.heartbeat,
        }

    # --- requests from pages -----------------------------------------------------------------
    def action(self, data: dict[str, Any]) -> dict[str, Any]:
        if self.desk is None:
            raise ValueError("actions need a GCS link (this watch is a replay or swarm-only)")
        known = sorted(s for s, v in self.model.vehicles.items() if v.t_autopilot > float("-inf"))
        req = ActionRequest.parse(data, known)
        sent = self.desk.request(req, known, self.now())
        return {"type": "accepted", "action": req.action, "targets": sent}

    def replay_control(self, data: dict[str, Any]) -> dict[str, Any]:
        if self.player is None:
            raise ValueError("replay controls need --replay")
        self.player.control(data)
        return {"type": "replay", **self.player.json()}
