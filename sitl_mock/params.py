"""PX4 parameter set and the parameter protocol's value encoding.

``ParamStore`` holds one vehicle's parameters in PX4 order (sorted by name, as PX4's
parameter table is), with PX4 defaults for every parameter the mock's behaviours read,
the ones QGroundControl waits for, and the deployment ones (MAV_*, SER_*, GF_*, ...).
INT32 values travel "byte-wise": the int's four bytes copied into PARAM_VALUE's float
field (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE), which is what PX4 does.

``load_params_file`` / ``save_params_file`` read and write QGroundControl's ``.params``
format (``sysid<TAB>compid<TAB>name<TAB>value<TAB>type`` lines, ``#`` comments).
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

MAV_PARAM_TYPE_UINT8 = 1
MAV_PARAM_TYPE_INT8 = 2
MAV_PARAM_TYPE_UINT16 = 3
MAV_PARAM_TYPE_INT16 = 4
MAV_PARAM_TYPE_UINT32 = 5
MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9

INT32 = MAV_PARAM_TYPE_INT32
REAL32 = MAV_PARAM_TYPE_REAL32
HASH_CHECK_NAME = "_HASH_CHECK"
HASH_CHECK_INDEX = 65535

_I32 = struct.Struct("<i")
_U32 = struct.Struct("<I")
_F32 = struct.Struct("<f")


def int_to_wire(value: int) -> float:
    """INT32 -> the float whose bytes are the int's bytes (PX4 byte-wise encoding).

    Exact except for ints whose pattern is a signalling NaN (a Python float quiets it);
    the mock packs PARAM_VALUE from the int itself, so its wire bytes are always exact.
    """
    return _F32.unpack(_I32.pack(int(value)))[0]


def wire_to_int(value: float) -> int:
    """Inverse of ``int_to_wire`` (NaN patterns survive because we go through bytes)."""
    return _I32.unpack(_F32.pack(value))[0]


def uint_to_wire(value: int) -> float:
    return _F32.unpack(_U32.pack(int(value) & 0xFFFFFFFF))[0]


def f32(value: float) -> float:
    """Round to float32, the precision PX4 stores REAL32 parameters with."""
    return _F32.unpack(_F32.pack(value))[0]


# fmt: off
# (name, type, default). Defaults are PX4's (v1.15/main), the SITL airframe's where it differs.
_DEFAULTS: list[tuple[str, int, float]] = [
    # battery
    ("BAT1_CAPACITY", REAL32, 5000.0), ("BAT1_N_CELLS", INT32, 4), ("BAT1_R_INTERNAL", REAL32, -1.0),
    ("BAT1_SOURCE", INT32, 0), ("BAT1_V_CHARGED", REAL32, 4.05), ("BAT1_V_EMPTY", REAL32, 3.6),
    ("BAT1_V_LOAD_DROP", REAL32, 0.1), ("BAT_AVRG_CURRENT", REAL32, 15.0),
    ("BAT_CRIT_THR", REAL32, 0.07), ("BAT_EMERGEN_THR", REAL32, 0.05), ("BAT_LOW_THR", REAL32, 0.15),
    ("BAT_N_CELLS", INT32, 4), ("BAT_V_CHARGED", REAL32, 4.05), ("BAT_V_EMPTY", REAL32, 3.6),
    ("BAT_CAPACITY", REAL32, 5000.0),
    # sensors / calibration QGC looks at
    ("CAL_ACC0_ID", INT32, 1310988), ("CAL_ACC0_PRIO", INT32, 50), ("CAL_ACC0_ROT", INT32, -1),
    ("CAL_ACC1_ID", INT32, 0), ("CAL_ACC_PRIME", INT32, 1310988),
    ("CAL_BARO0_ID", INT32, 6620172), ("CAL_GYRO0_ID", INT32, 1310988), ("CAL_GYRO0_PRIO", INT32, 50),
    ("CAL_GYRO0_ROT", INT32, -1), ("CAL_GYRO1_ID", INT32, 0), ("CAL_GYRO_PRIME", INT32, 1310988),
    ("CAL_MAG0_ID", INT32, 197388), ("CAL_MAG0_ROT", INT32, 0), ("CAL_MAG0_PRIO", INT32, 50),
    ("CAL_MAG1_ID", INT32, 0), ("CAL_MAG1_ROT", INT32, -1), ("CAL_MAG2_ID", INT32, 0),
    ("CAL_MAG2_ROT", INT32, -1), ("CAL_MAG3_ID", INT32, 0), ("CAL_MAG3_ROT", INT32, -1),
    ("CAL_MAG_PRIME", INT32, 197388), ("CAL_MAG_SIDES", INT32, 63),
    ("SENS_BOARD_ROT", INT32, 0), ("SENS_BOARD_X_OFF", REAL32, 0.0), ("SENS_BOARD_Y_OFF", REAL32, 0.0),
    ("SENS_BOARD_Z_OFF", REAL32, 0.0), ("SENS_DPRES_OFF", REAL32, 0.0), ("SENS_DPRES_ANSC", REAL32, 0.0),
    ("SENS_EN_GPSSIM", INT32, 1), ("SENS_EN_BAROSIM", INT32, 1), ("SENS_EN_MAGSIM", INT32, 1),
    ("TRIG_MODE", INT32, 0), ("UAVCAN_ENABLE", INT32, 0),
    ("SYS_AUTOSTART", INT32, 10040), ("SYS_AUTOCONFIG", INT32, 0), ("SYS_HITL", INT32, 0),
    ("SYS_MC_EST_GROUP", INT32, 2), ("SYS_HAS_MAG", INT32, 1), ("SYS_HAS_BARO", INT32, 1),
    ("SYS_HAS_GPS", INT32, 1), ("SYS_PARAM_VER", INT32, 1),
    ("CBRK_SUPPLY_CHK", INT32, 894281), ("CBRK_USB_CHK", INT32, 197848), ("CBRK_IO_SAFETY", INT32, 22027),
    ("CBRK_BUZZER", INT32, 782097), ("CBRK_FLIGHTTERM", INT32, 121212),
    # commander
    ("COM_ARM_WO_GPS", INT32, 1), ("COM_ARM_CHK_ESCS", INT32, 0), ("COM_ARM_MAG_STR", INT32, 1),
    ("COM_DISARM_LAND", REAL32, 2.0), ("COM_DISARM_PRFLT", REAL32, 10.0),
    ("COM_DL_LOSS_T", INT32, 10), ("COM_FAIL_ACT_T", REAL32, 0.0), ("COM_HLDL_LOSS_T", INT32, 120),
    ("COM_HOME_H_T", REAL32, 5.0), ("COM_HOME_V_T", REAL32, 10.0),
    ("COM_LOW_BAT_ACT", INT32, 0), ("COM_OBL_RC_ACT", INT32, 0), ("COM_OF_LOSS_T", REAL32, 1.0),
    ("COM_POSCTL_NAVL", INT32, 0), ("COM_RC_IN_MODE", INT32, 1), ("COM_RC_LOSS_T", REAL32, 0.5),
    ("COM_RCL_EXCEPT", INT32, 0), ("COM_TAKEOFF_ACT", INT32, 0), ("COM_ARMABLE", INT32, 1),
    ("COM_FLTMODE1", INT32, -1), ("COM_FLTMODE2", INT32, -1), ("COM_FLTMODE3", INT32, -1),
    ("COM_FLTMODE4", INT32, -1), ("COM_FLTMODE5", INT32, -1), ("COM_FLTMODE6", INT32, -1),
    ("COM_KILL_DISARM", REAL32, 5.0), ("COM_LKDOWN_TKO", REAL32, 3.0), ("COM_SPOOLUP_TIME", REAL32, 1.0),
    ("COM_FLIGHT_UUID", INT32, 0),
    # navigator / RTL / geofence / mission
    ("NAV_ACC_RAD", REAL32, 2.0), ("NAV_DLL_ACT", INT32, 0), ("NAV_FW_ALT_RAD", REAL32, 10.0),
    ("NAV_LOITER_RAD", REAL32, 80.0), ("NAV_MC_ALT_RAD", REAL32, 0.8), ("NAV_RCL_ACT", INT32, 2),
    ("NAV_TRAFF_AVOID", INT32, 1), ("NAV_MIN_LTR_ALT", REAL32, -1.0),
    ("MIS_TAKEOFF_ALT", REAL32, 2.5), ("MIS_DIST_1WP", REAL32, 900.0), ("MIS_MNT_YAW_CTL", INT32, 0),
    ("MIS_YAW_TMT", REAL32, -1.0), ("MIS_YAW_ERR", REAL32, 12.0), ("MIS_TKO_LAND_REQ", INT32, 0),
    ("MIS_COMMAND_TOUT", REAL32, 0.0),
    ("RTL_RETURN_ALT", REAL32, 60.0), ("RTL_DESCEND_ALT", REAL32, 30.0), ("RTL_LAND_DELAY", REAL32, 0.0),
    ("RTL_MIN_DIST", REAL32, 10.0), ("RTL_TYPE", INT32, 0), ("RTL_CONE_ANG", INT32, 45),
    ("RTL_LOITER_RAD", REAL32, 80.0),
    ("GF_ACTION", INT32, 2), ("GF_ALTMODE", INT32, 0), ("GF_MAX_HOR_DIST", REAL32, 0.0),
    ("GF_MAX_VER_DIST", REAL32, 0.0), ("GF_PREDICT", INT32, 1), ("GF_SOURCE", INT32, 0),
    ("GF_COUNT", INT32, -1),
    # multicopter position control
    ("MPC_ACC_DOWN_MAX", REAL32, 3.0), ("MPC_ACC_HOR", REAL32, 3.0), ("MPC_ACC_HOR_MAX", REAL32, 5.0),
    ("MPC_ACC_UP_MAX", REAL32, 4.0), ("MPC_JERK_AUTO", REAL32, 4.0), ("MPC_JERK_MAX", REAL32, 8.0),
    ("MPC_LAND_ALT1", REAL32, 10.0), ("MPC_LAND_ALT2", REAL32, 5.0), ("MPC_LAND_SPEED", REAL32, 0.7),
    ("MPC_LAND_CRWL", REAL32, 0.3), ("MPC_MAN_Y_MAX", REAL32, 150.0), ("MPC_TILTMAX_AIR", REAL32, 45.0),
    ("MPC_TKO_RAMP_T", REAL32, 3.0), ("MPC_TKO_SPEED", REAL32, 1.5), ("MPC_THR_HOVER", REAL32, 0.5),
    ("MPC_VEL_MANUAL", REAL32, 10.0), ("MPC_XY_CRUISE", REAL32, 5.0), ("MPC_XY_P", REAL32, 0.95),
    ("MPC_XY_VEL_MAX", REAL32, 12.0), ("MPC_YAWRAUTO_MAX", REAL32, 45.0), ("MPC_Z_P", REAL32, 1.0),
    ("MPC_Z_V_AUTO_DN", REAL32, 1.5), ("MPC_Z_V_AUTO_UP", REAL32, 3.0),
    ("MPC_Z_VEL_MAX_DN", REAL32, 1.5), ("MPC_Z_VEL_MAX_UP", REAL32, 3.0),
    ("MC_YAWRATE_MAX", REAL32, 200.0), ("MC_ROLLRATE_MAX", REAL32, 220.0),
    ("MC_PITCHRATE_MAX", REAL32, 220.0), ("MC_AIRMODE", INT32, 0),
    ("LNDMC_ALT_MAX", REAL32, -1.0), ("LNDMC_Z_VEL_MAX", REAL32, 0.5), ("LNDMC_XY_VEL_MAX", REAL32, 1.5),
    # fixed-wing
    ("FW_AIRSPD_MAX", REAL32, 20.0), ("FW_AIRSPD_MIN", REAL32, 10.0), ("FW_AIRSPD_TRIM", REAL32, 15.0),
    ("FW_AIRSPD_STALL", REAL32, 7.0), ("FW_CLMBOUT_DIFF", REAL32, 10.0), ("FW_R_LIM", REAL32, 50.0),
    ("FW_P_LIM_MAX", REAL32, 30.0), ("FW_P_LIM_MIN", REAL32, -30.0), ("FW_T_CLMB_MAX", REAL32, 5.0),
    ("FW_T_SINK_MAX", REAL32, 5.0), ("FW_T_SINK_MIN", REAL32, 2.0), ("FW_LND_ANG", REAL32, 5.0),
    ("FW_TKO_PITCH_MIN", REAL32, 10.0),
    # MAVLink / serial / deployment
    ("MAV_0_CONFIG", INT32, 101), ("MAV_0_FORWARD", INT32, 1), ("MAV_0_MODE", INT32, 0),
    ("MAV_0_RATE", INT32, 1200), ("MAV_0_RADIO_CTL", INT32, 1), ("MAV_0_FLOW_CTRL", INT32, 2),
    ("MAV_1_CONFIG", INT32, 0), ("MAV_1_FORWARD", INT32, 0), ("MAV_1_MODE", INT32, 2),
    ("MAV_1_RATE", INT32, 0), ("MAV_1_RADIO_CTL", INT32, 1), ("MAV_1_FLOW_CTRL", INT32, 2),
    ("MAV_2_CONFIG", INT32, 0), ("MAV_2_MODE", INT32, 0), ("MAV_2_RATE", INT32, 1200),
    ("MAV_COMP_ID", INT32, 1), ("MAV_FWDEXTSP", INT32, 1), ("MAV_HASH_CHK_EN", INT32, 1),
    ("MAV_HB_FORW_EN", INT32, 1), ("MAV_PROTO_VER", INT32, 0), ("MAV_RADIO_TOUT", INT32, 5),
    ("MAV_SIK_RADIO_ID", INT32, 0), ("MAV_SYS_ID", INT32, 1), ("MAV_TYPE", INT32, 2),
    ("MAV_USEHILGPS", INT32, 0), ("MAV_SIGN_CFG", INT32, 0),
    ("SER_TEL1_BAUD", INT32, 57600), ("SER_TEL2_BAUD", INT32, 921600), ("SER_GPS1_BAUD", INT32, 0),
    ("UXRCE_DDS_CFG", INT32, 0),
    # estimator / GPS
    ("EKF2_AID_MASK", INT32, 1), ("EKF2_EN", INT32, 1), ("EKF2_GPS_CTRL", INT32, 7),
    ("EKF2_HGT_REF", INT32, 1), ("EKF2_REQ_EPH", REAL32, 3.0), ("EKF2_REQ_EPV", REAL32, 5.0),
    ("EKF2_REQ_NSATS", INT32, 6), ("GPS_1_CONFIG", INT32, 201), ("GPS_1_GNSS", INT32, 0),
    ("GPS_UBX_DYNMODEL", INT32, 7), ("SIM_GPS_USED", INT32, 10),
    # RC (none on the mock) and misc
    ("RC_MAP_ROLL", INT32, 0), ("RC_MAP_PITCH", INT32, 0), ("RC_MAP_YAW", INT32, 0),
    ("RC_MAP_THROTTLE", INT32, 0), ("RC_MAP_FLTMODE", INT32, 0), ("RC_MAP_KILL_SW", INT32, 0),
    ("RC_CHAN_CNT", INT32, 0),
    ("SDLOG_MODE", INT32, 0), ("SDLOG_PROFILE", INT32, 1),
    ("CA_AIRFRAME", INT32, 0), ("CA_ROTOR_COUNT", INT32, 4),
    ("MOT_ORDERING", INT32, 0), ("PWM_MAIN_FUNC1", INT32, 101), ("PWM_MAIN_FUNC2", INT32, 102),
    ("PWM_MAIN_FUNC3", INT32, 103), ("PWM_MAIN_FUNC4", INT32, 104),
    ("SIM_BAT_DRAIN", REAL32, 60.0), ("SIM_BAT_MIN_PCT", REAL32, 50.0),
    ("ASPD_PRIMARY", INT32, 1), ("CBRK_AIRSPD_CHK", INT32, 0),
]
# fmt: on

PX4_DEFAULTS: dict[str, tuple[int, float]] = {n: (t, v) for n, t, v in _DEFAULTS}

# PX4's airframe scripts override parameter defaults with `param set-default`. The SIH
# quadrotor (10040_sihsim_quadx) sources rc.mc_defaults, which lowers the return: PX4's
# RTL_RETURN_ALT 60 / RTL_DESCEND_ALT 30 are the parameters' own defaults, which the
# fixed wing keeps here.
MULTICOPTER_DEFAULTS: dict[str, float] = {"RTL_RETURN_ALT": 30.0, "RTL_DESCEND_ALT": 10.0}


class ParamError(ValueError):
    """A parameter name, value or type that PX4 would not accept."""


@dataclass
class Param:
    name: str
    ptype: int
    value: float | int

    def wire_value(self) -> float:
        """The float PARAM_VALUE carries (byte-wise for integers)."""
        if self.ptype == REAL32:
            return float(self.value)
        return int_to_wire(int(self.value))


def coerce(name: str, ptype: int, value: float | int | str) -> float | int:
    """Check and convert a value for a parameter of ``ptype``; raise ParamError naming it."""
    if isinstance(value, str):
        text = value.strip()
        try:
            num: float = float(text)
        except ValueError:
            raise ParamError(f"parameter {name}: value {value!r} is not a number") from None
    else:
        num = float(value)
    if ptype == REAL32:
        if math.isnan(num) or math.isinf(num):
            raise ParamError(f"parameter {name}: value {value!r} is not finite")
        return f32(num)
    if not math.isfinite(num) or num != int(num):
        raise ParamError(f"parameter {name} is an integer (INT32); got {value!r}")
    iv = int(num)
    if not -(2**31) <= iv < 2**31:
        raise ParamError(f"parameter {name}: {iv} does not fit in INT32")
    return iv


class ParamStore:
    """One vehicle's parameters, PX4-ordered, with change tracking for the hash."""

    def __init__(self, overrides: Mapping[str, float | int | str] | None = None) -> None:
        self._params: dict[str, Param] = {
            name: Param(name, t, coerce(name, t, v)) for name, (t, v) in PX4_DEFAULTS.items()
        }
        self._order: list[str] = sorted(self._params)
        # name -> value, kept in step with every change: the vehicle reads it every tick
        self.values: dict[str, float | int] = {n: p.value for n, p in self._params.items()}
        self._index = {n: i for i, n in enumerate(self._order)}
        self.version = 0
        if overrides:
            self.update(overrides)

    # -- access -------------------------------------------------------------------------
    def __contains__(self, name: str) -> bool:
        return name in self._params

    def __len__(self) -> int:
        return len(self._order)

    def __getitem__(self, name: str) -> float | int:
        return self._params[name].value

    def get(self, name: str, default: float | int | None = None) -> float | int | None:
        p = self._params.get(name)
        return default if p is None else p.value

    def param(self, name: str) -> Param | None:
        return self._params.get(name)

    def by_index(self, index: int) -> Param | None:
        if 0 <= index < len(self._order):
            return self._params[self._order[index]]
        return None

    def index_of(self, name: str) -> int:
        return self._index[name]

    def names(self) -> list[str]:
        return list(self._order)

    def as_dict(self) -> dict[str, float | int]:
        return {n: self._params[n].value for n in self._order}

    # -- change -------------------------------------------------------------------------
    def set(self, name: str, value: float | int | str) -> Param:
        """Set a known parameter (type-checked); raise ParamError for unknown/bad values."""
        p = self._params.get(name)
        if p is None:
            raise ParamError(f"unknown parameter {name!r}")
        p.value = coerce(name, p.ptype, value)
        self.values[name] = p.value
        self.version += 1
        return p

    def update(self, values: Mapping[str, float | int | str]) -> None:
        """Set several parameters; all are validated first, so nothing is half-applied."""
        checked: dict[str, float | int] = {}
        for name, value in values.items():
            p = self._params.get(name)
            if p is None:
                raise ParamError(f"unknown parameter {name!r}")
            checked[name] = coerce(name, p.ptype, value)
        for name, v in checked.items():
            self._params[name].value = v
            self.values[name] = v
        if checked:
            self.version += 1

    def set_from_wire(
        self, name: str, wire_value: float, ptype: int, raw: bytes | None = None
    ) -> Param | None:
        """PARAM_SET: the type must match (PX4); returns None (no reply) otherwise.

        ``raw`` is the field's 4 bytes as received: an INT32 whose pattern is a signalling
        NaN does not survive a trip through a Python float, so integers are taken from it.
        """
        p = self._params.get(name)
        if p is None or ptype != p.ptype:
            return None
        if p.ptype == REAL32:
            if not math.isfinite(wire_value):
                return None
            p.value = f32(wire_value)
        elif raw is not None and len(raw) == 4:
            p.value = _I32.unpack(raw)[0]
        else:
            p.value = wire_to_int(wire_value)
        self.values[name] = p.value
        self.version += 1
        return p

    def hash(self) -> int:
        """CRC32 over names and values, PX4's _HASH_CHECK idea (changes when any value does)."""
        crc = 0
        for n in self._order:
            p = self._params[n]
            crc = zlib.crc32(n.encode(), crc)
            raw = _F32.pack(p.value) if p.ptype == REAL32 else _I32.pack(int(p.value))
            crc = zlib.crc32(raw, crc)
        return crc & 0xFFFFFFFF


