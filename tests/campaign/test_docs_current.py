"""Every campaign figure in the docs is generated from committed results and current: each
section between ``<!-- campaign-NAME:begin/end -->`` markers is regenerated here from the
results it was made from, and a mismatch fails (rerun the command the page names)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from companion.campaign.compare import compare_markdown
from companion.campaign.execute import read_rows
from companion.campaign.report import summary_markdown
from companion.campaign.run_record import read_run

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
FIGURES = {
    "Minimum separation: histogram and CDF": "min_separation.png",
    "Failures by fault kind": "failures_by_fault.png",
    "Minimum separation per law": "min_separation_per_law.png",
}
# page, section -> the committed results it shows: one directory (a summary) or several
# labelled ones (a comparison)
SECTIONS: dict[tuple[str, str], str | list[tuple[str, str]]] = {
    ("campaign.md", "sample-sim"): "campaign/sample-sim",
    ("campaign.md", "sample-agent"): "campaign/sample-agent",
    ("campaign.md", "default-filter-on"): "campaign/default-filter-on",
    ("campaign.md", "agent-filter-on"): "campaign/agent-filter-on",
    ("campaign.md", "agent-filter-off"): "campaign/agent-filter-off",
    ("campaign.md", "agent-on-vs-off"): [
        ("filter on", "campaign/agent-filter-on"),
        ("filter off", "campaign/agent-filter-off"),
    ],
    ("campaign.md", "agent-speed"): [
        ("run 4", "campaign/agent-filter-on-run4"),
        ("run 5", "campaign/agent-filter-on-run5"),
        ("run 6", "campaign/agent-filter-on-run6"),
        ("run 7", "campaign/agent-filter-on"),
    ],
    ("campaign.md", "agent-step"): [
        ("step 0.05", "campaign/agent-filter-on"),
        ("step 0.02", "campaign/agent-step-0.02"),
    ],
    ("campaign.md", "agent-v1-filter-on"): "campaign/agent-v1-filter-on",
    ("campaign.md", "agent-v1-filter-off"): "campaign/agent-v1-filter-off",
    ("campaign.md", "agent-v1-on-vs-off"): [
        ("filter on", "campaign/agent-v1-filter-on"),
        ("filter off", "campaign/agent-v1-filter-off"),
    ],
    ("campaign.md", "report"): "campaign/short",
    ("safety-filter.md", "cbf-vs-orca"): [
        ("CBF", "campaign/cbf-vs-orca/cbf"),
        ("ORCA", "campaign/cbf-vs-orca/orca"),
    ],
}


def _section(page: Path, name: str) -> str:
    m = re.search(
        rf"<!-- campaign-{re.escape(name)}:begin -->\n(.*?)\n<!-- campaign-{re.escape(name)}:end -->",
        page.read_text(),
        re.S,
    )
    assert m, f"{page.name}: no campaign-{name} markers"
    return m.group(1)


def test_every_marked_section_is_listed_here():
    found = {
        (p.name, m)
        for p in DOCS.glob("*.md")
        for m in re.findall(r"<!-- campaign-([\w-]+):begin -->", p.read_text())
    }
    assert found == set(SECTIONS)


@pytest.mark.parametrize("key", sorted(SECTIONS), ids=lambda k: f"{k[0]}:{k[1]}")
def test_section_matches_its_committed_results(key):
    page = DOCS / key[0]
    source = SECTIONS[key]
    if isinstance(source, str):
        rows = read_rows(DOCS / source)
        rel = os.path.relpath(DOCS / source, page.parent)
        want = summary_markdown(rows, FIGURES, read_run(DOCS / source)).replace("](", f"]({rel}/")
    else:
        want = compare_markdown(
            [(label, read_rows(DOCS / d)) for label, d in source],
            [read_run(DOCS / d) for _, d in source],
        )
        want = want.replace("](", "](./")
    assert _section(page, key[1]) == want, f"{key}: stale; rerun the command {key[0]} names"
