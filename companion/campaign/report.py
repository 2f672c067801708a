"""Campaign report: summary tables and plots from a results file, nothing hand-written.

``write_report(rows, out_dir)`` writes ``summary.md`` and three figures (minimum-separation
histogram and CDF, failures by fault kind, minimum separation per law) into ``out_dir``;
``splice(doc, summary)`` puts the summary between the report markers of a Markdown page
(docs/campaign.md), so the page's figures always come from a generator run.
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from .run_record import RunRecord, read_run
from .spec import FAULT_KINDS


def _kinds(row: dict[str, Any]) -> list[str]:
    k = row.get("fault_kinds") or "none"
    return [] if k == "none" else k.split(",")


def _fault_level(row: dict[str, Any]) -> str:
    n = len(_kinds(row))
    return (
        "none"
        if n == 0
        else ("1 fault" if n == 1 else f"{min(n, 3)}{'+' if n >= 3 else ''} faults")
    )


def _q(values: list[float], q: float) -> str:
    return f"{np.quantile(values, q):.2f}" if values else "—"


def _group_table(rows: list[dict[str, Any]], key, title: str) -> list[str]:
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        for k in key(r):
            groups[k].append(r)
    lines = [
        f"| {title} | scenarios | ok | collision | fence breach | warning intrusion | NaN "
        "| error | route not done | min sep. min (m) | p5 (m) | median (m) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in sorted(groups):
        g = groups[name]
        seps = [r["min_separation_m"] for r in g if r.get("min_separation_m") is not None]
        c = Counter(r["outcome"] for r in g)
        lines.append(
            f"| {name} | {len(g)} | {c['ok']} | {sum(r.get('collisions', 0) > 0 for r in g)} "
            f"| {sum((r.get('geofence_violations', 0) or 0) + (r.get('obstacle_violations', 0) or 0) > 0 for r in g)} "
            f"| {sum((r.get('warning_intrusions') or 0) > 0 for r in g)} "
            f"| {c['nan']} | {c['error']} | {sum(r.get('route_done') is False for r in g)} "
            f"| {min(seps):.2f} | {_q(seps, 0.05)} | {_q(seps, 0.5)} |"
            if seps
            else f"| {name} | {len(g)} | {c['ok']} | — | — | — | {c['nan']} | {c['error']} | — | — | — | — |"
        )
    return lines


def _filter_words(row: dict[str, Any]) -> str:
    if not row.get("filter"):
        return "off"
    form = row.get("formulation") or "cbf"
    return "on" if form == "cbf" else f"on ({form} formulation)"


def _filter_effect(rows: list[dict[str, Any]]) -> list[str]:
    """What the separation filter changed: how often it moved the law's command, how often it
    was boxed in, and the path flown (the on/off comparison puts the path lengths side by side)."""
    got = [r for r in rows if r.get("filter_interventions") is not None]
    paths = [r["total_path_length_m"] for r in rows if r.get("total_path_length_m") is not None]
    if not got:
        return []
    inter = [int(r["filter_interventions"]) for r in got]
    boxed = [int(r.get("filter_infeasible") or 0) for r in got]
    words = (
        f"Filter: it changed the law's command in {sum(inter)} vehicle-ticks over the "
        f"{len(got)} scenarios ({sum(i > 0 for i in inter)} scenarios with at least one "
        f"change, {np.mean(inter):.0f} per scenario on average); boxed in (no safe velocity, "
        f"braked toward the most clearance) in {sum(boxed)} vehicle-ticks in "
        f"{sum(b > 0 for b in boxed)} scenarios."
    )
    if paths:
        words += f" Path flown: {np.mean(paths):.0f} m per scenario (all vehicles)."
    return [words, ""]


def summary_markdown(
    rows: list[dict[str, Any]], figures: dict[str, str], run: RunRecord | None = None
) -> str:
    """The summary page: what ran, outcomes, tables per law, fault level and fault kind;
    ``run`` (the run record) adds the campaign's elapsed time."""
    if not rows:
        return "No scenarios in the results.\n"
    c = Counter(r["outcome"] for r in rows)
    wall = [r["wall_time_s"] for r in rows if r.get("wall_time_s") is not None]
    cpu = [r["cpu_time_s"] for r in rows if r.get("cpu_time_s") is not None]
    sim = sum(r.get("sim_seconds") or 0.0 for r in rows)
    first = rows[0]
    lines = [
        f"Campaign `{first.get('campaign')}`: {len(rows)} scenarios, engine `{first.get('engine')}`, "
        f"filter {_filter_words(first)}.",
        "",
        "| outcome | scenarios |",
        "|---|---|",
        *(f"| {k} | {v} |" for k, v in sorted(c.items())),
        "",
        f"Cost: {sum(wall):.1f} wall s, {sum(cpu):.1f} CPU s in the scenarios ({np.mean(cpu):.2f} s mean, "
        f"{max(cpu):.2f} s worst); {sim:.0f} simulated s, "
        f"{sim / max(sum(cpu), 1e-9):.0f} scenario-seconds per CPU second, "
        f"{sim / max(sum(wall), 1e-9):.0f} per wall second of a worker. At this mean, "
        f"1000 such scenarios take {1000 * np.mean(cpu) / 60:.0f} CPU minutes: "
        f"{1000 * np.mean(cpu) / 120:.0f} min on 2 idle cores, "
        f"{1000 * np.mean(wall) / 120:.0f} min at this run's wall time per scenario "
        "(a shared machine).",
        "",
        *([run.words(), ""] if run is not None else []),
        *(_filter_effect(rows) if first.get("filter") else []),
        "### Per law",
        "",
        *_group_table(rows, lambda r: [r["law"]], "law"),
        "",
        "### Per law and fault level",
        "",
        *_group_table(rows, lambda r: [f"{r['law']}, {_fault_level(r)}"], "law, faults"),
        "",
        "### Per mission template",
        "",
        *_group_table(rows, lambda r: [r.get("template") or "?"], "template"),
        "",
        "### Per fault kind (a scenario counts under each of its faults)",
        "",
        *_group_table(rows, lambda r: _kinds(r) or ["none"], "fault"),
        "",
    ]
    for title, name in figures.items():
        lines += [f"![{title}]({name})", ""]
    worst = sorted(
        (r for r in rows if r.get("min_separation_m") is not None),
        key=lambda r: r["min_separation_m"],
    )[:5]
    if worst:
        lines += [
            "### Closest approaches",
            "",
            "| id | law | shape | template | vehicles | faults | min sep. (m) | at (s) | outcome |",
            "|---|---|---|---|---|---|---|---|---|",
            *(
                f"| {r['id']} | {r['law']} | {r['shape']} | {r['template']} | {r['vehicles']} "
                f"| {r['fault_kinds']} | {r['min_separation_m']:.2f} "
                f"| {r.get('min_separation_time_s') or 0:.1f} | {r['outcome']} |"
                for r in worst
            ),
            "",
        ]
    errors = [r for r in rows if r["outcome"] == "error"]
    if errors:
        lines += ["### Errors", ""] + [f"- {r['id']}: `{r['error']}`" for r in errors[:20]] + [""]
    return "\n".join(lines)


