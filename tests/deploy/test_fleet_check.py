"""Bad fleet files are rejected with a message naming the field and the reason."""

from __future__ import annotations

import copy

import pytest
import yaml

from companion.deploy.cli import main as deploy_main
from companion.deploy.fleet import FleetError, fleet_problems, load_fleet
from companion.deploy.render import render_fleet

from .conftest import fleet_dict, write_fleet


def problems_for(d, mutate) -> list[str]:
    data = fleet_dict("mission.yaml")
    mutate(data)
    path = write_fleet(d, data)
    try:
        fleet = load_fleet(path)
    except FleetError as exc:
        return exc.problems
    return fleet_problems(fleet, path)


def test_clean_fleet_has_no_problems(fleet_dir):
    assert problems_for(fleet_dir, lambda d: None) == []


@pytest.mark.parametrize(
    "mutate, expect",
    [
        (
            lambda d: d["vehicles"][1].update(id=1),
            ["vehicles[1].id: 1 is also used by vehicles[0]"],
        ),
        (lambda d: d["vehicles"][0].update(id=0), ["vehicles[0] (id 0).id", "1..254"]),
        (lambda d: d["vehicles"][0].update(id=255), ["vehicles[0] (id 255).id", "255 is the GCS"]),
        (
            lambda d: d["vehicles"][2]["serial"].update(baud=12345),
            ["vehicles[2] (id 3).serial.baud", "12345 is not a baud rate PX4 supports"],
        ),
        (
            lambda d: d["vehicles"][1]["serial"].pop("device"),
            ["vehicles[1] (id 2).serial.device: is required but missing"],
        ),
        (lambda d: d["vehicles"][1].update(address="10.42.0.11"), ["vehicles[1].address"]),
        (lambda d: d["vehicles"][1].update(hostname="drone1"), ["vehicles[1].hostname"]),
        (lambda d: d["vehicles"][1].update(peers=[7]), ["peer 7 is not a vehicle of this fleet"]),
        (lambda d: d["vehicles"][1].update(address="not-an-ip"), ["is not an IP address"]),
        (lambda d: d["vehicles"][1].update(role="leader"), ["more than one vehicle has role"]),
        (lambda d: d["vehicles"][1].update(colour="red"), ["vehicles[1] (id 2).colour"]),
        (lambda d: d["vehicles"].pop(), ["mission vehicles [3] have no companion"]),
        (lambda d: d["fleet"].update(mission="nope.yaml"), ["fleet.mission", "cannot read file"]),
        (
            lambda d: d["fleet"].update(watch={"address": "laptop"}),
            ["fleet.watch.address: 'laptop' is not an IP address"],
        ),
        (
            lambda d: d["fleet"].update(watch={"address": "10.42.0.100", "gcs_port": 14550}),
            ["fleet.watch.gcs_port: 14550 on 10.42.0.100 is QGroundControl's"],
        ),
    ],
)
def test_bad_fleet_is_rejected_with_reason(fleet_dir, mutate, expect):
    problems = problems_for(fleet_dir, mutate)
    text = "\n".join(problems)
    for fragment in expect:
        assert fragment in text, text


def test_render_refuses_bad_fleet_and_writes_nothing(fleet_dir, tmp_path):
    data = copy.deepcopy(fleet_dict("mission.yaml"))
    data["vehicles"][1]["id"] = 1
    path = write_fleet(fleet_dir, data)
    out = tmp_path / "out"
    with pytest.raises(FleetError):
        render_fleet(load_fleet(path), path, out)
    assert not out.exists()


def test_cli_check_exit_codes(fleet_dir, capsys):
    assert deploy_main(["check", str(fleet_dir / "fleet.yaml")]) == 0
    data = yaml.safe_load((fleet_dir / "fleet.yaml").read_text())
    data["vehicles"][0]["serial"]["baud"] = 1
    write_fleet(fleet_dir, data)
    assert deploy_main(["check", str(fleet_dir / "fleet.yaml")]) == 1
    err = capsys.readouterr().err
    assert "serial.baud" in err and "not a baud rate PX4 supports" in err


def test_mission_flight_errors_block_the_fleet(fleet_dir):
    from .conftest import MISSION

    bad = copy.deepcopy(MISSION)
    bad["route"]["waypoints"][0]["pos"] = [900, 0, 10]  # outside the 300 m fence circle
    (fleet_dir / "mission.yaml").write_text(yaml.safe_dump(bad))
    problems = problems_for(fleet_dir, lambda d: None)
    assert any("fleet.mission" in p and "geofence" in p for p in problems), problems
