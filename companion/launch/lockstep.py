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
import heapq
import random
import selectors
import time
from collections.abc import Callable, Coroutine, Iterable
from dataclasses import dataclass, field
from typing import Any, TypeVar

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

from .simulator import backend
from .start_gate import DEFAULT_TIMEOUT_S, StartGate


@dataclass
class LinkFaults:
    """Seeded faults on one vehicle's link, on the lockstep clock (both directions).

    Each datagram is lost with ``loss``, else delayed by ``latency_s`` plus a uniform
    ``[0, jitter_s]`` (released at the first lockstep step at or after its time; order kept
    per release time), and with ``duplicate`` delivered a second time (its own delay). ``freeze`` silences the vehicle's telemetry over ``[start, end)``;
    ``kill_at`` ends the agent there as a crash would: its link goes dead first, so nothing
    it sends afterwards (not even a polite hold) reaches the vehicle.
    """

    loss: float = 0.0
    latency_s: float = 0.0
    jitter_s: float = 0.0
    duplicate: float = 0.0
    seed: int = 0
    freeze: tuple[float, float] | None = None
    kill_at: float | None = None
    dropped: int = 0

    def __post_init__(self) -> None:
        if not 0.0 <= self.loss < 1.0:
            raise ValueError(f"loss must be in [0, 1), got {self.loss}")
        if not 0.0 <= self.duplicate <= 1.0:
            raise ValueError(f"duplicate must be in [0, 1], got {self.duplicate}")
        if self.latency_s < 0 or self.jitter_s < 0:
            raise ValueError("latency_s and jitter_s must be >= 0")
        self._rng = random.Random(self.seed)
        self._count = 0

    def delay(self, now: float) -> float | None:
        """When a datagram sent now arrives, or None when it is lost."""
        if self.loss > 0 and self._rng.random() < self.loss:
            self.dropped += 1
            return None
        extra = self._rng.uniform(0.0, self.jitter_s) if self.jitter_s > 0 else 0.0
        return now + self.latency_s + extra

    def arrivals(self, now: float) -> list[float]:
        """When the copies of a datagram sent now arrive: none (lost), one, or two."""
        first = self.delay(now)
        if first is None:
            return []
        if self.duplicate > 0 and self._rng.random() < self.duplicate:
            extra = self._rng.uniform(0.0, self.jitter_s) if self.jitter_s > 0 else 0.0
            return [first, now + self.latency_s + extra]
        return [first]

    def frozen(self, now: float) -> bool:
        return self.freeze is not None and self.freeze[0] <= now < self.freeze[1]

    def killed(self, now: float) -> bool:
        return self.kill_at is not None and now >= self.kill_at

    def push(self, queue: list, at: float, data: bytes) -> None:
        self._count += 1
        heapq.heappush(queue, (at, self._count, data))


T = TypeVar("T")

LOCKSTEP_EPOCH_S = 1_700_000_000.0  # the mocks' Unix time at t = 0: no wall clock in lockstep


def _lockstep_wall_clock() -> float:
    return LOCKSTEP_EPOCH_S


class LockstepVehicle:
    """A mock PX4 vehicle on the far end of an in-memory link, stepped explicitly."""

    def __init__(
        self,
        mock: Any,
        transport: MemoryTransport,
        clock: ManualClock,
        faults: LinkFaults | None = None,
    ) -> None:
        sim = backend()
        self.mock, self.clock, self._link, self._gcs = mock, clock, sim.ONBOARD_LINK, sim.GCS_LINK
        self.attach(transport, faults)

    def attach(self, transport: MemoryTransport, faults: LinkFaults | None = None) -> None:
        """Put a new link end (with its faults) on this vehicle: the next sortie's agent."""
        self.transport, self.faults = transport, faults
        self._up: list[tuple[float, int, bytes]] = []  # agent -> vehicle, delayed
        self._down: list[tuple[float, int, bytes]] = []  # vehicle -> agent, delayed
        transport.on_receive = self._receive if faults is None else self._receive_faulty
        self.setpoints: list[tuple[float, float, float]] = []
        self.mock.silent = False

    def _receive_faulty(self, data: bytes, addr: Any) -> None:
        f, now = self.faults, self.clock.now()
        if f is None:  # attach() installs this receiver only together with faults
            self._receive(data, addr)
            return
        if f.killed(now):
            return
        for at in f.arrivals(now):
            f.push(self._up, at, data)

    def _release(self, queue: list, deliver) -> None:
        now = self.clock.now()
        while queue and queue[0][0] <= now:
            deliver(heapq.heappop(queue)[2])

    def _receive(self, data: bytes, addr: Any) -> None:
        before = self.mock.offboard_sp
        self.mock.receive(data, self._link, ("memory", 0), self.clock.now())
        sp = self.mock.offboard_sp
        if sp is not None and sp is not before and sp.vel is not None:
            self.setpoints.append(tuple(sp.vel))

    def step(self) -> None:
        step_all([self])

    def _before_physics(self) -> None:
        """Datagrams from the agent due by now; the freeze fault's state."""
        f = self.faults
        if f is not None:
            self._release(self._up, lambda d: self._receive(d, None))
            self.mock.silent = f.frozen(self.clock.now())

    def _after_physics(self) -> None:
        """The vehicle's logic and streams; its datagrams onto the link (or its faults)."""
        now = self.clock.now()
        self.mock.update(now)
        self.mock.drain(self._gcs)  # no GCS listens: its replies and texts are dropped
        f = self.faults
        if f is None:
            for d in self.mock.drain(self._link):
                self.transport.send(d)
            return
        for d in self.mock.drain(self._link):
            for at in f.arrivals(now):
                f.push(self._down, at, d)
        self._release(self._down, self.transport.send)


