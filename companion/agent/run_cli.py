"""``companion run``: one agent for one vehicle (on a companion computer, or next to SITL)."""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import json
import logging
import signal
import sys
from pathlib import Path

from companion.agent.options import (
    add_failsafe_args,
    add_filter_arg,
    add_startup_args,
    add_stream_args,
    add_swarm_key_arg,
    failsafe_from_args,
    filter_from_args,
    parse_peer_list,
    ready_timeout_from_args,
    run_cli,
    swarm_key_path,
)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="companion run", description=__doc__)
    p.add_argument(
        "--connect",
        required=True,
        metavar="URL",
        help="udpin://0.0.0.0:14540 | udpout://host:port | tcp://host:port | serial:///dev/ttyAMA0:921600",
    )
    p.add_argument("--mission", required=True, type=Path, metavar="MISSION.yaml")
    p.add_argument(
        "--vehicle",
        required=True,
        type=int,
        metavar="ID",
        help="mission vehicle id = MAVLink sysid",
    )
    p.add_argument(
        "--peers",
        default="",
        metavar="[ID@]HOST:PORT,...",
        help="swarm bus peers (other agents); ID@ pins vehicle ID to that address",
    )
    p.add_argument(
        "--swarm-bind",
        default="127.0.0.1",
        metavar="ADDR",
        help="address the swarm bus binds (default 127.0.0.1; the fleet network's interface "
        "address on a companion computer, 0.0.0.0 for all)",
    )
    add_swarm_key_arg(p)
    p.add_argument(
        "--swarm-port",
        type=int,
        default=None,
        metavar="PORT",
        help="swarm bus UDP port to bind (default 15540 + ID - 1)",
    )
    p.add_argument("--no-upload", action="store_true", help="do not upload mission/geofence items")
    p.add_argument(
        "--sync-timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="wait this long for every peer to be airborne before the formation starts",
    )
    p.add_argument("--log-dir", type=Path, default=Path("logs"), help=".tlog and per-tick CSV here")
    p.add_argument("--json", type=Path, default=None, metavar="OUT.json", help="write the result")
    p.add_argument("-v", "--verbose", action="store_true")
    add_startup_args(p)
    add_failsafe_args(p)
    add_stream_args(p)
    add_filter_arg(p)
    return p  # fmt: skip


async def _run(a: argparse.Namespace) -> int:
    from companion.agent.agent import Agent, AgentConfig, Phase
    from companion.agent.swarm import SwarmBus
    from companion.link.mavlink_link import MavLink
    from companion.link.signing import Signing
    from companion.mission.loader import load_mission
    from companion.safety.plausibility import PlausibilityGate
    from companion.vehicle.vehicle import Vehicle

    mission = load_mission(a.mission)
    if a.vehicle not in mission.ids:
        print(
            f"companion run: vehicle {a.vehicle} is not in {a.mission} (ids {mission.ids})",
            file=sys.stderr,
        )
        return 2
    fs = failsafe_from_args(a, mission)
    ready_timeout = ready_timeout_from_args(a)
    peers, pins = parse_peer_list(a.peers)
    key = swarm_key_path(a.swarm_key, mission, a.mission)
    signing = Signing.from_key_file(key, sysid=a.vehicle) if key is not None else None
    link = await MavLink(a.connect, sysid=a.vehicle).start()
    swarm = None
    if peers or a.swarm_port:
        swarm = await SwarmBus(
            a.vehicle, mission.origin.geo(), port=a.swarm_port or 15540 + a.vehicle - 1,
            host=a.swarm_bind, peers=peers, stale_after_s=fs.neighbour_stale_s,
            roster=mission.ids, signing=signing, pinned=pins,
            gate=PlausibilityGate.for_mission(mission, a.vehicle),
        ).start()  # fmt: skip
    others = [i for i in mission.ids if i != a.vehicle]
    if others and swarm is None:
        logging.warning(
            "no --peers/--swarm-port: vehicle %d flies without neighbours (a follower holds)",
            a.vehicle,
        )

    async def gate() -> None:
        # start together: every peer airborne and waiting (or the timeout passes)
        loop = asyncio.get_running_loop()
        end = loop.time() + a.sync_timeout
        while loop.time() < end:
            ready = [
                i
                for i in others
                if swarm and i in swarm.neighbours and swarm.neighbours[i].phase >= Phase.WAIT
            ]
            if len(ready) == len(others):
                return
            await asyncio.sleep(0.1)
        logging.warning(
            "start gate: not every peer ready after %.0f s; starting anyway", a.sync_timeout
        )

    vehicle = Vehicle(link, a.vehicle)
    cfg = AgentConfig(
        vehicle_id=a.vehicle,
        rate_hz=a.rate,
        failsafe=fs,
        upload=not a.no_upload,
        log_dir=a.log_dir,
        streams=a.streams,
        ready_timeout_s=ready_timeout,
        safety_filter=filter_from_args(a),
    )
    agent = Agent(
        mission, vehicle, config=cfg, swarm=swarm, start_gate=gate if swarm and others else None
    )
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, agent.request_stop, signal.Signals(sig).name)
    rejected: dict = {}
    try:
        result = await agent.run()
        rejected = {
            "swarm_signed": signing is not None,
            "swarm": swarm.rejections.summary() if swarm is not None else None,
            "vehicle_link": link.rejections.summary(),
            "own_telemetry": agent.own_gate.rejections.summary(),
        }
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
        vehicle.close()
        if swarm is not None:
            await swarm.close()
        await link.close()
    print(f"vehicle {result.vehicle_id}: {result.outcome} ({result.reason}); {result.ticks} ticks, "
          f"{result.overruns} overruns, {result.clips} clipped setpoints")  # fmt: skip
    if a.json:
        a.json.write_text(
            json.dumps({**dataclasses.asdict(result), "rejected": rejected}, indent=2)
        )
    return 0 if result.outcome in ("completed", "signal") else 1


def main(argv: list[str] | None = None) -> int:
    return run_cli("companion run", build_parser(), _run, argv)
