"""Pin each remote sysid to one transport address, so a forged frame cannot redirect a link.

A sysid is pinned to the address it was first heard from (or to a configured address). A
frame claiming that sysid from another address is refused (and counted by the caller) while
the pinned address is alive; the change is accepted once the old address has been silent for
``silence_s``, or at once when the frame carries a valid MAVLink 2 signature. Configured pins
move only with a valid signature. Stream transports (addr None) are not pinned.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

log = logging.getLogger(__name__)

# A sysid's moves are logged at most once per this many seconds (the rest are counted and
# reported with the next line): a peer that keeps re-homing must not flood the log.
MOVE_LOG_EVERY_S = 60.0


@dataclass
class _Pin:
    addr: Any
    last: float
    configured: bool = False


@dataclass
class AddressPins:
    silence_s: float = 3.0
    pins: dict[int, _Pin] = field(default_factory=dict)
    moved: int = 0
    _logged: set[tuple[int, Any]] = field(default_factory=set)
    _move_logged: dict[int, tuple[float, int]] = field(default_factory=dict)  # last log, unsaid

    def configure(self, sysid: int, addr: Any) -> None:
        """A fixed address for ``sysid`` (from a peer list); moves only with a valid signature."""
        self.pins[sysid] = _Pin(addr, float("-inf"), configured=True)

    def address(self, sysid: int) -> Any:
        p = self.pins.get(sysid)
        return None if p is None else p.addr

    def admit(self, sysid: int, addr: Any, now: float, signed: bool = False) -> bool:
        """True when a frame claiming ``sysid`` from ``addr`` may be used."""
        if addr is None:
            return True
        p = self.pins.get(sysid)
        if p is None:
            self.pins[sysid] = _Pin(addr, now)
            return True
        if p.addr == addr:
            p.last = now
            return True
        silent = not p.configured and now - p.last > self.silence_s
        if signed or silent:
            self._log_move(sysid, p.addr, addr, signed, now)
            self.pins[sysid] = _Pin(addr, now, p.configured and not signed)
            self.moved += 1
            return True
        if (sysid, addr) not in self._logged and len(self._logged) < 64:
            self._logged.add((sysid, addr))
            log.warning(
                "refusing frames claiming sysid %d from %r: it is pinned to %r", sysid, addr, p.addr
            )
        return False

    def _log_move(self, sysid: int, old: Any, new: Any, signed: bool, now: float) -> None:
        last, unsaid = self._move_logged.get(sysid, (float("-inf"), 0))
        if now - last < MOVE_LOG_EVERY_S:
            self._move_logged[sysid] = (last, unsaid + 1)
            return
        why = "valid signature" if signed else f"old silent > {self.silence_s:g} s"
        more = f"; {unsaid} more moves in the last {now - last:.0f} s not logged" if unsaid else ""
        log.warning("sysid %d moved from %r to %r (%s%s)", sysid, old, new, why, more)
        self._move_logged[sysid] = (now, 0)
