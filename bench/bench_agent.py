"""Companion agent costs: per-tick cost, telemetry-to-setpoint latency, setpoint jitter, capacity.

1. Per-tick cost of a wingman's agent loop (own state + neighbours -> MissionRuntime -> law ->
   SetpointLimits -> packed SET_POSITION_TARGET_LOCAL_NED) for every law on its own paper
   mission, with 10 and 100 neighbours all inside the law's interaction radius and flying at
   the wingman (vgr/hvk: closed in until the law reports a live conflict), as a share of the
   law's control period (target: <= 1 %).
2. Telemetry-to-setpoint latency on loopback UDP: a separate process plays the autopilot and
   sends GLOBAL_POSITION_INT; (a) event-driven: the agent ticks on each one and the peer
   measures the round trip to the setpoint; (b) clocked at 20 Hz against a 50 Hz stream: the
   age of the telemetry each setpoint was computed from.
(100 agents in one process fed by a real mock fleet: bench_agents_on_mock.py.)

The machine is shared and noisy (2 cores): read ratios and orders of magnitude.
"""

from __future__ import annotations

import asyncio
import math
import os
import platform
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np

from bench import results
from bench.bench_guidance import LAW_PARAMS as PARAMS
from bench.bench_guidance import law_radius
from companion.agent.agent import Agent, AgentConfig, Phase
from companion.agent.swarm import LocalSwarm, SwarmState
from companion.clock import ManualClock, MonotonicClock
from companion.guidance import LAW_REGISTRY, make_law
from companion.link.loop import uvloop_available
from companion.link.mavlink_link import MavLink
from companion.link.transports import MemoryTransport
from companion.mission.loader import load_mission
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


def _set_telemetry(v: MavVehicle, origin, ned, now: float, vel=(0.0, 0.0, 0.0)) -> None:
    t = v.telemetry
    lat, lon, alt = origin.to_geodetic(np.asarray(ned, dtype=float))
    t.lat_deg, t.lon_deg, t.alt_amsl_m = float(lat), float(lon), float(alt)
    t.t_global = t.t_local = now
    t.velocity_ned = tuple(float(x) for x in vel)
    t.flight_mode, t.armed = FlightMode.OFFBOARD, True


def _agent(mission: Mission, vid: int, link: MavLink, swarm, clock, offset: float = 0.0) -> Agent:
    v = MavVehicle(link, vid, clock=clock)
    fs = FailsafeConfig(telemetry_stale_s=1.0)
    cfg = AgentConfig(vehicle_id=vid, failsafe=fs, phase_offset_s=offset)
    a = Agent(mission, v, config=cfg, swarm=swarm, clock=clock)
    a.phase = Phase.FORMATION
    return a


# --- 1. per-tick cost ------------------------------------------------------------------------
MISSIONS = Path(__file__).resolve().parent.parent / "missions"
BASE_OF = {"apf": "iapf"}  # the traditional APF flies the IAPF paper's mission as its baseline
SHELLS = ((0.35, 0.8), (0.15, 0.4), (0.05, 0.2))  # tried in turn until the law avoids
# laws that decide conflicts among the pairs in range (info["avoiding"] on the row); for the
# others every neighbour inside the interaction radius already acts on the wingman
CONFLICT_LAWS = ("vgr", "hvk")


def law_base_mission(law: str) -> Mission:
    """The first of the project's missions that flies ``law`` (its airframe, speeds, params)."""
    for path in sorted(MISSIONS.glob("*.yaml")):
        m = load_mission(path)
        if m.guidance.law == law:
            return m
    raise LookupError(f"no mission in {MISSIONS} flies {law!r}")


