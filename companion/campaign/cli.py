"""``companion campaign``: randomized fault campaigns over the lockstep engines.

    companion campaign run SPEC.yaml --out DIR [--executor dask|pool|serial] [--workers N]
                           [--scheduler tcp://HOST:8786] [--filter on|off] [--scenarios N]
                           [--engine sim|agent] [--export-failures]
    companion campaign report DIR [--docs docs/campaign.md]
    companion campaign show SPEC.yaml ID        # the scenario's mission YAML and faults
    companion campaign replay SPEC.yaml ID      # fly one scenario again, print its row
    companion campaign replay FAILURE.yaml      # fly an exported failure again (no SPEC)

Exit status: 0 ran (whatever the outcomes), 2 the SPEC or options were rejected before
anything ran, 1 the run itself failed (e.g. no scheduler at that address).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml

from .spec import CampaignError, CampaignSpec, load_spec


def _on_off(text: str) -> bool:
    if text not in ("on", "off"):
        raise argparse.ArgumentTypeError(f"use on or off, not {text!r}")
    return text == "on"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="companion campaign", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="verb", required=True)
    r = sub.add_parser("run", help="run a SPEC's scenarios")
    r.add_argument("spec", help="campaign SPEC YAML (campaigns/default.yaml)")
    r.add_argument("--out", required=True, help="directory for results.jsonl/csv and report")
    r.add_argument("--executor", default="dask", choices=("dask", "pool", "serial"))
    r.add_argument("--workers", type=int, help="worker processes (default: the CPU count)")
    r.add_argument("--scheduler", help="address of a running Dask scheduler (tcp://HOST:8786)")
    r.add_argument("--filter", type=_on_off, help="override the SPEC's filter: on or off")
    r.add_argument("--engine", choices=("sim", "agent"), help="override the SPEC's engine")
    r.add_argument(
        "--formulation", choices=("cbf", "orca"), help="override the filter's formulation"
    )
    r.add_argument("--scenarios", type=int, help="override the SPEC's scenario count")
    r.add_argument(
        "--step-s", type=float, help="override the SPEC's step_s (agent engine's lockstep step)"
    )
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--no-report", action="store_true", help="results only, no summary/plots")
    r.add_argument(
        "--export-failures",
        action="store_true",
        help="write each scenario that is not ok as DIR/failures/<id>.yaml (mission + faults)",
    )
    rep = sub.add_parser("report", help="summary and plots from a results directory")
    rep.add_argument("dir", help="a campaign's --out directory")
    rep.add_argument("--docs", help="Markdown page to put the summary into (between markers)")
    rep.add_argument(
        "--section", default="report", help="marker name: <!-- campaign-SECTION:begin -->"
    )
    cmp = sub.add_parser("compare", help="two or more result directories side by side")
    cmp.add_argument("dirs", nargs="+", help="LABEL=DIR (or DIR: labelled by its name)")
    cmp.add_argument("--docs", help="Markdown page to put the table into (between markers)")
    cmp.add_argument("--section", default="compare", help="marker: <!-- campaign-SECTION:begin -->")
    for verb in ("show", "replay"):
        s = sub.add_parser(verb, help=f"{verb} one scenario of a SPEC")
        s.add_argument("spec", help="the SPEC (replay: or a --export-failures file, no ID)")
        s.add_argument("id", type=int, nargs="?" if verb == "replay" else None)
        s.add_argument("--filter", type=_on_off, help="override the SPEC's filter")
    return p


def _spec(args) -> CampaignSpec:
    spec = load_spec(args.spec)
    update = {}
    if getattr(args, "filter", None) is not None:
        update["filter"] = args.filter
    if getattr(args, "engine", None) is not None:
        update["engine"] = args.engine
    if getattr(args, "formulation", None) is not None:
        update["formulation"] = args.formulation
    if getattr(args, "step_s", None) is not None:
        update["step_s"] = args.step_s
    if getattr(args, "scenarios", None) is not None:
        if args.scenarios < 1:
            raise CampaignError("--scenarios", [f"--scenarios: must be >= 1, got {args.scenarios}"])
        update["scenarios"] = args.scenarios
    from .spec import parse_spec

    spec = parse_spec({**spec.model_dump(), **update}, args.spec)
    from .scenarios import require_filter_setting

    require_filter_setting(spec.filter)
    return spec


def _run(args) -> int:
    from rich.console import Console

    from .execute import run_campaign
    from .scenarios import filter_supported, generate

    if args.workers is not None and args.workers < 1:
        raise CampaignError("--workers", [f"--workers: must be >= 1, got {args.workers}"])
    if args.scheduler and args.executor != "dask":
        raise CampaignError("--scheduler", ["--scheduler needs --executor dask"])
    spec = _spec(args)
    console = Console(stderr=True)
    if not filter_supported():
        console.print(
            "note: this build's mission schema has no safety.filter; the missions fly "
            "without one (filter off)",
            highlight=False,
        )
    scenarios = generate(spec)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "spec.yaml").write_text(yaml.safe_dump(spec.model_dump(mode="json"), sort_keys=False))
    rows = run_campaign(
        scenarios,
        out,
        executor=args.executor,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
    )
    bad = [r for r in rows if r["outcome"] != "ok"]
    console.print(f"{len(rows)} scenarios, {len(bad)} not ok; results: {out / 'results.jsonl'}")
    if args.export_failures and bad:
        fail_dir = out / "failures"
        fail_dir.mkdir(exist_ok=True)
        by_id = {sc.id: sc for sc in scenarios}
        for r in bad:
            (fail_dir / f"{r['id']:05d}.yaml").write_text(_scenario_yaml(by_id[r["id"]], r))
        console.print(f"failures: {fail_dir} ({len(bad)})")
    if not args.no_report:
        from .report import write_report

        write_report(rows, out)
        console.print(f"summary: {out / 'summary.md'}")
    return 0


def _report(args) -> int:
    from .execute import read_rows
    from .report import splice, write_report

    rows = read_rows(args.dir)
    text = write_report(rows, args.dir)
    print(f"summary: {Path(args.dir) / 'summary.md'} ({len(rows)} scenarios)")
    if args.docs:
        import os

        rel = os.path.relpath(Path(args.dir), Path(args.docs).parent)
        try:
            splice(args.docs, text, rel, args.section)
        except ValueError as exc:
            raise CampaignError(args.docs, [str(exc)]) from None
        print(f"docs: {args.docs}")
    return 0


def _scenario_yaml(sc, row: dict | None = None) -> str:
    """A scenario as YAML: its faults, its outcome (if flown) and its mission document."""
    from .runner import drawn_fields
    from .scenarios import build_mission

    doc = build_mission(sc).model_dump(mode="json", exclude_defaults=True)
    head = {"scenario": sc.id, "seed": sc.seed, "engine": sc.engine, "faults": sc.faults}
    if row is not None:
        head["outcome"] = row["outcome"]
        head["min_separation_m"] = row.get("min_separation_m")
    # everything `companion campaign replay FILE` needs to fly it again without the SPEC
    return yaml.safe_dump({**head, "drawn": drawn_fields(sc), "mission": doc}, sort_keys=False)


def _show(args) -> int:
    from .scenarios import draw

    spec = _spec(args)
    if not 0 <= args.id < spec.scenarios:
        raise CampaignError("id", [f"id: {args.id} is not in 0..{spec.scenarios - 1}"])
    print(_scenario_yaml(draw(spec, args.id)))
    return 0


def _replay(args) -> int:
    from .runner import run_exported, run_scenario
    from .scenarios import draw

    if args.id is None:  # an exported failure file: flown as written, no SPEC needed
        if args.filter is not None:
            raise CampaignError("--filter", ["--filter: an exported file flies as written"])
        print(json.dumps(run_exported(args.spec), indent=2, sort_keys=True))
        return 0
    spec = _spec(args)
    if not 0 <= args.id < spec.scenarios:
        raise CampaignError("id", [f"id: {args.id} is not in 0..{spec.scenarios - 1}"])
    row = run_scenario(draw(spec, args.id))
    print(json.dumps(row, indent=2, sort_keys=True))
    return 0


def _compare(args) -> int:
    from .compare import compare_markdown
    from .execute import read_rows
    from .report import splice
    from .run_record import read_run

    runs, records = [], []
    for item in args.dirs:
        label, _, d = item.rpartition("=")
        path = Path(d)
        if not (path / "results.jsonl").exists():
            raise CampaignError(d, [f"{d}: no results.jsonl (not a campaign --out directory)"])
        runs.append((label or path.name, read_rows(path)))
        records.append(read_run(path))
    text = compare_markdown(runs, records)
    print(text)
    if args.docs:
        try:
            splice(args.docs, text, ".", args.section)
        except ValueError as exc:
            raise CampaignError(args.docs, [str(exc)]) from None
    return 0


VERBS = {"run": _run, "report": _report, "show": _show, "replay": _replay, "compare": _compare}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] not in VERBS and not argv[0].startswith("-"):
        argv = ["run", *argv]  # `companion campaign SPEC.yaml --out DIR` is `run`
    args = build_parser().parse_args(argv)
    try:
        return VERBS[args.verb](args)
    except CampaignError as exc:
        print(f"companion campaign: rejected: {exc.source}", file=sys.stderr)
        for p in exc.problems:
            print(f"  - {p}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"companion campaign: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
