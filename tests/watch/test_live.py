"""``companion fly missions/demo.yaml --watch`` on the mock, looked at in headless chromium.

One real-process flight: the page shows 3 vehicles that move, its separation readout agrees
with ``--json``, a page without the token is refused, and "Hold all" puts every vehicle in
Hold, as the vehicles' own HEARTBEATs (recorded in the agents' tlogs) say.
"""

from __future__ import annotations

import asyncio
import json
import math

from pymavlink import mavutil

from companion.vehicle.modes import FlightMode, decode_custom_mode
from tests.agent.ports import block
from tests.watch.browser import browser, open_page
from tests.watch.conftest import DEMO
from tests.watch.procs import Proc, fly_args


def heartbeat_modes(tlog) -> list[tuple[float, FlightMode]]:
    """(time, mode) of every autopilot HEARTBEAT in a tlog."""
    conn = mavutil.mavlink_connection(str(tlog))
    out = []
    while (m := conn.recv_match(type="HEARTBEAT")) is not None:
        if m.get_srcComponent() == 1:
            out.append((m._timestamp, decode_custom_mode(m.custom_mode)))
    conn.close()
    return out


async def positions(page) -> dict[int, tuple[float, float]]:
    vs = await page.evaluate("window.__watch.state.vehicles")
    return {v["id"]: (v["n"], v["e"]) for v in vs if v["n"] is not None}


async def test_fly_demo_with_watch_page_hold_all(tmp_path) -> None:
    p = block()
    out = tmp_path / "fly.json"
    fly = await Proc.start(*fly_args(DEMO, p, "--watch", "--http", "127.0.0.1:0",
                                     "--json", str(out), "--log-dir", str(tmp_path / "logs")))  # fmt: skip
    try:
        url = await fly.url()
        assert "token=" in url
        async with browser() as ctx:
            page = await open_page(ctx, url)
            await page.wait_for_function(
                "window.__watch.state && window.__watch.state.vehicles.filter("
                "v => v.mode === 'OFFBOARD' && v.alt > 5).length === 3",
                timeout=40000,
            )
            a = await positions(page)
            shot_a = await page.screenshot()
            await asyncio.sleep(2.0)
            b = await positions(page)
            shot_b = await page.screenshot()
            assert sorted(a) == sorted(b) == [1, 2, 3]
            for vid in a:  # every vehicle moved between the two screenshots
                assert math.dist(a[vid], b[vid]) > 2.0, (vid, a[vid], b[vid])
            assert shot_a != shot_b
            rows = await page.eval_on_selector_all("#vehicles tbody tr", "rs => rs.length")
            assert rows == 3
            assert "FORMATION" in await page.inner_text("#vehicles")  # the agents' phase

            # without the token: the page works, its actions are refused
            viewer = await open_page(ctx, url.split("?")[0])
            await viewer.wait_for_function("window.__watch.state !== null")
            assert "view only" in await viewer.inner_text("#rights")
            await viewer.click("#btn-hold-all")
            await viewer.click("#confirm-yes")
            await viewer.wait_for_function(
                "document.querySelector('#notice').innerText.includes('refused')"
            )
            await asyncio.sleep(1.5)
            modes = await page.evaluate("window.__watch.state.vehicles.map(v => v.mode)")
            assert modes == ["OFFBOARD"] * 3

            # let the followers swap sides (the closest approach), then Hold all with the token
            await page.wait_for_function(
                "window.__watch.state.progress.reached >= 1", timeout=40000
            )
            await asyncio.sleep(6.0)
            await page.click("#btn-hold-all")
            assert await page.is_visible("#confirm")
            await page.click("#confirm-yes")
            await page.wait_for_function(
                "document.querySelector('#events').innerText.split('Hold: ACCEPTED').length > 3",
                timeout=10000,
            )
            await fly.wait_line("flight over", timeout_s=30)
            summary = json.loads(out.read_text())
            shown = float(await page.inner_text("#sep-min"))
            await page.screenshot(path=str(tmp_path / "watch.png"))
    finally:
        await fly.stop()
    for vid, r in summary["agents"].items():
        assert r["outcome"] == "operator", (vid, r)  # the agents stood down, as for an operator
    assert abs(shown - summary["min_separation_m"]) <= 0.5, (shown, summary["min_separation_m"])
    for vid in (1, 2, 3):
        modes = heartbeat_modes(tmp_path / "logs" / f"vehicle{vid}.tlog")
        assert modes[-1][1] is FlightMode.HOLD, (vid, modes[-3:])
