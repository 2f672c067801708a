"""Small helpers for driving the mock with MAVSDK 4.1's asyncio API."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator, Callable
from typing import Any

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk


@contextlib.asynccontextmanager
async def mavsdk_systems(*ports: int, timeout: float = 5.0) -> AsyncIterator[tuple[Mavsdk, list]]:
    """One MAVSDK (GCS component) listening on each port; yields (mavsdk, systems)."""
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        for port in ports:
            await m.add_any_connection(f"udpin://127.0.0.1:{port}")
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        systems: list = []
        while loop.time() < deadline:
            systems = [s for s in await m.get_systems() if await s.has_autopilot()]
            if len(systems) >= len(ports):
                break
            await asyncio.sleep(0.05)
        yield m, systems


async def first_match(gen, pred: Callable[[Any], bool], timeout: float) -> Any:
    """First item of an async generator satisfying ``pred`` (TimeoutError otherwise)."""

    async def run():
        async for item in gen:
            if pred(item):
                return item
        return None

    try:
        return await asyncio.wait_for(run(), timeout)
    finally:
        await gen.aclose()


async def wait_for(pred: Callable[[], bool], timeout: float, what: str = "") -> None:
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while not pred():
        if loop.time() > deadline:
            raise AssertionError(f"timed out after {timeout} s: {what}")
        await asyncio.sleep(0.05)