def parse_param_assignment(text: str) -> tuple[str, str]:
    """'NAME=VALUE' (from ``--param``) -> (name, value); ParamError on a bad shape."""
    if "=" not in text:
        raise ParamError(f"--param {text!r}: expected NAME=VALUE")
    name, value = text.split("=", 1)
    name = name.strip()
    if not name or not value.strip():
        raise ParamError(f"--param {text!r}: expected NAME=VALUE")
    return name, value.strip()


@dataclass(frozen=True)
class ParamFileEntry:
    sysid: int
    compid: int
    name: str
    value: str
    ptype: int


def read_params_file(path: str | Path) -> list[ParamFileEntry]:
    """Parse a QGC ``.params`` file; ParamError with file:line on a malformed line."""
    entries: list[ParamFileEntry] = []
    text = Path(path).read_text(encoding="utf-8")
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        cols = line.split("\t") if "\t" in line else line.split()
        if len(cols) != 5:
            raise ParamError(
                f"{path}:{lineno}: expected 5 columns (sysid compid name value type), got {len(cols)}"
            )
        try:
            sysid, compid, ptype = int(cols[0]), int(cols[1]), int(cols[4])
        except ValueError:
            raise ParamError(f"{path}:{lineno}: sysid, compid and type must be integers") from None
        entries.append(ParamFileEntry(sysid, compid, cols[2], cols[3], ptype))
    return entries


