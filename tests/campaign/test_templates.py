"""The campaign's mission templates beyond route and crossing: head-on swaps between two
groups and formation changes, on both engines, plus wind and a mid-air stall on the agent
engine (the mock models both now)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from companion.campaign import draw, generate, load_spec, parse_spec, run_scenario
from companion.campaign.scenarios import build_mission, two_rows

ROOT = Path(__file__).resolve().parents[2]

AGENT = {
    "name": "tpl",
    "seed": 3,
    "scenarios": 1,
    "engine": "agent",
    "filter": True,
    "laws": ["vvf"],
    "templates": ["head_on"],
    "vehicles": [2, 2],
    "duration_s": [30.0, 30.0],
    "spacing_m": [5.0, 5.0],
    "speed": [2.0, 2.0],
    "faults": {},
}


def test_templates_added_later_never_move_a_spec_that_does_not_list_them():
    """The committed sim campaign (route and crossing only) draws the same scenarios."""
    spec = load_spec(ROOT / "campaigns" / "default.yaml")
    assert spec.templates == ["route", "crossing"]
    path = ROOT / "docs" / "campaign" / "default-filter-on" / "results.jsonl"
    rows = {r["id"]: r for r in map(json.loads, path.read_text().splitlines()[:60])}
    keys = ("seed", "law", "shape", "template", "vehicles", "spacing_m", "speed", "fault_kinds")
    for k, row in rows.items():
        now = draw(spec, k).as_row()
        assert {x: now[x] for x in keys} == {x: row[x] for x in keys}, k


def test_head_on_rows_swap_straight_through_each_other():
    spec = parse_spec({**AGENT, "vehicles": [3, 8], "scenarios": 20, "engine": "sim"})
    for sc in generate(spec):
        m = build_mission(sc)
        f = m.formation
        assert f.shape == "custom" and len(f.changes) == 1
        gap = sc.changes[0][2]
        assert 2 * sc.spacing_m <= gap <= 4 * sc.spacing_m
        before, after = f.offsets, f.changes[0].offsets
        assert f.changes[0].at_time == sc.swap_at_s and 0 < sc.swap_at_s < sc.duration_s
        front = [v for v, o in before.items() if o[0] > 0]
        assert len(front) == (sc.vehicles + 1) // 2
        for vid, (fwd, right, _) in before.items():
            assert after[vid] == (-fwd, right, 0.0)  # straight along the rows' axis
        # every vehicle of the back row faces one of the front row on the same line
        for vid in set(before) - set(front):
            assert any(before[u][1] == before[vid][1] for u in front)
        # planners fly to the swapped slots: the front row's goals lie behind the back row's
        fwd = np.array(
            [np.cos(np.radians(m.route.start_heading)), np.sin(np.radians(m.route.start_heading))]
        )
        g = {v.id: np.array(v.goal[:2]) @ fwd for v in m.vehicles}
        s = {v.id: np.array(v.start[:2]) @ fwd for v in m.vehicles}
        for u in front:
            assert s[u] - min(s.values()) == pytest.approx(gap, abs=0.05)
            assert g[u] == pytest.approx(min(g.values()), abs=0.05)


def test_two_rows_pair_up_across_the_gap():
    rows = two_rows(5, 4.0, 12.0)
    assert [rows[v][0] for v in range(1, 6)] == [6.0, 6.0, 6.0, -6.0, -6.0]
    assert [rows[v][1] for v in range(1, 6)] == [-4.0, 0.0, 4.0, -4.0, 0.0]


def test_formation_change_switches_shape_at_waypoints():
    spec = parse_spec({**AGENT, "templates": ["formation_change"], "vehicles": [3, 8], "scenarios": 30, "engine": "sim"})  # fmt: skip
    seen = set()
    for sc in generate(spec):
        m = build_mission(sc)
        ch = m.formation.changes
        assert 1 <= len(ch) <= 2 and [c.at_waypoint for c in ch] == list(range(len(ch)))
        assert all(c.shape != sc.shape and c.shape in spec.shapes for c in ch)
        assert all(sc.spacing_m <= c.spacing <= 1.5 * sc.spacing_m for c in ch)
        seen |= {c.shape for c in ch}
    assert len(seen) >= 4


def test_head_on_swap_on_the_agent_engine_keeps_out_with_the_filter_only():
    """Two vehicles swap rows head-on, flown by the real agents: the law (vvf, its own
    avoidance on) alone passes them closer than keep-out; the filter keeps them outside."""
    sc = draw(parse_spec(AGENT), 0)
    keep_out = build_mission(sc).safety.warning_radius
    on = run_scenario(sc)
    off = run_scenario(dataclasses.replace(sc, filter=False))
    for r in (on, off):
        assert r["outcome"] != "error", r.get("traceback")
        assert r["agents_completed"] == 2, r["agent_reasons"]
    assert off["min_separation_m"] < keep_out  # the template does make them meet
    assert on["min_separation_m"] >= keep_out and on["outcome"] == "ok"
    assert on["filter_interventions"] > 0 and off["filter_interventions"] == 0


def test_stall_and_wind_on_the_agent_engine(caplog):
    """A vehicle stalls mid-air (hovers, deaf) in a gusting wind: it stays where it stalled,
    its agent notices and announces health 0 (its neighbours then avoid it alone), the others
    go round it and finish; the scenario counts as done without it."""
    import asyncio
    import logging

    caplog.set_level(logging.WARNING, logger="companion.agent.agent")

    from companion.campaign.runner import wind_function
    from companion.launch.lockstep import fly_lockstep

    spec = parse_spec({**AGENT, "templates": ["route"], "vehicles": [3, 3], "speed": [3.5, 3.5]})
    gusts = {"speed": 2.0, "gust": 1.0, "gust_period_s": 6.0, "direction_deg": 45.0}
    sc = dataclasses.replace(
        draw(spec, 0), faults={"dead_neighbour": {"at_s": 14.0, "vehicle": 2}, "wind": gusts}
    )
    row = run_scenario(sc)
    assert row["outcome"] == "ok", (row.get("traceback"), row.get("agent_reasons"))
    outcomes = dict(x.split(":") for x in row["agent_outcomes"].split(","))
    assert outcomes["1"] == outcomes["3"] == "completed"
    deaf = [
        r.getMessage() for r in caplog.records if "not following its setpoints" in r.getMessage()
    ]
    assert deaf and all(m.startswith("vehicle 2:") for m in deaf), deaf
    assert row["not_tracking_events"] == len(deaf)
    rep = asyncio.run(
        fly_lockstep(
            build_mission(sc), max_time_s=70.0, wind=wind_function(gusts), stalls={2: 14.0}
        )
    )
    t, p = rep.times, rep.positions
    after = t >= 16.0  # vehicle 2 has braked to its hover
    assert t[-1] > 26.0
    held = p[after, 1]
    # told to fly the route at 2 m/s, it goes nowhere; only the gusts move it about (a
    # hover is a zero velocity command, as in the sim engine: no position hold)
    assert np.ptp(held[:, :2], axis=0).max() < 2.0
    assert -held[:, 2].max() > 5.0  # in the air, not fallen
    assert np.ptp(p[after][:, [0, 2], :2], axis=0).max() > 8.0  # the others flew on


def test_every_template_keeps_the_scenario_id():
    spec = parse_spec({**AGENT, "templates": ["route", "crossing", "head_on", "formation_change"], "scenarios": 40})  # fmt: skip
    scs = generate(spec)
    assert [s.id for s in scs] == list(range(40))
    assert {s.template for s in scs} == set(spec.templates)
