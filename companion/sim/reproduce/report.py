"""docs/reproduction.md from the experiments' entries (tables, figures, commentary)."""

from __future__ import annotations

import platform
from collections import Counter
from pathlib import Path
from typing import Any

from ..metrics import STEADY_FRACTION
from .claims import CLOSE, compare_claim
from .describe import describe
from .fmt import fmt
from .history import write_closing
from .notes import render_note

METRIC_ROWS = [
    ("min separation (m)", "min_separation_m"),
    ("  at time (s)", "min_separation_time_s"),
    ("  pair", "min_separation_pair"),
    ("first collision (s)", "first_collision_time_s"),
    ("collisions (pair-events)", "collisions"),
    ("warning-zone intrusions", "warning_intrusions"),
    ("min obstacle clearance (m)", "min_obstacle_clearance_m"),
    ("obstacle / geofence violations", "_violations"),
    ("formation error RMS (m)", "formation_error_rms_m"),
    ("formation error mean (m)", "formation_error_mean_m"),
    ("formation error steady (m)", "formation_error_steady_m"),
    ("formation error final (m)", "formation_error_final_m"),
    ("convergence time (s)", "convergence_time_s"),
    ("recovery after formation change (s)", "recovery_time_s"),
    ("mean detour recovery (s)", "mean_excursion_recovery_s"),
    ("at the target (s)", "target_reached_time_s"),
    ("final distance to the target (m)", "final_target_distance_m"),
    ("total path length (m)", "total_path_length_m"),
    ("flight time (s)", "flight_time_s"),
    ("arrival-time spread (s)", "arrival_time_spread_s"),
    ("energy proxy ∫\\|a\\|² dt", "total_energy_proxy"),
    ("simulated duration (s)", "duration_s"),
    ("speed (× real time)", "realtime_factor"),
]
BESIDE_ROWS = [r for r in METRIC_ROWS if r[1] not in {"total_energy_proxy", "realtime_factor"}]
FORMATION_KEYS = {
    "formation_error_rms_m",
    "formation_error_mean_m",
    "formation_error_steady_m",
    "formation_error_final_m",
    "convergence_time_s",
    "recovery_time_s",
    "mean_excursion_recovery_s",
}
CONVENTIONS = [
    "Vehicles start where the mission puts them, airborne, with `start_speed` along "
    "`start_heading`; no take-off phase is simulated (the papers start airborne).",
    "Control runs at the mission's `guidance.rate_hz`; the dynamics (`companion/core/dynamics.py`: "
    "first-order multicopter velocity loop with PX4-like limits, or the point-mass fixed-wing of "
    "virtual-guidance-route.txt) sub-step finely against their time constants "
    "(`companion/sim/engine.py`). Commands pass a limiter (safety speed caps, soft "
    "geofence/altitude clip) like PX4 would apply.",
    "Separation is the 3-D distance between vehicle centres, sampled every control tick; a "
    "*collision* is a pair going below `safety.collision_radius` (one event per entry), a "
    "*warning intrusion* the same for `safety.warning_radius`. The papers model point masses: "
    'their "distance reaches 0" is our separation falling below the collision radius.',
    "Formation error is |position − slot| for every vehicle except the leader and stalled "
    "drones; laws that fly their own reference (IAPF's virtual leader, VGR's morphing slots) "
    "report their slots and those are used. Steady state = mean RMS error over the last "
    f"{STEADY_FRACTION:.0%} of the run. Convergence/recovery = time until every vehicle stays within the tolerance "
    "(`companion/sim/metrics.py`); a detour's recovery = time from leaving the tolerance to "
    "re-entering it.",
    f"Verdicts: *agrees*/*differs* for outcomes; *close (±{CLOSE:.0%})*/*differs (±x%)* for measured "
    "numbers; *imposed*/*chosen* where the mission itself sets the quantity (no band is applied); "
    "*input, used* / *input, NOT used by the run* for setup values, checked against what the run "
    "flew. Runs under **As printed, beside ours** are shown, never judged.",
]


def _cell(m: dict, key: str, digits: int = 3) -> str:
    if m.get("plan") and key in FORMATION_KEYS:
        return "n/a (planner)"  # vehicles fly their own planned paths, not formation slots
    if key == "_violations":
        return f"{m.get('obstacle_violations', 0)} / {m.get('geofence_violations', 0)}"
    return fmt(m.get(key), digits)


def _node(x: Any) -> str:
    """A planner node: an int, or a tuple like ('start', ' of vehicle 1')."""
    if isinstance(x, (list, tuple)):
        return "".join(str(v) for v in x).split(" of ")[0]
    return str(x)


