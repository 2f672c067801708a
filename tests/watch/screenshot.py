"""Generates docs/img/watch.png: the watch page during ``companion fly missions/demo.yaml --watch``.

The picture in docs/watch.md and the README comes from this run, never from a hand-made
screenshot: it flies the demo on the mock (real processes, ports from the suite's blocks),
opens the page in Debian's headless chromium with the printed token, waits until the leader
has passed waypoint 0 and the followers are swapping sides, and saves the page.

    .venv/bin/python -m tests.watch.screenshot            # writes docs/img/watch.png
    .venv/bin/python -m tests.watch.screenshot out.png
"""

from __future__ import annotations

import asyncio
import sys
from pathlib import Path

from tests.agent.ports import block
from tests.watch.browser import browser, open_page
from tests.watch.conftest import DEMO, ROOT
from tests.watch.procs import Proc, fly_args

OUT = ROOT / "docs" / "img" / "watch.png"
SIZE = (1400, 760)


async def take(out: Path, tmp: Path) -> str:
    p = block()
    fly = await Proc.start(*fly_args(DEMO, p, "--watch", "--http", "127.0.0.1:0",
                                     "--log-dir", str(tmp)))  # fmt: skip
    try:
        url = await fly.url()
        async with browser(*SIZE) as ctx:
            page = await open_page(ctx, url)
            await page.wait_for_function(
                "window.__watch.state && window.__watch.state.progress"
                " && window.__watch.state.progress.reached >= 1",
                timeout=60000,
            )
            await asyncio.sleep(3.0)  # the followers mid-swap: slots, trails, separation lines
            await page.screenshot(path=str(out))
            return await page.inner_text("#sep-min")
    finally:
        await fly.stop()


def main(argv: list[str] | None = None) -> int:
    import tempfile

    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else OUT
    with tempfile.TemporaryDirectory(prefix="watch-shot-") as tmp:
        sep = asyncio.run(take(out, Path(tmp)))
    print(f"screenshot: {out} ({SIZE[0]}x{SIZE[1]}; minimum separation shown {sep} m)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
