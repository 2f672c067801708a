"""Fleet file: what each companion computer and its PX4 need to fly a mission.

One YAML describes the whole fleet (``deploy/fleet.example.yaml``); ``check_fleet`` finds
every problem at once, and ``companion deploy render`` turns a clean fleet into per-vehicle
bundles (systemd unit, env file, mavlink-router config, PX4 .params, install script).
"""

from __future__ import annotations

import ipaddress
import re
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

# Baud rates PX4 accepts for SER_TEL2_BAUD (PX4 serial-port configuration; 0 = auto).
PX4_BAUD_RATES = (
    9600,
    19200,
    38400,
    57600,
    115200,
    230400,
    460800,
    500000,
    921600,
    1000000,
    1500000,
    2000000,
    3000000,
)

# COM_OBL_RC_ACT / NAV_DLL_ACT / GF_ACTION values by name (PX4 parameter reference).
OFFBOARD_LOSS_ACTIONS = {
    "position": 0,
    "altitude": 1,
    "manual": 2,
    "return": 3,
    "land": 4,
    "hold": 5,
    "terminate": 6,
    "disarm": 7,
}
DATALINK_LOSS_ACTIONS = {"disabled": 0, "hold": 1, "return": 2, "land": 3, "terminate": 5}
GEOFENCE_ACTIONS = {"none": 0, "warning": 1, "hold": 2, "return": 3, "terminate": 4, "land": 5}

HOSTNAME_RE = re.compile(r"^(?!-)[A-Za-z0-9-]{1,63}(?<!-)$")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SerialLink(_Strict):
    device: str = Field(description="flight-controller UART on the companion, e.g. /dev/ttyAMA0")
    baud: int = Field(921600, description="TELEM2 baud rate (SER_TEL2_BAUD)")


class GroundStation(_Strict):
    address: str = Field(description="GCS IP address on the swarm/ground network")
    port: int = Field(14550, ge=1, le=65535)


class WatchStation(_Strict):
    """A ground laptop running ``companion watch``: its own GCS port beside QGroundControl's,
    and a swarm-bus peer address the agents add to their peers."""

    address: str = Field(description="the laptop's IP address on the swarm/ground network")
    gcs_port: int = Field(14551, ge=1, le=65535, description="companion watch --gcs port")
    swarm_port: int = Field(14601, ge=1, le=65535, description="companion watch --swarm port")


class Failsafes(_Strict):
    offboard_loss_timeout: float = Field(1.0, gt=0, le=60, description="COM_OF_LOSS_T, s")
    offboard_loss_action: Literal[tuple(OFFBOARD_LOSS_ACTIONS)] = "return"  # type: ignore[valid-type]
    datalink_loss_action: Literal[tuple(DATALINK_LOSS_ACTIONS)] = "return"  # type: ignore[valid-type]
    datalink_loss_timeout: int = Field(10, ge=5, le=300, description="COM_DL_LOSS_T, s")
    geofence_action: Literal[tuple(GEOFENCE_ACTIONS)] = "return"  # type: ignore[valid-type]


class FleetSettings(_Strict):
    name: str = "fleet"
    mission: str = Field(description="mission YAML, relative to the fleet file")
    swarm_port: int = Field(14600, ge=1024, le=65535, description="UDP port of the swarm bus")
    ground_station: GroundStation | None = None
    watch: WatchStation | None = None
    log_dir: str = "/var/log/companion"
    user: str = "companion"
    install_dir: str = "/opt/companion"
    config_dir: str = "/etc/companion"
    package_source: str = Field(
        "formation-companion",
        description="what pip installs on the companion (name, path or wheel)",
    )
    use_mavlink_router: bool = True
    router_agent_port: int = Field(14540, ge=1024, le=65535)
    control_rate_hz: float = Field(20.0, gt=0, le=100)
    telemetry_rate: int = Field(
        0, ge=0, description="MAV_1_RATE, B/s (0 = half the link's maximum)"
    )
    failsafes: Failsafes = Field(default_factory=Failsafes)
    on_signal: Literal["hold", "land"] = "hold"


class FleetVehicle(_Strict):
    id: int = Field(description="MAVLink system id (MAV_SYS_ID), 1..254")
    hostname: str
    address: str = Field(description="companion's IP address on the swarm network")
    serial: SerialLink
    role: Literal["leader", "follower"] = "follower"
    priority: float = 1.0
    peers: list[int] | None = Field(
        None, description="vehicle ids to share state with (default: every other vehicle)"
    )


class Fleet(_Strict):
    fleet: FleetSettings
    vehicles: list[FleetVehicle] = Field(min_length=1)


class FleetError(ValueError):
    def __init__(self, path: str, problems: list[str]) -> None:
        self.path = path
        self.problems = problems
        super().__init__(f"{path}: " + "; ".join(problems))


