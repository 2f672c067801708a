"""The page in headless chromium against an in-process mock fleet: actions, bad input."""

from __future__ import annotations

import asyncio
import json

import aiohttp

from companion.link.mavlink_link import MavLink
from companion.link.tlog import TlogWriter
from companion.mission.loader import load_mission, load_mission_text
from companion.watch.cli import serve
from companion.watch.hub import WatchOptions
from tests.watch.browser import browser, open_page
from tests.watch.conftest import DEMO, fleet_and_watch


async def wait_for(page, js: str, timeout_s: float = 10.0):
    await page.wait_for_function(js, timeout=timeout_s * 1000)


async def test_per_vehicle_land_asks_first_then_commands_that_vehicle_only() -> None:
    errors: list[str] = []
    async with fleet_and_watch() as (fleet, watch, server), browser() as ctx:
        requests: list[str] = []
        ctx.on("request", lambda r: requests.append(r.url))
        page = await open_page(ctx, server.url(), errors)
        await wait_for(page, "document.querySelectorAll('#vehicles tbody tr').length === 3")
        assert "actions enabled" in await page.inner_text("#rights")
        await page.click("#vehicles tr[data-id='2'] button.land")
        assert await page.is_visible("#confirm")
        assert "vehicle 2" in await page.inner_text("#confirm-text")
        await asyncio.sleep(0.6)
        assert fleet.vehicles[1].mode.name == "HOLD"  # the first click sent nothing
        await page.click("#confirm-yes")
        await wait_for(
            page, "document.querySelector('#events').innerText.includes('Land: ACCEPTED')"
        )
        await wait_for(page, "window.__watch.state.vehicles[1].mode === 'LAND'")
        assert [v.mode.name for v in fleet.vehicles] == ["HOLD", "LAND", "HOLD"]
        # the row (refreshed every 250 ms) shows the new mode and the ACK
        row = "document.querySelector(\"#vehicles tr[data-id='2']\").innerText"
        await wait_for(page, f"{row}.includes('Land ACCEPTED') && {row}.includes('LAND')")
    assert errors == []
    # no internet needed: the page, its script, style and socket all come from watch itself
    origin = server.url(token=False).rstrip("/")
    assert requests and all(u.split("://", 1)[1].startswith(origin.split("://", 1)[1])
                            for u in requests), requests  # fmt: skip
    assert {u.split("?")[0].removeprefix(origin) for u in requests} >= {"/", "/static/watch.js",
                                                                         "/static/watch.css"}  # fmt: skip


async def test_garbage_from_a_websocket_client_gets_errors_and_the_page_keeps_updating() -> None:
    text = (
        DEMO.read_text()
        .replace("  - id: 3\n", "  - id: 4\n")
        .replace("3: [-8.0, 8.0", "4: [-8.0, 8.0")
    )
    two = load_mission_text(text, "other.yaml")  # ids 1, 2, 4 against a fleet of 1, 2, 3
    async with fleet_and_watch(two) as (fleet, watch, server), browser() as ctx:
        page = await open_page(ctx, server.url(token=False))
        await wait_for(page, "window.__watch.state && window.__watch.state.vehicles.length === 3")
        # the mission does not match the fleet: named on the page, the view goes on
        await wait_for(page, "document.querySelector('#warnings').innerText.includes('vehicle 3')")
        assert "not in mission 'demo'" in await page.inner_text("#warnings")
        ws_url = server.url(token=False).replace("http", "ws").rstrip("/") + "/ws"
        replies = []
        async with aiohttp.ClientSession() as s, s.ws_connect(ws_url) as ws:
            assert json.loads((await ws.receive()).data)["type"] == "hello"
            for bad in ("not json {", "[1, 2]", '{"type": "boom"}', '{"type": "action"}',
                        '{"type": "replay", "op": "seek"}'):  # fmt: skip
                await ws.send_str(bad)
            await ws.send_bytes(b"\x00\xff")
            while len(replies) < 6:
                m = json.loads((await ws.receive(timeout=5)).data)
                if m["type"] != "state":
                    replies.append(m)
            big = await s.ws_connect(ws_url)  # an oversized message closes that socket only
            await big.receive()
            await big.send_str('{"type": "ping", "pad": "' + "x" * 5000 + '"}')
            while not big.closed and (await big.receive(timeout=5)).type != aiohttp.WSMsgType.CLOSE:
                pass
            assert big.close_code == aiohttp.WSCloseCode.MESSAGE_TOO_BIG
            await ws.send_str('{"type": "ping"}')  # the other socket is unaffected
            while (m := json.loads((await ws.receive(timeout=5)).data))["type"] == "state":
                pass
            assert m == {"type": "pong"}
        assert [r["type"] for r in replies] == ["error"] * 3 + ["refused"] + ["error"] * 2
        texts = " | ".join(r.get("error", r.get("reason", "")) for r in replies)
        assert "not JSON" in texts and "JSON object" in texts and "'boom'" in texts
        assert "binary" in texts and "replay" in texts
        n = await page.evaluate("window.__watch.stats.frames")
        await asyncio.sleep(1.0)
        assert await page.evaluate("window.__watch.stats.frames") >= n + 5  # still >= 5 Hz
        page2 = await open_page(ctx, server.url())  # and new pages are served
        await wait_for(page2, "window.__watch.state && window.__watch.state.vehicles.length === 3")


async def test_cut_short_tlog_replays_what_it_has_and_says_where_it_stops(tmp_path) -> None:
    async with fleet_and_watch() as (fleet, watch, server):
        link = await MavLink(
            f"udpin://127.0.0.1:{fleet.config.offboard_peer_base}", sysid=1, heartbeat_hz=0
        ).start()
        tlog = TlogWriter(tmp_path / "vehicle1.tlog", sysids={1})
        link.add_raw_hook(tlog.write)
        await asyncio.sleep(2.5)
        await link.close()
        tlog.close()
    path = tmp_path / "vehicle1.tlog"
    data = path.read_bytes()
    assert tlog.packets > 50
    path.write_bytes(data[:-7])  # the last packet loses its tail
    o = WatchOptions(gcs=None, replay=[tmp_path], mission=load_mission(DEMO), http_port=0)
    w, srv = await serve(o)
    try:
        assert any("cut short" in p for p in w.problems), w.problems
        async with browser() as ctx:
            page = await open_page(ctx, srv.url())
            await wait_for(
                page, "document.querySelector('#notice').innerText.includes('cut short')"
            )
            await wait_for(
                page, "window.__watch.state && window.__watch.state.vehicles.length === 1"
            )
            assert await page.is_visible("#replay-bar")
    finally:
        await srv.close()
        await w.close()
