"""Command-line options shared by ``companion run`` and ``companion fly``."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Coroutine
from pathlib import Path
from typing import Any

from companion.safety.failsafe import FailsafeConfig


def add_failsafe_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("failsafes")
    g.add_argument(
        "--telemetry-stale",
        type=float,
        default=0.5,
        metavar="S",
        help="own position older than this: hover until it is fresh again (default 0.5)",
    )
    g.add_argument(
        "--neighbour-stale",
        type=float,
        default=None,
        metavar="S",
        help="neighbour older than this is stale (default: mission safety.neighbour_timeout)",
    )
    g.add_argument(
        "--neighbour-keep",
        type=float,
        default=5.0,
        metavar="S",
        help="avoid a stale neighbour's last known state this long, then it is lost",
    )
    g.add_argument(
        "--neighbour-lost",
        choices=("widen", "hold"),
        default=None,
        help="when a neighbour is lost (default: mission safety.neighbour_lost_action)",
    )
    g.add_argument(
        "--widen-factor",
        type=float,
        default=2.0,
        help="lost neighbour guard radius = factor x min_separation (default 2)",
    )
    g.add_argument(
        "--rejoin-after",
        type=float,
        default=2.0,
        metavar="S",
        help="after a data fault (own telemetry stale or refused, leader lost) fly the "
        "formation again once the data has been good this long (default 2)",
    )
    g.add_argument(
        "--fault-hold-max",
        type=float,
        default=10.0,
        metavar="S",
        help="a data fault longer than this ends in the failsafe (Hold); 0: at once (default 10)",
    )
    g.add_argument(
        "--on-signal",
        choices=("hold", "land"),
        default="hold",
        help="SIGINT/SIGTERM: hold (default) or land, then exit",
    )
    g.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="control rate (default: mission guidance.rate_hz, 20 Hz)")  # fmt: skip


def add_stream_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--streams",
        choices=("lean", "px4"),
        default="lean",
        help="telemetry asked of PX4: lean (default) stops the onboard streams the agent never "
        "reads; px4 keeps PX4's defaults (another program shares the link)",
    )


def add_filter_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--no-filter",
        action="store_true",
        help="separation filter off (default: the mission's safety.filter, on); "
        "the law's own avoidance terms are unaffected",
    )


def filter_from_args(a: argparse.Namespace) -> bool | None:
    """``--no-filter`` -> False; otherwise None (the mission decides)."""
    return False if getattr(a, "no_filter", False) else None


def add_startup_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("start-up")
    g.add_argument(
        "--ready-timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="wait this long for the vehicle's health, and again for PX4 to accept the arm "
        "(a TEMPORARILY_REJECTED arm is retried with backoff, PX4's reason logged; default 30)",
    )


def ready_timeout_from_args(a: argparse.Namespace) -> float:
    t = float(a.ready_timeout)
    if not (t > 0 and t < 1e6):
        raise ValueError(f"--ready-timeout must be a positive number of seconds, got {t:g}")
    return t


def failsafe_from_args(a: argparse.Namespace, mission) -> FailsafeConfig:
    stale = a.neighbour_stale if a.neighbour_stale is not None else mission.safety.neighbour_timeout
    keep = max(a.neighbour_keep, stale)
    return FailsafeConfig(
        telemetry_stale_s=a.telemetry_stale,
        neighbour_stale_s=stale,
        neighbour_keep_s=keep,
        neighbour_forget_s=max(60.0, keep),
        neighbour_lost_action=a.neighbour_lost or mission.safety.neighbour_lost_action,
        widen_factor=a.widen_factor,
        on_signal=a.on_signal,
        rejoin_after_s=a.rejoin_after,
        fault_hold_max_s=a.fault_hold_max,
    )


def add_swarm_key_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--swarm-key",
        type=Path,
        default=None,
        metavar="FILE",
        help="sign the swarm bus with this key (32 raw bytes or 64 hex chars, mode 0600); "
        "default: the mission's swarm.key_file; without one the bus is open",
    )


def swarm_key_path(cli: Path | None, mission: Any, mission_path: Path | None) -> Path | None:
    """--swarm-key, else the mission's ``swarm.key_file`` (relative to the mission file)."""
    if cli is not None:
        return cli
    kf = mission.swarm.key_file
    if kf is None:
        return None
    p = Path(kf).expanduser()
    if not p.is_absolute() and mission_path is not None:
        p = Path(mission_path).resolve().parent / p
    return p


def parse_peers(text: str | None) -> list[tuple[str, int]]:
    """'127.0.0.1:15541,10.0.0.2:15540' -> [(host, port), ...] (ValueError naming the bad one)."""
    return parse_peer_list(text)[0]


def parse_peer_list(text: str | None) -> tuple[list[tuple[str, int]], dict[int, tuple[str, int]]]:
    """Peers and pins: 'ID@HOST:PORT' also pins sysid ID to that address (docs/security.md)."""
    out: list[tuple[str, int]] = []
    pins: dict[int, tuple[str, int]] = {}
    for part in (text or "").split(","):
        part = part.strip()
        if not part:
            continue
        sid: int | None = None
        if "@" in part:
            head, _, part = part.partition("@")
            if not head.isdigit() or not 1 <= int(head) <= 255:
                raise ValueError(f"peer {head}@{part!r}: {head!r} is not a sysid 1..255")
            sid = int(head)
        host, sep, port = part.rpartition(":")
        if not sep or not host:
            raise ValueError(f"peer {part!r}: expected host:port")
        try:
            p = int(port)
        except ValueError:
            raise ValueError(f"peer {part!r}: port {port!r} is not a number") from None
        if not 1 <= p <= 65535:
            raise ValueError(f"peer {part!r}: port out of range")
        out.append((host, p))
        if sid is not None:
            pins[sid] = (host, p)
    return out, pins


def run_cli(
    prog: str,
    parser: argparse.ArgumentParser,
    body: Callable[[argparse.Namespace], Coroutine[Any, Any, int]],
    argv: list[str] | None,
) -> int:
    """Shared entry of ``companion run`` / ``companion fly``: parse, set up logging, run
    ``body`` on the project's event loop, and turn bad input into exit code 2 with a
    one-line message instead of a traceback."""
    a = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if getattr(a, "verbose", False) else logging.WARNING,
        format="%(asctime)s %(name)s %(levelname)s %(message)s",
    )
    from companion.link.loop import run
    from companion.link.signing import KeyFileError
    from companion.mission.loader import MissionError

    try:
        return run(body(a))
    except (MissionError, KeyFileError, ValueError, OSError) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
