"""PX4 events metadata that both the mock (sender) and the agent (decoder) share.

An EVENT carries only an id and packed arguments; the name and text live in PX4's events
metadata (all_events.json). Without the component-metadata service, a client can decode only
the ids it knows: this table holds the ones the shared reference (section 10.2) saw PX4 send
around a sortie, with their texts and argument types. An unknown id is shown with its id and
raw argument bytes, never dropped.
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass

# Log levels of the events protocol, one per nibble of ``log_levels`` (low nibble: external).
LOG_LEVELS = (
    "emergency",
    "alert",
    "critical",
    "error",
    "warning",
    "notice",
    "info",
    "debug",
    "protocol",
    "disabled",
)

_FORMATS = {
    "uint8": "<B",
    "int8": "<b",
    "uint16": "<H",
    "int16": "<h",
    "uint32": "<I",
    "int32": "<i",
    "uint64": "<Q",
    "int64": "<q",
    "float": "<f",
}


@dataclass(frozen=True)
class EventSpec:
    """One event of PX4's metadata: id, name, user text, and its argument (name, type) list."""

    id: int
    name: str
    text: str
    args: tuple[tuple[str, str], ...] = ()
    measured: bool = True  # False: taken from PX4's source, not yet seen on a real vehicle


@dataclass(frozen=True)
class DecodedEvent:
    """An EVENT as a pilot reads it: name and text with the arguments filled in."""

    id: int
    name: str
    text: str
    level: str
    args: dict[str, float | int]
    known: bool


_HEALTH = "uint64"  # health_component_t bits (1 << 20 = system)
_MODES = "uint32"  # navigation_mode_group_t bits

# health_component_t bits seen in the summaries (reference 10.1 / 10.2).
HEALTH_REMOTE_CONTROL = 1 << 7
HEALTH_SYSTEM = 1 << 20

# navigation_mode_group_t: bit n is PX4's vehicle_status navigation state n.
MODE_GROUPS: dict[str, int] = {
    "manual": 1 << 0,
    "altctl": 1 << 1,
    "posctl": 1 << 2,
    "mission": 1 << 3,
    "loiter": 1 << 4,
    "rtl": 1 << 5,
    "acro": 1 << 10,
    "offboard": 1 << 14,
    "stab": 1 << 15,
    "takeoff": 1 << 17,
    "land": 1 << 18,
}


def event_id(name: str) -> int:
    """PX4's event id for ``name``: component 1 in the top byte, FNV-1a-32 of the name in the
    low 24 bits (events::ID()); every measured id in ``EVENTS`` follows it (tested)."""
    h = 0x811C9DC5
    for byte in name.encode():
        h = ((h ^ byte) * 0x01000193) & 0xFFFFFFFF
    return (1 << 24) | (h & 0xFFFFFF)


def mode_names(bits: int) -> list[str]:
    """The navigation mode groups set in ``bits`` (for "modes", "can_arm", "can_run")."""
    return [name for name, bit in MODE_GROUPS.items() if bits & bit]


