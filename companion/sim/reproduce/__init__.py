"""``make reproduce``: fly every paper experiment in the simulator and write the report.

Writes ``docs/reproduction.md`` (each paper's reported numbers beside ours, the printed form
of a law beside our default where it runs, the setup we assumed, where we differ and why),
``docs/reproduction.json`` (every run's metrics and the inputs hash) and the figures in
``docs/img/``. Exits 1 when a run fails or an experiment has no result; a claim that is not
reproduced is a verdict in the report, not a failure. The text is generated: change
``experiments.py`` (what is flown, the commentary) or the modules beside it, not the output.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from . import inputs as inputs_mod
from .claims import compare_claim
from .experiments import EXPERIMENTS, Experiment, Run
from .history import load_baseline, save_baseline
from .notes import render_note
from .report import verdicts, write_report
from .runner import Flights, run_experiment

ROOT = Path(__file__).resolve().parents[3]

__all__ = ["EXPERIMENTS", "Experiment", "Run", "compare_claim", "main", "render_note", "ROOT"]


def _json_entry(e: dict, claims: dict) -> dict:
    return {
        "status": e["status"],
        "verdicts": claims,
        "errors": e["errors"],
        "runs": e["runs"],
        "beside": e.get("beside", {}),
        "filtered": e.get("filtered", {}),
        "sweep": e.get("sweep"),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m companion.sim.reproduce", description=__doc__)
    p.add_argument("--missions-dir", type=Path, default=ROOT / "missions")
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "reproduction.md")
    p.add_argument("--img-dir", type=Path, default=None, help="default: <out dir>/img")
    p.add_argument("--only", nargs="*", help="mission stems to run (default: all)")
    p.add_argument("--fast", action="store_true", help="only the experiments the tests rerun")
    p.add_argument("--duration", type=float, help="cap every run (quick checks)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument(
        "--baseline",
        type=Path,
        default=ROOT / "docs" / "reproduction-baseline.json",
        help="verdicts the closing note compares with",
    )
    p.add_argument(
        "--baseline-from",
        type=Path,
        metavar="OLD_MD",
        help="write --baseline from an earlier report's claims tables and exit",
    )
    p.add_argument("--baseline-source", default="an earlier report", help="its description")
    args = p.parse_args(argv)
    if args.baseline_from:
        n = save_baseline(args.baseline_from, args.baseline, args.baseline_source)
        print(f"wrote {args.baseline} ({n} claims)")
        return 0
    img_dir = args.img_dir or args.out.parent / "img"
    if args.only:
        unknown = sorted(set(args.only) - {e.mission for e in EXPERIMENTS})
        if unknown:
            print(f"unknown experiment(s): {', '.join(unknown)}", file=sys.stderr)
            return 2
    chosen = [
        e
        for e in EXPERIMENTS
        if (not args.only or e.mission in args.only) and (not args.fast or e.fast)
    ]
    flights = Flights(args.missions_dir, img_dir, args.duration, not args.no_plots, progress=True)
    entries, start = [], time.perf_counter()
    for exp in chosen:
        t0 = time.perf_counter()
        print(f"{exp.mission}:", flush=True)
        e = run_experiment(exp, flights)
        print(f"{exp.mission}: {e['status']} ({time.perf_counter() - t0:.1f} s)", flush=True)
        for err in e["errors"]:
            print(f"  {err}", flush=True)
        entries.append(e)
    table = inputs_mod.inputs_table(ROOT, flights.files | inputs_mod.loaded_code(ROOT))
    inputs = {"hash": inputs_mod.combined(table), "files": table}
    baseline = load_baseline(args.baseline)
    docs = ROOT / "docs" / "guidance"
    wall = time.perf_counter() - start
    write_report(entries, args.out, img_dir, docs, inputs, flights.missions, baseline, wall)
    claims = verdicts(entries)
    doc = {
        "inputs": inputs,
        "experiments": {
            e["experiment"].mission: _json_entry(e, claims[e["experiment"].mission])
            for e in entries
        },
    }
    json_path = args.out.with_suffix(".json")
    json_path.write_text(json.dumps(doc, indent=1, default=str) + "\n")
    print(f"wrote {args.out}, {json_path} and figures in {img_dir}")
    failed = [e["experiment"].mission for e in entries if e["status"] != "ran" or e["errors"]]
    if failed:
        print(f"runs failed or missing: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0
