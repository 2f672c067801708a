"""Vehicle-control errors: each says what was asked, of whom, and what the autopilot answered."""

from __future__ import annotations

from companion.dialect import mavlink


def result_name(result: int) -> str:
    e = mavlink.enums["MAV_RESULT"].get(result)
    return e.name if e is not None else f"MAV_RESULT({result})"


def command_name(command: int) -> str:
    e = mavlink.enums["MAV_CMD"].get(command)
    return e.name if e is not None else f"MAV_CMD({command})"


class VehicleError(Exception):
    """Base class of vehicle-control failures."""


class CommandTimeout(VehicleError, TimeoutError):
    def __init__(self, command: int, sysid: int, attempts: int, timeout_s: float) -> None:
        self.command, self.sysid = command, sysid
        super().__init__(
            f"{command_name(command)} to sysid {sysid}: no COMMAND_ACK after "
            f"{attempts} attempts x {timeout_s:g} s"
        )


class CommandDenied(VehicleError):
    """The autopilot answered with a result other than ACCEPTED."""

    def __init__(self, command: int, sysid: int, result: int, detail: str = "") -> None:
        self.command, self.sysid, self.result = command, sysid, result
        self.result_name = result_name(result)
        extra = f" ({detail})" if detail else ""
        super().__init__(f"{command_name(command)} to sysid {sysid}: {self.result_name}{extra}")


class ModeChangeFailed(VehicleError):
    def __init__(self, sysid: int, wanted: str, seen: str, timeout_s: float) -> None:
        self.wanted, self.seen = wanted, seen
        super().__init__(
            f"sysid {sysid}: mode {wanted} ACKed but HEARTBEAT still shows {seen} "
            f"after {timeout_s:g} s"
        )


class ParamError(VehicleError):
    pass


class NotConnected(VehicleError, TimeoutError):
    pass
