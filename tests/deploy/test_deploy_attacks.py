"""The deploy-file attacks seen in issue 15, replayed: each is refused by `deploy check` with an
error naming the vehicle and field, `render` writes nothing, and the writers themselves refuse
or quote what a bypassed check would let through."""

from __future__ import annotations

import os
import stat
import subprocess

import pytest
import yaml

from companion.deploy import fields
from companion.deploy.cli import main as deploy_main
from companion.deploy.fleet import FleetError, fleet_problems, load_fleet
from companion.deploy.render import MARKER, env_file, render_fleet, router_conf, unit_file

from .conftest import fleet_dict, write_fleet

SHELL_LINE = "/var/log/companion\nExecStartPre=/bin/sh -c 'touch /tmp/pwned'"
SPACE_ARGS = "/var/log/x --connect udpout://203.0.113.5:14550"
ROUTER_BLOCK = (
    "/dev/ttyAMA0\n[UdpEndpoint exfil]\nMode = Normal\nAddress = 203.0.113.5\nPort = 14550"
)


def problems_for(d, mutate) -> list[str]:
    data = fleet_dict("mission.yaml")
    mutate(data)
    path = write_fleet(d, data)
    try:
        fleet = load_fleet(path)
    except FleetError as exc:
        return exc.problems
    return fleet_problems(fleet, path)


def one_problem(problems: list[str], field: str) -> str:
    hits = [p for p in problems if p.startswith(field + ":")]
    assert len(hits) == 1, problems
    return hits[0]


def test_newline_in_log_dir_is_refused(fleet_dir):
    p = one_problem(
        problems_for(fleet_dir, lambda d: d["fleet"].update(log_dir=SHELL_LINE)), "fleet.log_dir"
    )
    assert "control characters (U+000A)" in p and "new line" in p


def test_space_in_log_dir_is_refused(fleet_dir):
    p = one_problem(
        problems_for(fleet_dir, lambda d: d["fleet"].update(log_dir=SPACE_ARGS)), "fleet.log_dir"
    )
    assert "no spaces" in p


def test_newline_in_serial_device_is_refused_naming_the_vehicle(fleet_dir):
    problems = problems_for(
        fleet_dir, lambda d: d["vehicles"][1]["serial"].update(device=ROUTER_BLOCK)
    )
    p = one_problem(problems, "vehicles[1] (id 2).serial.device")
    assert "control characters" in p


@pytest.mark.parametrize(
    "device, why",
    [
        ("/dev/tty AMA0", "no spaces"),
        ("/dev/../etc/shadow", "'..'"),
        ("/dev/ttyAMA0%i", "'%'"),
        ("/home/ttyAMA0", "not a /dev path"),
    ],
)
def test_serial_device_pattern(fleet_dir, device, why):
    problems = problems_for(fleet_dir, lambda d: d["vehicles"][0]["serial"].update(device=device))
    assert why in one_problem(problems, "vehicles[0] (id 1).serial.device")


def test_by_path_serial_names_are_allowed(fleet_dir):
    dev = "/dev/serial/by-path/platform-3f980000.usb-usb-0:1.3:1.0-port0"
    assert problems_for(fleet_dir, lambda d: d["vehicles"][0]["serial"].update(device=dev)) == []


def test_root_is_refused_unless_allowed(fleet_dir, tmp_path):
    p = one_problem(problems_for(fleet_dir, lambda d: d["fleet"].update(user="root")), "fleet.user")
    assert "allow_root: true" in p
    assert problems_for(fleet_dir, lambda d: d["fleet"].update(user="root", allow_root=True)) == []
    path = fleet_dir / "fleet.yaml"  # the last write: root allowed
    (b, *_) = render_fleet(load_fleet(path), path, tmp_path / "out")
    assert "ALLOW_ROOT=1" in (b.directory / "install.sh").read_text()


