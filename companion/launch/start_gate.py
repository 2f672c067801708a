"""The start gate of agents flying in one process (``companion fly``, lockstep simulation).

Every agent waits at the gate, airborne, until each mission vehicle has either arrived or
ended (a failed set-up, a killed or crashed agent withdraws), so the formation starts
together. A member that neither arrives nor ends must not hold the others in the air for
ever: ``timeout_s`` after the first arrival the gate opens with whoever is there and a warning
names the missing ones (the formation then treats them as it treats any lost neighbour), as
``companion run``'s swarm gate does with ``--sync-timeout``. Time is the injected clock's.
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections.abc import Awaitable, Callable, Iterable

from companion.clock import Clock

log = logging.getLogger(__name__)

DEFAULT_TIMEOUT_S = 30.0  # s, as companion run's --sync-timeout


class StartGate:
    """All agents start the formation together; an agent that ends early withdraws."""

    def __init__(self, ids: Iterable[int], clock: Clock, timeout_s: float = DEFAULT_TIMEOUT_S):
        if not (timeout_s > 0 and math.isfinite(timeout_s)):
            raise ValueError(f"start gate timeout must be a positive number, got {timeout_s!r}")
        self.ids = set(ids)
        self.clock = clock
        self.timeout_s = timeout_s
        self.arrived: set[int] = set()
        self.withdrawn: set[int] = set()
        self.missing_at_start: set[int] = set()  # who the timeout left behind
        self._first: float | None = None
        self._open = asyncio.Event()

    @property
    def is_open(self) -> bool:
        return self._open.is_set()

    def _check(self) -> None:
        if self.arrived | self.withdrawn >= self.ids:
            self._open.set()

    def waiter(self, vid: int) -> Callable[[], Awaitable[None]]:
        """The ``start_gate`` callable for agent ``vid``."""

        async def wait() -> None:
            self.arrived.add(vid)
            if self._first is None:
                self._first = self.clock.now()
            self._check()
            while not self._open.is_set():
                left = self._first + self.timeout_s - self.clock.now()
                if left <= 0:
                    self.missing_at_start = self.ids - self.arrived - self.withdrawn
                    log.warning(
                        "start gate: vehicle(s) %s neither ready nor ended %.0f s after the "
                        "first arrived; the formation starts without them",
                        sorted(self.missing_at_start),
                        self.timeout_s,
                    )
                    self._open.set()
                    break
                await self.clock.sleep(min(0.1, left))

        return wait

    def withdraw(self, vid: int) -> None:
        """Agent ``vid`` ended (any way): it no longer holds the others."""
        if vid not in self.arrived:
            self.withdrawn.add(vid)
            self._check()
