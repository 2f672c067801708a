"""``companion plan import|export``: QGroundControl .plan files <-> mission YAML."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

from .loader import MissionError, load_mission_text
from .problems import LineIndex
from .qgc import ImportOptions, PlanError, export_plans, import_plan, read_plan
from .validate import check, check_file, errors


def _import(a: argparse.Namespace) -> int:
    opts = ImportOptions(
        vehicles=a.vehicles,
        shape=a.shape,
        spacing=a.spacing,
        law=a.law,
        name=a.name,
        skip_unsupported=a.skip_unsupported,
    )
    try:
        res = import_plan(read_plan(a.plan), a.plan, opts)
    except PlanError as exc:
        print(f"{exc.path}: cannot import this plan:", file=sys.stderr)
        for reason in exc.problems:
            print(f"  {reason}", file=sys.stderr)
        return 1
    for w in res.warnings:
        print(f"{a.plan}: warning: {w}", file=sys.stderr)
    header = (
        f"# Imported from the QGroundControl plan {Path(a.plan).name} by `companion plan import`.\n"
        "# Positions are [north, east, up] m about origin; see missions/README.md.\n"
    )
    text = header + yaml.safe_dump(res.data, sort_keys=False, default_flow_style=None)
    out = Path(a.out)
    try:
        mission = load_mission_text(text, str(out))
    except MissionError as exc:  # a plan value our schema rejects (e.g. a zero radius)
        for p in exc.details:
            print(str(p), file=sys.stderr)
        print(f"{a.plan}: not written: the converted mission is invalid", file=sys.stderr)
        return 1
    problems = check(mission, str(out), LineIndex.from_text(text))
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    except OSError as exc:
        print(f"{out}: cannot write: {exc.strerror}", file=sys.stderr)
        return 1
    for p in problems:
        print(str(p), file=sys.stderr)
    n_wp = len(mission.route.waypoints)
    print(f"wrote {out}: {len(mission.ids)} vehicles, {n_wp} waypoints, end: {mission.end_action}")
    if errors(problems):
        print(f"{out}: written, but it does not pass `companion validate` yet", file=sys.stderr)
        return 1
    return 0


def _export(a: argparse.Namespace) -> int:
    mission, problems = check_file(a.mission)
    for p in problems:
        print(str(p), file=sys.stderr)
    if mission is None or (errors(problems) and not a.force):
        print(f"{a.mission}: not exported (fix the errors, or --force)", file=sys.stderr)
        return 1
    try:
        paths = export_plans(mission, a.out)
    except OSError as exc:
        print(f"{a.out}: cannot write the plans: {exc.strerror}", file=sys.stderr)
        return 1
    for path in paths:
        print(f"wrote {path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="companion plan", description="convert QGroundControl .plan files"
    )
    sub = ap.add_subparsers(dest="cmd", required=True)
    im = sub.add_parser("import", help="a .plan route -> a formation mission YAML")
    im.add_argument("plan")
    im.add_argument("--out", required=True, help="mission YAML to write")
    im.add_argument("--vehicles", type=int, default=3, help="formation size (default 3)")
    im.add_argument("--shape", default="wedge", help="formation shape (default wedge)")
    im.add_argument("--spacing", type=float, default=5.0, help="m between slots (default 5)")
    im.add_argument("--law", default=None, help="guidance law (default vvf, vgr for planes)")
    im.add_argument("--name", default=None, help="mission name (default: the plan's file name)")
    im.add_argument(
        "--skip-unsupported", action="store_true", help="drop items we cannot fly, with a warning"
    )
    ex = sub.add_parser("export", help="a mission -> one .plan per vehicle")
    ex.add_argument("mission")
    ex.add_argument("--out", required=True, help="directory for the .plan files")
    ex.add_argument("--force", action="store_true", help="export even if validation fails")
    a = ap.parse_args(argv)
    if a.cmd == "import" and a.vehicles < 1:
        ap.error("--vehicles must be at least 1")
    return _import(a) if a.cmd == "import" else _export(a)


if __name__ == "__main__":
    sys.exit(main())
