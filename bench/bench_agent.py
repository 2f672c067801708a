"""Companion agent costs: per-tick cost, telemetry-to-setpoint latency, setpoint jitter, capacity.

1. Per-tick cost of the agent loop (own state + neighbours -> MissionRuntime -> VVF law ->
   SetpointLimits -> packed SET_POSITION_TARGET_LOCAL_NED) with 10 and 100 neighbours, as a
   share of the 50 ms period at 20 Hz (target: <= 1 % with 10 neighbours).
2. Telemetry-to-setpoint latency on loopback UDP: a separate process plays the autopilot and
   sends GLOBAL_POSITION_INT; (a) event-driven: the agent ticks on each one and the peer
   measures the round trip to the setpoint; (b) clocked at 20 Hz against a 50 Hz stream: the
   age of the telemetry each setpoint was computed from.
3. Setpoint-interval jitter with 10 and 100 agents in one process (real UDP out, in-process
   neighbour table), p50 / p99.9 / max gap (target: max gap < 250 ms at 100 agents).
4. How many agents one process sustains at 20 Hz (every agent >= 95 % of its ticks, max gap
   < 2 periods).

The machine is shared and noisy (2 cores): read ratios and orders of magnitude.
"""

from __future__ import annotations

import asyncio
import math
import os
import platform
import socket
import subprocess
import sys
import textwrap
import time

import numpy as np

from companion.agent.agent import Agent, AgentConfig, Phase
from companion.agent.swarm import LocalSwarm, SwarmState
from companion.clock import ManualClock, MonotonicClock
from companion.link.loop import uvloop_available
from companion.link.mavlink_link import MavLink
from companion.link.transports import MemoryTransport
from companion.mission.schema import Mission, Vehicle
from companion.safety.failsafe import FailsafeConfig
from companion.vehicle.modes import FlightMode
from companion.vehicle.vehicle import Vehicle as MavVehicle

SPACING = 6.0


def bench_mission(n: int) -> Mission:
    """Leader 1 + followers on a grid behind it, flying north for a long time (VVF)."""
    cols = math.ceil(math.sqrt(n))
    vehicles = []
    for i in range(n):
        r, c = divmod(i, cols)
        vehicles.append(
            {"id": i + 1, "start": (-r * SPACING, (c - (cols - 1) / 2) * SPACING, 10.0)}
        )
    vehicles[0]["role"] = "leader"
    return Mission.model_validate(
        {
            "name": f"bench_agent_{n}",
            "vehicles": [Vehicle.model_validate(v) for v in vehicles],
            "formation": {"leader": 1, "shape": "grid", "spacing": SPACING},
            "route": {"speed": 3.0, "waypoints": [{"pos": [5000, 0, 10]}]},
            "guidance": {
                "law": "vvf",
                "rate_hz": 20.0,
                "params": {"r_max": 5.0, "b1": 2.0, "b2": 2.0, "s1": 10.0, "sm": 30.0},
            },
            "safety": {"collision_radius": 1.0, "warning_radius": 2.0, "min_separation": 4.0},
            "duration": 1e6,
        }
    )


def _set_telemetry(v: MavVehicle, origin, ned, now: float) -> None:
    t = v.telemetry
    lat, lon, alt = origin.to_geodetic(np.asarray(ned, dtype=float))
    t.lat_deg, t.lon_deg, t.alt_amsl_m = float(lat), float(lon), float(alt)
    t.t_global = t.t_local = now
    t.velocity_ned = (0.0, 0.0, 0.0)
    t.flight_mode, t.armed = FlightMode.OFFBOARD, True


def _agent(mission: Mission, vid: int, link: MavLink, swarm, clock, offset: float = 0.0) -> Agent:
    v = MavVehicle(link, vid, clock=clock)
    fs = FailsafeConfig(telemetry_stale_s=1.0)
    cfg = AgentConfig(vehicle_id=vid, failsafe=fs, phase_offset_s=offset)
    a = Agent(mission, v, config=cfg, swarm=swarm, clock=clock)
    a.phase = Phase.FORMATION
    return a


# --- 1. per-tick cost ------------------------------------------------------------------------
async def tick_cost(neighbours: int, ticks: int = 1500) -> dict[str, float]:
    mission = bench_mission(neighbours + 1)
    clock = ManualClock(10.0)
    ids = mission.ids
    swarms = LocalSwarm.group(ids, clock)
    ta, _tb = MemoryTransport.pair()  # the far end never reads: only the packing cost counts
    link = await MavLink(ta, sysid=2, clock=clock, heartbeat_hz=0).start()
    agent = _agent(mission, 2, link, swarms[2], clock)
    origin = mission.origin.geo()
    starts = mission.start_ned()
    starts[:, 2] = -10.0
    costs = []
    for k in range(ticks):
        clock._now += 0.05
        _set_telemetry(agent.vehicle, origin, starts[1], clock.now())
        for i, vid in enumerate(ids):
            if vid != 2:
                swarms[vid].publish(SwarmState(vid, starts[i], np.zeros(3)))
        t0 = time.perf_counter()
        verdict = agent._tick(k * 0.05)
        costs.append(time.perf_counter() - t0)
        if verdict is not None:
            raise RuntimeError(f"bench agent stopped: {verdict}")
    await link.close()
    c = np.array(costs[100:]) * 1e6
    return {"p50_us": float(np.median(c)), "p99_us": float(np.percentile(c, 99))}


