"""Injected clocks: the same code runs in real time and in deterministic lockstep.

Everything that waits or time-stamps takes a ``Clock``. ``MonotonicClock`` follows the
event loop's monotonic time; ``ManualClock`` only moves when a test or the lockstep
simulator advances it, waking sleepers in deadline order.
"""

from __future__ import annotations

import asyncio
import heapq
import itertools
import time
from typing import Protocol


class Clock(Protocol):
    def now(self) -> float:
        """Seconds on a monotonic timeline."""

    async def sleep_until(self, deadline: float) -> None:
        """Return once ``now() >= deadline``."""

    async def sleep(self, seconds: float) -> None: ...


class MonotonicClock:
    """Real time (time.monotonic, the clock asyncio's loop uses)."""

    def now(self) -> float:
        return time.monotonic()

    async def sleep_until(self, deadline: float) -> None:
        delay = deadline - time.monotonic()
        if delay > 0:
            await asyncio.sleep(delay)

    async def sleep(self, seconds: float) -> None:
        await asyncio.sleep(max(0.0, seconds))


class ManualClock:
    """A clock that advances only when told; sleepers wake in deadline order."""

    def __init__(self, start: float = 0.0) -> None:
        self._now = start
        self._sleepers: list[tuple[float, int, asyncio.Future[None]]] = []
        self._counter = itertools.count()

    def now(self) -> float:
        return self._now

    async def sleep_until(self, deadline: float) -> None:
        if deadline <= self._now:
            await asyncio.sleep(0)
            return
        fut: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        heapq.heappush(self._sleepers, (deadline, next(self._counter), fut))
        await fut

    async def sleep(self, seconds: float) -> None:
        await self.sleep_until(self._now + max(0.0, seconds))

    def next_deadline(self) -> float | None:
        while self._sleepers and self._sleepers[0][2].done():
            heapq.heappop(self._sleepers)
        return self._sleepers[0][0] if self._sleepers else None

    async def advance(self, seconds: float) -> None:
        """Move time forward, waking every sleeper whose deadline passes, in order."""
        await self.advance_to(self._now + seconds)

    async def advance_to(self, target: float) -> None:
        while True:
            nxt = self.next_deadline()
            if nxt is None or nxt > target:
                break
            self._now = max(self._now, nxt)
            # every sleeper due at this instant wakes (in the order they slept), then they run
            # until they block again: one set of loop turns per instant, not one per sleeper
            # (a lockstep fleet's agents tick at the same instants)
            while self._sleepers and self._sleepers[0][0] <= nxt:
                _, _, fut = heapq.heappop(self._sleepers)
                if not fut.done():
                    fut.set_result(None)
            for _ in range(3):
                await asyncio.sleep(0)
        self._now = max(self._now, target)