def crowded_mission(
    law: str, neighbours: int, seed: int = 3, shell: tuple[float, float] = (0.35, 0.8)
) -> tuple[Mission, float]:
    """``law``'s mission with a wingman (id 2) and ``neighbours`` others all inside the law's
    interaction radius, flying toward the wingman: avoidance runs on every tick.

    Returns the mission and the radius used. Neighbours sit on shells between 0.35 and 0.8 of
    the radius (never closer than 1.5 collision radii), so every pair the wingman sees is live.
    """
    base = law_base_mission(BASE_OF.get(law, law))
    if law != base.guidance.law:
        base = base.model_copy(update={"guidance": base.guidance.model_copy(update={"law": law})})
    own = law == BASE_OF.get(law, law)  # flies its own paper mission: keep its parameters
    params = {**(base.guidance.params if own else {}), **PARAMS.get(law, {})}
    base = base.model_copy(update={"guidance": base.guidance.model_copy(update={"params": params})})
    law_obj = make_law(law, params)
    radius = law_radius(law_obj)
    rng = np.random.default_rng(seed)
    proto = base.vehicles[1] if len(base.vehicles) > 1 else base.vehicles[0]
    wing = np.array(proto.start, dtype=float)
    lo = max(shell[0] * radius, 1.5 * base.safety.collision_radius)
    hi = max(shell[1] * radius, lo * 1.01)
    vehicles = [base.vehicles[0].model_copy(update={"id": 1, "role": "leader"})]
    # the wingman has the lowest priority: under every priority rule it is the one that avoids
    vehicles.append(proto.model_copy(update={"id": 2, "role": "follower", "priority": 0.5}))
    ahead = math.radians(proto.start_heading)
    for k in range(neighbours - 1):
        # in a 120-degree fan ahead of the wingman, nearly level, flying at it: the pushes add
        # up instead of cancelling, and every pair is on a collision course
        bearing = ahead + rng.uniform(-math.pi / 3, math.pi / 3)
        d = np.array([math.cos(bearing), math.sin(bearing), rng.uniform(-0.1, 0.1)])
        d /= np.linalg.norm(d)
        r = rng.uniform(lo, hi)
        start = tuple(float(x) for x in wing + d * r)
        heading = math.degrees(math.atan2(-d[1], -d[0]))  # toward the wingman
        vehicles.append(
            proto.model_copy(
                update={
                    "id": k + 3,
                    "role": "follower",
                    "priority": 1.0,
                    "start": start,
                    "start_heading": heading,
                }
            )
        )
    formation = base.formation.model_copy(update={"offsets": None, "changes": []})
    if formation.shape == "custom":  # per-id offsets do not fit a made-up fleet: a plain grid
        formation = formation.model_copy(update={"shape": "grid"})
    if isinstance(formation.leader, int):
        formation = formation.model_copy(update={"leader": 1})
    return base.model_copy(
        update={"vehicles": vehicles, "formation": formation, "duration": 1e6}
    ), radius


async def tick_cost(law: str, neighbours: int, ticks: int = 600) -> dict[str, float]:
    """Median/p99 cost of the wingman's whole tick (runtime, law, limits, packed setpoint).

    The neighbours are moved closer (SHELLS) until the law itself reports avoiding on the
    wingman's row, for laws that report it; the figure is for that live geometry.
    """
    shell = SHELLS[0]
    if law in CONFLICT_LAWS:  # pairs in range are not yet conflicts: close in until they are
        for shell in SHELLS:
            if (await _tick_cost(law, neighbours, 20, shell))["avoiding"] > 0:
                break
    r = await _tick_cost(law, neighbours, ticks, shell)
    r["shell"] = shell[1]
    return r