def plot_figures(rows: list[dict[str, Any]], out: Path, prefix: str = "") -> dict[str, str]:
    """Write the figures; return {title: file name}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    seps = np.array([r["min_separation_m"] for r in rows if r.get("min_separation_m") is not None])
    radius = next((r["collision_radius_m"] for r in rows if r.get("collision_radius_m")), 1.0)
    names: dict[str, str] = {}

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    if len(seps):
        ax1.hist(seps, bins=min(40, max(5, len(seps) // 5)), color="tab:blue")
        xs = np.sort(seps)
        ax2.step(xs, np.arange(1, len(xs) + 1) / len(xs), where="post")
    for ax in (ax1, ax2):
        ax.axvline(radius, color="tab:red", ls="--", label=f"collision radius {radius:g} m")
        ax.set_xlabel("minimum separation over the scenario (m)")
        ax.grid(alpha=0.3)
    ax1.set_ylabel("scenarios")
    ax2.set_ylabel("share of scenarios")
    ax1.legend()
    fig.suptitle(f"Minimum separation, {len(seps)} scenarios")
    fig.tight_layout()
    names["Minimum separation: histogram and CDF"] = f"{prefix}min_separation.png"
    fig.savefig(out / names["Minimum separation: histogram and CDF"], dpi=110)
    plt.close(fig)

    kinds = ["none", *FAULT_KINDS]
    tot = Counter(k for r in rows for k in (_kinds(r) or ["none"]))
    bad = Counter(k for r in rows if r["outcome"] not in ("ok",) for k in (_kinds(r) or ["none"]))
    kinds = [k for k in kinds if tot[k]]
    fig, ax = plt.subplots(figsize=(8, 3.6))
    x = np.arange(len(kinds))
    ax.bar(x, [tot[k] for k in kinds], color="lightgray", label="scenarios")
    ax.bar(x, [bad[k] for k in kinds], color="tab:red", label="not ok")
    ax.set_xticks(x, kinds, rotation=20)
    ax.set_ylabel("scenarios")
    ax.set_title("Scenarios not ok, by fault kind")
    ax.legend()
    fig.tight_layout()
    names["Failures by fault kind"] = f"{prefix}failures_by_fault.png"
    fig.savefig(out / names["Failures by fault kind"], dpi=110)
    plt.close(fig)

    laws = sorted({r["law"] for r in rows})
    data = [
        [
            r["min_separation_m"]
            for r in rows
            if r["law"] == law and r.get("min_separation_m") is not None
        ]
        for law in laws
    ]
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.boxplot([d if d else [math.nan] for d in data])
    ax.set_xticks(np.arange(1, len(laws) + 1), laws)
    ax.axhline(radius, color="tab:red", ls="--")
    ax.set_ylabel("minimum separation (m)")
    ax.set_title("Minimum separation per law")
    fig.tight_layout()
    names["Minimum separation per law"] = f"{prefix}min_separation_per_law.png"
    fig.savefig(out / names["Minimum separation per law"], dpi=110)
    plt.close(fig)
    return names


def write_report(rows: list[dict[str, Any]], out_dir: str | Path, prefix: str = "") -> str:
    """summary.md and the figures in ``out_dir`` (with its run record, if any); returns the
    summary text."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures = plot_figures(rows, out, prefix)
    text = summary_markdown(rows, figures, read_run(out))
    (out / f"{prefix}summary.md").write_text(text)
    return text


def splice(doc: str | Path, summary: str, figure_dir: str, section: str = "report") -> None:
    """Replace the text between ``<!-- campaign-SECTION:begin/end -->`` in ``doc`` (figure
    links made relative to it)."""
    p = Path(doc)
    text = p.read_text()
    BEGIN, END = f"<!-- campaign-{section}:begin -->", f"<!-- campaign-{section}:end -->"
    if BEGIN not in text or END not in text:
        raise ValueError(f"{p}: no {BEGIN} ... {END} markers to put the report between")
    body = summary.replace("](", f"]({figure_dir}/")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    p.write_text(f"{head}{BEGIN}\n{body}\n{END}{tail}")
