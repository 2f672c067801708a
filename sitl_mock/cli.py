"""``sitl-mock``: run N PX4-like mock vehicles on UDP in real time.

    sitl-mock --vehicles 3 --param COM_OF_LOSS_T=0.5 --layout grid --spacing 8

MAVSDK: ``udpin://0.0.0.0:14540`` (vehicle 1), 14541 (vehicle 2), ...;
QGroundControl / MAVProxy: ``udpin:0.0.0.0:14550`` (all vehicles).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import importlib.util
import logging
import signal
import sys

from companion.core.geodesy import DEFAULT_HOME, GeoOrigin

from .faults import FaultConfig, FaultConfigError
from .fleet import LAYOUTS, FleetConfig, FleetConfigError, MockFleet
from .params import ParamError, parse_param_assignment

log = logging.getLogger(__name__)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="sitl-mock",
        description="PX4-like MAVLink mock vehicles (PX4 SITL port conventions).",
    )
    ap.add_argument("--vehicles", "-n", type=int, default=1, help="number of vehicles (1..254)")
    ap.add_argument("--airframe", choices=("multicopter", "fixed_wing"), default="multicopter")
    ap.add_argument(
        "--home",
        default=f"{DEFAULT_HOME.lat_deg},{DEFAULT_HOME.lon_deg},{DEFAULT_HOME.alt_m}",
        help="home LAT,LON,ALT (deg, deg, m AMSL); default PX4 SITL's Zurich home",
    )
    ap.add_argument("--layout", choices=LAYOUTS, default="line")
    ap.add_argument("--spacing", type=float, default=5.0, help="metres between vehicles")
    ap.add_argument(
        "--start",
        action="append",
        default=[],
        metavar="N,E[,D]",
        help="start position of the next vehicle in the fleet frame (repeat per vehicle)",
    )
    ap.add_argument("--offboard-bind-base", type=int, default=14580)
    ap.add_argument("--offboard-peer-base", type=int, default=14540)
    ap.add_argument("--gcs-bind-base", type=int, default=18570)
    ap.add_argument("--gcs-peer-port", type=int, default=14550)
    ap.add_argument(
        "--bind-host",
        default="127.0.0.1",
        help="address the links bind (default 127.0.0.1; 0.0.0.0: all)",
    )
    ap.add_argument("--peer-host", default="127.0.0.1")
    ap.add_argument(
        "--param", action="append", default=[], metavar="NAME=VALUE", help="PX4 parameter override"
    )
    ap.add_argument("--param-file", help="QGroundControl .params file loaded at start")
    ap.add_argument(
        "--param-store",
        help="parameter file that persists PARAM_SETs across runs (loaded if present, saved on exit)",
    )
    ap.add_argument("--physics-hz", type=float, default=50.0)
    ap.add_argument(
        "--gcs-rates",
        choices=("sitl", "normal"),
        default="sitl",
        help="GCS-link stream rates: PX4 SITL's (50 Hz position/attitude) or plain 'normal' mode",
    )
    ap.add_argument("--loss", type=float, default=0.0, help="packet loss probability 0..1")
    ap.add_argument("--latency-ms", type=float, default=0.0)
    ap.add_argument("--jitter-ms", type=float, default=0.0)
    ap.add_argument("--duplicate", type=float, default=0.0, help="duplication probability 0..1")
    ap.add_argument("--gps-noise", type=float, default=0.0, help="GPS noise std-dev, m")
    ap.add_argument("--freeze-at", type=float, help="s after start: vehicles stop sending")
    ap.add_argument("--freeze-for", type=float, help="s the freeze lasts (default: forever)")
    ap.add_argument("--dropout-at", type=float, help="s after start: vehicles vanish")
    ap.add_argument(
        "--stall-at", type=float, help="s after start: vehicles hover where they are, deaf"
    )
    ap.add_argument("--wind", default="0,0", help="steady wind NORTH,EAST m/s (default 0,0)")
    ap.add_argument(
        "--fault-vehicles",
        default="",
        help="comma-separated vehicle indices (0-based) the faults apply to; default all",
    )
    ap.add_argument("--duration", type=float, help="stop after this many seconds")
    ap.add_argument("--seed", type=int)
    ap.add_argument(
        "--loop",
        choices=("auto", "uvloop", "asyncio"),
        default="auto",
        help="event loop: uvloop when installed (auto, logged), or force one",
    )
    ap.add_argument("--log-level", default="INFO")
    return ap


def _floats(text: str, n: tuple[int, ...], what: str) -> list[float]:
    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        raise SystemExit(f"sitl-mock: {what} {text!r}: expected comma-separated numbers") from None
    if len(vals) not in n:
        raise SystemExit(f"sitl-mock: {what} {text!r}: expected {' or '.join(map(str, n))} numbers")
    return vals


def config_from_args(args: argparse.Namespace) -> FleetConfig:
    lat, lon, alt = _floats(args.home, (3,), "--home")
    params: dict[str, str] = {}
    for text in args.param:
        try:
            name, value = parse_param_assignment(text)
        except ParamError as exc:
            raise SystemExit(f"sitl-mock: {exc}") from None
        params[name] = value
    starts = [_floats(s, (2, 3), "--start") for s in args.start] or None
    try:
        faults = FaultConfig(
            loss=args.loss,
            latency_ms=args.latency_ms,
            jitter_ms=args.jitter_ms,
            duplicate=args.duplicate,
            gps_noise_m=args.gps_noise,
            freeze_at=args.freeze_at,
            freeze_for=args.freeze_for,
            dropout_at=args.dropout_at,
            stall_at=args.stall_at,
            wind=tuple(_floats(args.wind, (2,), "--wind")),  # type: ignore[arg-type]
        )
    except FaultConfigError as exc:
        raise SystemExit(f"sitl-mock: {exc}") from None
    fault_arg: FaultConfig | dict[int, FaultConfig] = faults
    if args.fault_vehicles:
        try:
            idx = [int(x) for x in args.fault_vehicles.split(",") if x.strip()]
        except ValueError:
            raise SystemExit("sitl-mock: --fault-vehicles expects indices like 0,2") from None
        fault_arg = {i: faults for i in idx}
    cfg = FleetConfig(
        vehicles=args.vehicles,
        offboard_bind_base=args.offboard_bind_base,
        offboard_peer_base=args.offboard_peer_base,
        gcs_bind_base=args.gcs_bind_base,
        gcs_peer_port=args.gcs_peer_port,
        bind_host=args.bind_host,
        peer_host=args.peer_host,
        airframe=args.airframe,
        home=GeoOrigin(lat, lon, alt),
        spacing=args.spacing,
        layout=args.layout,
        start_positions=starts,
        params=params,
        param_file=args.param_file,
        param_store=args.param_store,
        faults=fault_arg,
        physics_hz=args.physics_hz,
        sitl_gcs_rates=args.gcs_rates == "sitl",
        seed=args.seed,
    )
    try:
        cfg.validate()
    except (FleetConfigError, FaultConfigError) as exc:
        raise SystemExit(f"sitl-mock: {exc}") from None
    return cfg


async def run(cfg: FleetConfig, duration: float | None) -> None:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(sig, stop.set)
    async with MockFleet(cfg) as fleet:
        for i, v in enumerate(fleet.vehicles):
            p = fleet.ports(i)
            print(
                f"vehicle {i} sysid {v.sysid}: onboard {p['onboard_bind']} -> {p['onboard_peer']}, "
                f"gcs {p['gcs_bind']} -> {p['gcs_peer']}",
                flush=True,
            )
        try:
            await asyncio.wait_for(stop.wait(), timeout=duration)
        except TimeoutError:
            pass


def _join_negative_values(argv: list[str]) -> list[str]:
    """'--start -6,6' -> '--start=-6,6': argparse would take '-6,6' for an option."""
    out: list[str] = []
    it = iter(argv)
    for a in it:
        if a in ("--start", "--home"):
            nxt = next(it, None)
            out.append(a if nxt is None else f"{a}={nxt}")
        else:
            out.append(a)
    return out


class LoopUnavailable(RuntimeError):
    """--loop uvloop without uvloop installed."""


def choose_loop(choice: str) -> str:
    """The event loop to run on: uvloop (~3x faster UDP, the ``fast`` extra) or asyncio.
    ``auto`` takes uvloop when it is installed; the choice is always logged."""
    have_uvloop = importlib.util.find_spec("uvloop") is not None
    if choice == "uvloop" and not have_uvloop:
        raise LoopUnavailable("--loop uvloop: uvloop is not installed (pip install '.[fast]')")
    if choice == "auto":
        return "uvloop" if have_uvloop else "asyncio"
    return choice


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(_join_negative_values(argv))
    logging.basicConfig(
        level=args.log_level.upper(), format="%(asctime)s %(name)s %(levelname)s %(message)s"
    )
    cfg = config_from_args(args)
    try:
        loop = choose_loop(args.loop)
    except LoopUnavailable as exc:
        print(f"sitl-mock: {exc}", file=sys.stderr)
        return 2
    log.info("sitl-mock: event loop %s", loop)
    try:
        if loop == "uvloop":
            import uvloop

            uvloop.run(run(cfg, args.duration))
        else:
            asyncio.run(run(cfg, args.duration))
    except (FleetConfigError, OSError) as exc:
        print(f"sitl-mock: {exc.args[0] if exc.args else exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
