"""``companion`` command: dispatches to sub-commands, each living beside the code it drives.

Every sub-command module exposes ``main(argv: list[str]) -> int`` with its own argparse, and is
imported only when used, so start-up stays fast and one broken command cannot break the rest.
"""

from __future__ import annotations

import importlib
import sys

COMMANDS: dict[str, tuple[str, str]] = {
    "validate": ("companion.mission.validate_cli", "check a mission file (schema and flight)"),
    "upload": ("companion.mission.upload_cli", "upload a mission's items and geofence to vehicles"),
    "plan": ("companion.mission.plan_cli", "import/export QGroundControl .plan files"),
    "simulate": ("companion.sim.cli", "run a mission in the deterministic lockstep simulator"),
    "run": ("companion.agent.run_cli", "run one agent for one vehicle"),
    "fly": ("companion.launch.fly_cli", "fly a whole mission: one agent per vehicle, one process"),
    "campaign": ("companion.campaign.cli", "randomized fault campaigns (lockstep, Dask)"),
    "deploy": ("companion.deploy.cli", "render/check companion-computer deployment bundles"),
    "watch": (
        "companion.watch.cli",
        "live view of the formation in a browser; fleet Hold/Land/RTL",
    ),
}


def usage() -> str:
    width = max(len(n) for n in COMMANDS)
    lines = ["usage: companion COMMAND [options]", "", "commands:"]
    lines += [f"  {n.ljust(width)}  {h}" for n, (_, h) in COMMANDS.items()]
    lines += ["", "Run 'companion COMMAND --help' for a command's options."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(usage())
        return 0
    if args[0] == "--version":
        from companion import __version__

        print(__version__)
        return 0
    name, rest = args[0], args[1:]
    if name not in COMMANDS:
        print(f"companion: unknown command {name!r}\n\n{usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0])
    return int(module.main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
