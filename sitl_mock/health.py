"""PX4's health and arming checks as the mock reproduces them (reference 3, 9, 10, 10.1, 10.2).

Each check that fails names the navigation modes it blocks. Arming is refused when a failure
blocks the current mode: PX4 then sends the check's own STATUSTEXT (sensor checks only), the
critical STATUSTEXT "Arming denied: Resolve system health failures first" and the events
``commander_arm_denied_resolve_failures`` plus a fresh report. A report (the check_* events,
the arming-check summary and the health summary) also goes out whenever the outcome changes,
e.g. ~COM_OF_LOSS_T after the offboard stream stops ("No offboard signal").

``HealthChecks`` owns the last outcome and when it was reported; the facts come from the
vehicle as a plain ``Facts`` value, so the checks themselves are pure.
"""

from __future__ import annotations

from dataclasses import dataclass

from companion.dialect.px4_events import HEALTH_REMOTE_CONTROL, HEALTH_SYSTEM, MODE_GROUPS

from . import events as ev
from .events import EventReporter
from .modes import FlightMode

RESOLVE_FAILURES = "Arming denied: Resolve system health failures first"
GCS_LOST_TEXT = "Preflight Fail: No connection to the ground control station"
COMPONENT_INDEX = 64  # health_component_index PX4 put in the check_modes_* events (10.2)
EVAL_PERIOD_S = 0.1

MODE_BIT: dict[FlightMode, int] = {
    FlightMode.MANUAL: MODE_GROUPS["manual"],
    FlightMode.ALTCTL: MODE_GROUPS["altctl"],
    FlightMode.POSCTL: MODE_GROUPS["posctl"],
    FlightMode.MISSION: MODE_GROUPS["mission"],
    FlightMode.HOLD: MODE_GROUPS["loiter"],
    FlightMode.RTL: MODE_GROUPS["rtl"],
    FlightMode.ACRO: MODE_GROUPS["acro"],
    FlightMode.OFFBOARD: MODE_GROUPS["offboard"],
    FlightMode.STABILIZED: MODE_GROUPS["stab"],
    FlightMode.TAKEOFF: MODE_GROUPS["takeoff"],
    FlightMode.LAND: MODE_GROUPS["land"],
    FlightMode.READY: 0,
}
ALL_MODES = 0
for _bit in MODE_GROUPS.values():
    ALL_MODES |= _bit
MANUAL_MODES = (
    MODE_GROUPS["manual"]
    | MODE_GROUPS["altctl"]
    | MODE_GROUPS["posctl"]
    | MODE_GROUPS["acro"]
    | MODE_GROUPS["stab"]
)


@dataclass(frozen=True)
class Facts:
    """What the checks look at, taken from the vehicle at one instant."""

    offboard_signal: bool
    mission_valid: bool
    gcs_lost_blocks: bool  # GCS link marked lost and NAV_DLL_ACT > 0
    sensor_failure: str | None = None  # a simulated failing check (its PX4 text)
    battery_low: bool = False
    outside_fence: bool = False
    manual_control: bool = False  # the mock has no RC / joystick


@dataclass(frozen=True)
class Failure:
    """One failing check: the modes it blocks, its event (if PX4 sends one), its text."""

    key: str
    modes: int
    event: str | None = None
    log_levels: int = ev.ERROR
    text: str | None = None  # STATUSTEXT sent with a refused arm
    arming_only: bool = False  # blocks arming, not running (the modes still fly when armed)


@dataclass(frozen=True)
class Outcome:
    failures: tuple[Failure, ...]
    error: int
    warning: int
    can_arm: int
    can_run: int

    def blocking(self, mode: FlightMode) -> list[Failure]:
        """Failures that refuse arming in ``mode``."""
        bit = MODE_BIT.get(mode, 0)
        return [f for f in self.failures if f.modes & bit or f.modes == ALL_MODES]


def evaluate(facts: Facts, mode: FlightMode) -> Outcome:
    """Pure: which checks fail for ``facts`` while in ``mode``."""
    failures: list[Failure] = []
    if not facts.manual_control:
        failures.append(
            Failure("manual_control", MANUAL_MODES, "check_modes_manual_control", ev.WARNING)
        )
    if not facts.mission_valid:
        failures.append(Failure("mission", MODE_GROUPS["mission"], "check_modes_mission", ev.INFO))
    if not facts.offboard_signal:
        failures.append(
            Failure("offboard", MODE_GROUPS["offboard"], "check_modes_offboard_signal", ev.ERROR)
        )
    if facts.gcs_lost_blocks:
        failures.append(
            Failure(
                "gcs_link",
                ALL_MODES,
                "check_rc_dl_no_dllink",
                ev.ERROR,
                GCS_LOST_TEXT,
                arming_only=True,
            )
        )
    if facts.sensor_failure:
        failures.append(Failure("sensor", ALL_MODES, None, ev.ERROR, facts.sensor_failure, True))
    if facts.battery_low:
        failures.append(
            Failure(
                "battery", ALL_MODES, None, ev.ERROR, "Arming denied: battery level too low", True
            )
        )
    if facts.outside_fence:
        text = "Arming denied: vehicle outside geofence"
        failures.append(Failure("fence", ALL_MODES, None, ev.ERROR, text, True))
    can_arm = ALL_MODES
    can_run = ALL_MODES
    for f in failures:
        can_arm &= ~f.modes
        if not f.arming_only:
            can_run &= ~f.modes
    bit = MODE_BIT.get(mode, 0)
    error = HEALTH_SYSTEM if any(f.modes & bit for f in failures) else 0
    warning = 0 if facts.manual_control else HEALTH_REMOTE_CONTROL
    return Outcome(tuple(failures), error, warning, can_arm, can_run)


@dataclass
class HealthChecks:
    """Runs the checks at most every EVAL_PERIOD_S and reports each change as PX4 does."""

    events: EventReporter
    last: Outcome | None = None
    next_eval: float = 0.0  # the vehicle builds Facts only when this is due

    def update(self, facts: Facts, mode: FlightMode, now: float) -> Outcome:
        self.next_eval = now + EVAL_PERIOD_S
        out = evaluate(facts, mode)
        if out != self.last:
            self.last = out
            self.report(out, now)
        return out

    def refresh(self, facts: Facts, mode: FlightMode, now: float) -> Outcome:
        """Evaluate now (an arming request), reporting only if the outcome changed."""
        return self.update(facts, mode, now)

    def report(self, out: Outcome, now: float) -> None:
        """The check events, then the arming-check and health summaries."""
        for f in out.failures:
            if f.event is not None:
                self.events.emit(
                    f.event, f.modes, COMPONENT_INDEX, now=now, log_levels=f.log_levels
                )
        self.events.emit(
            "commander_arming_check_summary",
            0,
            out.error,
            out.warning,
            out.can_arm,
            out.can_run,
            now=now,
            log_levels=ev.PROTOCOL,
        )
        self.events.emit(
            "commander_health_summary",
            0,
            HEALTH_SYSTEM | HEALTH_REMOTE_CONTROL,
            out.error,
            out.warning,
            now=now,
            log_levels=ev.PROTOCOL,
        )

    def deny(self, out: Outcome, mode: FlightMode, now: float, statustext) -> str:
        """A refused arm: texts and events as PX4 sends them; returns the main text."""
        for f in out.blocking(mode):
            if f.text:
                statustext(f.text)
        statustext(RESOLVE_FAILURES)
        self.events.emit(
            "commander_arm_denied_resolve_failures", now=now, log_levels=ev.CRITICAL_USER
        )
        self.report(out, now)
        return RESOLVE_FAILURES
