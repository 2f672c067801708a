"""The watch page with 100 flying mock vehicles, in headless chromium: frame time and rate.

Three processes, as on an operator's laptop: ``sitl-mock`` (100 vehicles, GCS links to the
watch's port), ``companion watch`` on that port, and this one, which flies every vehicle
(offboard velocity setpoints on its onboard link, each on a circle, so trails grow) and drives
the page with Playwright + Debian's chromium. Measured over the window, in the page:

- frame time: a drawn update's animation frame from its start to the end of its rendering,
  so it holds the script (canvas redraw, the table every 250 ms) and the browser's style,
  layout and paint, p50/p95/max; the script part alone (with the frame's JSON parse), p95;
  and the interval from a drawn frame to the next animation frame, p95 (that one also holds
  the wait for the browser's next frame, so it is never below its frame period);
- update rate: frames received per second;
- and the watch process's CPU (user+system, % of one core).

    python -m bench.bench_watch                 # 100 vehicles, SITL's and normal GCS rates
    python -m bench.bench_watch --vehicles 50 --window 8 --gcs-rates sitl
"""

from __future__ import annotations

import argparse
import asyncio
import math
import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from bench import results
from companion.dialect import mavlink as M

P95_TARGET_MS = 50.0  # issue 19: frame time p95 under 50 ms
RATE_TARGET_HZ = 5.0  # and updates still at >= 5 Hz
ROOT = Path(__file__).resolve().parent.parent
CLK_TCK = os.sysconf("SC_CLK_TCK")
VEL_MASK = 0x0DC7  # velocity only (position, acceleration, yaw, yaw rate ignored)


