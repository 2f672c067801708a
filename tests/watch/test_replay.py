"""One quick_line flight with a separate ``companion watch`` process that is closed mid-flight.

- Closing watch changes nothing on the vehicles: with NAV_DLL_ACT = RTL and a 2 s
  COM_DL_LOSS_T, a watch that had posed as a ground station would send the fleet home when it
  went away; every vehicle stays in OFFBOARD until its agent lands it, and the flight completes.
- The agents' tlogs of that flight replayed (``companion watch --replay``) show the
  trajectory the tlogs hold, read back independently with pymavlink.
"""

from __future__ import annotations

import asyncio
import json
import math
import signal
import time

import numpy as np
import pytest
from pymavlink import mavutil

from companion.mission.loader import load_mission
from companion.vehicle.modes import FlightMode
from tests.agent.ports import block
from tests.watch.browser import browser, open_page
from tests.watch.conftest import QUICK
from tests.watch.procs import Proc, fly_args
from tests.watch.test_live import heartbeat_modes

DLL = ["--param", "NAV_DLL_ACT=2", "--param", "COM_DL_LOSS_T=2"]


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    """Fly quick_line; watch on its GCS link until the formation flies, then SIGTERM it."""
    tmp = tmp_path_factory.mktemp("flight")

    async def run():
        p = block()
        watch = await Proc.start("watch", "--gcs", f"udpin://127.0.0.1:{p.gcs_peer}",
                                 "--mission", str(QUICK), "--http", "127.0.0.1:0")  # fmt: skip
        fly = None
        try:
            url = await watch.url()
            fly = await Proc.start(*fly_args(QUICK, p, *DLL, "--json", str(tmp / "fly.json"),
                                             "--log-dir", str(tmp / "logs")))  # fmt: skip
            async with browser() as ctx:
                page = await open_page(ctx, url)
                await page.wait_for_function(
                    "window.__watch.state && window.__watch.state.vehicles.filter("
                    "v => v.mode === 'OFFBOARD' && v.alt > 2).length === 3",
                    timeout=40000,
                )
            closed_at = time.time()
            watch_rc = await watch.stop(signal.SIGTERM)
            fly_rc = await asyncio.wait_for(fly.proc.wait(), 90)
            await fly.stop()
        finally:
            await watch.stop()
            if fly is not None:
                await fly.stop()
        return closed_at, watch_rc, fly_rc, watch.output, fly.output

    closed_at, watch_rc, fly_rc, wout, fout = asyncio.run(run())
    return {"dir": tmp, "closed_at": closed_at, "watch_rc": watch_rc, "fly_rc": fly_rc,
            "watch_out": wout, "fly_out": fout}  # fmt: skip


def test_closing_watch_mid_flight_changes_nothing_on_the_vehicles(flight) -> None:
    assert flight["watch_rc"] == 0, flight["watch_out"]
    assert "GCS heartbeat off" in flight["watch_out"]
    assert flight["fly_rc"] == 0, flight["fly_out"]
    summary = json.loads((flight["dir"] / "fly.json").read_text())
    for vid, r in summary["agents"].items():
        assert r["outcome"] == "completed", (vid, r)
    t_closed = flight["closed_at"]
    for vid in (1, 2, 3):
        modes = heartbeat_modes(flight["dir"] / "logs" / f"vehicle{vid}.tlog")
        before = [m for t, m in modes if t <= t_closed]
        after = [m for t, m in modes if t > t_closed]
        assert before[-1] is FlightMode.OFFBOARD, (vid, before[-3:])
        # longer than COM_DL_LOSS_T in OFFBOARD after watch left, then only the agent's landing
        kept = [t for t, m in modes if t > t_closed and m is FlightMode.OFFBOARD]
        assert kept and kept[-1] - t_closed > 2.5, vid
        assert set(after) <= {FlightMode.OFFBOARD, FlightMode.LAND}, (vid, after)


def tlog_track(path, origin) -> tuple[np.ndarray, np.ndarray]:
    """(times, NED positions) of a vehicle's GLOBAL_POSITION_INT, read with pymavlink."""
    conn = mavutil.mavlink_connection(str(path))
    ts, ps = [], []
    while (m := conn.recv_match(type="GLOBAL_POSITION_INT")) is not None:
        if m.get_srcComponent() == 1:
            ts.append(m._timestamp)
            ps.append(origin.from_int7(m.lat, m.lon, m.alt * 1e-3))
    conn.close()
    return np.array(ts), np.array(ps)


def first_stamp(path) -> float:
    conn = mavutil.mavlink_connection(str(path))
    m = conn.recv_match()
    conn.close()
    return float(m._timestamp)


async def test_replay_shows_the_trajectory_of_the_tlogs(flight) -> None:
    logs = flight["dir"] / "logs"
    origin = load_mission(QUICK).origin.geo()
    tracks = {vid: tlog_track(logs / f"vehicle{vid}.tlog", origin) for vid in (1, 2, 3)}
    t0 = min(first_stamp(logs / f"vehicle{vid}.tlog") for vid in (1, 2, 3))
    watch = await Proc.start("watch", "--replay", str(logs), "--mission", str(QUICK),
                             "--http", "127.0.0.1:0")  # fmt: skip
    try:
        url = await watch.url()
        async with browser() as ctx:
            page = await open_page(ctx, url)
            await page.wait_for_function("window.__watch.state && window.__watch.state.replay")
            assert await page.is_visible("#replay-bar")
            await page.click("#pause")
            await page.wait_for_function("!window.__watch.state.replay.playing")
            duration = await page.evaluate("window.__watch.state.replay.duration")
            assert duration > 15.0
            for frac in (0.3, 0.6, 0.9, 0.45):  # forward and back along the slider
                want = round(duration * frac, 1)
                await page.evaluate(
                    "t => { const s = document.getElementById('slider'); s.value = t;"
                    " s.dispatchEvent(new Event('change')); }",
                    want,
                )
                await page.wait_for_function(
                    f"Math.abs(window.__watch.state.replay.t - {want}) < 0.01"
                )
                await asyncio.sleep(0.3)
                state = await page.evaluate("window.__watch.state")
                t_rec = state["replay"]["t"]
                for v in state["vehicles"]:
                    ts, ps = tracks[v["id"]]
                    k = int(np.searchsorted(ts - t0, t_rec, side="right")) - 1
                    expect = ps[k]
                    got = (v["n"], v["e"], v["alt"])
                    assert math.dist(got, (expect[0], expect[1], -expect[2])) < 0.05, (
                        v["id"], t_rec, got, expect,
                    )  # fmt: skip
            # the trail drawn is the recorded path: every point on the tlog's track
            trails = await page.evaluate("window.__watch.trails")
            for vid, (_ts, ps) in tracks.items():
                pts = np.array(trails[str(vid)])[:, :2]
                assert len(pts) > 10
                d = np.min(np.linalg.norm(pts[:, None, :] - ps[None, :, :2], axis=2), axis=1)
                assert d.max() < 0.05, (vid, d.max())
            # play at 4x: replay time runs about four times faster than the wall clock
            await page.select_option("#speed", "4")
            await page.click("#play")
            await page.wait_for_function("window.__watch.state.replay.speed === 4")
            t1 = await page.evaluate("window.__watch.state.replay.t")
            await asyncio.sleep(1.0)
            t2 = await page.evaluate("window.__watch.state.replay.t")
            assert 2.5 < t2 - t1 < 6.0, (t1, t2)
    finally:
        await watch.stop()
