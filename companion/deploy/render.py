"""Render one ready-to-copy bundle per vehicle from a checked fleet file.

Bundle layout (``OUT/<hostname>/``):
  .formation-bundle           marker: render only ever replaces a folder that carries it
  companion-agent.service     systemd unit for the agent
  agent.env                   the agent's settings (connection, sysid, peers, mission)
  mission.yaml                the mission the agent flies (copied, so the bundle is self-contained)
  swarm.key                   the fleet's 32-byte swarm-bus signing key (mode 0600)
  mavlink-router/main.conf    UART <-> agent / GCS bridge (when the fleet uses mavlink-router)
  px4-vehicle-<id>.params     PX4 parameters for this vehicle, QGroundControl format
  wheelhouse/                 the project wheel + dependencies for this vehicle's platform,
                              with requirements.lock (hashes); absent when rendered without
  install.sh, install-venv.sh idempotent installer (unit, config, key; offline venv)
  README.md                   flashing, wiring and checking the service

``OUT/_fleet/`` (also marked) keeps the fleet key, so a re-render keeps the key the fleet
already flies with unless ``rotate_key`` is asked for.

Every value is checked by ``fleet_problems`` first; each writer then quotes for its format
(``fields``), so nothing from the fleet file can add a line, a section or an argument.
"""

from __future__ import annotations

import json
import os
import pwd
import secrets
import shlex
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from string import Template

from companion.mission import load_mission
from companion.mission.schema import Mission
from companion.vehicle.px4_actions import (
    DATALINK_LOSS_ACTIONS,
    GEOFENCE_ACTIONS,
    OFFBOARD_LOSS_ACTIONS,
)

from . import fields
from .fleet import (
    Fleet,
    FleetError,
    FleetVehicle,
    fleet_problems,
    mission_path,
    peers_of,
)
from .params_file import MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32, ParamRow, write_params
from .wheelhouse import copy_wheelhouse, verify_wheelhouse

TEMPLATES = Path(__file__).parent / "templates"
MAV_1_CONFIG_TELEM2 = 102
MAV_MODE_ONBOARD = 2
MARKER = ".formation-bundle"
FLEET_DIR = "_fleet"  # '_' is not allowed in host names, so it never meets a bundle
KEY_FILE = "swarm.key"
KEY_LEN = 32
# systemd's StateDirectory=companion: writable by the service user under ProtectSystem=strict,
# where the agent keeps the key and the signing timestamps it persists beside it.
STATE_DIR = "/var/lib/companion"


@dataclass(frozen=True)
class Bundle:
    vehicle_id: int
    directory: Path
    files: tuple[Path, ...]


def agent_connection(fleet: Fleet, v: FleetVehicle) -> str:
    """How the agent reaches its flight controller: via mavlink-router's UDP, or the UART."""
    if fleet.fleet.use_mavlink_router:
        return f"udpin://127.0.0.1:{fleet.fleet.router_agent_port}"
    return f"serial://{v.serial.device}:{v.serial.baud}"


def _host(address: str) -> str:
    return f"[{address}]" if ":" in address else address


def agent_env(fleet: Fleet, v: FleetVehicle) -> dict[str, str]:
    """The agent's settings. Each peer is pinned to its address: 'ID@ADDRESS:PORT'."""
    f = fleet.fleet
    addrs = [f"{p.id}@{_host(p.address)}:{f.swarm_port}" for p in peers_of(fleet, v)]
    if f.watch is not None:  # a ground peer (not pinned): companion watch listens there
        addrs.append(f"{_host(f.watch.address)}:{f.watch.swarm_port}")
    peers = ",".join(addrs)
    env = {
        "COMPANION_CONNECT": agent_connection(fleet, v),
        "COMPANION_VEHICLE": str(v.id),
        "COMPANION_MISSION": f"{f.config_dir.rstrip('/')}/mission.yaml",
        "COMPANION_SWARM_PORT": str(f.swarm_port),
        "COMPANION_SWARM_BIND": v.address,
        "COMPANION_SWARM_KEY": f"{STATE_DIR}/{KEY_FILE}",
        "COMPANION_PEERS": peers,
        "COMPANION_RATE_HZ": f"{f.control_rate_hz:g}",
        "COMPANION_LOG_DIR": f.log_dir,
        "COMPANION_ON_SIGNAL": f.on_signal,
    }
    return env


def env_file(fleet: Fleet, v: FleetVehicle) -> str:
    """agent.env in systemd's EnvironmentFile format (each value quoted if not bare)."""
    lines = [f"# Agent settings for vehicle {v.id} ({v.hostname}); read by companion-agent.service"]
    for k, val in agent_env(fleet, v).items():
        lines.append(f"{k}={fields.env_value(val, f'agent.env {k}')}")
    return "\n".join(lines) + "\n"


