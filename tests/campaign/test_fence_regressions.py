"""Fence breaches the filter-on campaign found (campaigns/default.yaml, first 40 scenarios),
kept as exported failures (``--export-failures``) and flown again as written.

All five were wind (and a dead neighbour) on the ``sim`` engine: the multicopter model flew
its velocity command through the air and drifted with the whole wind, so a hovering or
fence-hugging vehicle was carried out at wind speed, and the filter was handed the air
velocity, blind to the drift. PX4's velocity loop tracks the command over ground and its
integral action rejects a steady wind (docs/campaign.md, "Wind"). Each file records the
outcome it had before that fix (``fence_breach``).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from companion.campaign.runner import run_exported
from companion.mission.schema import Mission

DATA = Path(__file__).parent / "data"
FILES = sorted(DATA.glob("fence_breach_*.yaml"))
# 90-100 s flights of 4-8 vehicles (5-10 s each on a loaded machine): make test-slow. The two
# vgr ones (whole fleet out, 60 s) and tests/core's hovering-in-wind test stay in the suite.
LONG = {"fence_breach_00004", "fence_breach_00020", "fence_breach_00026"}
CASES = [pytest.param(f, marks=pytest.mark.slow) if f.stem in LONG else f for f in FILES]


def test_the_five_exported_breaches_are_here():
    assert [f.stem[-2:] for f in FILES] == ["04", "07", "19", "20", "26"]


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_exported_fence_breach_holds_the_fence(path):
    doc = yaml.safe_load(path.read_text())
    assert doc["outcome"] == "fence_breach"  # what it was when exported
    safety = Mission.model_validate(doc["mission"]).safety
    assert doc["drawn"]["filter"] and safety.filter.enabled
    row = run_exported(path)
    assert row["error"] is None, row.get("traceback")
    assert row["geofence_violations"] == 0, row
    assert row["min_geofence_margin_m"] > 0.0
    assert row["collisions"] == 0
    assert row["min_separation_m"] >= safety.warning_radius - 1e-6


def test_replay_refuses_a_spec_without_an_id(capsys):
    from companion.campaign.cli import main

    spec = Path(__file__).resolve().parents[2] / "campaigns" / "default.yaml"
    assert main(["replay", str(spec)]) == 2
    assert "not an exported scenario" in capsys.readouterr().err
    assert main(["replay", str(FILES[0]), "--filter", "off"]) == 2