def load_params_file(
    path: str | Path, sysid: int | None = None, strict: bool = True
) -> dict[str, float | int]:
    """Values from a QGC ``.params`` file for the autopilot component (compid 1).

    With several system ids in the file, only ``sysid``'s lines are used; a file with a
    single system id applies to every vehicle. Unknown names raise (``strict``) or are
    skipped; a type that disagrees with PX4's raises.
    """
    entries = [e for e in read_params_file(path) if e.compid in (1, 0)]
    ids = {e.sysid for e in entries}
    if len(ids) > 1 and sysid is not None:
        entries = [e for e in entries if e.sysid == sysid]
    out: dict[str, float | int] = {}
    for e in entries:
        known = PX4_DEFAULTS.get(e.name)
        if known is None:
            if strict:
                raise ParamError(f"{path}: unknown parameter {e.name!r}")
            continue
        ptype = known[0]
        file_is_int = e.ptype not in (REAL32, 10)
        if file_is_int != (ptype != REAL32):
            raise ParamError(
                f"{path}: parameter {e.name} has type {e.ptype} in the file but PX4 type {ptype}"
            )
        out[e.name] = coerce(e.name, ptype, e.value)
    return out


def save_params_file(
    path: str | Path, stores: Iterable[tuple[int, ParamStore]], compid: int = 1
) -> None:
    """Write QGC's ``.params`` format for one or more (sysid, store) pairs."""
    lines = [
        "# Onboard parameters",
        "#",
        "# Stack: PX4 Pro (sitl_mock)",
        "#",
        "# Vehicle-Id Component-Id Name Value Type",
    ]
    for sysid, store in stores:
        for name in store.names():
            p = store.param(name)
            assert p is not None
            value = repr(float(p.value)) if p.ptype == REAL32 else str(int(p.value))
            if p.ptype == REAL32:
                value = f"{float(p.value):.18g}"
            lines.append(f"{sysid}\t{compid}\t{name}\t{value}\t{p.ptype}")
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