def _claims(e: dict) -> list[tuple[str, Any, str, str]]:
    m, exp = e.get("mission"), e["experiment"]
    if m is None or m.reference is None or not e["runs"]:
        return []
    rows = [
        (k, c, *compare_claim(k, c, e["runs"], m, exp.chosen))
        for k, c in m.reference.claims.items()
    ]
    return [_over_sweep(r, exp.sweep, e.get("sweep")) for r in rows]


def _over_sweep(row: tuple, sweep, cells: list[dict] | None) -> tuple:
    """A comparison claim re-judged over the sweep: one baseline's sign is not the verdict."""
    k, c, ours, verdict = row
    if sweep is None or k != sweep.claim or not cells:
        return row
    reds = [s["reduction"] for s in cells if s["reduction"] is not None]
    worse = sum(1 for r in reds if r <= 0)
    if not reds or not worse:
        return k, c, ours, f"{verdict} (in all {len(reds)} sweep cells)"
    return (
        k,
        c,
        ours,
        (
            f"depends on the baseline (same direction in {len(reds) - worse} of {len(reds)} sweep "
            f"cells, opposite in {worse}; {min(reds):+.0%} to {max(reds):+.0%})"
        ),
    )


def _word(verdict: str) -> str:
    """The verdict's word for the summary tally ("input NOT used" kept apart from "used")."""
    if verdict.startswith("input"):
        return "input NOT used" if "NOT" in verdict else "input used"
    return verdict.split(" (")[0]


def _summary_row(e: dict) -> str:
    exp, rows = e["experiment"], _claims(e)
    if not rows:
        return f"| {exp.title} | `missions/{exp.mission}.yaml` | {e['status']} | — | — | — | — |"
    outcome = [r for r in rows if not r[3].startswith(("input", "setup", "imposed", "chosen"))]
    k, c, ours, verdict = (outcome or rows)[0]
    words = Counter(_word(r[3]) for r in rows)
    tally = ", ".join(f"{n} {w}" for w, n in sorted(words.items()))
    return (
        f"| {exp.title} | `missions/{exp.mission}.yaml` | {e['status']} | {k} = {fmt(c)} | "
        f"{ours} | {verdict} | {tally} |"
    )


def _plan_table(w, r: dict) -> None:
    w(f"Planner's choice ({r['run_label']}):")
    w("")
    w(
        "| vehicle | path nodes | length (km) | speed (m/s) | T_a (s) | turn radius (m) | candidates (km) |"
    )
    w("|---|---|---|---|---|---|---|")
    for p in r["plan"]:
        nodes = " → ".join(_node(x) for x in p.get("nodes", []))
        w(
            f"| {p.get('id')} | {nodes} | {fmt(p.get('length_km'), 4)} | "
            f"{fmt(p.get('speed_mps'), 4)} | {fmt(p.get('arrival_s'), 5)} | "
            f"{fmt(p.get('turn_radius_m'), 4)} | {fmt(p.get('candidate_lengths_km'), 4)} |"
        )
    w("")


def _beside(w, e: dict) -> None:
    exp, m = e["experiment"], e["mission"]
    cols = list(e["runs"].values()) + list(e["beside"].values())
    w("**As printed, beside ours** (the paper's own formula or our variant next to the default)")
    w("")
    w("| run | what differs from the default |")
    w("|---|---|")
    for r in cols:
        w(f"| {r['run_label']} | {describe(r, m, exp.mission) or 'default (judged above)'} |")
    w("")
    w("| metric | " + " | ".join(r["run_label"] for r in cols) + " |")
    w("|---|" + "---|" * len(cols))
    for label, key in BESIDE_ROWS:
        if all(r.get(key) is None for r in cols) and key != "_violations":
            continue
        w(f"| {label} | " + " | ".join(_cell(r, key, 4) for r in cols) + " |")
    w("")
    for r in e["beside"].values():
        if r.get("plan"):
            _plan_table(w, r)


FILTER_ROWS = [
    ("min separation (m)", "min_separation_m"),
    ("collisions (pair-events)", "collisions"),
    ("warning-zone intrusions", "warning_intrusions"),
    ("obstacle / geofence violations", "_violations"),
    ("formation error RMS (m)", "formation_error_rms_m"),
    ("formation error final (m)", "formation_error_final_m"),
    ("convergence time (s)", "convergence_time_s"),
    ("total path length (m)", "total_path_length_m"),
    ("filter interventions (vehicle-ticks)", "filter_interventions"),
    ("filter boxed in (vehicle-ticks)", "filter_infeasible"),
]


