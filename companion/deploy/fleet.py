"""Fleet file: what each companion computer and its PX4 need to fly a mission.

One YAML describes the whole fleet (``deploy/fleet.example.yaml``); ``fleet_problems`` finds
every problem at once, and ``companion deploy render`` turns a clean fleet into per-vehicle
bundles (systemd unit, env file, mavlink-router config, PX4 .params, install script).

Every string that lands in one of those files is checked against a strict pattern here
(``fields``): a fleet file is as dangerous as a root shell script, since install.sh runs it.
"""

from __future__ import annotations

import platform
import sys
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from companion.mission.bounded import BoundError, Limits, load, read_bounded
from companion.vehicle.px4_actions import DatalinkLossAction, GeofenceAction, OffboardLossAction

from . import fields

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

# Target platforms a fleet wheelhouse can be built for (manylinux wheels on PyPI).
PLATFORMS = ("x86_64", "aarch64")
# Directories the agent's own dirs must not be (install.sh chowns its log dir to the user).
SYSTEM_DIRS = {
    "/bin", "/boot", "/dev", "/etc", "/home", "/lib", "/lib32", "/lib64", "/media", "/mnt",
    "/opt", "/proc", "/root", "/run", "/sbin", "/srv", "/sys", "/tmp", "/usr", "/var",
    "/etc/systemd", "/etc/systemd/system", "/usr/bin", "/usr/lib", "/usr/local",
    "/usr/local/bin", "/usr/sbin", "/usr/share", "/var/lib", "/var/log", "/var/tmp",
    "/var/cache", "/var/run",
}  # fmt: skip
VIRTUAL_FS = ("/proc", "/sys", "/dev", "/run")


def host_platform() -> str:
    return platform.machine()


def host_python() -> str:
    return f"{sys.version_info.major}.{sys.version_info.minor}"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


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
    offboard_loss_action: OffboardLossAction | None = Field(
        None,
        description="COM_OBL_RC_ACT; None: the mission's safety.offboard_loss_action, which the "
        "agent also sets before arming (the two may not disagree)",
    )
    datalink_loss_action: DatalinkLossAction = "return"
    datalink_loss_timeout: int = Field(10, ge=5, le=300, description="COM_DL_LOSS_T, s")
    geofence_action: GeofenceAction = "return"


