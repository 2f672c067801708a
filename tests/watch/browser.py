"""Debian's chromium, headless, driven by Playwright (never ``playwright install``).

A missing browser is a failure, not a skip: CI's .ci/run installs it (apt-get chromium).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import AsyncIterator

CHROMIUM = os.environ.get("WATCH_CHROMIUM", "/usr/bin/chromium")
ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip


@contextlib.asynccontextmanager
async def browser(width: int = 1400, height: int = 800) -> AsyncIterator[object]:
    """A fresh browser context (own user-data dir); yields the Playwright context."""
    from playwright.async_api import async_playwright

    if not os.access(CHROMIUM, os.X_OK):
        raise RuntimeError(
            f"{CHROMIUM} not found: install Debian's chromium (apt-get install -y chromium)"
        )
    profile = tempfile.mkdtemp(prefix="watch-chromium-")
    try:
        async with async_playwright() as pw:
            ctx = await pw.chromium.launch_persistent_context(
                profile, executable_path=CHROMIUM, headless=True, args=ARGS,
                viewport={"width": width, "height": height},
            )  # fmt: skip
            try:
                yield ctx
            finally:
                await ctx.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)


async def open_page(ctx, url: str, errors: list[str] | None = None):
    """A new page at ``url``; JavaScript errors are appended to ``errors``."""
    page = await ctx.new_page()
    if errors is not None:
        page.on("pageerror", lambda e: errors.append(str(e)))
    await page.goto(url)
    await page.wait_for_function("window.__watch !== undefined")  # the page script has run
    return page
