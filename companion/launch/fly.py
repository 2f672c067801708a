"""``companion fly``: one agent per mission vehicle in one process, against the fleet.

By default the local mock fleet (``sitl_mock.fleet.MockFleet``) is started in-process with
each vehicle at its mission start position; with ``start_fleet=False`` the agents connect to
whatever listens (real PX4 SITL instances on 14540+i). The agents share state over the UDP
swarm bus. A recorder samples every vehicle's own telemetry (GLOBAL_POSITION_INT in the
mission frame) and the metrics are computed with ``companion.sim.metrics.compute_metrics``,
so the report has the same keys as ``companion simulate``.

The swarm bus is signed: with ``swarm_key`` (or the mission's ``swarm.key_file``) that key,
otherwise a fresh random key made for this run in a private temporary folder (deleted after).
The report's ``rejected`` block counts every frame and report refused on each agent's swarm
bus, vehicle link and own-telemetry gate.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from companion.agent.agent import Agent, AgentConfig, AgentResult, Phase
from companion.agent.options import swarm_key_path
from companion.agent.swarm import LocalSwarm, SwarmBus
from companion.clock import MonotonicClock
from companion.link.mavlink_link import MavLink
from companion.link.rejections import Rejections
from companion.link.signing import Signing, make_key_file
from companion.mission.loader import load_mission
from companion.mission.schema import Mission
from companion.safety.failsafe import FailsafeConfig
from companion.safety.plausibility import PlausibilityGate
from companion.vehicle.vehicle import Vehicle

from .simulator import backend
from .start_gate import StartGate

log = logging.getLogger(__name__)


@dataclass
class FlyOptions:
    connect_base: int = 14540
    start_fleet: bool = True
    fleet_bind_base: int = 14580
    gcs_bind_base: int = 18570
    gcs_peer_port: int = 14550
    swarm_base: int = 15540
    swarm: str = "udp"  # "udp" (the MAVLink swarm bus) or "local" (in-process, for benches)
    rate_hz: float | None = None
    log_dir: Path | None = None
    record_hz: float = 10.0
    fleet_params: dict[str, Any] = field(default_factory=dict)
    faults: Any = None  # sitl_mock.faults.FaultConfig or {index: FaultConfig}
    failsafe: FailsafeConfig = field(default_factory=FailsafeConfig)
    upload: bool = True
    ready_timeout_s: float = 30.0  # health wait, then PX4 accepting the arm (each)
    duration_s: float | None = None
    law: str | None = None
    law_params: dict[str, Any] | None = None
    seed: int | None = 0
    swarm_key: Path | None = None  # None: the mission's swarm.key_file, else a key per run
    sign: bool = True  # False: an open swarm bus (comparisons, tests of the open bus)
    swarm_extra_peers: list[tuple[str, int]] = field(default_factory=list)  # e.g. companion watch
    on_agents: Any = None  # called with the agents once built (companion watch's probe)
    streams: str = "lean"  # telemetry streams asked of PX4 (companion.vehicle.streams)
    safety_filter: bool | None = None  # None: the mission's safety.filter.enabled


@dataclass
class FlyReport:
    mission: Mission
    results: list[AgentResult]
    metrics: dict[str, Any]
    times: np.ndarray
    positions: np.ndarray
    rejected: dict[str, Any] = field(default_factory=dict)
    setpoint_times: dict[int, list[float]] = field(default_factory=dict)  # per vehicle, clock s

    def summary(self) -> dict[str, Any]:
        out = {k: v for k, v in self.metrics.items() if not isinstance(v, np.ndarray)}
        out["mission"] = self.mission.name
        out["agents"] = {
            str(r.vehicle_id): {
                "outcome": r.outcome,
                "reason": r.reason,
                "ticks": r.ticks,
                "overruns": r.overruns,
                "clips": r.clips,
                "landed": r.landed,
                "max_altitude_m": round(r.max_altitude_m, 2),
                "formation_changes": [[round(t, 2), shape] for t, shape in r.changes],
                "filter_interventions": r.filter_interventions,
                "filter_infeasible": r.filter_infeasible,
            }
            for r in self.results
        }
        out["rejected"] = self.rejected
        return out


def _rejected(signed: bool, agents: list[Agent], links: list[MavLink], swarms: list[Any]) -> dict:
    """Refusal counters per agent and in total, by link (JSON-ready)."""
    per: dict[str, Any] = {}
    tot = {"swarm": Rejections(), "vehicle_link": Rejections(), "own_telemetry": Rejections()}
    for a, link, sw in zip(agents, links, swarms, strict=True):
        parts = {
            "swarm": sw.rejections if isinstance(sw, SwarmBus) else Rejections(),
            "vehicle_link": link.rejections,
            "own_telemetry": a.own_gate.rejections,
        }
        for k, r in parts.items():
            tot[k].merge(r)
        per[str(a.vid)] = {k: r.summary() for k, r in parts.items()}
    return {"swarm_signed": signed, **{k: r.summary() for k, r in tot.items()}, "agents": per}


class Recorder:
    """Samples every vehicle's telemetry at a fixed rate (mission frame)."""

    def __init__(self, agents: list[Agent], rate_hz: float) -> None:
        self.agents, self.period = agents, 1.0 / rate_hz
        self.t: list[float] = []
        self.pos: list[np.ndarray] = []
        self.vel: list[np.ndarray] = []
        self.slot: list[np.ndarray] = []
        self.mask: list[np.ndarray] = []

    async def run(self) -> None:
        clock = self.agents[0].clock
        t0 = clock.now()
        deadline = t0
        while True:
            rows = [a.own_state() for a in self.agents]
            p = np.array([r[0] for r in rows])
            if np.all(np.isfinite(p)):
                self.t.append(clock.now() - t0)
                self.pos.append(p)
                self.vel.append(np.nan_to_num(np.array([r[1] for r in rows])))
                in_form = np.array(
                    [
                        a.phase == Phase.FORMATION and np.all(np.isfinite(a.last_slot))
                        for a in self.agents
                    ]
                )
                slots = np.array(
                    [
                        a.last_slot if f else r[0]
                        for a, f, r in zip(self.agents, in_form, rows, strict=True)
                    ]
                )
                lead = np.array([a.leader_id == a.vid for a in self.agents])
                self.slot.append(slots)
                self.mask.append(in_form & ~lead)
            deadline += self.period
            await clock.sleep_until(max(deadline, clock.now()))