def exec_start(fleet: Fleet) -> str:
    """ExecStart: each ${VAR} is one argument (systemd's braced form never splits)."""
    f = fleet.fleet
    binary = fields.unit_arg(f"{f.install_dir.rstrip('/')}/venv/bin/companion", "install_dir")
    swarm = " --swarm-bind ${COMPANION_SWARM_BIND} --swarm-key ${COMPANION_SWARM_KEY}"
    return (
        f"{binary} run"
        " --connect ${COMPANION_CONNECT}"
        " --vehicle ${COMPANION_VEHICLE}"
        " --mission ${COMPANION_MISSION}"
        " --swarm-port ${COMPANION_SWARM_PORT}"
        f"{swarm}"
        " --peers ${COMPANION_PEERS}"
        " --rate ${COMPANION_RATE_HZ}"
        " --log-dir ${COMPANION_LOG_DIR}"
        " --on-signal ${COMPANION_ON_SIGNAL}"
    )


def px4_params(fleet: Fleet, v: FleetVehicle, mission: Mission) -> list[ParamRow]:
    f = fleet.fleet
    fs = f.failsafes

    def i(name: str, value: int) -> ParamRow:
        return ParamRow(v.id, 1, name, int(value), MAV_PARAM_TYPE_INT32)

    def r(name: str, value: float) -> ParamRow:
        return ParamRow(v.id, 1, name, float(value), MAV_PARAM_TYPE_REAL32)

    rows = [
        i("MAV_SYS_ID", v.id),
        i("MAV_1_CONFIG", MAV_1_CONFIG_TELEM2),
        i("MAV_1_MODE", MAV_MODE_ONBOARD),
        i("MAV_1_RATE", f.telemetry_rate),
        i("SER_TEL2_BAUD", v.serial.baud),
        r("COM_OF_LOSS_T", fs.offboard_loss_timeout),
    ]
    obl = fs.offboard_loss_action or mission.safety.offboard_loss_action
    if obl != "keep":  # the mission's "keep": the vehicle's own setting stays
        rows.append(i("COM_OBL_RC_ACT", OFFBOARD_LOSS_ACTIONS[obl]))
    rows += [
        i("NAV_DLL_ACT", DATALINK_LOSS_ACTIONS[fs.datalink_loss_action]),
        i("COM_DL_LOSS_T", fs.datalink_loss_timeout),
        i("GF_ACTION", GEOFENCE_ACTIONS[fs.geofence_action]),
        r("MIS_TAKEOFF_ALT", mission.takeoff_altitude),
    ]
    s = mission.safety
    airframe = mission.vehicle(v.id).airframe if v.id in mission.ids else "multicopter"
    if airframe == "multicopter":
        if s.max_speed_xy is not None:
            rows.append(r("MPC_XY_VEL_MAX", s.max_speed_xy))
        if s.max_speed_up is not None:
            rows.append(r("MPC_Z_VEL_MAX_UP", s.max_speed_up))
        if s.max_speed_down is not None:
            rows.append(r("MPC_Z_VEL_MAX_DN", s.max_speed_down))
    if mission.geofence is not None and mission.geofence.max_alt is not None:
        rows.append(r("GF_MAX_VER_DIST", mission.geofence.max_alt))
    return rows


def _template(name: str) -> Template:
    return Template((TEMPLATES / name).read_text())


def unit_file(fleet: Fleet, v: FleetVehicle) -> str:
    f = fleet.fleet
    device_unit = _device_unit(v.serial.device)
    if f.use_mavlink_router:
        after = "network-online.target mavlink-router.service"
        wants = "network-online.target mavlink-router.service"
        device_lines = ""
    else:
        after = f"network-online.target {device_unit}"
        wants = "network-online.target"
        device_lines = f"BindsTo={device_unit}\n"
    u = fields.unit_value
    return _template("companion-agent.service").substitute(
        vehicle_id=v.id,
        hostname=u(v.hostname, "hostname"),
        after=u(after, "serial.device"),
        wants=wants,
        device_lines=u(device_lines.rstrip("\n"), "serial.device") + ("\n" if device_lines else ""),
        user=u(f.user, "user"),
        config_dir=u(f.config_dir.rstrip("/"), "config_dir"),
        log_dir=u(f.log_dir, "log_dir"),
        exec_start=exec_start(fleet),
    )


def _device_unit(device: str) -> str:
    """systemd's device unit name for a /dev path (as `systemd-escape --path --suffix=device`)."""
    path = device.strip("/")
    out = []
    for ch in path:
        if ch == "/":
            out.append("-")
        elif ch.isalnum() or ch in "_.:":
            out.append(ch)
        else:
            out.append(f"\\x{ord(ch):02x}")
    return "".join(out) + ".device"


