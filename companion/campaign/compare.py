"""Two campaigns of the same scenarios side by side (``companion campaign compare A B``):
outcomes, safety figures, what the filter did and what it cost, one column per run.

Made for choosing by measurement (the filter's ``cbf`` against its ``orca`` formulation,
docs/safety-filter.md); any two result directories of the same SPEC compare. Only the
scenarios both contain are counted, so a run cut short compares on what it finished. The last
row counts the scenarios whose rows equal the first run's in every field but the timings: two
commits that fly the same (a speed change) show every scenario there.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .run_record import RunRecord

Row = dict[str, Any]


def _num(rows: Sequence[Row], key: str) -> np.ndarray:
    return np.array([float(r[key]) for r in rows if r.get(key) is not None], dtype=float)


def _stat(
    fn: Callable[[np.ndarray], float], digits: int = 2
) -> Callable[[Sequence[Row], str], str]:
    def cell(rows: Sequence[Row], key: str) -> str:
        x = _num(rows, key)
        return f"{fn(x):.{digits}f}" if len(x) else "-"

    return cell


def _count(pred: Callable[[Row], bool]) -> Callable[[Sequence[Row], str], str]:
    return lambda rows, key: str(sum(1 for r in rows if pred(r)))


ROWS: list[tuple[str, str, Callable[[Sequence[Row], str], str]]] = [
    ("scenarios ok", "outcome", _count(lambda r: r["outcome"] == "ok")),
    ("with a collision", "collisions", _count(lambda r: (r.get("collisions") or 0) > 0)),
    (
        "with a fence or obstacle breach",
        "",
        _count(
            lambda r: (r.get("geofence_violations") or 0) + (r.get("obstacle_violations") or 0) > 0
        ),
    ),  # fmt: skip
    ("with a pair inside keep-out", "", _count(lambda r: (r.get("warning_intrusions") or 0) > 0)),
    ("route not done", "", _count(lambda r: r.get("route_done") is False)),
    ("errors", "", _count(lambda r: r["outcome"] == "error")),
    ("min separation, worst (m)", "min_separation_m", _stat(np.min)),
    (
        "min separation, 5th percentile (m)",
        "min_separation_m",
        _stat(lambda x: np.percentile(x, 5)),
    ),
    ("min separation, median (m)", "min_separation_m", _stat(np.median)),
    ("formation error RMS, median (m)", "formation_error_rms_m", _stat(np.median)),
    ("path length per scenario, mean (m)", "total_path_length_m", _stat(np.mean, 0)),
    ("filter interventions per scenario, mean", "filter_interventions", _stat(np.mean, 0)),
    ("boxed-in vehicle-ticks, total", "filter_infeasible", _stat(np.sum, 0)),
    ("CPU s per scenario, mean", "cpu_time_s", _stat(np.mean)),
]


def compare_markdown(
    runs: Sequence[tuple[str, Sequence[Row]]],
    records: Sequence[RunRecord | None] | None = None,
) -> str:
    """A table with one column per (label, rows), over the scenario ids all runs share;
    ``records`` (each run's ``run.json``, None where there is none) add the runs' elapsed
    times, which are over all of each run's scenarios."""
    common = set.intersection(*({r["id"] for r in rows} for _, rows in runs))
    picked = [(label, [r for r in rows if r["id"] in common]) for label, rows in runs]
    lines = [
        f"{len(common)} scenarios flown by every run (same ids, same draws).",
        "",
        "| | " + " | ".join(label for label, _ in picked) + " |",
        "|---|" + "---|" * len(picked),
    ]
    for name, key, cell in ROWS:
        lines.append(f"| {name} | " + " | ".join(cell(rows, key) for _, rows in picked) + " |")
    if records is not None and any(rec is not None for rec in records):
        cells = [_elapsed(rec) for rec in records]
        lines.append("| campaign elapsed, whole run (min) | " + " | ".join(cells) + " |")
    base = {r["id"]: _outcome_fields(r) for r in picked[0][1]}
    same = [sum(_outcome_fields(r) == base[r["id"]] for r in rows) for _, rows in picked[1:]]
    lines.append(
        f"| rows equal to {picked[0][0]}'s, every field but the timings | - | "
        + " | ".join(str(n) for n in same)
        + " |"
    )
    return "\n".join(lines) + "\n"


TIMINGS = ("cpu_time_s", "wall_time_s")  # the machine's, not the flight's


def _elapsed(rec: RunRecord | None) -> str:
    if rec is None:
        return "-"
    done = "" if rec.complete else " (interrupted)"
    return f"{rec.elapsed_s / 60:.1f} for {rec.finished}{done}"


def _outcome_fields(row: Row) -> Row:
    """A row without its timings: equal for two runs of a scenario that flew the same."""
    return {k: v for k, v in row.items() if k not in TIMINGS}
