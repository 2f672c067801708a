"""Pilot words for a refusal: what PX4's words mean and what to do about them.

A handler table, not an if-chain: each ``Hint`` matches event names or a text pattern in what
the autopilot said (``reasons.Said``) and gives the sentence a pilot acts on. The first
matching hint wins; the generic "resolve health failures" event only speaks when nothing more
precise did. ``context`` carries facts the caller read itself (e.g. ``NAV_DLL_ACT``, and
``mode``, the flight mode the vehicle was in).

PX4 reports every mode that cannot run right now (``check_modes_offboard_signal``, "No manual
control input"...) with each arming check, whatever the current mode. Such a hint only speaks
when the vehicle is in one of the modes it is about (``Hint.modes``), so a refused arm in Hold
with the GCS lost does not also tell the pilot about OFFBOARD or RC.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from companion.vehicle.reasons import Said

Context = dict[str, Any]
# levels whose words can explain a refusal ("Armed by...", "Takeoff detected" are info)
_EXPLAINING = frozenset({"emergency", "alert", "critical", "error", "warning", "notice"})


@dataclass(frozen=True)
class Hint:
    key: str
    events: frozenset[str] = frozenset()
    pattern: re.Pattern[str] | None = None
    words: Callable[[Context], str] = field(default=lambda _c: "")
    modes: frozenset[str] | None = None  # only about these flight modes (None: any)

    def applies(self, ctx: Context) -> bool:
        mode = ctx.get("mode")
        return self.modes is None or mode in (None, "UNKNOWN") or str(mode) in self.modes

    def matches(self, s: Said) -> bool:
        if s.known and s.level not in _EXPLAINING:
            return False
        if s.name and s.name in self.events:
            return True
        return self.pattern is not None and bool(self.pattern.search(s.text))


def _p(regex: str) -> re.Pattern[str]:
    return re.compile(regex, re.IGNORECASE)


def _dll(c: Context) -> str:
    act = c.get("NAV_DLL_ACT")
    setting = f"NAV_DLL_ACT={act}" if act is not None else "NAV_DLL_ACT is set (> 0)"
    return (
        f"the ground station link is marked lost and {setting}; reconnect a GCS "
        "or set NAV_DLL_ACT=0"
    )


_MANUAL_MODES = frozenset({"MANUAL", "ALTCTL", "POSCTL", "ACRO", "STABILIZED", "RATTITUDE"})

HINTS: tuple[Hint, ...] = (
    Hint(
        "gcs_lost",
        frozenset({"commander_dl_lost", "check_rc_dl_no_dllink", "check_rc_dl_no_dllink_nor_rc"}),
        _p(
            r"(ground (control )?station|\bgcs\b|data ?link).*\b(lost|loss)\b"
            r"|no connection to the ground"
        ),
        _dll,
    ),
    Hint(
        "offboard",
        frozenset({"check_modes_offboard_signal"}),
        _p(r"offboard"),
        lambda _c: (
            "in OFFBOARD without setpoints; switch to Hold (the agent does) or "
            "stream setpoints for a second before arming"
        ),
        frozenset({"OFFBOARD"}),
    ),
    Hint(
        "gps",
        frozenset(),
        _p(r"\bgps\b|global position|position estimate|home position|estimator"),
        lambda _c: (
            "GPS not ready: wait for a 3D fix and a valid position estimate "
            "(outdoors, clear sky) before arming"
        ),
    ),
    Hint(
        "manual",
        frozenset({"check_modes_manual_control"}),
        _p(r"manual control|\brc\b"),
        lambda _c: (
            "the mode needs RC or a joystick and none is connected; arm in Hold, "
            "or connect manual control"
        ),
        _MANUAL_MODES,
    ),
    Hint(
        "mission",
        frozenset({"check_modes_mission"}),
        _p(r"no valid mission|mission (rejected|invalid)"),
        lambda _c: "no valid mission on the vehicle; upload one (companion upload) or arm in Hold",
        frozenset({"MISSION"}),
    ),
    Hint(
        "fence",
        frozenset(),
        _p(r"geofence|\bfence\b"),
        lambda _c: (
            "the vehicle is outside its geofence (or the fence is invalid); move it "
            "inside or fix the fence"
        ),
    ),
    Hint(
        "battery",
        frozenset(),
        _p(r"battery"),
        lambda _c: "the battery is too low; charge or replace it",
    ),
    Hint(
        "not_landed",
        frozenset(),
        _p(r"not landed"),
        lambda _c: "the vehicle is not landed; land it first",
    ),
    Hint(
        "health",
        frozenset({"commander_arm_denied_resolve_failures"}),
        _p(r"resolve system health failures|preflight fail"),
        lambda _c: (
            "PX4's health checks fail; see its messages (QGroundControl lists them) and fix them"
        ),
    ),
)


def pilot_words(said: Iterable[Said], context: Context | None = None) -> list[str]:
    """What to do, one sentence per distinct problem found in ``said`` (may be empty)."""
    ctx = context or {}
    said = list(said)
    found: list[str] = []
    keys: set[str] = set()
    for hint in HINTS:
        if hint.key == "health" and keys:
            continue  # the generic one only when nothing precise matched
        if hint.applies(ctx) and any(hint.matches(s) for s in said):
            keys.add(hint.key)
            found.append(hint.words(ctx))
    return found


def hint_keys(said: Iterable[Said], context: Context | None = None) -> set[str]:
    """Which problems ``said`` names (``gcs_lost``, ``offboard``, ``gps``...)."""
    ctx = context or {}
    said = list(said)
    return {h.key for h in HINTS if h.applies(ctx) and any(h.matches(s) for s in said)}