def router_conf(fleet: Fleet, v: FleetVehicle) -> str:
    f = fleet.fleet
    r = fields.router_value
    gcs = ""
    if f.ground_station is not None:
        gcs = (
            "\n[UdpEndpoint gcs]\n"
            "Mode = Normal\n"
            f"Address = {r(f.ground_station.address, 'ground_station.address')}\n"
            f"Port = {f.ground_station.port}\n"
        )
    if f.watch is not None:
        gcs += (
            "\n# companion watch on the operator's laptop (its own port beside QGroundControl's)\n"
            "[UdpEndpoint watch]\n"
            "Mode = Normal\n"
            f"Address = {f.watch.address}\n"
            f"Port = {f.watch.gcs_port}\n"
        )
    return _template("main.conf").substitute(
        vehicle_id=v.id,
        device=r(v.serial.device, "serial.device"),
        baud=v.serial.baud,
        agent_port=f.router_agent_port,
        gcs_endpoint=gcs,
    )


def install_script(fleet: Fleet, v: FleetVehicle) -> str:
    f = fleet.fleet
    q = shlex.quote
    for name, val in (("user", f.user), ("install_dir", f.install_dir),
                      ("config_dir", f.config_dir), ("log_dir", f.log_dir)):  # fmt: skip
        fields.unit_value(val, name)  # refuses control characters
    return _template("install.sh").substitute(
        vehicle_id=v.id,
        user=q(f.user),
        allow_root="1" if f.allow_root else "0",
        install_dir=q(f.install_dir),
        config_dir=q(f.config_dir),
        log_dir=q(f.log_dir),
        state_dir=q(STATE_DIR),
        key_file=q(KEY_FILE),
        use_router="1" if f.use_mavlink_router else "0",
    )


def install_venv_script(fleet: Fleet, v: FleetVehicle) -> str:
    return _template("install-venv.sh").substitute(
        platform=shlex.quote(v.target(fleet)), python=shlex.quote(fleet.fleet.python)
    )


def bundle_readme(fleet: Fleet, v: FleetVehicle) -> str:
    f = fleet.fleet
    return _template("README.md").substitute(
        vehicle_id=v.id,
        hostname=v.hostname,
        device=v.serial.device,
        baud=v.serial.baud,
        connection=agent_connection(fleet, v),
        peers=", ".join(
            [f"{p.hostname} ({p.address}:{f.swarm_port})" for p in peers_of(fleet, v)]
            + ([f"companion watch ({f.watch.address}:{f.watch.swarm_port})"] if f.watch else [])
        )
        or "none",
        config_dir=f.config_dir,
        log_dir=f.log_dir,
        router="yes" if f.use_mavlink_router else "no (the agent opens the UART itself)",
        bind=f"{v.address}:{f.swarm_port}",
        state_dir=STATE_DIR,
        key_file=KEY_FILE,
        platform=v.target(fleet),
        python=f.python,
    )


def _is_bundle(d: Path) -> bool:
    marker = d / MARKER
    return not d.is_symlink() and marker.is_file() and not marker.is_symlink()


def _replaceable(d: Path) -> str | None:
    """Why ``d`` must not be replaced (None: it is absent or a bundle we rendered)."""
    if not d.exists() and not d.is_symlink():
        return None
    if d.is_symlink() or not d.is_dir():
        return f"{d} exists and is not a folder rendered by companion deploy"
    if not _is_bundle(d):
        return (
            f"{d} exists and has no {MARKER} marker, so it is not a bundle rendered by "
            "companion deploy; move it away or render into another --out"
        )
    return None


def _write_marker(d: Path, fleet: Fleet, what: str) -> None:
    from importlib.metadata import version

    (d / MARKER).write_text(
        json.dumps(
            {
                "rendered_by": "companion deploy render",
                "fleet": fleet.fleet.name,
                "what": what,
                "version": version("formation-companion"),
            },  # fmt: skip
            indent=1,
        )
        + "\n"
    )


def fleet_dir(out: Path, fleet: Fleet) -> Path:
    """``OUT/_fleet``, marked as ours; a FleetError when something not rendered by us is there
    (checked before anything is written into it, e.g. the wheelhouses)."""
    d = Path(out) / FLEET_DIR
    why = _replaceable(d)
    if why:
        raise FleetError(str(out), [f"--out: {why}"])
    d.mkdir(parents=True, exist_ok=True)
    if not _is_bundle(d):
        _write_marker(d, fleet, "fleet key and wheelhouses")
    return d


