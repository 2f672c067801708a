"""Well-formed MAVLink messages with drawn field values, for fuzzing the input paths.

Every frame is packed by pymavlink, so its CRC (and, with a key, its signature) is valid and
the handlers behind the parser are reached; random bytes would stop at the CRC. Field values
come from the field's own type: extremes (NaN, +-inf, 1e38, integer minimum and maximum),
zero, small and ordinary values, and known names (``SW_PHASE``, parameter ids). Half of the
messages are mutations of real ones the target has sent or received (``observe``), so the
values that matter (a position near the vehicle, a plausible command) get past the first
check and the deeper paths are fuzzed too.

Seeded ``random.Random``: the same seed gives the same frames, and a failing batch is
reproduced from its seed alone (hypothesis draws the seeds in the suite).
"""

from __future__ import annotations

import functools
import math
import random
import struct
from dataclasses import dataclass, field
from typing import Any

from companion.dialect import mavlink as M

INT_RANGES = {
    "int8_t": (-(2**7), 2**7 - 1),
    "uint8_t": (0, 2**8 - 1),
    "int16_t": (-(2**15), 2**15 - 1),
    "uint16_t": (0, 2**16 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint32_t": (0, 2**32 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
    "uint64_t": (0, 2**64 - 1),
    "uint8_t_mavlink_version": (0, 255),
}
FLOAT_EXTREMES = [
    math.nan, math.inf, -math.inf, 0.0, -0.0, 3.4e38, -3.4e38, 1e30, -1e30, 1e-40, 1.0, -1.0,
]  # fmt: skip
NAMES = [
    b"SW_PHASE", b"SW_ROLE", b"SW_PRIO", b"SW_HLTH", b"MPC_XY_VEL_MAX", b"MPC_Z_VEL_MAX_UP",
    b"MIS_TAKEOFF_ALT", b"COM_RCL_EXCEPT", b"NAV_DLL_ACT", b"GF_MAX_HOR_DIST", b"MAV_SYS_ID",
    b"_HASH_CHECK", b"", b"\xff" * 16,
]  # fmt: skip
# commands the agent sends and the mock handles (plus whatever id is drawn)
COMMANDS = [
    M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_LAND,
    M.MAV_CMD_NAV_RETURN_TO_LAUNCH, M.MAV_CMD_DO_SET_MODE, M.MAV_CMD_DO_REPOSITION,
    M.MAV_CMD_MISSION_START, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAV_CMD_REQUEST_MESSAGE,
    M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
    M.MAV_CMD_DO_SET_HOME, M.MAV_CMD_NAV_LOITER_UNLIM, M.MAV_CMD_DO_FENCE_ENABLE,
]  # fmt: skip
ALL_TYPES = sorted(M.mavlink_map.values(), key=lambda c: c.msgname)


@functools.cache
def _fields(cls: type) -> list[tuple[str, str, int]]:
    """(name, type, array length or 0) in constructor order."""
    order = list(cls.ordered_fieldnames)
    return [
        (name, cls.fieldtypes[i], cls.array_lengths[order.index(name)])
        for i, name in enumerate(cls.fieldnames)
    ]


def _wire(v: Any) -> Any:
    """A decoded field back as the constructor takes it (char fields decode to str)."""
    return v.encode("utf-8", "replace") if isinstance(v, str) else v


@dataclass
class MessageFuzzer:
    """Draws messages of ``types`` (classes), mostly from ``sysid``/``compid``."""

    seed: int
    types: list[type]
    sysid: int = 1
    compid: int = 1
    targets: tuple[int, ...] = (0, 1)
    mutate_share: float = 0.5
    rng: random.Random = field(init=False)
    seen: dict[int, Any] = field(default_factory=dict)
    drawn: int = 0

    def __post_init__(self) -> None:
        self.rng = random.Random(self.seed)
        self._codecs: dict[tuple[int, int, int], M.MAVLink] = {}
        self._ids = frozenset(cls.id for cls in self.types)

    # --- values ----------------------------------------------------------------------------
    def _float(self, old: float | None = None) -> float:
        r = self.rng.random()
        if r < 0.35:
            return self.rng.choice(FLOAT_EXTREMES)
        if old is not None and math.isfinite(old) and r < 0.7:
            return old + self.rng.choice([-1, 1]) * 10 ** self.rng.uniform(-3, 7)
        v = self.rng.uniform(-1, 1) * 10 ** self.rng.uniform(-2, 8)
        return struct.unpack("<f", struct.pack("<f", v))[0] if abs(v) < 3.4e38 else v

    def _int(self, t: str, name: str, old: int | None = None) -> int:
        lo, hi = INT_RANGES[t]
        r = self.rng.random()
        if name in ("target_system",) and r < 0.8:
            return self.rng.choice(self.targets)
        if name in ("target_component",) and r < 0.8:
            return self.rng.choice((0, 1))
        if name == "command" and r < 0.8:
            return self.rng.choice(COMMANDS)
        if r < 0.3:
            return self.rng.choice([lo, hi, 0, min(hi, 1), max(lo, -1)])
        if old is not None and r < 0.65:
            return max(lo, min(hi, old + self.rng.randint(-(10**6), 10**6)))
        if r < 0.85:
            return max(lo, min(hi, self.rng.randint(-300, 300)))
        return self.rng.randint(lo, hi)

    def _char(self, n: int) -> bytes:
        if self.rng.random() < 0.5:
            return self.rng.choice(NAMES)[:n]
        return bytes(self.rng.randrange(256) for _ in range(self.rng.randint(0, n)))

    def _value(self, t: str, name: str, n: int, old: Any = None) -> Any:
        if t == "char":
            return self._char(n)
        if n > 4 and t in ("uint8_t", "int8_t"):  # payload arrays: bytes, fast
            raw = self.rng.randbytes(n) if self.rng.random() < 0.5 else bytes(n)
            return list(raw) if t == "uint8_t" else [b - 256 if b > 127 else b for b in raw]
        if n:
            olds = old if isinstance(old, (list, tuple)) and len(old) == n else [None] * n
            return [self._value(t, name, 0, o) for o in olds]
        if t in ("float", "double"):
            return self._float(old)
        return self._int(t, name, old)

    # --- messages --------------------------------------------------------------------------
    def observe(self, msg: Any) -> None:
        """A real message of the conversation, to mutate later."""
        if type(msg) in self.types:
            self.seen[msg.get_msgId()] = msg

    def observe_datagram(self, data: bytes, parser: Any) -> None:
        """``observe`` every message of a datagram whose type is fuzzed. Frames of other types
        are skipped by their header's message id, never decoded: pymavlink's parser is pure
        Python, and decoding the mock's whole telemetry stream was most of a long run's time."""
        ids = self._ids
        keep = bytearray()
        i, n = 0, len(data)
        while i + 8 <= n:
            magic, length = data[i], data[i + 1]
            if magic == 0xFD:  # MAVLink 2: 10-byte header, CRC, optional 13-byte signature
                size = 12 + length + (13 if data[i + 2] & 1 else 0)
                msgid = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
            elif magic == 0xFE:  # MAVLink 1
                size, msgid = 8 + length, data[i + 5]
            else:  # not a frame start: let the parser resynchronise on the rest
                keep += data[i:]
                break
            if msgid in ids:
                keep += data[i : i + size]
            i += size
        for m in parser.parse_buffer(bytes(keep)) or []:
            self.observe(m)

    def message(self) -> Any:
        self.drawn += 1
        if self.seen and self.rng.random() < self.mutate_share:
            base = self.seen[self.rng.choice(sorted(self.seen))]
            cls = type(base)
            fields = _fields(cls)
            values = [_wire(getattr(base, f)) for f, _, _ in fields]
            for _ in range(self.rng.randint(1, 3)):
                i = self.rng.randrange(len(fields))
                name, t, n = fields[i]
                values[i] = self._value(t, name, n, values[i])
            return cls(*values)
        cls = self.rng.choice(self.types)
        return cls(*[self._value(t, name, n) for name, t, n in _fields(cls)])

    def source(self) -> tuple[int, int]:
        """Mostly the expected sender; sometimes anyone."""
        r = self.rng.random()
        if r < 0.85:
            return self.sysid, self.compid
        return self.rng.randint(0, 255), self.rng.randint(0, 255)

    def codec(self, sysid: int, compid: int, signing: Any = None) -> M.MAVLink:
        c = self._codecs.get((sysid, compid, id(signing)))
        if c is None:
            c = M.MAVLink(None, srcSystem=sysid, srcComponent=compid)
            self._codecs[(sysid, compid, id(signing))] = c
            if signing is not None:
                signing.attach(c)
        return c

    def frame(self, msg: Any | None = None, signing: Any = None) -> bytes:
        """One packed frame (valid CRC; signed when ``signing`` is given)."""
        msg = self.message() if msg is None else msg
        c = self.codec(*self.source(), signing=signing)
        if signing is not None:
            signing.before_send()
        return msg.pack(c, force_mavlink1=False)

    def datagram(self, k: int, signing: Any = None) -> bytes:
        """``k`` frames in one datagram (as PX4 packs them)."""
        return b"".join(self.frame(signing=signing) for _ in range(k))
