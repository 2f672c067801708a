"""Render one ready-to-copy bundle per vehicle from a checked fleet file.

Bundle layout (``OUT/<hostname>/``):
  companion-agent.service     systemd unit for the agent
  agent.env                   the agent's settings (connection, sysid, peers, mission)
  mission.yaml                the mission the agent flies (copied, so the bundle is self-contained)
  mavlink-router/main.conf    UART <-> agent / GCS bridge (when the fleet uses mavlink-router)
  px4-vehicle-<id>.params     PX4 parameters for this vehicle, QGroundControl format
  install.sh                  idempotent installer (venv, unit, config)
  README.md                   flashing, wiring and checking the service
"""

from __future__ import annotations

import shlex
import shutil
from dataclasses import dataclass
from pathlib import Path
from string import Template

from companion.mission import load_mission

from .fleet import (
    DATALINK_LOSS_ACTIONS,
    GEOFENCE_ACTIONS,
    OFFBOARD_LOSS_ACTIONS,
    Fleet,
    FleetError,
    FleetVehicle,
    fleet_problems,
    mission_path,
    peers_of,
)
from .params_file import MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32, ParamRow, write_params

TEMPLATES = Path(__file__).parent / "templates"
MAV_1_CONFIG_TELEM2 = 102
MAV_MODE_ONBOARD = 2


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


def agent_env(fleet: Fleet, v: FleetVehicle) -> dict[str, str]:
    f = fleet.fleet
    addrs = [f"{p.address}:{f.swarm_port}" for p in peers_of(fleet, v)]
    if f.watch is not None:  # a ground peer: companion watch listens to the bus there
        addrs.append(f"{f.watch.address}:{f.watch.swarm_port}")
    peers = ",".join(addrs)
    return {
        "COMPANION_CONNECT": agent_connection(fleet, v),
        "COMPANION_VEHICLE": str(v.id),
        "COMPANION_MISSION": f"{f.config_dir}/mission.yaml",
        "COMPANION_SWARM_PORT": str(f.swarm_port),
        "COMPANION_PEERS": peers,
        "COMPANION_RATE_HZ": f"{f.control_rate_hz:g}",
        "COMPANION_LOG_DIR": f.log_dir,
        "COMPANION_ON_SIGNAL": f.on_signal,
    }


def exec_start(fleet: Fleet) -> str:
    f = fleet.fleet
    return (
        f"{f.install_dir}/venv/bin/companion run"
        " --connect ${COMPANION_CONNECT}"
        " --vehicle ${COMPANION_VEHICLE}"
        " --mission ${COMPANION_MISSION}"
        " --swarm-port ${COMPANION_SWARM_PORT}"
        " --peers ${COMPANION_PEERS}"
        " --rate ${COMPANION_RATE_HZ}"
        " --log-dir ${COMPANION_LOG_DIR}"
        " --on-signal ${COMPANION_ON_SIGNAL}"
    )


def px4_params(fleet: Fleet, v: FleetVehicle, mission) -> list[ParamRow]:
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
        i("COM_OBL_RC_ACT", OFFBOARD_LOSS_ACTIONS[fs.offboard_loss_action]),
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
    return _template("companion-agent.service").substitute(
        vehicle_id=v.id,
        hostname=v.hostname,
        after=after,
        wants=wants,
        device_lines=device_lines,
        user=f.user,
        config_dir=f.config_dir,
        install_dir=f.install_dir,
        log_dir=f.log_dir,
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
    gcs = ""
    if f.ground_station is not None:
        gcs = (
            "\n[UdpEndpoint gcs]\n"
            "Mode = Normal\n"
            f"Address = {f.ground_station.address}\n"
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
        device=v.serial.device,
        baud=v.serial.baud,
        agent_port=f.router_agent_port,
        gcs_endpoint=gcs,
    )


def install_script(fleet: Fleet, v: FleetVehicle) -> str:
    f = fleet.fleet
    return _template("install.sh").substitute(
        vehicle_id=v.id,
        user=shlex.quote(f.user),
        install_dir=shlex.quote(f.install_dir),
        config_dir=shlex.quote(f.config_dir),
        log_dir=shlex.quote(f.log_dir),
        package=shlex.quote(f.package_source),
        use_router="1" if f.use_mavlink_router else "0",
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
    )


def render_fleet(fleet: Fleet, fleet_path: str | Path, out: str | Path) -> list[Bundle]:
    """Check the fleet, then write every bundle; nothing is written if any check fails."""
    problems = fleet_problems(fleet, fleet_path)
    if problems:
        raise FleetError(str(fleet_path), problems)
    mpath = mission_path(fleet, fleet_path)
    mission = load_mission(mpath)
    out = Path(out)
    bundles = []
    for v in fleet.vehicles:
        d = out / v.hostname
        if d.exists():
            shutil.rmtree(d)
        (d / "mavlink-router").mkdir(parents=True)
        files: list[Path] = []

        def put(name: str, text: str, mode: int = 0o644, d=d, files=files) -> None:
            p = d / name
            p.write_text(text)
            p.chmod(mode)
            files.append(p)

        put("companion-agent.service", unit_file(fleet, v))
        env = agent_env(fleet, v)
        put(
            "agent.env",
            f"# Agent settings for vehicle {v.id} ({v.hostname}); read by companion-agent.service\n"
            + "".join(f"{k}={val}\n" for k, val in env.items()),
        )
        shutil.copyfile(mpath, d / "mission.yaml")
        files.append(d / "mission.yaml")
        if fleet.fleet.use_mavlink_router:
            put("mavlink-router/main.conf", router_conf(fleet, v))
        else:
            (d / "mavlink-router").rmdir()
        params = d / f"px4-vehicle-{v.id}.params"
        write_params(
            params,
            px4_params(fleet, v, mission),
            header=f"Fleet {fleet.fleet.name}, vehicle {v.id} ({v.hostname})\n"
            "Load in QGroundControl: Vehicle Setup > Parameters > Tools > Load from file",
        )
        files.append(params)
        put("install.sh", install_script(fleet, v), 0o755)
        put("README.md", bundle_readme(fleet, v))
        bundles.append(Bundle(v.id, d, tuple(files)))
    return bundles