def _free_udp_block(n: int, lo: int = 30000, hi: int = 60000) -> int:
    """A base port with n free UDP ports above it (checked now)."""
    for base in range(lo, hi - n, 997):
        socks = []
        try:
            for k in range(n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", base + k))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise RuntimeError("no free UDP port block")


class Pilot(threading.Thread):
    """Flies every vehicle in a circle with 10 Hz velocity setpoints on its onboard link."""

    def __init__(self, n: int, peer_base: int, bind_base: int) -> None:
        super().__init__(daemon=True)
        self.n, self.bind_base = n, bind_base
        self.mav = M.MAVLink(None, srcSystem=255, srcComponent=191)
        self.socks = []
        for i in range(n):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", peer_base + i))
            s.setblocking(False)
            self.socks.append(s)
        self.stop = threading.Event()

    def _send(self, i: int, msg) -> None:
        try:
            self.socks[i].sendto(msg.pack(self.mav), ("127.0.0.1", self.bind_base + i))
        except OSError:
            pass

    def run(self) -> None:
        t0 = time.monotonic()
        k = 0
        while not self.stop.is_set():
            t = time.monotonic() - t0
            for i in range(self.n):
                w = 0.25 + 0.01 * (i % 10)
                vz = -1.5 if t < 6 else 0.0
                vn, ve = (3.0 * math.cos(w * t + i), 3.0 * math.sin(w * t + i)) if t > 4 else (0, 0)
                self._send(i, M.MAVLink_set_position_target_local_ned_message(
                    0, i + 1, 1, 1, VEL_MASK, 0, 0, 0, vn, ve, vz, 0, 0, 0, 0, 0))  # fmt: skip
                if k == 10:  # after a second of setpoints: arm, then OFFBOARD
                    self._send(
                        i, M.MAVLink_command_long_message(i + 1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
                    )
                if k in (12, 20):
                    self._send(
                        i, M.MAVLink_command_long_message(i + 1, 1, 176, 0, 129, 6, 0, 0, 0, 0, 0)
                    )
                try:
                    while self.socks[i].recv(4096):
                        pass
                except OSError:
                    pass
            k += 1
            time.sleep(0.1)
        for s in self.socks:
            s.close()


def _cpu(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


async def _drive_page(url: str, warmup: float, window: float, n: int, watch_pid: int) -> dict:
    from tests.watch.browser import browser, open_page

    async with browser(1600, 900) as ctx:
        page = await open_page(ctx, url)
        await page.wait_for_function(
            f"window.__watch.state && window.__watch.state.vehicles.length >= {n}", timeout=30000
        )
        await asyncio.sleep(warmup)
        await page.evaluate(
            "() => { const s = window.__watch.stats; s.times = []; s.arrivals = []; s.intervals = []; s.work = []; }"
        )
        c0, t0 = _cpu(watch_pid), time.monotonic()
        await asyncio.sleep(window)
        stats = await page.evaluate("window.__watch.stats")
        cpu = (_cpu(watch_pid) - c0) / (time.monotonic() - t0) * 100
        moving = await page.evaluate(
            "window.__watch.state.vehicles.filter(v => Math.hypot(v.vn, v.ve) > 1).length"
        )
        trail = await page.evaluate(
            "Object.values(window.__watch.trails).reduce((a, t) => a + t.length, 0)"
        )
    work, times = np.array(stats["work"]), np.array(stats["times"])
    gaps, arr = np.array(stats["intervals"]), np.array(stats["arrivals"])
    rate = (len(arr) - 1) / ((arr[-1] - arr[0]) / 1000) if len(arr) > 1 else 0.0
    return {"frames": len(work), "p50": float(np.percentile(work, 50)),
            "p95": float(np.percentile(work, 95)), "max": float(work.max()),
            "script_p95": float(np.percentile(times, 95)),
            "gap_p95": float(np.percentile(gaps, 95)), "rate": rate, "cpu": cpu,
            "moving": moving, "trail_points": trail}  # fmt: skip


def run_once(n: int, gcs_rates: str, warmup: float, window: float) -> dict:
    base = _free_udp_block(3 * n + 2)
    bind, peer, gcs_bind, gcs_port = base, base + n, base + 2 * n, base + 3 * n
    py = sys.executable
    fleet = subprocess.Popen(
        [py, "-m", "sitl_mock.cli", "-n", str(n), "--layout", "grid", "--spacing", "8",
         "--offboard-bind-base", str(bind), "--offboard-peer-base", str(peer),
         "--gcs-bind-base", str(gcs_bind), "--gcs-peer-port", str(gcs_port),
         "--bind-host", "127.0.0.1", "--gcs-rates", gcs_rates, "--log-level", "WARNING"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    watch = subprocess.Popen(
        [py, "-m", "companion.cli", "watch", "--gcs", f"udpin://127.0.0.1:{gcs_port}",
         "--http", "127.0.0.1:0"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    pilot = Pilot(n, peer, bind)
    try:
        url = None
        assert watch.stdout is not None
        for line in watch.stdout:
            if m := re.search(r"watch: open (\S+)", line):
                url = m.group(1)
                break
        if url is None:
            raise RuntimeError("companion watch did not print its URL")
        pilot.start()
        return asyncio.run(_drive_page(url, warmup, window, n, watch.pid))
    finally:
        pilot.stop.set()
        for p in (watch, fleet):
            p.terminate()
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        pilot.join(5)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="bench_watch", description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, default=100)
    ap.add_argument(
        "--gcs-rates", nargs="*", default=["sitl", "normal"], choices=("sitl", "normal")
    )
    ap.add_argument(
        "--warmup", type=float, default=8.0, help="s: climb, start circling, fill trails"
    )
    ap.add_argument("--window", type=float, default=10.0)
    if argv is None:  # run by `python -m bench`: its argv is not ours
        argv = sys.argv[1:] if __name__ == "__main__" else []
    a = ap.parse_args(argv)
    rec = results.recorder(__name__)
    print(f"watch page, {a.vehicles} mock vehicles flying circles, headless chromium "
          f"(targets: frame p95 < {P95_TARGET_MS:.0f} ms, rate >= {RATE_TARGET_HZ:.0f} Hz)")  # fmt: skip
    print(f"{'GCS rates':>10} {'frames':>7} {'p50 ms':>7} {'p95 ms':>7} {'max ms':>7} "
          f"{'script p95':>10} {'gap p95':>8} {'rate Hz':>8} {'watch CPU':>10} {'moving':>7} "
          f"{'trail pts':>9} {'load':>5}  verdict")  # fmt: skip
    for rates in a.gcs_rates:
        r = run_once(a.vehicles, rates, a.warmup, a.window)
        load = os.getloadavg()[0]  # the machine is shared: say how busy it was
        ok = (
            r["p95"] < P95_TARGET_MS
            and r["rate"] >= RATE_TARGET_HZ
            and r["moving"] >= a.vehicles * 0.9
        )
        print(f"{rates:>10} {r['frames']:>7} {r['p50']:>7.2f} {r['p95']:>7.2f} {r['max']:>7.2f} "
              f"{r['script_p95']:>10.2f} {r['gap_p95']:>8.1f} {r['rate']:>8.2f} {r['cpu']:>9.0f}% "
              f"{r['moving']:>7} {r['trail_points']:>9} {load:>5.1f}  "
              f"{'PASS' if ok else 'FAIL'}", flush=True)  # fmt: skip
        setup = (f"{a.vehicles} mock vehicles flying circles, GCS links at {rates} rates, "
                 f"headless chromium 1600x900, load average {load:.1f} on {os.cpu_count()} cores")  # fmt: skip
        rec.record(f"frame_p95_{rates}", "watch page frame time p95 (rAF start to painted)",
                   r["p95"], "ms", setup, ("<", P95_TARGET_MS), readme=True)  # fmt: skip
        rec.record(f"rate_{rates}", "watch page updates received", r["rate"], "Hz", setup,
                   (">=", RATE_TARGET_HZ), readme=True)  # fmt: skip
    print(f"load: 1-minute load average of this {os.cpu_count()}-core machine after each run")


if __name__ == "__main__":
    main()
