"""``companion fly``: every vehicle of a mission, one agent each, in one process."""

from __future__ import annotations

import argparse
import asyncio
import json
import signal
import sys
from pathlib import Path
from typing import Any

from companion.agent.options import (
    add_failsafe_args,
    add_filter_arg,
    add_startup_args,
    add_stream_args,
    add_swarm_key_arg,
    failsafe_from_args,
    filter_from_args,
    ready_timeout_from_args,
    run_cli,
    swarm_key_path,
)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="companion fly", description=__doc__)
    p.add_argument("mission", type=Path, metavar="MISSION.yaml")
    p.add_argument(
        "--connect-base",
        type=int,
        default=14540,
        help="agent i listens on udpin://:BASE+i (PX4 SITL's offboard link; default 14540)",
    )
    p.add_argument(
        "--no-mock",
        action="store_true",
        help="do not start the in-process mock fleet (fly real PX4 SITL instances)",
    )
    p.add_argument("--fleet-bind-base", type=int, default=14580, help="mock vehicle i binds BASE+i")
    p.add_argument("--gcs-bind-base", type=int, default=18570, help="mock GCS links bind BASE+i")
    p.add_argument("--swarm-base", type=int, default=15540, help="agent i's swarm bus port BASE+i")
    p.add_argument("--json", type=Path, default=None, metavar="OUT.json", help="write the metrics")
    p.add_argument("--log-dir", type=Path, default=None, help=".tlog + per-tick CSV per vehicle")
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="mock fleet parameter override (repeatable); COM_OBL_RC_ACT is set again by each "
        "agent from the mission's safety.offboard_loss_action unless that is 'keep'",
    )
    p.add_argument(
        "--no-upload",
        action="store_true",
        help="fly what is on the vehicles (e.g. after `companion upload`); do not upload again",
    )
    p.add_argument(
        "--gcs-peer-port",
        type=int,
        default=None,
        help="mock GCS links send here (default 14550; with --watch 14551, watch's port)",
    )
    p.add_argument(
        "--watch",
        action="store_true",
        help="serve the live view (companion watch) beside the flight; stays up after it",
    )
    p.add_argument(
        "--http", default="127.0.0.1:8080", metavar="HOST:PORT", help="--watch page address"
    )
    p.add_argument("-v", "--verbose", action="store_true")
    add_swarm_key_arg(p)
    p.add_argument(
        "--open-swarm",
        action="store_true",
        help="do not sign the swarm bus (by default a key is made for the run)",
    )
    add_startup_args(p)
    add_failsafe_args(p)
    add_stream_args(p)
    add_filter_arg(p)
    return p  # fmt: skip


def print_summary(s: dict[str, Any]) -> None:
    def f(x: Any, unit: str = "") -> str:
        return "n/a" if x is None else (f"{x:.2f}{unit}" if isinstance(x, float) else f"{x}{unit}")

    print(
        f"mission {s['mission']}: flown by {len(s['agents'])} agents in {f(s.get('duration_s'), ' s')}"
    )
    print(
        f"  minimum separation  {f(s.get('min_separation_m'), ' m')} at t = {f(s.get('min_separation_time_s'), ' s')}"
        f"  (warning radius {f(s.get('warning_radius_m'), ' m')})"
    )
    print(f"  collisions          {s.get('collisions')}")
    print(f"  formation error RMS {f(s.get('formation_error_rms_m'), ' m')}")
    rej = s.get("rejected") or {}
    if rej:
        parts = ", ".join(
            f"{k} {rej[k]['total']}" for k in ("swarm", "vehicle_link", "own_telemetry")
        )
        print(
            f"  swarm bus {'signed' if rej.get('swarm_signed') else 'OPEN (unsigned)'}; refused: {parts}"
        )
    for vid, r in s["agents"].items():
        print(f"  vehicle {vid}: {r['outcome']:<9} {r['reason']}  ({r['ticks']} ticks, {r['overruns']} overruns, {r['clips']} clipped, {r['filter_interventions']} filtered, {r['filter_infeasible']} boxed in)")  # fmt: skip


def _params(items: list[str]) -> dict[str, float]:
    out = {}
    for it in items:
        name, sep, val = it.partition("=")
        if not sep:
            raise ValueError(f"--param {it!r}: expected NAME=VALUE")
        try:
            out[name.strip()] = float(val) if "." in val or "e" in val.lower() else int(val)
        except ValueError:
            raise ValueError(f"--param {it!r}: value {val!r} is not a number") from None
    return out


async def _fly(a: argparse.Namespace) -> int:
    from companion.launch.fly import FlyOptions
    from companion.mission.loader import load_mission

    mission = load_mission(a.mission)
    o = FlyOptions(
        connect_base=a.connect_base, start_fleet=not a.no_mock, fleet_bind_base=a.fleet_bind_base,
        gcs_bind_base=a.gcs_bind_base, swarm_base=a.swarm_base, rate_hz=a.rate, log_dir=a.log_dir,
        fleet_params=_params(a.param), failsafe=failsafe_from_args(a, mission),
        swarm_key=swarm_key_path(a.swarm_key, mission, a.mission), sign=not a.open_swarm,
        streams=a.streams,
        safety_filter=filter_from_args(a),
        ready_timeout_s=ready_timeout_from_args(a), upload=not a.no_upload,
    )  # fmt: skip
    if a.gcs_peer_port is not None:
        o.gcs_peer_port = a.gcs_peer_port
    if a.watch:
        from companion.watch.embed import DEFAULT_WATCH_GCS_PORT, probe, start_beside_fly

        o.gcs_peer_port = a.gcs_peer_port or DEFAULT_WATCH_GCS_PORT
        watch, server, peer = await start_beside_fly(mission, a.http, o.gcs_peer_port)
        o.swarm_extra_peers.append(peer)
        o.on_agents = lambda agents: setattr(watch, "probe", probe(agents))
        try:
            return await _fly_and_report(a, mission, o, linger=True)
        finally:
            await server.close()
            await watch.close()
    return await _fly_and_report(a, mission, o, linger=False)


async def _fly_and_report(a: argparse.Namespace, mission: Any, o: Any, *, linger: bool) -> int:
    from companion.launch.fly import fly

    task = asyncio.ensure_future(fly(mission, o))
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, task.cancel)
    try:
        report = await task
    except asyncio.CancelledError:
        print("companion fly: interrupted; vehicles commanded to hold/land", file=sys.stderr)
        return 130
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
    s = report.summary()
    print_summary(s)
    if a.json:
        a.json.write_text(json.dumps(s, indent=2, default=float))
    ok = all(r.outcome == "completed" for r in report.results) and not s.get("collisions")
    if linger:  # the page stays up for a look at the flight; Ctrl-C ends it
        print("companion fly: flight over; the watch page stays up until Ctrl-C", flush=True)
        stop = asyncio.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        try:
            await stop.wait()
        finally:
            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.remove_signal_handler(sig)
    return 0 if ok else 1


def main(argv: list[str] | None = None) -> int:
    return run_cli("companion fly", build_parser(), _fly, argv)
