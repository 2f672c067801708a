"""``companion deploy render FLEET.yaml --out DIR`` and ``companion deploy check FLEET.yaml``."""

from __future__ import annotations

import argparse
import sys

from .fleet import FleetError, fleet_problems, load_fleet
from .render import render_fleet


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="companion deploy", description=__doc__)
    sub = ap.add_subparsers(dest="action", required=True)
    r = sub.add_parser("render", help="write one bundle per vehicle")
    r.add_argument("fleet")
    r.add_argument("--out", required=True, help="output directory (one sub-folder per vehicle)")
    c = sub.add_parser("check", help="validate a fleet file and its mission")
    c.add_argument("fleet")
    args = ap.parse_args(argv)
    try:
        fleet = load_fleet(args.fleet)
        if args.action == "check":
            problems = fleet_problems(fleet, args.fleet)
            if problems:
                raise FleetError(args.fleet, problems)
            print(f"{args.fleet}: fleet of {len(fleet.vehicles)} vehicles is deployable")
            return 0
        bundles = render_fleet(fleet, args.fleet, args.out)
    except FleetError as exc:
        print(f"{exc.path}: {len(exc.problems)} problem(s):", file=sys.stderr)
        for p in exc.problems:
            print(f"  - {p}", file=sys.stderr)
        return 1
    for b in bundles:
        print(f"vehicle {b.vehicle_id}: {b.directory} ({len(b.files)} files)")
    return 0
