"""The filter wired in: mission YAML ``safety.filter``, the simulator, ``--no-filter`` and the
agent in lockstep (the same SeparationFilter everywhere)."""

from __future__ import annotations

import json
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest

from companion.guidance import LAW_REGISTRY
from companion.launch.lockstep import fly_lockstep
from companion.mission.loader import MissionError, load_mission, load_mission_text
from companion.sim import simulate, testing
from companion.sim.cli import main as simulate_main

SWAP = """
name: swap
vehicles:
  - {id: 1, start: [0, 0, 0]}
  - {id: 2, start: [20, 0.5, 0]}
formation:
  leader: virtual
  shape: custom
  offsets: {1: [20, 0, 0], 2: [0, 0, 0]}
route:
  start: [0, 0, 5]
  speed: 1.0
  waypoints: [{pos: [15, 0, 5], acceptance_radius: 1.0}]
guidance: {law: sim_slot, rate_hz: 20, params: {avoidance: false}}
safety: {collision_radius: 1.0, warning_radius: 3.0, min_separation: 2.0SAFETY}
takeoff_altitude: 5.0
duration: 15
"""


@pytest.fixture(autouse=True)
def slot_law(monkeypatch: pytest.MonkeyPatch) -> None:
    """The simulator's test law flies straight at its slot: blind to the others."""
    monkeypatch.setitem(LAW_REGISTRY, testing.NAME, f"{testing.__name__}:SlotTracker")


def swap(extra: str = "") -> str:
    return SWAP.replace("SAFETY", extra)


def min_sep(positions: np.ndarray) -> float:
    n = positions.shape[1]
    return min(
        float(np.linalg.norm(positions[:, i] - positions[:, j], axis=1).min())
        for i, j in combinations(range(n), 2)
    )


@pytest.mark.parametrize(
    "text, enabled",
    [("", True), (", filter: on", True), (", filter: off", False), (", filter: 'off'", False),
     (", filter: {enabled: false}", False), (", filter: {keep_out: 4.0, lag_s: 0.5}", True)],
)  # fmt: skip
def test_mission_key_on_off_and_parameters(text: str, enabled: bool) -> None:
    m = load_mission_text(swap(text))
    assert m.safety.filter.enabled is enabled


@pytest.mark.parametrize(
    "text, where",
    [(", filter: {keep_out: -1}", "keep_out"), (", filter: {lag: 1}", "lag"),
     (", filter: {alpha: .nan}", "alpha"), (", filter: maybe", "filter")],
)  # fmt: skip
def test_bad_filter_parameters_are_named(text: str, where: str) -> None:
    with pytest.raises(MissionError) as exc:
        load_mission_text(swap(text), "swap.yaml")
    assert "filter" in str(exc.value) and where in str(exc.value)


def test_simulator_filter_keeps_the_swap_apart() -> None:
    m = load_mission_text(swap())
    on = simulate(m)
    off = simulate(load_mission_text(swap(", filter: off")))
    assert on.safety_filter and not off.safety_filter
    assert off.metrics["collisions"] >= 1  # the law alone collides
    assert on.metrics["collisions"] == 0
    assert on.metrics["min_separation_m"] >= 3.0
    assert on.metrics["filter_interventions"] > 0 and off.metrics["filter_interventions"] == 0
    assert on.metrics["formation_error_final_m"] < 0.5  # and it still gets there


def test_simulate_cli_no_filter(tmp_path: Path) -> None:
    path = tmp_path / "swap.yaml"
    path.write_text(swap())
    for flag, filtered in (([], True), (["--no-filter"], False)):
        out = tmp_path / f"{filtered}.json"
        assert simulate_main([str(path), "--no-progress", "--json", str(out), *flag]) == 0
        doc = json.loads(out.read_text())
        assert doc["safety_filter"] is filtered
        assert (doc["collisions"] == 0) is filtered


async def test_agent_lockstep_head_on_keeps_out() -> None:
    """The real agent stack (link, swarm bus, failsafes, mock vehicles) with the filter."""
    mission = load_mission_text(swap())
    on = await fly_lockstep(mission, max_time_s=60.0, upload=False)
    assert [r.outcome for r in on.results] == ["completed"] * 2
    assert all(r.formation_time_s > 5.0 for r in on.results)
    assert min_sep(on.positions) >= mission.safety.warning_radius
    assert sum(r.filter_interventions for r in on.results) > 0
    off = await fly_lockstep(mission, max_time_s=60.0, upload=False, safety_filter=False)
    assert min_sep(off.positions) < mission.safety.warning_radius
    assert all(r.filter_interventions == 0 for r in off.results)


async def test_agent_lockstep_head_on_with_300ms_latency_keeps_out() -> None:
    """The same swap with 300 ms (+ 50 ms jitter) on every vehicle link, both directions."""
    from companion.launch.lockstep import LinkFaults

    # take off to PX4's default MIS_TAKEOFF_ALT (2.5 m): at 300 ms the set-up's parameter set
    # trips over a late echo (the set-up bug issue 18 lists; not the filter's business)
    mission = load_mission_text(swap().replace("takeoff_altitude: 5.0", "takeoff_altitude: 2.5"))
    faults = {vid: LinkFaults(latency_s=0.3, jitter_s=0.05, seed=vid) for vid in mission.ids}
    on = await fly_lockstep(mission, max_time_s=60.0, upload=False, link_faults=faults)
    assert [r.outcome for r in on.results] == ["completed"] * 2
    assert all(r.formation_time_s > 5.0 for r in on.results)
    assert min_sep(on.positions) >= mission.safety.warning_radius
    faults = {vid: LinkFaults(latency_s=0.3, jitter_s=0.05, seed=vid) for vid in mission.ids}
    off = await fly_lockstep(
        mission, max_time_s=60.0, upload=False, link_faults=faults, safety_filter=False
    )
    assert min_sep(off.positions) < mission.safety.warning_radius


def test_paper_missions_still_load_with_the_filter_default() -> None:
    m = load_mission(Path(__file__).parents[2] / "missions" / "demo.yaml")
    assert m.safety.filter.enabled and m.safety.filter.keep_out is None


def test_fly_and_run_take_no_filter() -> None:
    from companion.agent import run_cli
    from companion.agent.options import filter_from_args
    from companion.launch import fly_cli

    fly = fly_cli.build_parser()
    assert filter_from_args(fly.parse_args(["m.yaml", "--no-filter"])) is False
    assert filter_from_args(fly.parse_args(["m.yaml"])) is None
    run = run_cli.build_parser()
    base = ["--connect", "udpin://127.0.0.1:14540", "--mission", "m.yaml", "--vehicle", "1"]
    assert filter_from_args(run.parse_args([*base, "--no-filter"])) is False
    assert filter_from_args(run.parse_args(base)) is None


def test_validate_warns_about_slots_inside_the_keep_out() -> None:
    from companion.mission.validate import validate_mission

    tight = swap().replace(
        "offsets: {1: [20, 0, 0], 2: [0, 0, 0]}", "offsets: {1: [3, 0, 0], 2: [0, 0, 0]}"
    )
    probs = validate_mission(load_mission_text(tight), "tight.yaml")
    assert [p.severity for p in probs if "keep-out" in p.message] == ["warning"]
    off = validate_mission(load_mission_text(tight.replace("2.0}", "2.0, filter: off}")), "t.yaml")
    assert not [p for p in off if "keep-out" in p.message]
