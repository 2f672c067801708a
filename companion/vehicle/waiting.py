"""Timeouts on the injected clock, so retries behave the same in real time and in lockstep."""

from __future__ import annotations

import asyncio
from typing import Any, TypeVar

from companion.clock import Clock, MonotonicClock

T = TypeVar("T")


async def wait_future(fut: asyncio.Future[T], timeout: float, clock: Clock) -> T:
    """Await ``fut`` for at most ``timeout`` clock seconds; TimeoutError (and fut cancelled) after."""
    if isinstance(clock, MonotonicClock):
        return await asyncio.wait_for(fut, timeout)
    sleeper = asyncio.ensure_future(clock.sleep(timeout))
    try:
        waiters: set[asyncio.Future[Any]] = {fut, sleeper}
        done, _ = await asyncio.wait(waiters, return_when=asyncio.FIRST_COMPLETED)
    finally:
        sleeper.cancel()
    if fut in done:
        return fut.result()
    fut.cancel()
    raise TimeoutError