# --- 2. telemetry-to-setpoint latency -----------------------------------------------------
PEER = textwrap.dedent(
    """
    import socket, sys, time
    from companion.dialect import mavlink as m
    port, n, mode = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    mav = m.MAVLink(None, srcSystem=1, srcComponent=1); mav.robust_parsing = True
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0))
    s.settimeout(0.5)
    hb = m.MAVLink_heartbeat_message(2, 12, 129, 6 << 16, 4, 3).pack(mav)  # sysid 1, OFFBOARD
    s.sendto(hb, ("127.0.0.1", port))
    def gpi(k):
        return m.MAVLink_global_position_int_message(k, 473977420, 85455940, 498000, 10000, 0, 0, 0, 0).pack(mav)
    out = []
    if mode == "event":
        for k in range(n):
            t0 = time.perf_counter(); s.sendto(gpi(k), ("127.0.0.1", port))
            while True:
                try: data = s.recv(2048)
                except socket.timeout: break
                msgs = mav.parse_buffer(data) or []
                if any(x.get_type() == "SET_POSITION_TARGET_LOCAL_NED" for x in msgs):
                    out.append(time.perf_counter() - t0); break
            if k % 50 == 0: s.sendto(hb, ("127.0.0.1", port))
    else:
        s.setblocking(False)
        t_next = time.perf_counter()
        end = t_next + n / 50.0
        k = 0
        while time.perf_counter() < end:
            s.sendto(gpi(k), ("127.0.0.1", port)); k += 1
            if k % 50 == 0: s.sendto(hb, ("127.0.0.1", port))
            t_next += 0.02
            time.sleep(max(0.0, t_next - time.perf_counter()))
            try:
                while True: s.recv(2048)
            except BlockingIOError: pass
    print(",".join(f"{x:.7f}" for x in out))
    """
)


async def latency(port: int = 31950, samples: int = 1500) -> dict[str, float]:
    mission = bench_mission(3)
    clock = MonotonicClock()
    link = await MavLink(f"udpin://127.0.0.1:{port}", sysid=1, clock=clock).start()
    agent = _agent(mission, 1, link, None, clock)  # the leader: needs no neighbours
    vehicle = agent.vehicle

    stopped: list[str] = []

    def on_msg(m) -> None:
        if m.get_type() == "GLOBAL_POSITION_INT":
            vehicle.telemetry.flight_mode = FlightMode.OFFBOARD
            verdict = agent._tick(0.0)
            if verdict is not None:
                stopped.append(verdict.reason)

    remove = vehicle.on_message(on_msg)
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-c", PEER, str(port), str(samples), "event", stdout=subprocess.PIPE
    )
    out, _ = await proc.communicate()
    remove()
    if stopped:
        raise RuntimeError(f"bench agent refused to tick: {stopped[0]}")
    rtt = np.array([float(x) for x in out.decode().strip().split(",") if x]) * 1e6
    # clocked: 20 Hz ticks against a 50 Hz stream; age of the data each setpoint used
    ages: list[float] = []
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-c", PEER, str(port), str(200), "clocked", stdout=subprocess.PIPE
    )
    await asyncio.sleep(0.3)
    deadline = clock.now()
    for _ in range(60):
        if vehicle.telemetry.t_global > -math.inf:
            ages.append(clock.now() - vehicle.telemetry.t_global)
            vehicle.telemetry.flight_mode = FlightMode.OFFBOARD
            agent._tick(0.0)
        deadline += 0.05
        await clock.sleep_until(deadline)
    await proc.communicate()
    vehicle.close()
    await link.close()
    a = np.array(ages) * 1e3
    return {
        "event_p50_us": float(np.median(rtt)) if len(rtt) else math.nan,
        "event_p99_us": float(np.percentile(rtt, 99)) if len(rtt) else math.nan,
        "event_samples": len(rtt),
        "clocked_age_p50_ms": float(np.median(a)),
        "clocked_age_p99_ms": float(np.percentile(a, 99)),
    }


