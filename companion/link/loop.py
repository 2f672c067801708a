"""Run the asyncio entry point on uvloop when installed (>= 3x faster UDP), else asyncio.

uvloop is an optional extra (``pip install 'formation-companion[fast]'``); without it the
stack runs on asyncio's own loop and says so once in the log, never silently.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Coroutine
from typing import Any, TypeVar

T = TypeVar("T")


log = logging.getLogger(__name__)


def uvloop_available() -> bool:
    try:
        import uvloop  # noqa: F401
    except ImportError as exc:
        log.info("uvloop not installed (%s): running on asyncio's event loop", exc)
        return False
    return True


def run(main: Coroutine[Any, Any, T], *, use_uvloop: bool = True) -> T:
    """``asyncio.run`` on uvloop's loop when available."""
    if use_uvloop and uvloop_available():
        import uvloop

        return uvloop.run(main)
    return asyncio.run(main)
