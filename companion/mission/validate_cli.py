"""``companion validate MISSION.yaml ...``: schema, then flight checks; non-zero on any error."""

from __future__ import annotations

import argparse
import sys

from .validate import check_file, errors


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="companion validate",
        description="check mission files: types and units, then the flight itself",
    )
    ap.add_argument("missions", nargs="+", metavar="MISSION.yaml")
    ap.add_argument("-q", "--quiet", action="store_true", help="errors only, no warnings")
    ap.add_argument("--strict", action="store_true", help="warnings count as errors")
    a = ap.parse_args(argv)
    bad = 0
    for path in a.missions:
        mission, problems = check_file(path)
        errs = errors(problems)
        shown = errs if a.quiet else problems
        for p in shown:
            print(str(p), file=sys.stderr if p.is_error else sys.stdout)
        failed = bool(errs) or (a.strict and bool(problems))
        if failed:
            bad += 1
            n = len(problems) if a.strict else len(errs)
            print(f"{path}: NOT OK ({n} problem{'s' if n != 1 else ''})", file=sys.stderr)
        else:
            assert mission is not None
            warn = len(problems)
            extra = f", {warn} warning{'s' if warn != 1 else ''}" if warn else ""
            print(
                f"{path}: OK ({len(mission.vehicles)} vehicles, "
                f"{len(mission.route.waypoints)} waypoints, law {mission.guidance.law}{extra})"
            )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
