"""The agent, unchanged, in deterministic lockstep: mock vehicles over in-memory links.

Each ``sitl_mock`` vehicle sits on the far end of a ``MemoryTransport`` pair and is stepped
(``MockVehicle.step``) by the same ``ManualClock`` the agents wait on, so no socket and no
wall clock is involved: the same mission and seed give the same setpoints, bit for bit, and
a minute of flight runs in seconds. Used by the tests to prove the agent is clock- and
transport-agnostic, and usable for quick what-ifs.

    report = await fly_lockstep(mission)      # -> LockstepReport (results, positions, setpoints)
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from companion.agent.agent import Agent, AgentConfig, AgentResult
from companion.agent.swarm import LocalSwarm
from companion.clock import ManualClock
from companion.link.mavlink_link import MavLink, RawHook
from companion.link.rejections import Rejections
from companion.link.transports import MemoryTransport
from companion.mission.schema import Mission
from companion.safety.failsafe import FailsafeConfig
from companion.vehicle.vehicle import Vehicle


class LockstepVehicle:
    """A mock PX4 vehicle on the far end of an in-memory link, stepped explicitly."""

    def __init__(self, mock: Any, transport: MemoryTransport, clock: ManualClock) -> None:
        from sitl_mock.vehicle import ONBOARD_LINK

        self.mock, self.transport, self.clock, self._link = mock, transport, clock, ONBOARD_LINK
        transport.on_receive = self._receive
        self.setpoints: list[tuple[float, float, float]] = []

    def _receive(self, data: bytes, addr: Any) -> None:
        before = self.mock.offboard_sp
        self.mock.receive(data, self._link, ("memory", 0), self.clock.now())
        sp = self.mock.offboard_sp
        if sp is not None and sp is not before and sp.vel is not None:
            self.setpoints.append(tuple(sp.vel))

    def step(self) -> None:
        self.mock.step(self.clock.now())
        for d in self.mock.drain(self._link):
            self.transport.send(d)


@dataclass
class LockstepReport:
    results: list[AgentResult]
    times: np.ndarray
    positions: np.ndarray  # (T, N, 3) mission-frame NED, true (mock) positions
    setpoints: dict[int, list[tuple[float, float, float]]] = field(default_factory=dict)
    rejections: dict[int, Rejections] = field(default_factory=dict)  # link + own telemetry
    unfinished: list[int] = field(default_factory=list)  # still flying at max_time_s


STOP_GRACE_S = 30.0  # simulated seconds a cancelled agent gets to stop its vehicle


async def fly_lockstep(
    mission: Mission,
    *,
    dt: float = 0.02,
    max_time_s: float = 300.0,
    failsafe: FailsafeConfig | None = None,
    upload: bool = True,
    params: dict[str, Any] | None = None,
    seed: int = 0,
    inject: Callable[[int, float], Iterable[bytes]] | None = None,
    raw_hook: RawHook | None = None,
) -> LockstepReport:
    """Fly every mission vehicle with its own agent against lockstep mock vehicles.

    ``inject(vid, now)``: extra datagrams delivered to agent ``vid`` each tick from its
    autopilot's side of the link (faults, forgeries, fuzzing); ``raw_hook``: every packet
    in and out of every agent's link (``MavLink.add_raw_hook``)."""
    from sitl_mock.vehicle import MockVehicle, VehicleConfig

    clock = ManualClock(0.0)
    ids = sorted(mission.ids)
    origin = mission.origin.geo()
    swarms = LocalSwarm.group(ids, clock)
    sims: list[LockstepVehicle] = []
    links: list[MavLink] = []
    agents: list[Agent] = []
    starts = mission.start_ned()
    for vid in ids:
        n, e, d = (float(c) for c in starts[mission.ids.index(vid)])
        cfg = VehicleConfig(
            sysid=vid,
            frame_origin=origin,
            start_ned=(n, e, min(d, 0.0)),
            params=dict(params or {}),
            seed=seed * 1000 + vid,
        )
        ours, theirs = MemoryTransport.pair(f"lockstep{vid}")
        sims.append(LockstepVehicle(MockVehicle(cfg, clock.now()), theirs, clock))
        await theirs.open()
        link = await MavLink(ours, sysid=vid, clock=clock).start()
        if raw_hook is not None:
            link.add_raw_hook(raw_hook)
        links.append(link)
        acfg = AgentConfig(vehicle_id=vid, upload=upload, failsafe=failsafe or FailsafeConfig())
        agents.append(
            Agent(
                mission,
                Vehicle(link, vid, clock=clock),
                config=acfg,
                swarm=swarms[vid],
                clock=clock,
            )
        )
    arrived: set[int] = set()
    go = asyncio.Event()

    def gate_for(vid: int):
        async def gate() -> None:  # start the formation together (finished agents count)
            arrived.add(vid)
            finished = {a.vid for a in agents if a.result is not None}
            if arrived | finished >= set(ids):
                go.set()
            await go.wait()

        return gate

    for a in agents:
        a.start_gate = gate_for(a.vid)
    tasks = [asyncio.ensure_future(a.run()) for a in agents]
    times: list[float] = []
    pos: list[np.ndarray] = []

    async def tick(injecting: bool) -> None:
        for vid, s in zip(ids, sims, strict=True):
            s.step()
            for d in inject(vid, clock.now()) if injecting and inject is not None else ():
                s.transport.send(d)
        for _ in range(4):  # deliver (call_soon) and let the agents react
            await asyncio.sleep(0)
        await clock.advance(dt)

    try:
        while not all(t.done() for t in tasks) and clock.now() < max_time_s:
            times.append(clock.now())
            pos.append(np.array([s.mock.position_ned for s in sims], dtype=float))
            await tick(True)
    finally:
        for t in tasks:
            if not t.done():
                t.cancel()
        # A cancelled agent still commands hold or land and waits for the ACK on this clock:
        # keep the vehicles and the clock going until it is done (it hung here before).
        end = clock.now() + STOP_GRACE_S
        while not all(t.done() for t in tasks) and clock.now() < end:
            await tick(False)
        for t in tasks:
            if not t.done():
                t.cancel()
        outs = await asyncio.gather(*tasks, return_exceptions=True)
        for a in agents:
            a.vehicle.close()
        for link in links:
            await link.close()
    crashed = [r for r in outs if isinstance(r, Exception)]
    if crashed:  # an agent that raised is a bug to see, never a missing row
        raise crashed[0]
    return LockstepReport(
        results=[r for r in outs if isinstance(r, AgentResult)],
        unfinished=[
            vid for vid, r in zip(ids, outs, strict=True) if not isinstance(r, AgentResult)
        ],
        times=np.array(times),
        positions=np.array(pos),
        setpoints={a.vid: s.setpoints for a, s in zip(agents, sims, strict=True)},
        rejections={a.vid: _refused(a, link) for a, link in zip(agents, links, strict=True)},
    )


def _refused(agent: Agent, link: MavLink) -> Rejections:
    r = Rejections()
    r.merge(link.rejections)
    r.merge(agent.own_gate.rejections)
    return r