def _filtered(w, e: dict) -> None:
    """Each judged run beside the same run with the safety filter under the law."""
    m = e["mission"]
    if not any(v.airframe == "multicopter" for v in m.vehicles):
        w("**With the safety filter**: not flown: every vehicle is fixed-wing, and the filter's")
        w("braking barriers assume a vehicle that can stop (docs/safety-filter.md).")
        w("")
        return
    pairs = [(e["runs"][k], f) for k, f in e["filtered"].items() if k in e["runs"]]
    if not pairs:
        return
    keep = m.safety.filter.keep_out or m.safety.warning_radius
    w(f"**With the safety filter** (the same runs, filter on, keep-out {fmt(keep)} m; shown, not")
    w("judged: the claims above are the law's own)")
    w("")
    heads = [h for r, _ in pairs for h in (r["run_label"], "+ filter")]
    w("| metric | " + " | ".join(heads) + " |")
    w("|---|" + "---|" * len(heads))
    for label, key in FILTER_ROWS:
        cells = [c for r, f in pairs for c in (_cell(r, key, 4), _cell(f, key, 4))]
        w(f"| {label} | " + " | ".join(cells) + " |")
    w("")


def filter_summary_rows(entries: list[dict]) -> list[str]:
    """One line per experiment: the closest approach and collisions without and with the filter."""
    out = []
    for e in entries:
        m, runs, filt = e.get("mission"), e.get("runs", {}), e.get("filtered", {})
        if m is None or not runs:
            continue
        title = e["experiment"].title
        if not filt:
            out.append(f"| {title} | fixed-wing: not filtered | | | |")
            continue
        for k, f in filt.items():
            r = runs.get(k)
            if r is None:
                continue
            out.append(
                f"| {title}: {r['run_label']} | {_cell(r, 'min_separation_m', 3)} / "
                f"{_cell(f, 'min_separation_m', 3)} | {_cell(r, 'collisions')} / "
                f"{_cell(f, 'collisions')} | {_cell(r, 'formation_error_rms_m', 3)} / "
                f"{_cell(f, 'formation_error_rms_m', 3)} | {_cell(f, 'filter_interventions')} |"
            )
    return out


def _sweep(w, e: dict) -> None:
    sw = e["experiment"].sweep
    w(
        f"**`{sw.claim}` over the baseline's `{sw.param}` and the trap** (judged runs above are one cell)"
    )
    w("")
    w(f"| mission | {sw.baseline} {sw.param} | RMS ours (m) | RMS {sw.baseline} (m) | reduction | "
      f"recovery ours / {sw.baseline} (s) | at target ours / {sw.baseline} |")  # fmt: skip
    w("|---|---|---|---|---|---|---|")
    for s in e["sweep"]:
        red = "—" if s["reduction"] is None else f"{s['reduction']:+.0%}"
        w(
            f"| {s['label']} (`{s['mission']}`) | {s['value']:g} | {fmt(s['ours_rms_m'])} | "
            f"{fmt(s['base_rms_m'])} | {red} | {fmt(s['ours_recovery_s'])} / "
            f"{fmt(s['base_recovery_s'])} | {fmt(s['ours_reaches_target'])} / "
            f"{fmt(s['base_reaches_target'])} |"
        )
    w("")


def _section(w, e: dict, img_dir: Path, law_docs: Path, missions: dict) -> None:
    exp, m = e["experiment"], e.get("mission")
    w(f"## {exp.title}")
    w("")
    law = m.guidance.law if m is not None else None
    doc = (
        f"[docs/guidance/{law}.md](guidance/{law}.md)"
        if law and (law_docs / f"{law}.md").exists()
        else "—"
    )
    w(f"- Paper: `shared/papers/{exp.paper}`")
    w(f"- Mission: `missions/{exp.mission}.yaml` · law `{law}` · law notes: {doc}")
    w(f"- Status: **{e['status']}**")
    w("")
    if e["status"] == "not yet available":
        w(f"`missions/{exp.mission}.yaml` is not in the tree yet; nothing was run.")
        w("")
        return
    for err in e["errors"]:
        w(f"- ⚠ {err}")
    if e["errors"]:
        w("")
    if m is None:
        return
    if m.reference is not None and m.reference.experiment:
        w(f"Paper's experiment: {m.reference.experiment}")
        w("")
    if e.get("assumptions"):
        w("**Setup and assumptions** (from the mission file):")
        w("")
        for line in e["assumptions"].splitlines():
            w(f"> {line}" if line else ">")
        w("")
    rows = _claims(e)
    if rows:
        w("**The paper's numbers beside ours**")
        w("")
        w("| claim | paper | ours | verdict |")
        w("|---|---|---|---|")
        for k, c, ours, verdict in rows:
            w(f"| `{k}` | {fmt(c)} | {ours} | {verdict} |")
        w("")
    if e["runs"]:
        w("**Our runs**")
        w("")
        runs = list(e["runs"].values())
        heads = [
            r["run_label"] + ("" if f"({r['law']})" in r["run_label"] else f" ({r['law']})")
            for r in runs
        ]
        w("| metric | " + " | ".join(heads) + " |")
        w("|---|" + "---|" * len(runs))
        for label, key in METRIC_ROWS:
            w(f"| {label} | " + " | ".join(_cell(r, key) for r in runs) + " |")
        w("")
        for r in runs:
            if r.get("plan"):
                _plan_table(w, r)
    if e.get("beside"):
        _beside(w, e)
    if e["runs"]:
        _filtered(w, e)
    if e.get("sweep"):
        _sweep(w, e)
    if e.get("compare_plot"):
        w(f"![{exp.title} — runs compared]({img_dir.name}/{e['compare_plot']})")
        w("")
    for r in e["runs"].values():
        if r.get("plot"):
            w(f"![{exp.title} — {r['run_label']}]({img_dir.name}/{r['plot']})")
            w("")
    w("**Where we differ and why**")
    w("")
    note = render_note(exp, e, missions)
    w(note if note else "_No commentary written yet; see the verdicts above and the law notes._")
    w("")