EVENTS: dict[int, EventSpec] = {
    spec.id: spec
    for spec in (
        EventSpec(0x1D93424, "commander_dl_regained", "GCS connection regained"),
        EventSpec(
            0x1A893E0,
            "commander_arming_check_summary",
            "Arming check summary event",
            (
                ("chunk_idx", "uint8"),
                ("error", _HEALTH),
                ("warning", _HEALTH),
                ("can_arm", _MODES),
                ("can_run", _MODES),
            ),
        ),
        EventSpec(
            0x11D3727,
            "commander_health_summary",
            "Health report summary event",
            (
                ("chunk_idx", "uint8"),
                ("is_present", _HEALTH),
                ("error", _HEALTH),
                ("warning", _HEALTH),
            ),
        ),
        EventSpec(
            0x105C2D9,
            "check_modes_mission",
            "No valid mission available",
            (("modes", _MODES), ("health_component_index", "uint8")),
        ),
        EventSpec(
            0x12F1DC7,
            "check_modes_offboard_signal",
            "No offboard signal",
            (("modes", _MODES), ("health_component_index", "uint8")),
        ),
        EventSpec(
            0x106ED29,
            "check_modes_manual_control",
            "No manual control input",
            (("modes", _MODES), ("health_component_index", "uint8")),
        ),
        EventSpec(0x190CAF3, "commander_armed_by", "Armed by {1}", (("reason", "uint8"),)),
        EventSpec(
            0x13B2FC7,
            "navigator_takeoff_default_alt",
            "Using default takeoff altitude: {1:.2m}",
            (("altitude", "float"),),
        ),
        EventSpec(0x1414569, "commander_takeoff_detected", "Takeoff detected"),
        EventSpec(0x132B2DE, "commander_landing_current_pos", "Landing at current position"),
        EventSpec(0x19638AC, "commander_landing_detected", "Landing detected"),
        EventSpec(0x1F46777, "commander_disarmed_by", "Disarmed by {1}", (("reason", "uint8"),)),
        EventSpec(
            0x102089D,
            "commander_arm_denied_resolve_failures",
            "Arming denied: Resolve system health failures first",
        ),
        # PX4 rcAndDataLinkCheck: GCS link marked lost while NAV_DLL_ACT > 0 (not measured;
        # the id is events::ID() of the name in PX4's source).
        EventSpec(
            event_id("check_rc_dl_no_dllink"),
            "check_rc_dl_no_dllink",
            "No connection to the ground control station",
            (("modes", _MODES), ("health_component_index", "uint8")),
            measured=False,
        ),
    )
}
BY_NAME: dict[str, EventSpec] = {spec.name: spec for spec in EVENTS.values()}

# arm_disarm_reason_t values PX4 puts in "Armed by {1}" / "Disarmed by {1}".
ARM_DISARM_REASONS = {
    0: "transition to standby",
    1: "RC stick",
    2: "RC switch",
    3: "command internal",
    4: "external command",
    5: "mission start",
    6: "landing",
    7: "preflight inaction",
    8: "kill switch",
    9: "RC button",
}

_PLACEHOLDER = re.compile(r"\{(\d+)(?::([^}]*))?\}")


def pack_arguments(spec: EventSpec, *values: float | int) -> list[int]:
    """The 40 argument bytes of an EVENT for ``spec`` (the mock's side)."""
    if len(values) != len(spec.args):
        raise ValueError(f"{spec.name} takes {len(spec.args)} arguments, got {len(values)}")
    raw = b"".join(
        struct.pack(_FORMATS[kind], value)
        for (_, kind), value in zip(spec.args, values, strict=True)
    )
    return list(raw.ljust(40, b"\0"))


def external_level(log_levels: int) -> str:
    """The user-facing (low-nibble) log level name of an EVENT."""
    nibble = log_levels & 0x0F
    return LOG_LEVELS[nibble] if nibble < len(LOG_LEVELS) else f"level {nibble}"


def decode(event_id: int, arguments: bytes | list[int], log_levels: int = 0x66) -> DecodedEvent:
    """Decode one EVENT with the shared table; an unknown id keeps its id and raw bytes."""
    raw = bytes(arguments)
    level = external_level(log_levels)
    spec = EVENTS.get(event_id)
    if spec is None:
        hexed = raw.rstrip(b"\0").hex() or "none"
        return DecodedEvent(
            event_id,
            f"0x{event_id:x}",
            f"unknown event 0x{event_id:x} (arguments {hexed})",
            level,
            {},
            False,
        )
    values: dict[str, float | int] = {}
    offset = 0
    for name, kind in spec.args:
        fmt = _FORMATS[kind]
        (values[name],) = struct.unpack_from(fmt, raw, offset)
        offset += struct.calcsize(fmt)
    ordered = list(values.values())

    def fill(match: re.Match[str]) -> str:
        index = int(match.group(1)) - 1
        if index >= len(ordered):
            return match.group(0)
        value = ordered[index]
        style = match.group(2) or ""
        if spec.name in ("commander_armed_by", "commander_disarmed_by"):
            return ARM_DISARM_REASONS.get(int(value), str(value))
        if style.endswith("m"):
            return f"{value:{style[:-1]}f} m"
        return f"{value:{style}}" if style else str(value)

    return DecodedEvent(event_id, spec.name, _PLACEHOLDER.sub(fill, spec.text), level, values, True)
