"""``make demo``: the mock fleet (3 vehicles) plus ``companion fly`` on missions/demo.yaml.

Prints the flight summary with the minimum separation; the .tlog and per-tick CSV of every
vehicle land in ``logs/demo/``. It also says how to watch the flight in a browser
(``make demo WATCH=1``: ``companion fly --watch``, which prints the page's URL with its token).
``--quick`` gives the mock PX4's take-off and landing quicker parameters (same mission, same
logic, shorter climb and descent); the test of ``make demo`` uses it. Every other option goes
to ``companion fly`` (ports, --json, ...).
"""

from __future__ import annotations

import sys
from pathlib import Path

DEMO = Path(__file__).resolve().parent.parent / "missions" / "demo.yaml"
QUICK = ("MPC_TKO_SPEED=3.0", "MPC_LAND_SPEED=2.5", "COM_DISARM_LAND=0.5")
WATCH_HINT = "companion fly missions/demo.yaml --watch, then open the URL it prints"


def main(argv: list[str] | None = None) -> int:
    from companion.launch.fly_cli import main as fly_main

    args = list(sys.argv[1:] if argv is None else argv)
    if "--quick" in args:
        args.remove("--quick")
        args = [*(f"--param={p}" for p in QUICK), *args]
    mission = str(DEMO)
    print(f"demo: starting a 3-vehicle mock fleet and one agent per vehicle on {DEMO.name} ...")
    if "--watch" in args:
        print("demo: the live view's URL (with its action token) follows as 'watch: open ...'")
    else:
        print(f"demo: to watch it live in a browser: make demo WATCH=1 (or {WATCH_HINT})")
    return fly_main([mission, "--log-dir", "logs/demo", *args])


if __name__ == "__main__":
    sys.exit(main())
