"""Rendered bundles: systemd units verify, router configs parse as mavlink-router reads them,
.params files carry the vehicle's settings, install scripts are valid bash."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import get_args

import pytest
import yaml

from companion.deploy.fleet import load_fleet
from companion.deploy.render import render_fleet
from companion.mission.schema import Safety
from companion.vehicle import px4_actions as px4

from .conftest import MISSION, fleet_dict, param_rows, write_fleet

REPO = Path(__file__).resolve().parents[2]


def parse_router_conf(text: str) -> dict[tuple[str, str], dict[str, str]]:
    """mavlink-router's format: [Type name] sections, key = value, '#' full-line comments,
    case-insensitive names; raises on anything it would reject."""
    sections: dict[tuple[str, str], dict[str, str]] = {}
    current = None
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        m = re.fullmatch(r"\[(\w+)(?:\s+(\S+))?\]", line)
        if m:
            current = (m.group(1).lower(), (m.group(2) or "").lower())
            assert current not in sections, f"line {n}: duplicate section {line}"
            sections[current] = {}
            continue
        assert current is not None, f"line {n}: key outside a section"
        assert "=" in line, f"line {n}: not key=value: {line!r}"
        assert "#" not in line, f"line {n}: end-of-line comments are not allowed"
        k, v = (s.strip() for s in line.split("=", 1))
        sections[current][k.lower()] = v
    return sections


def render(tmp_path: Path, fleet_file: Path):
    return render_fleet(load_fleet(fleet_file), fleet_file, tmp_path / "out")


def test_bundle_files_and_contents(fleet_dir, tmp_path):
    bundles = render(tmp_path, fleet_dir / "fleet.yaml")
    assert [b.vehicle_id for b in bundles] == [1, 2, 3]
    b2 = bundles[1].directory
    names = {p.relative_to(b2).as_posix() for p in bundles[1].files}
    assert names == {
        "companion-agent.service",
        "agent.env",
        "mission.yaml",
        "mavlink-router/main.conf",
        "px4-vehicle-2.params",
        "install.sh",
        "install-venv.sh",
        "swarm.key",
        "README.md",
    }
    env = dict(
        line.split("=", 1)
        for line in (b2 / "agent.env").read_text().splitlines()
        if line and not line.startswith("#")
    )
    assert env["COMPANION_VEHICLE"] == "2"
    assert env["COMPANION_CONNECT"] == "udpin://127.0.0.1:14540"
    assert env["COMPANION_PEERS"] == "1@10.42.0.11:14600,3@10.42.0.13:14600"  # pinned peers
    assert env["COMPANION_SWARM_BIND"] == "10.42.0.12"
    assert os.access(b2 / "install.sh", os.X_OK)
    subprocess.run(["bash", "-n", str(b2 / "install.sh")], check=True)


def test_params_file_has_vehicle_settings(fleet_dir, tmp_path):
    bundles = render(tmp_path, fleet_dir / "fleet.yaml")
    rows = {r.name: r for r in param_rows(bundles[2].directory / "px4-vehicle-3.params")}
    assert rows["MAV_SYS_ID"].value == 3 and rows["MAV_SYS_ID"].type == 6
    assert rows["MAV_1_CONFIG"].value == 102  # TELEM 2
    assert rows["MAV_1_MODE"].value == 2  # Onboard
    assert rows["SER_TEL2_BAUD"].value == 921600
    assert rows["COM_OF_LOSS_T"].value == pytest.approx(1.0) and rows["COM_OF_LOSS_T"].type == 9
    assert rows["COM_OBL_RC_ACT"].value == 5  # hold: the mission's safety.offboard_loss_action
    assert rows["NAV_DLL_ACT"].value == 2  # return
    assert rows["MPC_XY_VEL_MAX"].value == pytest.approx(6.0)  # mission's safety limit
    assert rows["GF_MAX_VER_DIST"].value == pytest.approx(60.0)
    assert all(r.sysid == 3 and r.compid == 1 for r in rows.values())


def test_router_config_parses(fleet_dir, tmp_path):
    bundles = render(tmp_path, fleet_dir / "fleet.yaml")
    conf = parse_router_conf((bundles[0].directory / "mavlink-router/main.conf").read_text())
    assert conf[("uartendpoint", "flightcontroller")]["device"] == "/dev/ttyAMA0"
    assert int(conf[("uartendpoint", "flightcontroller")]["baud"]) == 921600
    agent = conf[("udpendpoint", "agent")]
    assert agent["mode"].lower() == "normal" and agent["address"] == "127.0.0.1"
    assert int(agent["port"]) == 14540
    gcs = conf[("udpendpoint", "gcs")]
    assert gcs["address"] == "10.42.0.100" and int(gcs["port"]) == 14550
    for (kind, _), keys in conf.items():
        if kind == "udpendpoint":
            assert keys["mode"].lower() in ("normal", "server")


def test_watch_ground_peer_gets_its_own_router_port_and_is_a_swarm_peer(fleet_dir, tmp_path):
    data = fleet_dict("mission.yaml")
    data["fleet"]["watch"] = {"address": "10.42.0.100", "gcs_port": 14551, "swarm_port": 14601}
    bundles = render(tmp_path, write_fleet(fleet_dir, data))
    d = bundles[1].directory
    conf = parse_router_conf((d / "mavlink-router/main.conf").read_text())
    watch, gcs = conf[("udpendpoint", "watch")], conf[("udpendpoint", "gcs")]
    assert watch["mode"].lower() == "normal" and watch["address"] == "10.42.0.100"
    assert int(watch["port"]) == 14551 != int(gcs["port"])  # beside QGroundControl, not on it
    env = (d / "agent.env").read_text()
    assert "COMPANION_PEERS=1@10.42.0.11:14600,3@10.42.0.13:14600,10.42.0.100:14601" in env
    assert "companion watch (10.42.0.100:14601)" in (d / "README.md").read_text()


def test_direct_serial_without_router(fleet_dir, tmp_path):
    data = fleet_dict("mission.yaml")
    data["fleet"]["use_mavlink_router"] = False
    path = write_fleet(fleet_dir, data)
    bundles = render(tmp_path, path)
    d = bundles[0].directory
    assert not (d / "mavlink-router").exists()
    assert "COMPANION_CONNECT=serial:///dev/ttyAMA0:921600" in (d / "agent.env").read_text()
    unit = (d / "companion-agent.service").read_text()
    assert (
        "BindsTo=dev-ttyAMA0.device" in unit
        and "After=network-online.target dev-ttyAMA0.device" in unit
    )


def test_units_pass_systemd_analyze_verify(fleet_dir, tmp_path):
    # .ci/run installs it; a missing tool is a failure, never a silent skip
    assert shutil.which("systemd-analyze"), (
        "systemd-analyze is missing: run .ci/run once or apt-get install systemd"
    )
    # Point install_dir at a tree whose venv/bin/companion is this project's real entry point,
    # so verify checks the real ExecStart binary.
    install = tmp_path / "opt"
    (install / "venv" / "bin").mkdir(parents=True)
    real = Path(sys.executable).parent / "companion"
    assert real.exists(), "the project's console script must be installed"
    (install / "venv" / "bin" / "companion").symlink_to(real)
    data = fleet_dict("mission.yaml")
    data["fleet"].update(
        install_dir=str(install), config_dir=str(tmp_path / "etc"), log_dir=str(tmp_path / "log")
    )
    path = write_fleet(fleet_dir, data)
    for b in render(tmp_path, path):
        unit = b.directory / "companion-agent.service"
        res = subprocess.run(
            ["systemd-analyze", "verify", str(unit)], capture_output=True, text=True, timeout=60
        )
        problems = [
            line
            for line in res.stderr.splitlines()
            if "companion-agent.service" in line and "Special user" not in line
        ]
        assert res.returncode == 0 and not problems, res.stderr


def test_example_fleet_renders(tmp_path):
    example = REPO / "deploy" / "fleet.example.yaml"
    data = yaml.safe_load(example.read_text())
    assert len(data["vehicles"]) >= 3
    bundles = render_fleet(load_fleet(example), example, tmp_path / "out")
    assert len(bundles) == len(data["vehicles"])


def test_fleet_dir_is_marked_before_anything_is_written_into_it(fleet_dir, tmp_path):
    """`deploy render` builds the wheelhouses into OUT/_fleet before the bundles: that folder
    must carry the marker from the start (a first render into a fresh --out was refused as
    foreign), and a foreign _fleet is refused before anything is written."""
    from companion.deploy.fleet import FleetError
    from companion.deploy.render import fleet_dir as make_fleet_dir

    fleet_file = write_fleet(fleet_dir, fleet_dict("mission.yaml"))
    fleet = load_fleet(fleet_file)
    out = tmp_path / "fresh"
    (make_fleet_dir(out, fleet) / "wheelhouse").mkdir()  # what the wheelhouse build does
    bundles = render_fleet(fleet, fleet_file, out)
    assert len(bundles) == len(fleet.vehicles)
    assert (out / "_fleet" / "wheelhouse").is_dir()  # kept: it is ours
    foreign = tmp_path / "foreign"
    (foreign / "_fleet").mkdir(parents=True)
    (foreign / "_fleet" / "notes.txt").write_text("mine")
    with pytest.raises(FleetError, match="no .formation-bundle marker"):
        make_fleet_dir(foreign, fleet)
    assert sorted(p.name for p in (foreign / "_fleet").iterdir()) == ["notes.txt"]


@pytest.mark.parametrize(
    ("names", "table"),
    [
        (px4.OffboardLossAction, px4.OFFBOARD_LOSS_ACTIONS),
        (px4.DatalinkLossAction, px4.DATALINK_LOSS_ACTIONS),
        (px4.GeofenceAction, px4.GEOFENCE_ACTIONS),
    ],
)
def test_every_failsafe_action_the_schema_accepts_has_a_px4_value(names, table) -> None:
    assert list(get_args(names)) == list(table)  # a name without a value would fail at render


def test_every_offboard_loss_action_a_mission_names_has_a_px4_value() -> None:
    names = get_args(Safety.model_fields["offboard_loss_action"].annotation)
    assert "hold" in names and "keep" in names
    assert all(n in px4.OFFBOARD_LOSS_ACTIONS for n in names if n != "keep")


def test_a_fleet_offboard_loss_action_may_not_disagree_with_the_mission(tmp_path) -> None:
    from companion.deploy.fleet import FleetError

    (tmp_path / "mission.yaml").write_text(yaml.safe_dump(MISSION))  # hold, by default
    data = fleet_dict("mission.yaml")
    data["fleet"]["failsafes"] = {"offboard_loss_action": "return"}
    with pytest.raises(FleetError, match="offboard_loss_action: 'return' disagrees"):
        render(tmp_path, write_fleet(tmp_path, data))
    # the mission's "keep" leaves the vehicle's parameter to the fleet file
    mission = {**MISSION, "safety": {"offboard_loss_action": "keep"}}
    (tmp_path / "mission.yaml").write_text(yaml.safe_dump(mission))
    bundles = render(tmp_path, write_fleet(tmp_path, data))
    rows = {r.name: r for r in param_rows(bundles[0].directory / "px4-vehicle-1.params")}
    assert rows["COM_OBL_RC_ACT"].value == 3
    del data["fleet"]["failsafes"]  # keep, and no fleet setting: no row at all
    bundles = render(tmp_path, write_fleet(tmp_path, data))
    rows = {r.name: r for r in param_rows(bundles[0].directory / "px4-vehicle-1.params")}
    assert "COM_OBL_RC_ACT" not in rows
