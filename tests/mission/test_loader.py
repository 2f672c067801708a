"""Loading: safe YAML only, every schema error at once, each with its line and field."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from companion.mission import MissionError, load_mission
from companion.mission.loader import load_mission_text, parse_mission
from companion.mission.problems import LineIndex, Problem, loc_to_field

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
        - pos: [20, 0, 5]
          hold: 2
    """
)


def test_good_text_loads() -> None:
    m = load_mission_text(GOOD, "t.yaml")
    assert m.ids == [1, 2]
    assert m.route.waypoints[1].hold == 2.0


def test_missing_file_is_a_mission_error(tmp_path: Path) -> None:
    with pytest.raises(MissionError) as ei:
        load_mission(tmp_path / "nope.yaml")
    assert "cannot read file" in str(ei.value)


def test_errors_carry_lines_and_fields() -> None:
    bad = GOOD.replace("hold: 2", "hold: -2").replace("id: 2", "id: two")
    with pytest.raises(MissionError) as ei:
        load_mission_text(bad, "t.yaml")
    by_field = {p.field: p for p in ei.value.details}
    assert by_field["route.waypoints[1].hold"].line == 11
    assert "at least 0" in by_field["route.waypoints[1].hold"].message
    assert by_field["vehicles[1].id"].line == 5
    assert "must be a number" in by_field["vehicles[1].id"].message
    assert len(ei.value.problems) == 2
    assert ei.value.problems[0].startswith("line ")
    assert str(ei.value).splitlines()[0].startswith("t.yaml:")


def test_safe_loading_refuses_python_tags(tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    text = f"name: !!python/object/apply:os.system ['touch {marker}']\nvehicles: [{{id: 1}}]\n"
    mission, problems = parse_mission(text, "x.yaml")
    assert mission is None
    assert "not allowed" in problems[0].message
    assert not marker.exists()


def test_duplicate_keys_are_errors() -> None:
    text = GOOD.replace("name: t\n", "name: t\nname: u\n")
    mission, problems = parse_mission(text, "x.yaml")
    assert mission is None
    assert problems[0].field == "name" and problems[0].line == 2
    assert "also on line 1" in problems[0].message


def test_line_index_skips_pydantic_markers() -> None:
    idx = LineIndex.from_text("obstacles:\n  - type: cylinder\n    radius: -1\n")
    assert idx.line(("obstacles", 0, "cylinder", "radius")) == 3
    assert idx.line(("obstacles", 5)) == 1  # no such item: the closest parent
    assert LineIndex.from_text(":\n  - [").line(("a",)) is None


def test_problem_formatting() -> None:
    assert loc_to_field(("route", "waypoints", 2, "pos")) == "route.waypoints[2].pos"
    p = Problem("m.yaml", 23, "route.waypoints[2].pos", "outside", "warning")
    assert str(p) == "m.yaml:23 route.waypoints[2].pos: warning: outside"
    assert not p.is_error
    assert str(Problem("m.yaml", None, "", "bad")) == "m.yaml bad"