def step_all(
    sims: list[LockstepVehicle], after: Callable[[int, LockstepVehicle], None] | None = None
) -> None:
    """``MockVehicle.step`` for every vehicle, their physics in one numpy batch (the same
    numbers as one by one); ``after(k, sim)`` right after vehicle k's datagrams are sent."""
    if not sims:
        return
    for s in sims:
        s._before_physics()
    backend().step_physics([s.mock for s in sims], sims[0].clock.now())
    for k, s in enumerate(sims):
        s._after_physics()
        if after is not None:
            after(k, s)


@dataclass
class LockstepReport:
    results: list[AgentResult]
    times: np.ndarray
    positions: np.ndarray  # (T, N, 3) mission-frame NED, true (mock) positions
    setpoints: dict[int, list[tuple[float, float, float]]] = field(default_factory=dict)
    rejections: dict[int, Rejections] = field(default_factory=dict)  # link + own telemetry
    unfinished: list[int] = field(default_factory=list)  # still flying at max_time_s


class LockstepFleet:
    """The mission's mock vehicles and the ManualClock that steps them, kept across sorties."""

    def __init__(
        self,
        mission: Mission,
        *,
        params: dict[str, Any] | None = None,
        seed: int = 0,
        gps_noise_m: float = 0.0,  # every mock's GPS noise, m
    ) -> None:
        sim = backend()
        MockVehicle, VehicleConfig = sim.MockVehicle, sim.VehicleConfig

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
                wall_clock=_lockstep_wall_clock,
                gcs_streams=False,  # no GCS in lockstep: nothing would read them
            )
            mock = MockVehicle(cfg, 0.0)
            mock.gps_noise_std = gps_noise_m
            _, theirs = MemoryTransport.pair(f"lockstep{vid}")
            self.sims[vid] = LockstepVehicle(mock, theirs, self.clock)

    def mock(self, vid: int) -> Any:
        return self.sims[vid].mock

    async def run_for(self, seconds: float, dt: float = 0.02) -> None:
        """Step the vehicles with no agent connected (they land, disarm, sit)."""
        end = self.clock.now() + seconds
        while self.clock.now() < end:
            step_all(list(self.sims.values()))
            await self.clock.advance(dt)


STOP_GRACE_S = 10.0  # lockstep s a cancelled agent gets to stop its vehicle (command + ACK)


async def _wind_down(tasks: list, sims: list[LockstepVehicle], clock: ManualClock, dt: float):
    """Keep the lockstep turning while cancelled agents stop politely: an agent's hold command
    waits for its ACK on this clock, which would otherwise never move again (a deadlock when
    ``max_time_s`` ends a flight with agents still running). Past the grace, cancel again."""
    end = clock.now() + STOP_GRACE_S
    while not all(t.done() for t in tasks) and clock.now() < end:
        step_all(sims)
        for _ in range(4):
            await asyncio.sleep(0)
        await clock.advance(dt)
    for t in tasks:
        if not t.done():
            t.cancel()