def _fleet_key(out: Path, fleet: Fleet, rotate: bool) -> bytes:
    """The fleet's key: kept from OUT/_fleet/swarm.key across renders unless ``rotate``."""
    d = out / FLEET_DIR
    key_path = d / KEY_FILE
    if not rotate and _is_bundle(d) and key_path.is_file() and not key_path.is_symlink():
        key = key_path.read_bytes()
        if len(key) == KEY_LEN and any(key):
            return key
    key = secrets.token_bytes(KEY_LEN)
    d.mkdir(parents=True, exist_ok=True)
    _write_marker(d, fleet, "fleet key")
    _write_secret(key_path, key)
    return key


def _write_secret(path: Path, data: bytes, owner: str | None = None) -> None:
    """Create ``path`` with mode 0600 from the start (never world-readable, even briefly)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.unlink(missing_ok=True)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
    if owner is not None and os.geteuid() == 0:
        try:
            pw = pwd.getpwnam(owner)
        except KeyError:
            pass  # the user is made on the companion; install.sh sets the owner there
        else:
            os.chown(tmp, pw.pw_uid, pw.pw_gid)
    os.replace(tmp, path)


def render_fleet(
    fleet: Fleet,
    fleet_path: str | Path,
    out: str | Path,
    wheelhouses: dict[str, Path] | None = None,
    rotate_key: bool = False,
) -> list[Bundle]:
    """Check the fleet, then write every bundle; nothing is written if any check fails.

    ``wheelhouses`` maps each platform of the fleet to a built wheelhouse
    (``wheelhouse.build_wheelhouse``); without it the bundles carry no wheels and
    install.sh says so. An existing ``OUT/<hostname>`` is replaced only if it is a bundle.
    """
    problems = fleet_problems(fleet, fleet_path)
    out = Path(out)
    for v in fleet.vehicles:
        why = _replaceable(out / v.hostname)
        if why:
            problems.append(f"vehicles (id {v.id}).hostname: {why}")
    why = _replaceable(out / FLEET_DIR)
    if why:
        problems.append(f"--out: {why}")
    if wheelhouses is not None:
        for plat in {v.target(fleet) for v in fleet.vehicles}:
            if plat not in wheelhouses:
                problems.append(f"fleet.platforms: no wheelhouse was built for {plat}")
            else:
                problems += [
                    f"wheelhouse {plat}: {p}"
                    for p in verify_wheelhouse(wheelhouses[plat], plat, fleet.fleet.python)
                ]
    if problems:
        raise FleetError(str(fleet_path), problems)
    mpath = mission_path(fleet, fleet_path)
    mission = load_mission(mpath)
    out.mkdir(parents=True, exist_ok=True)
    key = _fleet_key(out, fleet, rotate_key)
    bundles = []
    for v in fleet.vehicles:
        final = out / v.hostname
        d = Path(tempfile.mkdtemp(prefix=f".{v.hostname}.", dir=out))
        try:
            files = _write_bundle(d, fleet, v, mission, mpath, key, wheelhouses)
            if final.exists():
                shutil.rmtree(final)  # checked above: a bundle we rendered
            os.replace(d, final)
        except BaseException:
            shutil.rmtree(d, ignore_errors=True)
            raise
        final.chmod(0o755)
        bundles.append(Bundle(v.id, final, tuple(final / f.relative_to(d) for f in files)))
    return bundles


def _write_bundle(d, fleet, v, mission, mpath, key, wheelhouses) -> list[Path]:
    files: list[Path] = []

    def put(name: str, text: str, mode: int = 0o644) -> None:
        p = d / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
        p.chmod(mode)
        files.append(p)

    _write_marker(d, fleet, f"bundle for vehicle {v.id}")
    put("companion-agent.service", unit_file(fleet, v))
    put("agent.env", env_file(fleet, v))
    shutil.copyfile(mpath, d / "mission.yaml")
    files.append(d / "mission.yaml")
    _write_secret(d / KEY_FILE, key, owner=fleet.fleet.user)
    files.append(d / KEY_FILE)
    if fleet.fleet.use_mavlink_router:
        put("mavlink-router/main.conf", router_conf(fleet, v))
    params = d / f"px4-vehicle-{v.id}.params"
    write_params(
        params,
        px4_params(fleet, v, mission),
        header=f"Fleet {fleet.fleet.name}, vehicle {v.id} ({v.hostname})\n"
        "Load in QGroundControl: Vehicle Setup > Parameters > Tools > Load from file",
    )
    files.append(params)
    if wheelhouses is not None:
        copy_wheelhouse(wheelhouses[v.target(fleet)], d / "wheelhouse")
    put("install.sh", install_script(fleet, v), 0o755)
    put("install-venv.sh", install_venv_script(fleet, v), 0o755)
    put("README.md", bundle_readme(fleet, v))
    return files
