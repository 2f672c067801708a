"""Cost of the mock's mission parts per vehicle: protocol server, executor step, fence check.

Answers "does adding missions and a geofence eat the fleet's real-time budget?": figures are
per call on this machine and as ratios to the costs that dominate a vehicle anyway (one
MAVLink encode+pack+parse round, one dynamics step).
"""

from __future__ import annotations

import os
import platform
import statistics
import time

import numpy as np

from bench import results
from companion.core.dynamics import KinematicState, make_model
from companion.core.geodesy import DEFAULT_HOME
from companion.core.mission_item import MissionItem
from companion.dialect import mavlink as mavlink2
from sitl_mock.geofence import FenceChecker
from sitl_mock.mission_executor import MissionExecutor
from sitl_mock.mission_server import MissionServer

HOME = DEFAULT_HOME
REPEATS = 5


def _median_time(fn, n: int) -> float:
    """Median over REPEATS runs of the per-call time of ``fn`` called ``n`` times (s)."""
    runs = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        runs.append((time.perf_counter() - t0) / n)
    return statistics.median(runs)


def _mission(n: int) -> list[MissionItem]:
    lat, lon, _ = HOME.to_int7([0.0, 0.0, 0.0])
    items = [MissionItem(0, 6, 22, current=1, x=lat, y=lon, z=10.0, param4=float("nan"))]
    for i in range(1, n):
        la, lo, _ = HOME.to_int7([20.0 * (i % 10), 20.0 * (i // 10 % 10), 0.0])
        items.append(MissionItem(i, 6, 16, param2=2.0, param4=float("nan"), x=la, y=lo, z=10.0))
    return items


def bench_upload(n_items: int) -> tuple[float, float]:
    """Wall time of one full n-item upload over packed bytes, and of the bare codec work."""
    items = _mission(n_items)
    cli = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    srv_pack = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    srv_parse, cli_parse = mavlink2.MAVLink(None), mavlink2.MAVLink(None)
    inbox: list = []

    def deliver(msg) -> None:
        inbox.extend(cli_parse.parse_buffer(msg.pack(srv_pack)) or [])

    def upload() -> None:
        srv = MissionServer(deliver, 1, 1, max_items=n_items)
        now = 0.0
        srv.handle(
            srv_parse.parse_buffer(cli.mission_count_encode(1, 1, n_items).pack(cli))[0], now
        )
        while inbox:
            m = inbox.pop()
            if m.get_type() == "MISSION_ACK":
                assert m.type == 0
                break
            it = items[m.seq]
            msg = cli.mission_item_int_encode(
                1, 1, it.seq, it.frame, it.command, it.current, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z,
            )  # fmt: skip
            srv.handle(srv_parse.parse_buffer(msg.pack(cli))[0], now)
        assert len(srv.items()) == n_items

    def codec_only() -> None:  # the same messages encoded/parsed, no server logic
        for it in items:
            req = srv_pack.mission_request_int_encode(255, 190, it.seq)
            cli_parse.parse_buffer(req.pack(srv_pack))
            msg = cli.mission_item_int_encode(
                1, 1, it.seq, it.frame, it.command, it.current, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z,
            )  # fmt: skip
            srv_parse.parse_buffer(msg.pack(cli))

    return _median_time(upload, 3), _median_time(codec_only, 3)


def bench_executor_step(airframe: str) -> tuple[float, float]:
    """Per-step cost of MissionExecutor.step and of one single-vehicle dynamics step."""
    ex = MissionExecutor(_mission(50), HOME, {}, airframe)
    model = make_model(airframe)
    st = KinematicState.create(np.zeros((1, 3)))
    ex.start(0.0, st.pos[0])
    t = [0.0]

    def step() -> None:
        tgt = ex.step(t[0], st.pos[0], st.vel[0])
        ex.pop_events()
        t[0] += 0.02
        st.pos[0] = tgt.position_ned  # teleport: keeps the executor advancing through items

    cmd = np.array([[3.0, 1.0, -0.5]])
    return _median_time(step, 2000), _median_time(lambda: model.step(st, cmd, 0.02), 2000)


def bench_fence() -> tuple[float, float, float]:
    """Scalar breach test per call, vectorised per point for 1000 points, and reason()."""
    ring = np.array([[0, 0], [0, 400], [300, 500], [400, 200], [300, -100]], dtype=float)
    items = []
    for i, (n, e) in enumerate(ring):
        la, lo, _ = HOME.to_int7([n, e, 0.0])
        items.append(MissionItem(i, 5, 5001, param1=5.0, x=la, y=lo, mission_type=1))
    la, lo, _ = HOME.to_int7([150.0, 150.0, 0.0])
    items.append(MissionItem(5, 5, 5004, param1=30.0, x=la, y=lo, mission_type=1))
    fc = FenceChecker.from_items(items, HOME, max_hor_dist=800.0, max_ver_dist=120.0)
    p = np.array([100.0, 100.0, -20.0])
    pts = np.random.default_rng(1).uniform(-100, 500, (1000, 3))
    single = _median_time(lambda: fc.breached(p), 5000)
    many = _median_time(lambda: fc.breached_many(pts), 50) / len(pts)
    reason = _median_time(lambda: fc.reason(p), 2000)
    return single, many, reason


def main() -> None:
    rec = results.recorder(__name__)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()} (shared machine: compare ratios)")  # fmt: skip
    print(f"{'what':<48} {'per call':>12} {'ratio':>10}")
    for n in (50, 500):
        up, codec = bench_upload(n)
        print(f"{f'upload {n} items (server + codec)':<48} {up * 1e3:>9.2f} ms "
              f"{up / codec:>9.2f}x codec")  # fmt: skip
        print(f"{'  per item':<48} {up / n * 1e6:>9.1f} us {'':>10}")
        rec.record(
            f"upload_server_{n}",
            f"mock mission server, {n}-item upload",
            up * 1e3,
            "ms",
            "in-process, MAVLink 2 bytes both ways, no sockets",
            target=("<", 100.0),
        )
    for af in ("multicopter", "fixed_wing"):
        ex, dyn = bench_executor_step(af)
        print(f"{f'executor step ({af})':<48} {ex * 1e6:>9.1f} us {ex / dyn:>9.2f}x dyn")
    single, many, reason = bench_fence()
    print(f"{'fence breached() one point (5-gon + circle)':<48} {single * 1e6:>9.2f} us {'':>10}")
    print(f"{'fence breached_many() per point (N=1000)':<48} {many * 1e6:>9.2f} us "
          f"{many / single:>9.2f}x one")  # fmt: skip
    rec.record(
        "fence_point",
        "fence check, one point (5-gon + circle)",
        single * 1e6,
        "us",
        "sitl_mock geofence, per physics step",
        target=("<", 100.0),
    )
    print(f"{'fence reason() one point':<48} {reason * 1e6:>9.2f} us {reason / single:>9.2f}x one")


if __name__ == "__main__":
    main()