def verdicts(entries: list[dict]) -> dict[str, dict[str, dict[str, str]]]:
    """{mission stem: {claim: {"paper", "ours", "verdict"}}} as the claims tables show them."""
    return {
        e["experiment"].mission: {
            k: {"paper": fmt(c), "ours": ours, "verdict": v} for k, c, ours, v in _claims(e)
        }
        for e in entries
    }


def write_report(
    entries: list[dict],
    out: Path,
    img_dir: Path,
    law_docs: Path,
    inputs: dict[str, Any],
    missions: dict,
    baseline: dict[str, Any] | None = None,
    wall_s: float | None = None,
) -> None:
    lines: list[str] = []
    w = lines.append
    w("# Reproducing the papers' experiments")
    w("")
    n_m = sum(1 for p in inputs["files"] if p.startswith("missions/"))
    w(
        "Generated by `make reproduce` (`python -m companion.sim.reproduce`) — edit "
        "`companion/sim/reproduce/`, not this file. "
        f"Inputs hash `{inputs['hash']}`: sha256 over the {n_m} mission files flown and the "
        f"{len(inputs['files']) - n_m} project modules that ran, each listed with its own hash "
        "under `inputs` in `reproduction.json` (`tests/sim/test_reproduce.py` fails when they "
        f"no longer match the tree). Python {platform.python_version()} on a shared 2-core "
        "machine (speeds are indicative)"
        + (f"; this run took {wall_s / 60:.1f} min wall time." if wall_s is not None else ".")
    )
    w("")
    w(
        "Every experiment is a mission file in `missions/` flown by the deterministic lockstep "
        "simulator (`companion simulate`, the same dynamics code as the live mock) with the "
        "seed in the file. We compare *qualitative* claims (collision or not, which variant is "
        "better) and show our numbers beside the paper's; where the law as printed can run, its "
        "numbers are shown beside the default's. Re-run one experiment: `companion simulate "
        "missions/vvf_overlap.yaml [--no-avoidance] [--plot out.png] [--json out.json]`; "
        "re-generate this page: `make reproduce` (`--only STEM ...` for a subset)."
    )
    w("")
    w("## Summary")
    w("")
    w(
        "| experiment | mission | status | paper (first outcome claim) | ours | verdict | all verdicts |"
    )
    w("|---|---|---|---|---|---|---|")
    for e in entries:
        w(_summary_row(e))
    w("")
    w("### The same runs with the safety filter")
    w("")
    w(
        "Every judged run is flown a second time with the separation filter under the law "
        "(`safety_filter=True`, the mission's `safety.filter` settings, keep-out = its warning "
        "radius; docs/safety-filter.md). These runs are shown, never judged: the verdicts above "
        "are the law's own. Per experiment, the full table is under its section."
    )
    w("")
    w("| run | min separation (m): law / + filter | collisions: law / + filter | "
      "formation error RMS (m): law / + filter | filter interventions |")  # fmt: skip
    w("|---|---|---|---|---|")
    for row in filter_summary_rows(entries):
        w(row)
    w("")
    w("## Simulator conventions that matter for every experiment")
    w("")
    for c in CONVENTIONS:
        w(f"- {c}")
    w("")
    for e in entries:
        _section(w, e, img_dir, law_docs, missions)
    write_closing(w, baseline, verdicts(entries), {e["experiment"].mission for e in entries})
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines).rstrip() + "\n")
