"""``companion simulate MISSION.yaml``: run the lockstep simulator, print metrics, plot, JSON.

Exit status: 0 run completed, 2 the mission/options were rejected before anything ran,
1 a run started but the law failed (the message names the law and the time).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from companion.mission.loader import MissionError, load_mission

# (label, metric key, format) rows of the metrics table
ROWS: list[tuple[str, str, str]] = [
    ("min separation (m)", "min_separation_m", "{:.2f}"),
    ("  at time (s)", "min_separation_time_s", "{:.1f}"),
    ("  pair", "min_separation_pair", "{}"),
    ("collisions (pair-events)", "collisions", "{}"),
    ("warning-zone intrusions", "warning_intrusions", "{}"),
    ("min obstacle clearance (m)", "min_obstacle_clearance_m", "{:.2f}"),
    ("obstacle violations", "obstacle_violations", "{}"),
    ("geofence violations", "geofence_violations", "{}"),
    ("filter interventions (ticks)", "filter_interventions", "{}"),
    ("filter boxed in (ticks)", "filter_infeasible", "{}"),
    ("formation error RMS (m)", "formation_error_rms_m", "{:.2f}"),
    ("formation error steady (m)", "formation_error_steady_m", "{:.2f}"),
    ("formation error max (m)", "formation_error_max_m", "{:.2f}"),
    ("convergence time (s)", "convergence_time_s", "{:.1f}"),
    ("recovery after change (s)", "recovery_time_s", "{:.1f}"),
    ("mean detour recovery (s)", "mean_excursion_recovery_s", "{:.1f}"),
    ("total path length (m)", "total_path_length_m", "{:.1f}"),
    ("flight time (s)", "flight_time_s", "{:.1f}"),
    ("arrival-time spread (s)", "arrival_time_spread_s", "{:.2f}"),
    ("energy proxy ∫|a|² (m²/s³)", "total_energy_proxy", "{:.1f}"),
    ("duration (s)", "duration_s", "{:.1f}"),
    ("speed (x real time)", "realtime_factor", "{:.0f}"),
    ("  per CPU second", "realtime_factor_cpu", "{:.0f}"),
]


def fmt(value: Any, spec: str) -> str:
    if value is None:
        return "—"
    try:
        return spec.format(value)
    except (ValueError, TypeError):
        return str(value)


def json_ready(summary: dict[str, Any]) -> dict[str, Any]:
    """Drop the per-sample numpy series; everything else is already plain JSON."""
    return {k: v for k, v in summary.items() if not isinstance(v, np.ndarray)}


def metrics_table(columns: list[tuple[str, dict[str, Any]]], title: str):
    from rich.table import Table

    table = Table(title=title)
    table.add_column("metric")
    for name, _ in columns:
        table.add_column(name, justify="right")
    for label, key, spec in ROWS:
        table.add_row(label, *(fmt(s.get(key), spec) for _, s in columns))
    return table


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="companion simulate",
        description="Run a mission in the deterministic lockstep simulator (no sockets).",
    )
    p.add_argument("mission", help="mission YAML file")
    p.add_argument("--law", help="guidance law (default: the mission's guidance.law)")
    p.add_argument("--no-avoidance", action="store_true", help="the law's own avoidance terms off")
    p.add_argument(
        "--no-filter",
        action="store_true",
        help="separation filter off (default: the mission's safety.filter, on)",
    )
    p.add_argument("--duration", type=float, help="simulated seconds (default: mission's)")
    p.add_argument("--seed", type=int, help="random seed (default: mission's)")
    p.add_argument("--dt", type=float, help="control period s (default: 1/guidance.rate_hz)")
    p.add_argument("--plot", metavar="OUT.png", help="write a figure")
    p.add_argument("--json", metavar="OUT.json", help="write the metrics as JSON")
    p.add_argument("--compare", metavar="LAW1,LAW2", help="run under several laws, one table")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _label(r) -> str:
    return (
        r.law
        + ("" if r.avoidance is not False else " (no avoid.)")
        + ("" if r.safety_filter else " (no filter)")
    )


def _suffixed(path: str, law: str) -> Path:
    p = Path(path)
    return p.with_name(f"{p.stem}_{law}{p.suffix}")


def _flight_check_notes(mission, path: str, err) -> None:
    """The mission checker's findings, shown but not enforced: the simulator exists to show
    what happens, even for a formation the checker calls unsafe (e.g. overlapping slots)."""
    try:
        from companion.mission.validate import validate_mission

        problems = validate_mission(mission, path)
    except Exception:  # noqa: BLE001 - notes only; the run itself already succeeded
        return
    for p in problems:
        err.print(f"note: {p}", highlight=False, markup=False, soft_wrap=True)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from rich.console import Console

    from .engine import SimulationError, simulate

    console = Console()
    err = Console(stderr=True)
    if args.duration is not None and not args.duration > 0:
        err.print(f"companion simulate: --duration must be > 0 s, got {args.duration}")
        return 2
    if args.dt is not None and not args.dt > 0:
        err.print(f"companion simulate: --dt must be > 0 s, got {args.dt}")
        return 2
    laws = [x.strip() for x in args.compare.split(",") if x.strip()] if args.compare else None
    if args.compare is not None and not laws:
        err.print("companion simulate: --compare needs a comma-separated list of laws")
        return 2
    if laws and args.law:
        err.print("companion simulate: give either --law or --compare, not both")
        return 2
    avoidance = False if args.no_avoidance else None
    try:
        mission = load_mission(args.mission)
        from .checks import check_mission

        for law in laws or [args.law]:  # reject every bad law before running any
            check_mission(mission, args.mission, law, None, avoidance)
        runs = []
        for law in laws or [args.law]:
            res = simulate(
                mission,
                law=law,
                avoidance=avoidance,
                duration=args.duration,
                seed=args.seed,
                dt=args.dt,
                progress=not args.no_progress and console.is_terminal,
                safety_filter=False if args.no_filter else None,
            )
            res.source = args.mission
            runs.append(res)
    except MissionError as exc:
        err.print(f"[bold red]rejected[/]: {exc.path}", highlight=False, soft_wrap=True)
        for problem in exc.problems:
            err.print(f"  - {problem}", highlight=False, markup=False, soft_wrap=True)
        return 2
    except SimulationError as exc:
        err.print(f"run failed: {exc}", highlight=False, markup=False, soft_wrap=True)
        return 1
    _flight_check_notes(mission, args.mission, err)
    columns = [(_label(r), r.summary()) for r in runs]
    console.print(metrics_table(columns, f"{mission.name}: {Path(args.mission).name}"))
    if args.plot:
        from .plot import plot_result

        for r in runs:
            out = _suffixed(args.plot, r.law) if len(runs) > 1 else Path(args.plot)
            plot_result(r, out)
            console.print(f"plot: {out}")
    if args.json:
        if len(runs) == 1:
            doc: dict[str, Any] = json_ready(runs[0].summary())
        else:
            doc = {
                "mission": mission.name,
                "source": args.mission,
                "runs": {r.law: json_ready(r.summary()) for r in runs},
            }
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(doc, indent=2, sort_keys=False) + "\n")
        console.print(f"json: {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
