"""Run the asyncio entry point on uvloop when installed (>= 3x faster UDP), else asyncio."""

from __future__ import annotations

import asyncio
from collections.abc import Coroutine
from typing import Any, TypeVar

T = TypeVar("T")


def uvloop_available() -> bool:
    try:
        import uvloop  # noqa: F401
    except ImportError:
        return False
    return True


def run(main: Coroutine[Any, Any, T], *, use_uvloop: bool = True) -> T:
    """``asyncio.run`` on uvloop's loop when available."""
    if use_uvloop and uvloop_available():
        import uvloop

        return uvloop.run(main)
    return asyncio.run(main)
