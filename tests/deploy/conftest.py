"""Fixtures: a small mission and fleet written to a temp dir, so each test can break one thing."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

MISSION = {
    "name": "deploy-test",
    "vehicles": [
        {"id": 1, "role": "leader", "start": [0, 0, 0]},
        {"id": 2, "start": [0, -6, 0]},
        {"id": 3, "start": [0, 6, 0]},
    ],
    "formation": {"leader": 1, "shape": "wedge", "spacing": 6},
    "route": {"speed": 3, "waypoints": [{"pos": [40, 0, 10]}]},
    "guidance": {"law": "vvf"},
    "safety": {"max_speed_xy": 6, "max_speed_up": 2, "max_speed_down": 1},
    "geofence": {"inclusion": [{"circle": {"center": [0, 0], "radius": 300}}], "max_alt": 60},
}


def fleet_dict(mission_file: str) -> dict:
    return {
        "fleet": {
            "name": "t",
            "mission": mission_file,
            "swarm_port": 14600,
            "ground_station": {"address": "10.42.0.100", "port": 14550},
        },
        "vehicles": [
            {
                "id": i,
                "hostname": f"drone{i}",
                "address": f"10.42.0.{10 + i}",
                "serial": {"device": "/dev/ttyAMA0", "baud": 921600},
                "role": "leader" if i == 1 else "follower",
            }
            for i in (1, 2, 3)
        ],
    }


@pytest.fixture
def fleet_dir(tmp_path: Path) -> Path:
    (tmp_path / "mission.yaml").write_text(yaml.safe_dump(MISSION))
    (tmp_path / "fleet.yaml").write_text(yaml.safe_dump(fleet_dict("mission.yaml")))
    return tmp_path


def write_fleet(d: Path, data: dict) -> Path:
    p = d / "fleet.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def param_rows(path) -> list:
    """A bundle's .params rows with typed values, read by the mock's own file parser."""
    from types import SimpleNamespace

    from sitl_mock.params import read_params_file

    return [
        SimpleNamespace(
            sysid=e.sysid,
            compid=e.compid,
            name=e.name,
            type=e.ptype,
            value=int(e.value) if e.ptype == 6 else float(e.value),
        )
        for e in read_params_file(path)
    ]