async def _tick_cost(
    law: str, neighbours: int, ticks: int, shell: tuple[float, float]
) -> dict[str, float]:
    mission, radius = crowded_mission(law, neighbours, shell=shell)
    clock = ManualClock(10.0)
    ids = mission.ids
    swarms = LocalSwarm.group(ids, clock)
    ta, _tb = MemoryTransport.pair()  # the far end never reads: only the packing cost counts
    link = await MavLink(ta, sysid=2, clock=clock, heartbeat_hz=0).start()
    agent = _agent(mission, 2, link, swarms[2], clock)
    period = agent.period
    origin = mission.origin.geo()
    starts = mission.start_ned()
    vel = np.array(
        [
            [
                v.start_speed * math.cos(math.radians(v.start_heading)),
                v.start_speed * math.sin(math.radians(v.start_heading)),
                0.0,
            ]
            for v in mission.vehicles
        ]
    )
    live: list[int] = []
    law_obj = agent.runtime.law
    compute = law_obj.compute

    def counted(state, who=None):  # the law's own word on how many pairs it avoided
        out = compute(state, who)
        avoiding = out.info.get("avoiding") if out.info else None
        if avoiding is not None:
            live.append(int(np.count_nonzero(avoiding)))
        return out

    law_obj.compute = counted  # type: ignore[method-assign]
    me = ids.index(2)
    in_range = int(
        np.count_nonzero(
            np.linalg.norm(np.delete(starts, me, axis=0) - starts[me], axis=1) < radius
        )
    )
    costs = []
    for k in range(ticks):
        clock._now += period
        _set_telemetry(agent.vehicle, origin, starts[me], clock.now(), vel[me])
        for i, vid in enumerate(ids):
            if vid != 2:
                swarms[vid].publish(SwarmState(vid, starts[i], vel[i]))
        t0 = time.perf_counter()
        verdict = agent._tick(k * period)
        costs.append(time.perf_counter() - t0)
        if verdict is not None:
            raise RuntimeError(f"bench agent ({law}) stopped: {verdict}")
    await link.close()
    c = np.array(costs[min(100, ticks // 5) :]) * 1e6
    return {
        "p50_us": float(np.median(c)),
        "p99_us": float(np.percentile(c, 99)),
        "period_ms": period * 1e3,
        "in_range": in_range,
        "radius_m": radius,
        "avoiding": max(live) if live else -1,
    }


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


def _loop_name() -> str:
    return "uvloop" if uvloop_available() else "asyncio"


async def _main() -> None:
    rec = results.recorder(__name__)
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, loop {_loop_name()}"
    )
    print(
        "\n1. wingman tick (state -> runtime -> law -> limits -> packed setpoint), every neighbour"
        " inside the law's interaction radius, flying at the wingman"
    )
    print(
        f"{'law':>9} {'neighbours':>10} {'in range':>8} {'avoiding':>8} {'p50 us':>8} {'p99 us':>8} "
        f"{'period ms':>9} {'p50 % of period':>16}"
    )
    for law in sorted(LAW_REGISTRY):
        for nb in (10, 100):
            r = await tick_cost(law, nb)
            share = r["p50_us"] / (r["period_ms"] * 1e3) * 100
            print(
                f"{law:>9} {nb:>10} {r['in_range']:>8} {r['avoiding']:>8} {r['p50_us']:>8.0f} "
                f"{r['p99_us']:>8.0f} {r['period_ms']:>9.0f} {share:>15.2f}%"
            )
            setup = (
                f"{law}, wingman row, {r['in_range']} of {nb} neighbours within "
                f"{r['radius_m']:g} m, {r['period_ms']:g} ms period"
                + (", live conflict" if law in CONFLICT_LAWS and r["avoiding"] > 0 else "")
            )
            rec.record(
                f"tick_{law}_{nb}",
                f"agent tick, {nb} neighbours, p50 share of the control period",
                share,
                "%",
                setup,
                target=("<=", 1.0),
                readme=nb == 100,  # README: the harder case; docs/benchmarks.md has both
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
    rec.record(
        "latency_event_p99",
        "telemetry -> setpoint round trip p99",
        r["event_p99_us"] / 1e3,
        "ms",
        "loopback UDP, autopilot peer in another process, vvf",
        target=("<", 5.0),
    )


def main() -> None:
    from companion.link.loop import run

    run(_main())


if __name__ == "__main__":
    main()
