"""Every mission in missions/ loads and validates; ours convert to MAVLink items PX4 accepts."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from companion.mission import load_mission
from companion.mission.items import (
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    FRAME_MISSION,
    all_vehicle_items,
)
from companion.mission.json_schema import SCHEMA_PATH, render
from companion.mission.validate import check_file, errors
from companion.mission.validate_cli import main as validate_main
from sitl_mock.geofence import validate_fence_items

from .conftest import MISSIONS

ALL = sorted(MISSIONS.glob("*.yaml"))
OURS = [
    MISSIONS / n
    for n in ("demo.yaml", "demo_small.yaml", "show_transition.yaml", "fixedwing_canyon.yaml")
]


@pytest.mark.parametrize("path", ALL, ids=[p.stem for p in ALL])
def test_every_mission_file_validates(path: Path) -> None:
    mission, problems = check_file(path)
    assert mission is not None, "\n".join(map(str, problems))
    assert not errors(problems), "\n".join(map(str, errors(problems)))


@pytest.mark.parametrize("path", OURS, ids=[p.stem for p in OURS])
def test_our_examples_convert(path: Path) -> None:
    m = load_mission(path)
    per = all_vehicle_items(m)
    assert set(per) == set(m.ids)
    for vi in per.values():
        items = vi.mission
        assert [i.seq for i in items] == list(range(len(items)))
        assert [i.current for i in items].count(1) == 1 and items[0].current == 1
        assert items[0].command == 22
        nav = [i for i in items if i.command in (16, 17, 19, 21, 22)]
        assert all(i.frame == FRAME_GLOBAL_RELATIVE_ALT_INT for i in nav)
        assert all(i.frame == FRAME_MISSION for i in items if i.command in (20, 177, 178))
        assert len([i for i in items if i.command in (16, 19)]) == len(m.route.waypoints)
        assert validate_fence_items(vi.fence) is None
    assert m.geofence is not None and per[m.ids[0]].fence


def test_demo_is_short_three_multicopters() -> None:
    m = load_mission(MISSIONS / "demo.yaml")
    assert len(m.vehicles) == 3 and all(v.airframe == "multicopter" for v in m.vehicles)
    assert m.guidance.law == "vvf" and 8 <= m.takeoff_altitude <= 12
    assert m.geofence is not None and m.formation.changes
    from companion.mission.slots import arrival_times

    assert arrival_times(m)[-1] < 60.0


def test_schema_json_is_up_to_date() -> None:
    assert SCHEMA_PATH.read_text() == render(), "run python -m companion.mission.json_schema"
    schema = json.loads(SCHEMA_PATH.read_text())
    assert schema["additionalProperties"] is False
    assert {"name", "vehicles"} <= set(schema["required"])


def test_validate_cli_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    assert validate_main([str(MISSIONS / "demo.yaml")]) == 0
    assert "OK" in capsys.readouterr().out
    broken = Path(__file__).parent / "broken" / "unknown_law.yaml"
    assert validate_main([str(MISSIONS / "demo.yaml"), str(broken)]) == 1
    err = capsys.readouterr().err
    assert "unknown guidance law" in err and "NOT OK" in err


def test_readme_field_table_is_up_to_date() -> None:
    from companion.mission.docs import README, render_readme

    text = README.read_text()
    assert render_readme(text) == text, "run python -m companion.mission.docs"
    for field in ("route.waypoints[].loiter_radius", "rally_points", "safety.min_separation"):
        assert f"`{field}`" in text
