"""The agent, unchanged, in deterministic lockstep: mock vehicles over in-memory links.

Each ``sitl_mock`` vehicle sits on the far end of a ``MemoryTransport`` pair and is stepped
(``MockVehicle.step``) by the same ``ManualClock`` the agents wait on, so no socket and no
wall clock is involved: the same mission and seed give the same setpoints, bit for bit, and
a minute of flight runs in seconds. Used by the tests to prove the agent is clock- and
transport-agnostic, and usable for quick what-ifs.

    report = await fly_lockstep(mission)      # -> LockstepReport (results, positions, setpoints)

Sorties: a ``LockstepFleet`` keeps the mock vehicles and their clock, so the same vehicles fly
again (``fly_lockstep(mission, fleet=fleet)``) with new agents on new links, as after a
landing or an agent restart on a real vehicle.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from companion.agent.agent import Agent, AgentConfig, AgentResult
from companion.agent.swarm import LocalSwarm
from companion.clock import ManualClock
from companion.link.mavlink_link import MavLink
from companion.link.transports import MemoryTransport
from companion.mission.schema import Mission
from companion.safety.failsafe import FailsafeConfig
from companion.vehicle.vehicle import Vehicle


class LockstepVehicle:
    """A mock PX4 vehicle on the far end of an in-memory link, stepped explicitly."""

    def __init__(self, mock: Any, transport: MemoryTransport, clock: ManualClock) -> None:
        from sitl_mock.vehicle import ONBOARD_LINK

        self.mock, self.clock, self._link = mock, clock, ONBOARD_LINK
        self.setpoints: list[tuple[float, float, float]] = []
        self.attach(transport)

    def attach(self, transport: MemoryTransport) -> None:
        """Put a new link end on this vehicle (the next sortie's agent)."""
        self.transport = transport
        transport.on_receive = self._receive
        self.setpoints = []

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


class LockstepFleet:
    """The mission's mock vehicles and the ManualClock that steps them, kept across sorties."""

    def __init__(
        self, mission: Mission, *, params: dict[str, Any] | None = None, seed: int = 0
    ) -> None:
        from sitl_mock.vehicle import MockVehicle, VehicleConfig

        self.clock = ManualClock(0.0)
        self.ids = sorted(mission.ids)
        origin = mission.origin.geo()
        starts = mission.start_ned()
        self.sims: dict[int, LockstepVehicle] = {}
        for vid in self.ids:
            n, e, d = (float(c) for c in starts[mission.ids.index(vid)])
            cfg = VehicleConfig(
                sysid=vid,
                frame_origin=origin,
                start_ned=(n, e, min(d, 0.0)),
                params=dict(params or {}),
                seed=seed * 1000 + vid,
            )
            _, theirs = MemoryTransport.pair(f"lockstep{vid}")
            self.sims[vid] = LockstepVehicle(MockVehicle(cfg, 0.0), theirs, self.clock)

    def mock(self, vid: int) -> Any:
        return self.sims[vid].mock

    async def run_for(self, seconds: float, dt: float = 0.02) -> None:
        """Step the vehicles with no agent connected (they land, disarm, sit)."""
        end = self.clock.now() + seconds
        while self.clock.now() < end:
            for s in self.sims.values():
                s.step()
            await self.clock.advance(dt)


async def fly_lockstep(
    mission: Mission,
    *,
    dt: float = 0.02,
    max_time_s: float = 300.0,
    failsafe: FailsafeConfig | None = None,
    upload: bool = True,
    params: dict[str, Any] | None = None,
    seed: int = 0,
    fleet: LockstepFleet | None = None,
    ready_timeout_s: float = 30.0,
) -> LockstepReport:
    """Fly every mission vehicle with its own agent against lockstep mock vehicles (those of
    ``fleet`` when given: a next sortie on the same vehicles, with new agents)."""
    if fleet is not None and (params is not None or seed != 0):
        raise ValueError("fly_lockstep: params and seed belong to the LockstepFleet given")
    if fleet is not None and set(fleet.ids) != set(mission.ids):
        raise ValueError(f"fly_lockstep: fleet has vehicles {fleet.ids}, mission {mission.ids}")
    fleet = fleet or LockstepFleet(mission, params=params, seed=seed)
    clock = fleet.clock
    t_end = clock.now() + max_time_s
    ids = sorted(mission.ids)
    swarms = LocalSwarm.group(ids, clock)
    sims: list[LockstepVehicle] = []
    links: list[MavLink] = []
    agents: list[Agent] = []
    for vid in ids:
        ours, theirs = MemoryTransport.pair(f"lockstep{vid}")
        sims.append(fleet.sims[vid])
        fleet.sims[vid].attach(theirs)
        await theirs.open()
        link = await MavLink(ours, sysid=vid, clock=clock).start()
        links.append(link)
        acfg = AgentConfig(
            vehicle_id=vid,
            upload=upload,
            failsafe=failsafe or FailsafeConfig(),
            ready_timeout_s=ready_timeout_s,
        )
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
    try:
        while not all(t.done() for t in tasks) and clock.now() < t_end:
            for s in sims:
                s.step()
            for _ in range(4):  # deliver (call_soon) and let the agents react
                await asyncio.sleep(0)
            times.append(clock.now())
            pos.append(np.array([s.mock.position_ned for s in sims], dtype=float))
            await clock.advance(dt)
    finally:
        for t in tasks:
            if not t.done():
                t.cancel()
        results = await asyncio.gather(*tasks, return_exceptions=True)
        for a in agents:
            a.vehicle.close()
        for link in links:
            await link.close()
    return LockstepReport(
        results=[r for r in results if isinstance(r, AgentResult)],
        times=np.array(times),
        positions=np.array(pos),
        setpoints={a.vid: s.setpoints for a, s in zip(agents, sims, strict=True)},
    )
