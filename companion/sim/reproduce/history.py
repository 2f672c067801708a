"""The closing note: every verdict that changed against a baseline report, before and after.

The baseline (``docs/reproduction-baseline.json``) holds the verdicts of an earlier
``docs/reproduction.md``, read back from its claims tables by ``verdicts_from_md`` (``python -m
companion.sim.reproduce --baseline-from OLD.md``); the note is then recomputed at every
regeneration, so it keeps listing what changed since that report instead of going empty.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

_MISSION = re.compile(r"^- Mission: `missions/([^`]+)\.yaml`")
_ROW = re.compile(r"^\| `([^`]+)` \| (.*) \| (.*) \| (.*) \|$")


def verdicts_from_md(text: str) -> dict[str, dict[str, dict[str, str]]]:
    """{mission stem: {claim: {"paper", "ours", "verdict"}}} from a report's claims tables."""
    out: dict[str, dict[str, dict[str, str]]] = {}
    stem: str | None = None
    in_claims = False  # only ever true under a mission's heading (stem set)
    for line in text.splitlines():
        if line.startswith("## "):
            stem, in_claims = None, False
        elif (m := _MISSION.match(line)) is not None:
            stem = m.group(1)
        elif line.startswith("**The paper's numbers beside ours**"):
            in_claims = stem is not None
        elif in_claims and line.startswith("**"):
            in_claims = False
        elif in_claims and stem is not None and (r := _ROW.match(line)) is not None:
            key, paper, ours, verdict = r.groups()
            out.setdefault(stem, {})[key] = {"paper": paper, "ours": ours, "verdict": verdict}
    return out


def save_baseline(md: Path, dest: Path, source: str) -> int:
    """Write the baseline file from an earlier report; returns the number of claims read."""
    verdicts = verdicts_from_md(md.read_text())
    dest.write_text(json.dumps({"source": source, "verdicts": verdicts}, indent=1) + "\n")
    return sum(len(v) for v in verdicts.values())


def load_baseline(path: Path | None) -> dict[str, Any] | None:
    if path is None or not path.exists():
        return None
    return json.loads(path.read_text())


def _word(verdict: str) -> str:
    """The verdict without its parenthesis: "close (±15%)" and "close (±5%)" are one word."""
    return verdict.split(" (")[0].strip("*")


def changed_verdicts(
    baseline: dict[str, Any], now: dict[str, dict[str, dict[str, str]]]
) -> list[tuple[str, str, str, str, str]]:
    """(stem, claim, before, after, ours now) for every claim whose verdict word changed,
    was added or was dropped."""
    rows = []
    before_all = baseline.get("verdicts", {})
    for stem in sorted(set(before_all) | set(now)):
        before, after = before_all.get(stem, {}), now.get(stem, {})
        for key in [*after, *(k for k in before if k not in after)]:
            b = before.get(key, {}).get("verdict", "(no such claim)")
            a = after.get(key, {}).get("verdict", "(not judged now)")
            if _word(a) != _word(b):
                rows.append((stem, key, b, a, after.get(key, {}).get("ours", "—")))
    return rows


def write_closing(w, baseline: dict[str, Any] | None, now: dict, stems: set[str]) -> None:
    """The "Changed verdicts" section (only the experiments this run flew)."""
    w("## Changed verdicts")
    w("")
    if baseline is None:
        w("_No baseline report to compare with (`docs/reproduction-baseline.json`)._")
        w("")
        return
    rows = [r for r in changed_verdicts(baseline, now) if r[0] in stems]
    w(
        f"Against {baseline.get('source', 'the baseline report')}: each claim whose verdict "
        f"changed ({len(rows)}), recomputed from this run."
    )
    w("")
    if not rows:
        w("_None._")
        w("")
        return
    w("| mission | claim | before | after | ours now |")
    w("|---|---|---|---|---|")
    for stem, key, b, a, ours in rows:
        w(f"| `{stem}` | `{key}` | {b} | {a} | {ours} |")
    w("")