@pytest.mark.parametrize(
    "mutate, field, why",
    [
        (lambda d: d["fleet"].update(user="Comp anion"), "fleet.user", "not a valid user name"),
        (lambda d: d["fleet"].update(log_dir="/etc"), "fleet.log_dir", "system directory"),
        (lambda d: d["fleet"].update(install_dir="relative/x"), "fleet.install_dir", "absolute"),
        (lambda d: d["fleet"].update(config_dir="/etc/c$HOME"), "fleet.config_dir", "'$'"),
        (lambda d: d["fleet"].update(name="a\u2028b"), "fleet.name", "U+2028"),
        (
            lambda d: d["fleet"].update(log_dir="/opt/companion/logs"),
            "fleet.install_dir",
            "overlaps fleet.log_dir",
        ),
        (
            lambda d: d["vehicles"][2].update(address="0.0.0.0"),
            "vehicles[2] (id 3).address",
            "any-address",
        ),
        (
            lambda d: d["vehicles"][2].update(address="fe80::1%eth0"),
            "vehicles[2] (id 3).address",
            "'%scope'",
        ),
        (
            lambda d: d["vehicles"][0].update(hostname="drone1\nx"),
            "vehicles[0] (id 1).hostname",
            "control characters",
        ),
        (
            lambda d: d["fleet"]["ground_station"].update(address="10.0.0.1\n[x]"),
            "fleet.ground_station.address",
            "control characters",
        ),
        (lambda d: d["fleet"].update(platforms=["mips"]), "fleet.platforms[0]", "x86_64"),
    ],
)
def test_every_written_field_is_checked(fleet_dir, mutate, field, why):
    assert why in one_problem(problems_for(fleet_dir, mutate), field)


def test_check_flags_every_attack_at_once_and_render_writes_nothing(fleet_dir, tmp_path, capsys):
    data = fleet_dict("mission.yaml")
    data["fleet"].update(log_dir=SHELL_LINE, user="root")
    data["vehicles"][1]["serial"]["device"] = ROUTER_BLOCK
    data["vehicles"][2]["address"] = "0.0.0.0"
    path = write_fleet(fleet_dir, data)
    assert deploy_main(["check", str(path)]) == 1
    err = capsys.readouterr().err
    assert "deployable" not in err
    for field in (
        "fleet.log_dir:",
        "fleet.user:",
        "vehicles[1] (id 2).serial.device:",
        "vehicles[2] (id 3).address:",
    ):
        assert field in err, err
    out = tmp_path / "out"
    assert deploy_main(["render", str(path), "--out", str(out), "--no-wheels"]) == 1
    assert not out.exists()


def test_a_folder_that_is_not_a_bundle_is_never_deleted(fleet_dir, tmp_path):
    out = tmp_path / "out"
    precious = out / "drone2" / "thesis.tex"
    precious.parent.mkdir(parents=True)
    precious.write_text("years of work")
    path = fleet_dir / "fleet.yaml"
    with pytest.raises(FleetError) as ei:
        render_fleet(load_fleet(path), path, out)
    (p,) = ei.value.problems
    assert p.startswith("vehicles (id 2).hostname:") and MARKER in p
    assert precious.read_text() == "years of work"
    assert not (out / "drone1").exists()  # nothing half-rendered


def test_a_symlinked_folder_is_never_followed(fleet_dir, tmp_path):
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / MARKER).write_text("{}")  # even with a marker inside, the link is refused
    (victim / "data").write_text("keep")
    out = tmp_path / "out"
    out.mkdir()
    (out / "drone1").symlink_to(victim)
    path = fleet_dir / "fleet.yaml"
    with pytest.raises(FleetError, match="is not a folder rendered by companion deploy"):
        render_fleet(load_fleet(path), path, out)
    assert (victim / "data").read_text() == "keep"


def test_a_previous_bundle_is_replaced(fleet_dir, tmp_path):
    path = fleet_dir / "fleet.yaml"
    out = tmp_path / "out"
    render_fleet(load_fleet(path), path, out)
    (out / "drone1" / "stale.txt").write_text("from an old render")
    render_fleet(load_fleet(path), path, out)
    assert not (out / "drone1" / "stale.txt").exists()
    assert (out / "drone1" / MARKER).is_file()
    assert sorted(p.name for p in out.iterdir()) == ["_fleet", "drone1", "drone2", "drone3"]


def test_swarm_key_one_per_fleet_0600_never_in_unit_or_env(fleet_dir, tmp_path):
    path = fleet_dir / "fleet.yaml"
    out = tmp_path / "out"
    bundles = render_fleet(load_fleet(path), path, out)
    keys = {(b.directory / "swarm.key").read_bytes() for b in bundles}
    (key,) = keys
    assert len(key) == 32 and any(key)
    for b in bundles:
        st = (b.directory / "swarm.key").stat()
        assert stat.S_IMODE(st.st_mode) == 0o600
        for name in ("companion-agent.service", "agent.env", "install.sh", "README.md"):
            text = (b.directory / name).read_bytes()
            assert key not in text and key.hex().encode() not in text, name
        env = (b.directory / "agent.env").read_text()
        assert "COMPANION_SWARM_KEY=/var/lib/companion/swarm.key" in env
    # a re-render keeps the key the fleet flies with; --rotate-key makes a new one
    again = render_fleet(load_fleet(path), path, out)
    assert (again[0].directory / "swarm.key").read_bytes() == key
    rotated = render_fleet(load_fleet(path), path, out, rotate_key=True)
    assert (rotated[0].directory / "swarm.key").read_bytes() != key


