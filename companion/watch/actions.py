"""Fleet actions as a ground station sends them: COMMAND_LONG to each vehicle, ACKs tracked.

Why GCS commands and not requests over the swarm bus: Hold/Land/RTL are for when something
is wrong, and the agent may be what is wrong (stuck, crashed, partitioned from the bus). PX4
obeys a COMMAND_LONG on its GCS link whatever the agent does, ACKs it, and the agent already
stands down on a mode it did not command (companion.agent: "operator took over"). A swarm
request would need a working agent on every vehicle and a signed bus to be safe.

Like QGroundControl, a command without an ACK is resent (``confirmation`` + 1) up to
``RETRIES`` times a second apart; DO_SET_MODE is ACKed twice by PX4, the last ACK counts.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from companion.dialect import mavlink
from companion.vehicle.modes import FlightMode, main_sub

RETRIES, RETRY_S = 3, 1.0
NAN = math.nan


@dataclass(frozen=True)
class ActionSpec:
    name: str
    label: str
    command: int
    params: tuple[float, ...]
    fleet_only: bool = False


def _set_mode(mode: FlightMode) -> tuple[float, ...]:
    main, sub = main_sub(mode)
    return (float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(main), float(sub), 0, 0, 0, 0)


ACTIONS: dict[str, ActionSpec] = {
    "hold": ActionSpec("hold", "Hold", mavlink.MAV_CMD_DO_SET_MODE, _set_mode(FlightMode.HOLD)),
    "land": ActionSpec("land", "Land", mavlink.MAV_CMD_NAV_LAND, (0, 0, 0, NAN, NAN, NAN, NAN)),
    "rtl": ActionSpec("rtl", "RTL", mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, (0,) * 7, True),
}
_RESULTS = {v: k.removeprefix("MAV_RESULT_") for k, v in vars(mavlink).items()
            if k.startswith("MAV_RESULT_") and isinstance(v, int) and k != "MAV_RESULT_ENUM_END"}  # fmt: skip


class ActionError(ValueError):
    """A request the page (or a client posing as it) sent that cannot be carried out."""


@dataclass(frozen=True)
class ActionRequest:
    action: str
    target: int | None  # None: every vehicle

    @classmethod
    def parse(cls, data: dict[str, Any], known: list[int]) -> ActionRequest:
        name = data.get("action")
        if name not in ACTIONS:
            raise ActionError(f"unknown action {name!r}; one of {sorted(ACTIONS)}")
        target = data.get("target", "all")
        if target == "all":
            if not known:
                raise ActionError("no vehicle has been heard on the GCS link yet")
            return cls(name, None)
        if isinstance(target, bool) or not isinstance(target, int):
            raise ActionError(f"target must be 'all' or a vehicle id, not {target!r}")
        if ACTIONS[name].fleet_only:
            raise ActionError(f"{ACTIONS[name].label} is a fleet action (target 'all')")
        if target not in known:
            raise ActionError(f"vehicle {target} has not been heard on the GCS link")
        return cls(name, target)


@dataclass
class Pending:
    sysid: int
    spec: ActionSpec
    sent_t: float
    tries: int = 1
    results: list[str] = field(default_factory=list)
    done: bool = False


class ActionDesk:
    """Sends commands through ``send(msg)`` and matches COMMAND_ACKs; reports via ``log``."""

    def __init__(
        self,
        codec: Any,
        send: Callable[[Any], Any],
        log: Callable[[float, int, str, str, str], Any],
    ) -> None:
        self.codec, self._send, self.log = codec, send, log
        self.pending: dict[tuple[int, int], Pending] = {}
        self.last_ack: dict[int, str] = {}  # per vehicle, for the table

    def _command(self, sysid: int, spec: ActionSpec, confirmation: int) -> Any:
        return self.codec.command_long_encode(sysid, 1, spec.command, confirmation, *spec.params)

    def request(self, req: ActionRequest, targets: list[int], now: float) -> list[int]:
        spec = ACTIONS[req.action]
        sysids = targets if req.target is None else [req.target]
        for sid in sysids:
            self.pending[(sid, spec.command)] = Pending(sid, spec, now)  # take the time first
            self._send(self._command(sid, spec, 0))
            self.log(now, sid, "action", f"{spec.label} sent (COMMAND_LONG {spec.command})", "info")
        return sysids

    def on_ack(self, m: Any, now: float) -> None:
        sid = m.get_srcSystem()
        p = self.pending.get((sid, m.command))
        if p is None:
            return
        result = _RESULTS.get(m.result, str(m.result))
        p.results.append(result)
        p.done = True
        level = "info" if m.result == mavlink.MAV_RESULT_ACCEPTED else "error"
        ms = (now - p.sent_t) * 1000
        self.log(now, sid, "ack", f"{p.spec.label}: {result} ({ms:.0f} ms)", level)
        self.last_ack[sid] = f"{p.spec.label} {result}"

    def tick(self, now: float) -> None:
        """Resend what is still unanswered; give up after ``RETRIES``."""
        for key, p in list(self.pending.items()):
            if p.done:
                if now - p.sent_t > 3.0:  # a late second ACK (DO_SET_MODE) is still shown
                    del self.pending[key]
                continue
            if now - p.sent_t < RETRY_S * p.tries:
                continue
            if p.tries > RETRIES:
                self.log(
                    now, p.sysid, "ack", f"{p.spec.label}: no ACK after {p.tries} tries", "error"
                )
                del self.pending[key]
                continue
            self._send(self._command(p.sysid, p.spec, p.tries))
            p.tries += 1
