"""Mission and plan loading is bounded: each hostile file gets a clear error, quickly.

The pytest timeouts are hang guards (a hang was seen: the alias bomb), not speed claims.
"""

from __future__ import annotations

import json
import logging
import textwrap
from pathlib import Path

import pytest
import yaml

from companion.mission import MissionError, bounded, load_mission
from companion.mission.bounded import MB, BoundError, Limits
from companion.mission.loader import parse_mission
from companion.mission.problems import LineIndex
from companion.mission.qgc import PlanError, read_plan

GOOD = textwrap.dedent(
    """\
    name: t
    vehicles:
      - id: 1
        start: [0, 0, 0]
      - id: 2
        start: [0, 5, 0]
    route:
      waypoints:
        - pos: [10, 0, 5]
    """
)


def billion_laughs(levels: int = 9) -> str:
    """The classic bomb: 9 levels of 9 aliases each, 9^9 (387 M) values when expanded."""
    out = ["name: &l0 lol"]
    for i in range(1, levels + 1):
        out.append(f"x{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]")
    out.append("vehicles: [{id: 1}]")
    return "\n".join(out) + "\n"


def problems_of(text: str, limits: Limits | None = None) -> list:
    mission, problems = parse_mission(text, "m.yaml", limits)
    assert mission is None
    assert problems, "a rejected mission must say why"
    return problems


@pytest.mark.timeout(10)
def test_alias_bomb_is_refused_with_its_line(tmp_path: Path) -> None:
    f = tmp_path / "bomb.yaml"
    f.write_text(billion_laughs())
    with pytest.raises(MissionError) as ei:
        load_mission(f)
    (p,) = ei.value.details
    assert "alias bomb" in p.message and "100000" in p.message
    assert p.line is not None and 2 <= p.line <= 11
    assert str(f) in str(ei.value)


@pytest.mark.timeout(10)
def test_duplicate_key_walk_visits_an_aliased_node_once() -> None:
    # within the node cap, but the walk must not multiply: one duplicate is one report
    text = "a: &a {k: 1, k: 2}\nb: [*a, *a, *a, *a]\n"
    assert len(LineIndex.from_text(text).duplicate_keys()) == 1


def test_small_aliases_still_load() -> None:
    text = GOOD.replace("start: [0, 0, 0]", "start: &s [0, 0, 0]") + "    - pos: *s\n"
    mission, problems = parse_mission(text, "m.yaml")
    assert problems == [] and mission is not None
    assert len(mission.route.waypoints) == 2


def test_recursive_alias_is_refused() -> None:
    (p,) = problems_of("name: t\nvehicles: &v [{id: 1}, *v]\n")
    assert "refers to a node that contains it" in p.message and p.line == 2


@pytest.mark.timeout(10)
@pytest.mark.parametrize("flow", [True, False])
def test_deep_nesting_is_refused_not_a_recursion_error(flow: bool) -> None:
    n = 5000
    if flow:
        text = "name: t\nvehicles: " + "[" * n + "]" * n + "\n"
    else:
        text = "name: t\n" + "".join("  " * i + f"k{i}:\n" for i in range(200))
    (p,) = problems_of(text)
    assert "nest" in p.message and p.line is not None  # ours, or libyaml's own flow limit


@pytest.mark.timeout(10)
def test_deep_nesting_refused_by_the_pure_python_loader_too(monkeypatch) -> None:
    """Without libyaml's own flow limit, the event pass still stops it before recursion."""
    monkeypatch.setattr(bounded, "LOADER", yaml.SafeLoader)
    (p,) = problems_of("vehicles: " + "[" * 3000 + "]" * 3000 + "\n")
    assert f"nested deeper than {Limits().max_depth} levels" in p.message and p.line == 1


@pytest.mark.timeout(10)
def test_oversize_file_is_refused_before_it_is_read_whole(tmp_path: Path) -> None:
    f = tmp_path / "big.yaml"
    with f.open("w") as fh:
        fh.write(GOOD)
        fh.write("# " + "x" * 1000 + "\n" * 1)
        for _ in range(50_000):  # ~50 MB of comments
            fh.write("# " + "x" * 1000 + "\n")
    with pytest.raises(MissionError) as ei:
        load_mission(f)
    assert "larger than 4 MB" in str(ei.value) and "COMPANION_MAX_FILE_MB" in str(ei.value)