async def fly_lockstep(
    mission: Mission,
    *,
    dt: float = 0.02,
    max_time_s: float = 300.0,
    failsafe: FailsafeConfig | None = None,
    link_faults: dict[int, LinkFaults] | None = None,  # vehicle id -> faults on its link
    gps_noise_m: float = 0.0,  # every mock's GPS noise, m
    upload: bool = True,
    params: dict[str, Any] | None = None,
    seed: int = 0,
    fleet: LockstepFleet | None = None,
    ready_timeout_s: float = 30.0,
    safety_filter: bool | None = None,
    inject: Callable[[int, float], Iterable[bytes]] | None = None,
    raw_hook: RawHook | None = None,
    start_timeout_s: float = DEFAULT_TIMEOUT_S,
    wind: Callable[[float], np.ndarray] | None = None,
    stalls: dict[int, float] | None = None,
) -> LockstepReport:
    """Fly every mission vehicle with its own agent against lockstep mock vehicles (those of
    ``fleet`` when given: a next sortie on the same vehicles, with new agents; ``max_time_s``
    counts from now). ``link_faults`` are this sortie's; kill times are on the fleet clock.
    ``safety_filter`` False turns the separation filter off (None: the mission's setting).
    ``inject(vid, now)``: extra datagrams delivered to agent ``vid`` each tick from its
    autopilot's side of the link (forgeries, fuzzing); ``raw_hook``: every packet in and out
    of every agent's link (``MavLink.add_raw_hook``). ``start_timeout_s``: the start gate
    opens this long after the first agent arrived even if a member never did (StartGate).
    ``wind(t)``: the air's NED velocity (m/s) every mock flies in; ``stalls``: vehicle id ->
    fleet-clock time from which that vehicle hovers where it is, deaf to its agent (a stuck
    controller; its telemetry and swarm state go on)."""
    if fleet is not None and (params is not None or seed != 0 or gps_noise_m != 0.0):
        raise ValueError(
            "fly_lockstep: params, seed and gps_noise_m belong to the LockstepFleet given"
        )
    if fleet is not None and set(fleet.ids) != set(mission.ids):
        raise ValueError(f"fly_lockstep: fleet has vehicles {fleet.ids}, mission {mission.ids}")
    fleet = fleet or LockstepFleet(mission, params=params, seed=seed, gps_noise_m=gps_noise_m)
    clock = fleet.clock
    t_end = clock.now() + max_time_s
    for vid, at in (stalls or {}).items():
        fleet.mock(vid).state.stall_at = at
    ids = sorted(mission.ids)
    swarms = LocalSwarm.group(ids, clock)
    sims: list[LockstepVehicle] = []
    links: list[MavLink] = []
    agents: list[Agent] = []
    for vid in ids:
        ours, theirs = MemoryTransport.pair(f"lockstep{vid}")
        sim = fleet.sims[vid]
        sim.attach(theirs, (link_faults or {}).get(vid))
        sims.append(sim)
        await theirs.open()
        link = await MavLink(ours, sysid=vid, clock=clock).start()
        if raw_hook is not None:
            link.add_raw_hook(raw_hook)
        links.append(link)
        acfg = AgentConfig(
            vehicle_id=vid,
            upload=upload,
            failsafe=failsafe or FailsafeConfig(),
            ready_timeout_s=ready_timeout_s,
            safety_filter=safety_filter,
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
    gate = StartGate(ids, clock, start_timeout_s)
    for a in agents:
        a.start_gate = gate.waiter(a.vid)

    async def run(a: Agent) -> AgentResult:
        try:
            return await a.run()
        finally:  # ended, failed or killed: it no longer holds the others at the gate
            gate.withdraw(a.vid)

    tasks = [asyncio.ensure_future(run(a)) for a in agents]
    kills = (
        {
            k: f.kill_at
            for k, f in enumerate(link_faults.get(a.vid) for a in agents)
            if f and f.kill_at
        }
        if link_faults
        else {}
    )
    times: list[float] = []
    pos: list[np.ndarray] = []

    def injected(k: int, s: LockstepVehicle) -> None:
        for d in inject(ids[k], clock.now()) if inject is not None else ():
            s.transport.send(d)

    try:
        while not all(t.done() for t in tasks) and clock.now() < t_end:
            for k, at in list(kills.items()):
                if clock.now() >= at:
                    tasks[k].cancel()
                    del kills[k]
            if wind is not None:
                w = wind(clock.now())
                for sv in sims:
                    sv.mock.state.wind = (float(w[0]), float(w[1]), float(w[2]))
            step_all(sims, injected)
            for _ in range(4):  # deliver (call_soon) and let the agents react
                await asyncio.sleep(0)
            times.append(clock.now())
            pos.append(np.array([s.mock.position_ned for s in sims], dtype=float))
            await clock.advance(dt)
    finally:
        for t in tasks:
            if not t.done():
                t.cancel()
        await _wind_down(tasks, sims, clock, dt)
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


class _NoIoSelector(selectors.SelectSelector):
    """The selector of a lockstep event loop: nothing in lockstep does I/O (memory transports,
    a ManualClock), so polling the loop's self-pipe each turn is a wasted system call (3 % of
    an agent campaign's CPU). Registrations are kept; a wait for a real timer (none in
    lockstep) sleeps it out in 1 ms slices."""

    def select(self, timeout: float | None = None) -> list:
        wait = 0.001 if timeout is None else min(timeout, 0.001)
        if wait > 0:
            time.sleep(wait)
        return []


def run_lockstep(coro: Coroutine[Any, Any, T]) -> T:
    """``asyncio.run`` for a lockstep flight (``fly_lockstep`` and the like), on a loop with
    no I/O polling. Anything that needs real sockets or threads' wake-ups belongs on
    ``asyncio.run`` instead."""
    with asyncio.Runner(loop_factory=lambda: asyncio.SelectorEventLoop(_NoIoSelector())) as r:
        return r.run(coro)


def _refused(agent: Agent, link: MavLink) -> Rejections:
    r = Rejections()
    r.merge(link.rejections)
    r.merge(agent.own_gate.rejections)
    return r