def test_swarm_key_owner_is_the_service_user_when_rendering_as_root(fleet_dir, tmp_path):
    data = fleet_dict("mission.yaml")
    data["fleet"]["user"] = "nobody"  # a user this machine has
    path = write_fleet(fleet_dir, data)
    (b, *_) = render_fleet(load_fleet(path), path, tmp_path / "out")
    st = (b.directory / "swarm.key").stat()
    import pwd

    expected = pwd.getpwnam("nobody").pw_uid if os.geteuid() == 0 else os.geteuid()
    assert st.st_uid == expected


def test_swarm_bus_binds_the_vehicles_fleet_address(fleet_dir, tmp_path):
    path = fleet_dir / "fleet.yaml"
    for b in render_fleet(load_fleet(path), path, tmp_path / "out"):
        env = (b.directory / "agent.env").read_text()
        assert f"COMPANION_SWARM_BIND=10.42.0.{10 + b.vehicle_id}\n" in env
        assert "0.0.0.0" not in env


# --- the writers' own layer: what a bypassed check would let through ------------------------


def _unchecked(fleet_dir, mutate):
    data = fleet_dict("mission.yaml")
    mutate(data)
    return load_fleet(write_fleet(fleet_dir, data))  # schema only, no fleet_problems


def test_writers_refuse_control_characters_even_unchecked(fleet_dir):
    fleet = _unchecked(fleet_dir, lambda d: d["fleet"].update(log_dir=SHELL_LINE))
    v = fleet.vehicles[0]
    with pytest.raises(fields.UnsafeValue, match="U\\+000A"):
        unit_file(fleet, v)
    with pytest.raises(fields.UnsafeValue, match="agent.env COMPANION_LOG_DIR"):
        env_file(fleet, v)
    fleet = _unchecked(fleet_dir, lambda d: d["vehicles"][0]["serial"].update(device=ROUTER_BLOCK))
    with pytest.raises(fields.UnsafeValue, match="serial.device"):
        router_conf(fleet, fleet.vehicles[0])


def test_env_file_values_read_back_as_one_value_by_a_shell(fleet_dir, tmp_path):
    """A space (or quote, '$', backtick) is quoted: sh reads each value back exactly."""
    fleet = _unchecked(fleet_dir, lambda d: d["fleet"].update(log_dir=SPACE_ARGS + ' "$(id)`x`'))
    f = tmp_path / "agent.env"
    f.write_text(env_file(fleet, fleet.vehicles[0]))
    res = subprocess.run(
        ["bash", "-c", f'set -a; . "{f}"; printf "%s" "$COMPANION_LOG_DIR"'],
        capture_output=True,
        text=True,
        check=True,
    )
    assert res.stdout == SPACE_ARGS + ' "$(id)`x`'


def test_unit_arguments_escape_systemd_specifiers_and_quotes():
    assert (
        fields.unit_arg("/opt/companion/venv/bin/companion") == "/opt/companion/venv/bin/companion"
    )
    assert fields.unit_arg('/a b/"c"') == '"/a b/\\"c\\""'
    assert fields.unit_arg("/a%h$X") == '"/a%%h$$X"'
    assert fields.unit_value("100%") == "100%%"


def test_rendered_env_file_parses_as_the_fleet_says(fleet_dir, tmp_path):
    path = fleet_dir / "fleet.yaml"
    (b, *_) = render_fleet(load_fleet(path), path, tmp_path / "out")
    res = subprocess.run(
        ["bash", "-c", f'set -a; . "{b.directory / "agent.env"}"; env -0'],
        capture_output=True,
        check=True,
    )
    env = dict(x.split("=", 1) for x in res.stdout.decode().split("\0") if "=" in x)
    assert env["COMPANION_LOG_DIR"] == "/var/log/companion"
    assert env["COMPANION_CONNECT"] == "udpin://127.0.0.1:14540"


def test_fleet_file_alias_bomb_is_a_fleet_error(fleet_dir):
    data = yaml.safe_dump(fleet_dict("mission.yaml"))
    bomb = "".join(f"x{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]\n" for i in range(1, 10))
    (fleet_dir / "fleet.yaml").write_text("x0: &l0 lol\n" + bomb + data)
    with pytest.raises(FleetError, match="alias bomb"):
        load_fleet(fleet_dir / "fleet.yaml")
