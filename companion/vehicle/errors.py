"""Vehicle-control errors: each says what was asked, of whom, and what the autopilot answered."""

from __future__ import annotations

from collections.abc import Sequence

from companion.dialect import mavlink
from companion.vehicle.advice import Context, hint_keys, pilot_words
from companion.vehicle.reasons import WINDOW_S, Said, describe_said


def result_name(result: int) -> str:
    e = mavlink.enums["MAV_RESULT"].get(result)
    return e.name if e is not None else f"MAV_RESULT({result})"


def command_name(command: int) -> str:
    e = mavlink.enums["MAV_CMD"].get(command)
    return e.name if e is not None else f"MAV_CMD({command})"


class VehicleError(Exception):
    """Base class of vehicle-control failures."""


class CommandTimeout(VehicleError, TimeoutError):
    def __init__(
        self, command: int, sysid: int, attempts: int, timeout_s: float, silence: str = ""
    ) -> None:
        self.command, self.sysid = command, sysid
        tail = f" ({silence})" if silence else ""  # Tries.silence(): what ended the wait
        super().__init__(
            f"{command_name(command)} to sysid {sysid}: no COMMAND_ACK after "
            f"{attempts} attempts x {timeout_s:g} s{tail}"
        )


# what a refused command was meant to do, in a pilot's words
_ACTIONS = {
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM: "arm",
    mavlink.MAV_CMD_NAV_TAKEOFF: "take off",
    mavlink.MAV_CMD_NAV_LAND: "land",
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: "return to launch",
    mavlink.MAV_CMD_DO_SET_MODE: "change mode",
    mavlink.MAV_CMD_DO_REPOSITION: "go to the position",
    mavlink.MAV_CMD_MISSION_START: "start the mission",
}


def _why(said: Sequence[Said], context: Context | None, window_s: float) -> str:
    words = pilot_words(said, context)
    head = ("; ".join(words) + ". ") if words else ""
    return head + describe_said(list(said), window_s)


class CommandDenied(VehicleError):
    """The autopilot answered with a result other than ACCEPTED; ``said`` is its own words
    (STATUSTEXT/EVENT around the ACK) and the message says what to do about them."""

    def __init__(
        self,
        command: int,
        sysid: int,
        result: int,
        said: Sequence[Said] = (),
        *,
        context: Context | None = None,
        window_s: float = WINDOW_S,
        action: str | None = None,
    ) -> None:
        self.command, self.sysid, self.result = command, sysid, result
        self.result_name = result_name(result)
        self.said = list(said)
        self.context = dict(context or {})
        self.hints = hint_keys(self.said, self.context)
        self.action = action or _ACTIONS.get(command, command_name(command))
        self.summary = f"{command_name(command)} to sysid {sysid}: {self.result_name}"
        self.why = _why(self.said, context, window_s)
        super().__init__(f"PX4 refuses to {self.action} ({self.summary}): {self.why}")

    def with_context(self, context: Context) -> CommandDenied:
        """The same refusal, worded again with facts the caller looked up (e.g. NAV_DLL_ACT)."""
        return CommandDenied(
            self.command,
            self.sysid,
            self.result,
            self.said,
            context={**self.context, **context},
            action=self.action,
        )


class ModeChangeFailed(VehicleError):
    def __init__(
        self, sysid: int, wanted: str, seen: str, timeout_s: float, said: Sequence[Said] = ()
    ) -> None:
        self.wanted, self.seen = wanted, seen
        self.said = list(said)
        super().__init__(
            f"sysid {sysid}: mode {wanted} ACKed but HEARTBEAT still shows {seen} "
            f"after {timeout_s:g} s: {_why(self.said, None, timeout_s)}"
        )


class ParamError(VehicleError):
    pass


class NotConnected(VehicleError, TimeoutError):
    pass