class FleetSettings(_Strict):
    name: str = "fleet"
    mission: str = Field(description="mission YAML, relative to the fleet file")
    swarm_port: int = Field(14600, ge=1024, le=65535, description="UDP port of the swarm bus")
    ground_station: GroundStation | None = None
    watch: WatchStation | None = None
    log_dir: str = "/var/log/companion"
    user: str = "companion"
    allow_root: bool = Field(False, description="let `user: root` through (not recommended)")
    install_dir: str = "/opt/companion"
    config_dir: str = "/etc/companion"
    platforms: list[str] = Field(
        default_factory=lambda: [host_platform()],
        min_length=1,
        description="CPU architectures of the companions (x86_64, aarch64): one wheelhouse each",
    )
    python: str = Field(
        default_factory=host_python,
        pattern=r"^3\.[0-9]{1,2}$",
        description="the companions' python3 version (wheels are built for it)",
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
    platform: str | None = Field(
        None, description="this companion's architecture (default: the fleet's first platform)"
    )

    def target(self, fleet: Fleet) -> str:
        return self.platform or fleet.fleet.platforms[0]


class Fleet(_Strict):
    fleet: FleetSettings
    vehicles: list[FleetVehicle] = Field(min_length=1)


class FleetError(ValueError):
    def __init__(self, path: str, problems: list[str]) -> None:
        self.path = path
        self.problems = problems
        super().__init__(f"{path}: " + "; ".join(problems))


def _label(data: Any, loc: tuple) -> str:
    """('vehicles', 1, 'serial', 'device') -> 'vehicles[1] (id 2).serial.device'."""
    if len(loc) >= 2 and loc[0] == "vehicles" and isinstance(loc[1], int):
        vid = None
        if isinstance(data, dict) and isinstance(data.get("vehicles"), list):
            vs = data["vehicles"]
            if 0 <= loc[1] < len(vs) and isinstance(vs[loc[1]], dict):
                vid = vs[loc[1]].get("id")
        head = f"vehicles[{loc[1]}]" + (f" (id {vid!r})" if vid is not None else "")
        return ".".join([head, *(_part(x) for x in loc[2:])])
    if len(loc) == 1 and loc[0] not in ("fleet", "vehicles"):
        return f"the fleet file's top-level key {loc[0]!r}"  # '' printed nothing (fuzz)
    return ".".join(_part(x) for x in loc)


def _part(x: Any) -> str:
    """A location part as the user can find it: odd keys ('', 'a b') quoted."""
    return str(x) if isinstance(x, int) or (isinstance(x, str) and x.isidentifier()) else repr(x)


def load_fleet(path: str | Path, limits: Limits | None = None) -> Fleet:
    """Parse and schema-check a fleet file (raises FleetError listing every problem)."""
    p = Path(path)
    limits = limits or Limits.from_env()
    try:
        data = load(read_bounded(p, limits), limits)
    except OSError as exc:
        raise FleetError(str(p), [f"cannot read file: {exc.strerror}"]) from None
    except UnicodeDecodeError:
        raise FleetError(str(p), ["cannot read file: not a UTF-8 text file"]) from None
    except BoundError as exc:
        raise FleetError(str(p), [str(exc)]) from None
    except yaml.YAMLError as exc:
        raise FleetError(str(p), [f"malformed YAML: {exc}"]) from None
    if not isinstance(data, dict):
        raise FleetError(str(p), ["the fleet file must be a mapping with 'fleet' and 'vehicles'"])
    try:
        return Fleet.model_validate(data)
    except ValidationError as exc:
        problems = []
        for e in exc.errors():
            loc = _label(data, tuple(e["loc"]))
            msg = e["msg"]
            if e["type"] == "missing":
                msg = "is required but missing"
            if tuple(e["loc"]) == ("fleet", "package_source"):
                msg = (
                    "is no longer used: a bundle carries the project's own wheel and a "
                    "hash-locked wheelhouse (see fleet.platforms); remove the line"
                )
            problems.append(f"{loc}: {msg}")
        raise FleetError(str(p), problems) from None


def _strings(value: Any, where: str) -> list[tuple[str, str]]:
    """Every string in a dumped model with its field path ('fleet.log_dir', ...)."""
    if isinstance(value, str):
        return [(where, value)]
    if isinstance(value, dict):
        return [x for k, v in value.items() for x in _strings(v, f"{where}.{k}" if where else k)]
    if isinstance(value, list):
        return [x for i, v in enumerate(value) for x in _strings(v, f"{where}[{i}]")]
    return []


def _dir_problems(f: FleetSettings) -> list[str]:
    out = []
    dirs = {"log_dir": f.log_dir, "install_dir": f.install_dir, "config_dir": f.config_dir}
    for name, d in dirs.items():
        why = fields.check_path(d)
        if why:
            out.append(f"fleet.{name}: {why}")
            continue
        d = d.rstrip("/") or "/"
        if d == "/" or d in SYSTEM_DIRS or any(d.startswith(v + "/") for v in VIRTUAL_FS):
            out.append(
                f"fleet.{name}: {d!r} is a system directory; give the agent a directory of "
                f"its own (like {FleetSettings.model_fields[name].default})"
            )
    clean = {k: v.rstrip("/") for k, v in dirs.items() if not fields.check_path(v)}
    names = sorted(clean)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            x, y = clean[a], clean[b]
            if x == y or x.startswith(y + "/") or y.startswith(x + "/"):
                out.append(
                    f"fleet.{a}: {x!r} overlaps fleet.{b} {y!r}; give each its own directory"
                )
    return out


def fleet_problems(fleet: Fleet, fleet_path: str | Path) -> list[str]:
    """Every consistency problem of a schema-valid fleet (empty list: deployable)."""
    problems: list[str] = []
    f = fleet.fleet
    labels = {f"vehicles[{k}]": f"vehicles[{k}] (id {v.id})" for k, v in enumerate(fleet.vehicles)}
    tainted: set[str] = set()
    for where, text in _strings(fleet.model_dump(), ""):
        bad = fields.control_chars(text)
        if bad:
            head, dot, rest = where.partition(".")
            shown = labels.get(head, head) + dot + rest
            problems.append(
                f"{shown}: contains control characters ({', '.join(bad)}); "
                "a newline would start a new line in the unit, env or router file"
            )
            tainted.add(where)

    def check(where: str, label: str, why: str | None) -> None:
        if why and where not in tainted:
            problems.append(f"{label}: {why}")

    check("fleet.name", "fleet.name", fields.check_name(f.name))
    check("fleet.user", "fleet.user", fields.check_user(f.user, f.allow_root))
    problems += [p for p in _dir_problems(f) if p.split(":", 1)[0] not in tainted]
    for k, plat in enumerate(f.platforms):
        if plat not in PLATFORMS:
            check(
                f"fleet.platforms[{k}]",
                f"fleet.platforms[{k}]",
                f"{plat!r} is not a platform wheels are built for (one of {', '.join(PLATFORMS)})",
            )
    if len(set(f.platforms)) != len(f.platforms):
        problems.append("fleet.platforms: a platform is listed twice")
    ids = [v.id for v in fleet.vehicles]
    for k, v in enumerate(fleet.vehicles):
        where = f"vehicles[{k}] (id {v.id})"
        raw = f"vehicles[{k}]"
        if not 1 <= v.id <= 254:
            problems.append(
                f"{where}.id: MAVLink system id must be 1..254 (0 is broadcast, 255 is the GCS)"
            )
        if v.serial.baud not in PX4_BAUD_RATES:
            problems.append(
                f"{where}.serial.baud: {v.serial.baud} is not a baud rate PX4 supports on "
                f"TELEM2 (use one of {', '.join(map(str, PX4_BAUD_RATES))})"
            )
        check(
            f"{raw}.serial.device", f"{where}.serial.device", fields.check_device(v.serial.device)
        )
        check(f"{raw}.hostname", f"{where}.hostname", fields.check_hostname(v.hostname))
        check(f"{raw}.address", f"{where}.address", fields.check_unicast_ip(v.address))
        if v.platform is not None and v.platform not in f.platforms:
            check(
                f"{raw}.platform",
                f"{where}.platform",
                f"{v.platform!r} is not one of fleet.platforms {f.platforms}",
            )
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
    gs = f.ground_station
    if gs is not None:
        check(
            "fleet.ground_station.address",
            "fleet.ground_station.address",
            fields.check_unicast_ip(gs.address),
        )
    ws = fleet.fleet.watch
    if ws is not None:
        check("fleet.watch.address", "fleet.watch.address", fields.check_unicast_ip(ws.address))
        if gs is not None and (gs.address, gs.port) == (ws.address, ws.gcs_port):
            problems.append(
                f"fleet.watch.gcs_port: {ws.gcs_port} on {ws.address} is QGroundControl's "
                "(fleet.ground_station); watch needs a port of its own"
            )
    if "fleet.mission" not in tainted:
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
    from companion.mission.validate import validate_mission  # the laws: only when checking

    for prob in validate_mission(mission, str(path)):
        if prob.severity == "error":
            out.append(f"fleet.mission: {prob}")
    obl, m_obl = fleet.fleet.failsafes.offboard_loss_action, mission.safety.offboard_loss_action
    if obl is not None and m_obl != "keep" and obl != m_obl:
        out.append(
            f"fleet.failsafes.offboard_loss_action: {obl!r} disagrees with the mission's "
            f"safety.offboard_loss_action {m_obl!r}, which the agent sets before arming: drop "
            "one, or set the mission's to 'keep'"
        )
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