def load_fleet(path: str | Path) -> Fleet:
    """Parse and schema-check a fleet file (raises FleetError listing every problem)."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise FleetError(str(p), [f"cannot read file: {exc.strerror}"]) from None
    except yaml.YAMLError as exc:
        raise FleetError(str(p), [f"malformed YAML: {exc}"]) from None
    if not isinstance(data, dict):
        raise FleetError(str(p), ["the fleet file must be a mapping with 'fleet' and 'vehicles'"])
    try:
        return Fleet.model_validate(data)
    except ValidationError as exc:
        problems = []
        for e in exc.errors():
            loc = ".".join(str(x) for x in e["loc"])
            msg = e["msg"]
            if e["type"] == "missing":
                msg = "is required but missing"
            problems.append(f"{loc}: {msg}")
        raise FleetError(str(p), problems) from None


def fleet_problems(fleet: Fleet, fleet_path: str | Path) -> list[str]:
    """Every consistency problem of a schema-valid fleet (empty list: deployable)."""
    problems: list[str] = []
    ids = [v.id for v in fleet.vehicles]
    for k, v in enumerate(fleet.vehicles):
        where = f"vehicles[{k}] (id {v.id})"
        if not 1 <= v.id <= 254:
            problems.append(
                f"{where}.id: MAVLink system id must be 1..254 (0 is broadcast, 255 is the GCS)"
            )
        if v.serial.baud not in PX4_BAUD_RATES:
            problems.append(
                f"{where}.serial.baud: {v.serial.baud} is not a baud rate PX4 supports on "
                f"TELEM2 (use one of {', '.join(map(str, PX4_BAUD_RATES))})"
            )
        if not v.serial.device.startswith("/dev/"):
            problems.append(f"{where}.serial.device: {v.serial.device!r} is not a /dev path")
        if not HOSTNAME_RE.match(v.hostname):
            problems.append(f"{where}.hostname: {v.hostname!r} is not a valid host name")
        try:
            ipaddress.ip_address(v.address)
        except ValueError:
            problems.append(f"{where}.address: {v.address!r} is not an IP address")
        for peer in v.peers or []:
            if peer == v.id:
                problems.append(f"{where}.peers: a vehicle cannot be its own peer")
            elif peer not in ids:
                problems.append(f"{where}.peers: peer {peer} is not a vehicle of this fleet")
    for field, values in (
        ("id", ids),
        ("hostname", [v.hostname for v in fleet.vehicles]),
        ("address", [v.address for v in fleet.vehicles]),
    ):
        seen: dict[object, int] = {}
        for k, val in enumerate(values):
            if val in seen:
                problems.append(
                    f"vehicles[{k}].{field}: {val!r} is also used by vehicles[{seen[val]}]"
                )
            else:
                seen[val] = k
    if sum(v.role == "leader" for v in fleet.vehicles) > 1:
        problems.append("vehicles: more than one vehicle has role 'leader'")
    gs = fleet.fleet.ground_station
    if gs is not None:
        try:
            ipaddress.ip_address(gs.address)
        except ValueError:
            problems.append(f"fleet.ground_station.address: {gs.address!r} is not an IP address")
    ws = fleet.fleet.watch
    if ws is not None:
        try:
            ipaddress.ip_address(ws.address)
        except ValueError:
            problems.append(f"fleet.watch.address: {ws.address!r} is not an IP address")
        if gs is not None and (gs.address, gs.port) == (ws.address, ws.gcs_port):
            problems.append(
                f"fleet.watch.gcs_port: {ws.gcs_port} on {ws.address} is QGroundControl's "
                "(fleet.ground_station); watch needs a port of its own"
            )
    problems += _mission_problems(fleet, Path(fleet_path))
    return problems


def mission_path(fleet: Fleet, fleet_path: str | Path) -> Path:
    p = Path(fleet.fleet.mission)
    return p if p.is_absolute() else (Path(fleet_path).parent / p)


def _mission_problems(fleet: Fleet, fleet_path: Path) -> list[str]:
    from companion.mission import MissionError, load_mission

    path = mission_path(fleet, fleet_path)
    try:
        mission = load_mission(path)
    except MissionError as exc:
        return [f"fleet.mission: {path}: {p}" for p in exc.problems]
    out: list[str] = []
    try:
        from companion.mission.validate import validate_mission
    except ImportError:
        validate_mission = None
    if validate_mission is not None:
        for prob in validate_mission(mission, str(path)):
            if getattr(prob, "severity", "error") == "error":
                out.append(f"fleet.mission: {prob}")
    mission_ids = set(mission.ids)
    fleet_ids = {v.id for v in fleet.vehicles}
    if mission_ids - fleet_ids:
        out.append(
            f"fleet.mission: mission vehicles {sorted(mission_ids - fleet_ids)} have no companion in this fleet"
        )
    if fleet_ids - mission_ids:
        out.append(
            f"fleet.mission: fleet vehicles {sorted(fleet_ids - mission_ids)} are not in the mission"
        )
    for v in fleet.vehicles:
        if v.id in mission_ids and mission.vehicle(v.id).role != v.role:
            out.append(
                f"vehicles (id {v.id}).role: {v.role!r} but the mission says {mission.vehicle(v.id).role!r}"
            )
    return out


def peers_of(fleet: Fleet, vehicle: FleetVehicle) -> list[FleetVehicle]:
    wanted = vehicle.peers if vehicle.peers is not None else [v.id for v in fleet.vehicles]
    return [v for v in fleet.vehicles if v.id in wanted and v.id != vehicle.id]
