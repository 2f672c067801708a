"""``companion deploy render FLEET.yaml --out DIR`` and ``companion deploy check FLEET.yaml``."""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from .fleet import FleetError, fleet_problems, load_fleet
from .render import fleet_dir, render_fleet
from .wheelhouse import WheelhouseError, build_project_wheel, build_wheelhouse, check_project_wheel


def _wheelhouses(fleet, out: Path, wheel: Path | None) -> dict[str, Path]:
    """Build OUT/_fleet/wheelhouse/<platform> for each platform a vehicle uses (replacing
    the previous render's, which lives inside the marked _fleet folder)."""
    import shutil

    base = fleet_dir(out, fleet) / "wheelhouse"  # refuses a foreign _fleet before writing
    with tempfile.TemporaryDirectory() as tmp:
        if wheel is None:
            wheel = build_project_wheel(Path(tmp))
        else:
            check_project_wheel(wheel)
        built = {}
        for plat in sorted({v.target(fleet) for v in fleet.vehicles}):
            dest = base / plat
            if dest.exists():
                shutil.rmtree(dest)
            dest.parent.mkdir(parents=True, exist_ok=True)
            print(f"building the {plat} wheelhouse (Python {fleet.fleet.python}) ...", flush=True)
            built[plat] = build_wheelhouse(dest, plat, fleet.fleet.python, wheel).directory
    return built


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="companion deploy", description=__doc__)
    sub = ap.add_subparsers(dest="action", required=True)
    r = sub.add_parser("render", help="write one bundle per vehicle")
    r.add_argument("fleet")
    r.add_argument("--out", required=True, help="output directory (one sub-folder per vehicle)")
    r.add_argument("--no-wheels", action="store_true", help="config files only (no wheelhouse)")
    r.add_argument("--wheel", type=Path, default=None, help="the project wheel (default: build)")
    r.add_argument("--rotate-key", action="store_true", help="make a new fleet swarm key")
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
        problems = fleet_problems(fleet, args.fleet)
        if problems:  # before the slow wheelhouse build
            raise FleetError(args.fleet, problems)
        out = Path(args.out)
        wheelhouses = None if args.no_wheels else _wheelhouses(fleet, out, args.wheel)
        bundles = render_fleet(fleet, args.fleet, out, wheelhouses, rotate_key=args.rotate_key)
    except FleetError as exc:
        print(f"{exc.path}: {len(exc.problems)} problem(s):", file=sys.stderr)
        for p in exc.problems:
            print(f"  - {p}", file=sys.stderr)
        return 1
    except WheelhouseError as exc:
        print(f"companion deploy render: {exc}", file=sys.stderr)
        return 1
    for b in bundles:
        print(f"vehicle {b.vehicle_id}: {b.directory} ({len(b.files)} files)")
    return 0