def test_size_limit_is_configurable(tmp_path: Path, monkeypatch) -> None:
    f = tmp_path / "m.yaml"
    f.write_text(GOOD + "# " + "x" * 2 * MB + "\n")
    with pytest.raises(MissionError, match="larger than 1 MB"):
        load_mission(f, Limits(max_bytes=1 * MB))
    monkeypatch.setenv("COMPANION_MAX_FILE_MB", "1")
    with pytest.raises(MissionError, match="larger than 1 MB"):
        load_mission(f)
    monkeypatch.setenv("COMPANION_MAX_FILE_MB", "8")
    assert load_mission(f).ids == [1, 2]
    monkeypatch.setenv("COMPANION_MAX_FILE_MB", "lots")
    with pytest.raises(ValueError, match="COMPANION_MAX_FILE_MB"):
        Limits.from_env()


@pytest.mark.timeout(10)
def test_vehicle_cap_is_checked_before_the_schema() -> None:
    vehicles = "".join(f"  - {{id: {i}, start: [0, {i}, 0]}}\n" for i in range(1, 1001))
    (p,) = problems_of("name: t\nvehicles:\n" + vehicles)
    assert p.field == "vehicles" and p.line == 2
    assert "1000 vehicles, at most 254" in p.message


@pytest.mark.timeout(20)
def test_a_million_vehicles_stop_at_the_size_or_node_limit(tmp_path: Path) -> None:
    f = tmp_path / "many.yaml"
    f.write_text("name: t\nvehicles:\n" + "".join(f"- {{id: {i}}}\n" for i in range(10**6)))
    with pytest.raises(MissionError, match="larger than 4 MB"):
        load_mission(f)
    # under the size limit, the node count stops it in the event pass, before any build
    text = "name: t\nvehicles: [" + ",".join("{id: 1}" for _ in range(200_000)) + "]\n"
    (p,) = problems_of(text, Limits(max_bytes=8 * MB))
    assert "more than 100000 values" in p.message


def test_duration_cap() -> None:
    (p,) = problems_of(GOOD + "duration: 1.0e12\n")
    assert p.field == "duration" and p.line == 10
    assert "at most 86400 s" in p.message
    mission, problems = parse_mission(GOOD + "duration: 600\n", "m.yaml")
    assert problems == [] and mission.duration == 600


def test_limits_are_parameters() -> None:
    text = GOOD.replace("route:", "duration: 100\nroute:")
    (p,) = problems_of(text, Limits(max_vehicles=1, max_duration_s=1e6))
    assert p.field == "vehicles" and "at most 1" in p.message
    (p,) = problems_of(text, Limits(max_duration_s=10))
    assert p.field == "duration"


def test_the_c_loader_is_used_where_pyyaml_has_it() -> None:
    if yaml.__with_libyaml__:
        assert bounded.LOADER is yaml.CSafeLoader
    else:
        assert bounded.LOADER is yaml.SafeLoader


def test_fallback_to_the_python_loader_is_logged(monkeypatch, caplog) -> None:
    monkeypatch.delattr(yaml, "CSafeLoader", raising=False)
    with caplog.at_level(logging.WARNING, logger="companion.mission.bounded"):
        assert bounded._pick_loader() is yaml.SafeLoader
    assert "pure-Python SafeLoader" in caplog.text


def test_bound_error_line_in_message() -> None:
    assert str(BoundError(3, "too deep")) == "line 3: too deep"
    assert str(BoundError(None, "too big")) == "too big"


# --- QGroundControl plans ----------------------------------------------------------------------


@pytest.mark.timeout(10)
def test_plan_deep_nesting_is_a_plan_error(tmp_path: Path) -> None:
    f = tmp_path / "deep.plan"
    f.write_text('{"fileType": "Plan", "mission": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(PlanError) as ei:
        read_plan(f)
    assert "nested deeper than 64 levels" in str(ei.value) and str(f) in str(ei.value)


def test_plan_brackets_inside_strings_do_not_count(tmp_path: Path) -> None:
    f = tmp_path / "ok.plan"
    f.write_text(json.dumps({"fileType": "Plan", "note": "[[[[" * 100 + '\\"{'}))
    assert read_plan(f)["fileType"] == "Plan"


@pytest.mark.timeout(10)
def test_plan_oversize_and_huge_integer(tmp_path: Path) -> None:
    big = tmp_path / "big.plan"
    big.write_text('{"fileType": "Plan", "pad": "' + "x" * (5 * MB) + '"}')
    with pytest.raises(PlanError, match="larger than 4 MB"):
        read_plan(big)
    num = tmp_path / "num.plan"
    num.write_text('{"fileType": "Plan", "version": ' + "9" * 100_000 + "}")
    with pytest.raises(PlanError, match="not a JSON plan file"):
        read_plan(num)