def _check_ids(mission: Mission) -> None:
    ids = mission.ids
    if sorted(ids) != list(range(1, len(ids) + 1)):
        raise ValueError(
            f"mission {mission.name!r}: the mock fleet numbers vehicles 1..N; ids are {ids}"
        )


async def fly(mission: Mission | str | Path, options: FlyOptions | None = None) -> FlyReport:
    """Fly a whole mission; returns the agents' results and the metrics."""
    o = options or FlyOptions()
    mission_path = None
    if not isinstance(mission, Mission):
        mission_path = Path(mission)
        mission = load_mission(mission)
    vehicles_sorted = sorted(mission.vehicles, key=lambda v: v.id)
    ids = [v.id for v in vehicles_sorted]
    clock = MonotonicClock()
    fleet = None
    key_dir: str | None = None
    key_path = swarm_key_path(o.swarm_key, mission, mission_path)
    if key_path is None and o.swarm == "udp" and o.sign:
        key_dir = tempfile.mkdtemp(prefix="companion-fly-key-")
        key_path = make_key_file(Path(key_dir) / "swarm.key")
    sign_key = key_path if o.swarm == "udp" and o.sign else None
    signed = sign_key is not None
    if o.start_fleet:
        _check_ids(mission)
        sim = backend()
        FleetConfig, MockFleet = sim.FleetConfig, sim.MockFleet

        starts = [tuple(float(c) for c in mission.start_ned()[mission.ids.index(i)]) for i in ids]
        starts = [(n, e, min(d, 0.0)) for n, e, d in starts]  # the mock starts on the ground
        fleet = MockFleet(
            FleetConfig(
                vehicles=len(ids),
                offboard_bind_base=o.fleet_bind_base,
                offboard_peer_base=o.connect_base,
                gcs_bind_base=o.gcs_bind_base,
                gcs_peer_port=o.gcs_peer_port,
                home=mission.origin.geo(),
                start_positions=starts,
                params=o.fleet_params,
                faults=o.faults,
                seed=o.seed,
            )
        )
        await fleet.start()
    links: list[MavLink] = []
    swarms: list[Any] = []
    agents: list[Agent] = []
    rec_task: asyncio.Task[None] | None = None
    rejected: dict[str, Any] = {}
    try:
        gate = StartGate(ids, clock)
        local = LocalSwarm.group(ids, clock) if o.swarm == "local" else None
        for k, vid in enumerate(ids):
            if fleet is None:
                url = f"udpin://0.0.0.0:{o.connect_base + vid - 1}"
            else:
                url = f"udpin://127.0.0.1:{o.connect_base + vid - 1}"
            link = await MavLink(url, sysid=vid, clock=clock).start()
            links.append(link)
            if local is not None:
                swarm: Any = local[vid]
            else:
                pins = {i: ("127.0.0.1", o.swarm_base + j) for j, i in enumerate(ids) if i != vid}
                signing = Signing.from_key_file(sign_key, sysid=vid) if sign_key else None
                peers = list(pins.values()) + o.swarm_extra_peers
                swarm = await SwarmBus(
                    vid,
                    mission.origin.geo(),
                    port=o.swarm_base + k,
                    host="127.0.0.1",
                    peers=peers,
                    clock=clock,
                    stale_after_s=mission.safety.neighbour_timeout,
                    roster=ids,
                    signing=signing,
                    gate=PlausibilityGate.for_mission(mission, vid),
                    pinned=pins,
                ).start()
            swarms.append(swarm)
            cfg = AgentConfig(
                vehicle_id=vid,
                rate_hz=o.rate_hz,
                failsafe=o.failsafe,
                upload=o.upload,
                ready_timeout_s=o.ready_timeout_s,
                log_dir=o.log_dir,
                duration_s=o.duration_s,
                law=o.law,
                law_params=o.law_params,
                streams=o.streams,
                phase_offset_s=k / len(ids) / (o.rate_hz or mission.guidance.rate_hz),
                safety_filter=o.safety_filter,
            )
            agents.append(
                Agent(
                    mission,
                    Vehicle(link, vid),
                    config=cfg,
                    swarm=swarm,
                    clock=clock,
                    start_gate=gate.waiter(vid),
                )
            )
        if o.on_agents is not None:
            o.on_agents(agents)
        rec = Recorder(agents, o.record_hz)
        rec_task = asyncio.get_running_loop().create_task(rec.run())

        async def one(a: Agent) -> AgentResult:
            try:
                return await a.run()
            finally:
                gate.withdraw(a.vid)

        results = await asyncio.gather(*(one(a) for a in agents))
        rejected = _rejected(signed, agents, links, swarms)
    finally:
        if rec_task is not None:
            rec_task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await rec_task
        for a in agents:
            a.vehicle.close()
        for s in swarms:
            await s.close()
        for link in links:
            await link.close()
        if fleet is not None:
            await fleet.stop()
        if key_dir is not None:
            shutil.rmtree(key_dir, ignore_errors=True)
    report = _report(mission, list(results), rec, ids)
    report.rejected = rejected
    report.setpoint_times = {a.vid: list(a.setpoint_times) for a in agents}
    return report


def _report(
    mission: Mission, results: list[AgentResult], rec: Recorder, ids: list[int]
) -> FlyReport:
    from companion.sim.metrics import compute_metrics

    if len(rec.t) < 2:
        metrics: dict[str, Any] = {"duration_s": 0.0, "min_separation_m": None, "collisions": 0}
        return FlyReport(mission, results, metrics, np.array(rec.t), np.zeros((0, len(ids), 3)))
    t = np.array(rec.t)
    keep = np.concatenate([[True], np.diff(t) > 0])
    t = t[keep]
    pos = np.array(rec.pos)[keep]
    vel = np.array(rec.vel)[keep]
    slot = np.array(rec.slot)[keep]
    mask = np.array(rec.mask)[keep]
    metrics = compute_metrics(t, pos, vel, ids, mission, slot, mask=mask)
    for k in list(metrics):
        if isinstance(metrics[k], np.ndarray):
            metrics.pop(k)
    if math.isfinite(t[-1]):
        metrics["duration_s"] = float(t[-1] - t[0])
    return FlyReport(mission, results, metrics, t, pos)
