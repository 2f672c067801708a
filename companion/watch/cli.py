"""``companion watch``: the operator's live view (or a replay) of a formation, in a browser."""

from __future__ import annotations

import argparse
import asyncio
import ipaddress
import signal
import sys
from pathlib import Path

from companion.watch.hub import DEFAULT_GCS, Watch, WatchOptions
from companion.watch.server import WatchServer


def parse_http(text: str) -> tuple[str, int]:
    """'127.0.0.1:8080' -> (host, port); ValueError naming the input."""
    host, sep, port = text.rpartition(":")
    if not sep or not host:
        raise ValueError(f"--http {text!r}: expected HOST:PORT, e.g. 127.0.0.1:8080")
    try:
        p = int(port)
    except ValueError:
        raise ValueError(f"--http {text!r}: port {port!r} is not a number") from None
    if not 0 <= p <= 65535:
        raise ValueError(f"--http {text!r}: port {p} outside 0..65535")
    return host.strip("[]"), p


def is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="companion watch", description=__doc__)
    p.add_argument(
        "--gcs",
        default=DEFAULT_GCS,
        help=f"GCS link to listen on (default {DEFAULT_GCS}; "
        "QGroundControl keeps 14550); 'none' for no GCS link",
    )
    p.add_argument(
        "--swarm",
        default=None,
        metavar="udpin://HOST:PORT",
        help="also listen to the swarm bus here (the agents must list it as a peer)",
    )
    p.add_argument(
        "--swarm-key",
        default=None,
        metavar="FILE",
        help="fleet key of a signed swarm bus (not in this build yet: see docs/watch.md)",
    )
    p.add_argument(
        "--mission",
        type=Path,
        default=None,
        metavar="M.yaml",
        help="draw this mission's frame, fence, obstacles, route and slots",
    )
    p.add_argument(
        "--http",
        default="127.0.0.1:8080",
        metavar="HOST:PORT",
        help="where the page is served (default 127.0.0.1:8080; port 0 = any free)",
    )
    p.add_argument(
        "--replay",
        type=Path,
        nargs="+",
        default=None,
        metavar="DIR_OR_TLOG",
        help="play recorded .tlog files (a --log-dir, or files) instead of live links",
    )
    p.add_argument(
        "--gcs-heartbeat",
        action="store_true",
        help="send a 1 Hz GCS HEARTBEAT (PX4 then treats watch as its ground station, "
        "and NAV_DLL_ACT fires when watch stops: see docs/watch.md)",
    )
    p.add_argument("--sysid", type=int, default=250, help="watch's own MAVLink sysid (default 250)")
    return p  # fmt: skip


def options_from_args(a: argparse.Namespace) -> WatchOptions:
    from companion.mission.loader import load_mission

    host, port = parse_http(a.http)
    if not 1 <= a.sysid <= 255:
        raise ValueError(f"--sysid {a.sysid}: must be 1..255")
    return WatchOptions(
        gcs=None if a.replay or a.gcs == "none" else a.gcs, swarm=a.swarm, swarm_key=a.swarm_key,
        mission=load_mission(a.mission) if a.mission else None, replay=a.replay,
        http_host=host, http_port=port, heartbeat=a.gcs_heartbeat, sysid=a.sysid,
    )  # fmt: skip


async def serve(o: WatchOptions, out=sys.stdout) -> tuple[Watch, WatchServer]:
    """Start the core and the page; prints the URL with the token."""
    watch = await Watch(o).start()
    try:
        server = await WatchServer(watch, o.http_host, o.http_port).start()
    except BaseException:
        await watch.close()
        raise
    if not is_loopback(o.http_host):
        print(f"watch: WARNING: serving on {o.http_host}, not loopback: anyone who can reach it "
              "sees the fleet (actions still need the token)", file=out)  # fmt: skip
    src = "replay of " + ", ".join(str(p) for p in o.replay) if o.replay else (
        ", ".join(x for x in (o.gcs and f"GCS link {o.gcs}", o.swarm and f"swarm bus {o.swarm}") if x)
    )  # fmt: skip
    for p in watch.problems:
        print(f"watch: {p}", file=out)
    print(f"watch: {src or 'no input'}; GCS heartbeat {'ON' if o.heartbeat else 'off'}", file=out)
    print(f"watch: open {server.url()}", file=out, flush=True)
    return watch, server


async def _run(a: argparse.Namespace) -> int:
    o = options_from_args(a)
    watch, server = await serve(o)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    try:
        await stop.wait()
    finally:
        await server.close()
        await watch.close()
    print("watch: stopped (nothing was sent to the vehicles on the way out)")
    return 0


def main(argv: list[str] | None = None) -> int:
    from companion.agent.options import run_cli

    return run_cli("companion watch", build_parser(), _run, argv)