# --- 3/4. many agents in one process ------------------------------------------------------
async def many_agents(n: int, seconds: float, sink_port: int = 31960) -> dict[str, float]:
    mission = bench_mission(n)
    clock = MonotonicClock()
    origin = mission.origin.geo()
    swarms = LocalSwarm.group(mission.ids, clock)
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", sink_port))
    links, agents = [], []
    starts = mission.start_ned()
    starts[:, 2] = -10.0
    for i, vid in enumerate(mission.ids):
        link = await MavLink(f"udpout://127.0.0.1:{sink_port}", sysid=vid, clock=clock).start()
        links.append(link)
        a = _agent(mission, vid, link, swarms[vid], clock, offset=0.05 * i / n)  # spread ticks
        _set_telemetry(a.vehicle, origin, starts[i], clock.now())
        swarms[vid].publish(SwarmState(vid, starts[i], np.zeros(3)))
        agents.append(a)

    async def feeder() -> None:  # telemetry arrives (positions as last commanded, roughly)
        while True:
            now = clock.now()
            for i, a in enumerate(agents):
                a.vehicle.telemetry.t_global = a.vehicle.telemetry.t_local = now
                starts[i] += a.last_cmd * 0.05
            await asyncio.sleep(0.05)

    feed = asyncio.ensure_future(feeder())
    cpu0, wall0 = time.process_time(), time.perf_counter()
    loops = [asyncio.ensure_future(a._formation_loop()) for a in agents]
    await asyncio.sleep(seconds)
    for a in agents:
        a.request_stop("bench")
    await asyncio.gather(*loops)
    cpu = (time.process_time() - cpu0) / (time.perf_counter() - wall0)
    feed.cancel()
    for a in agents:
        a.vehicle.close()
    for link in links:
        await link.close()
    sink.close()
    gaps = np.concatenate([np.diff(a.setpoint_times) for a in agents if len(a.setpoint_times) > 1])
    rate = min(len(a.setpoint_times) for a in agents) / seconds
    return {
        "p50_ms": float(np.median(gaps) * 1e3),
        "p999_ms": float(np.percentile(gaps, 99.9) * 1e3),
        "max_ms": float(gaps.max() * 1e3),
        "min_rate_hz": rate,
        "overruns": int(sum(a.overruns for a in agents)),
        "cpu": cpu,
    }


def _loop_name() -> str:
    return "uvloop" if uvloop_available() else "asyncio"


async def _main() -> None:
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, loop {_loop_name()}"
    )
    print(
        "\n1. per-tick cost (state -> VVF law -> limits -> packed setpoint), 20 Hz period = 50 ms"
    )
    print(f"{'neighbours':>10} {'p50 us':>8} {'p99 us':>8} {'p50 % of period':>16}")
    for nb in (10, 100):
        r = await tick_cost(nb)
        print(
            f"{nb:>10} {r['p50_us']:>8.0f} {r['p99_us']:>8.0f} {r['p50_us'] / 50_000 * 100:>15.2f}%"
        )
    print("\n2. telemetry -> setpoint latency on loopback UDP (peer in another process)")
    r = await latency()
    print(
        f"  event-driven round trip (telemetry out -> setpoint back): p50 {r['event_p50_us']:.0f} us, "
        f"p99 {r['event_p99_us']:.0f} us ({r['event_samples']} samples)"
    )
    print(
        f"  clocked 20 Hz vs 50 Hz stream, age of the data used: p50 {r['clocked_age_p50_ms']:.1f} ms, "
        f"p99 {r['clocked_age_p99_ms']:.1f} ms"
    )
    print("\n3. setpoint intervals, N agents in one process at 20 Hz (all see all as neighbours)")
    print(
        f"{'agents':>7} {'p50 ms':>7} {'p99.9 ms':>9} {'max gap ms':>11} {'min rate Hz':>12} {'overruns':>9} {'CPU':>5}"
    )
    for n in (10, 100):
        r = await many_agents(n, 6.0)
        print(
            f"{n:>7} {r['p50_ms']:>7.1f} {r['p999_ms']:>9.1f} {r['max_ms']:>11.1f} {r['min_rate_hz']:>12.1f} "
            f"{r['overruns']:>9} {r['cpu']:>5.0%}"
        )
    print("\n4. agents sustained at 20 Hz (each >= 19 Hz, max gap < 100 ms)")
    best = 0
    for n in (25, 50, 75, 100, 150, 200):
        r = await many_agents(n, 4.0)
        ok = r["min_rate_hz"] >= 19.0 and r["max_ms"] < 100.0
        print(
            f"  {n:>4} agents: min rate {r['min_rate_hz']:.1f} Hz, max gap {r['max_ms']:.0f} ms, CPU {r['cpu']:.0%} -> {'ok' if ok else 'NOT sustained'}"
        )
        if not ok:
            break
        best = n
    print(f"  sustained: {best} agents in one process")  # fmt: skip


def main() -> None:
    from companion.link.loop import run

    run(_main())


if __name__ == "__main__":
    main()
