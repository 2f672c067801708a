"""``companion upload MISSION.yaml [--connect URL ...]``: validate, upload, verify, report.

Nothing is sent unless the mission passes ``companion validate``. Exit codes: 0 every vehicle
verified, 1 the mission is invalid (nothing uploaded), 2 bad options, 3 a vehicle failed.
"""

from __future__ import annotations

import argparse
import asyncio
import sys

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

from .upload import STEP_TIMEOUT_S, ConnectionSpecError, resolve_connections, upload_mission
from .validate import check_file, errors


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="companion upload",
        description="upload each vehicle's mission, geofence and rally points, then verify",
    )
    ap.add_argument("mission", metavar="MISSION.yaml")
    ap.add_argument(
        "--connect",
        action="append",
        metavar="URL",
        help="one shared URL, one per vehicle in mission order, or ID=URL (repeatable); "
        "default: each vehicle's connection, else udpin://0.0.0.0:14540+i",
    )
    ap.add_argument("--timeout", type=float, default=10.0, help="s to wait for each vehicle")
    ap.add_argument(
        "--step-timeout",
        type=float,
        default=STEP_TIMEOUT_S,
        help=f"s before re-sending a protocol step (default {STEP_TIMEOUT_S}; 0.25 on fast links)",
    )
    ap.add_argument("--no-progress", action="store_true", help="plain output (logs, CI)")
    a = ap.parse_args(argv)
    mission, problems = check_file(a.mission)
    for p in problems:
        print(str(p), file=sys.stderr)
    if mission is None or errors(problems):
        print(f"{a.mission}: invalid mission, nothing uploaded", file=sys.stderr)
        return 1
    try:
        connections = resolve_connections(mission, a.connect)
    except ConnectionSpecError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    out = Console()
    if a.no_progress or not out.is_terminal:
        results = asyncio.run(upload_mission(mission, connections, heartbeat_timeout_s=a.timeout))
    else:
        with Progress(
            TextColumn("[bold]vehicle {task.fields[vid]}"),
            TextColumn("{task.description}", style="dim"),
            BarColumn(),
            MofNCompleteColumn(),
            console=out,
        ) as bar:
            tasks = {
                vid: bar.add_task("waiting for heartbeat", total=None, vid=vid)
                for vid in connections
            }

            def progress(vid: int, phase: str, done: int, total: int) -> None:
                bar.update(tasks[vid], description=phase, completed=done, total=max(total, 1))

            results = asyncio.run(
                upload_mission(
                    mission,
                    connections,
                    progress=progress,
                    heartbeat_timeout_s=a.timeout,
                    step_timeout_s=a.step_timeout,
                )
            )
    failed = [r for r in results if not r.ok]
    for r in results:
        out.print(r.summary(), markup=False, highlight=False)
    n = len(results)
    if failed:
        out.print(f"{len(failed)} of {n} vehicles FAILED", markup=False)
        return 3
    out.print(f"all {n} vehicles uploaded and verified", markup=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
