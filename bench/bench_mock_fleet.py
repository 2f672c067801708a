"""How many mock vehicles one process keeps in real time at PX4's onboard stream rates.

The fleet runs as ``sitl-mock`` in its own process (uvloop). This process is the load:
one UDP socket per vehicle on its onboard peer port sends 20 Hz offboard position
setpoints (after arming and switching to OFFBOARD, so every vehicle flies), and counts
the vehicle's messages per id from the frame headers. A size passes when every onboard
stream of >= 5 Hz arrives at >= 90 % of its PX4 default rate for every vehicle AND the
vehicle's physics ran at >= 95 % of its rate (distinct sample times of its 50 Hz position
stream) AND the state a message carries is fresh (p99 age on arrival < 2 physics periods).
A starved mock sends fewer messages, never old samples under new timestamps, so message
counts alone cannot hide a slow physics loop. CPU is the fleet process's user+system time
over the window (from /proc), per vehicle.

    python -m bench.bench_mock_fleet            # sweep 50 ... 250 vehicles
    python -m bench.bench_mock_fleet --vehicles 100 --window 8
"""

from __future__ import annotations

import argparse
import math
import os
import selectors
import socket
import subprocess
import sys
import time
from dataclasses import dataclass

from bench import results
from companion.dialect import mavlink as M
from sitl_mock.streams import DEFAULT_RATES
from sitl_mock.testing import ports_free

CHECKED = {
    msgid: rates[0] for msgid, rates in DEFAULT_RATES.items() if rates[0] >= 5.0
}  # onboard streams of >= 5 Hz
CHECKED.pop(M.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT, None)  # not a default PX4 onboard
NAMES = {
    v: k.replace("MAVLINK_MSG_ID_", "")
    for k, v in vars(M).items()
    if k.startswith("MAVLINK_MSG_ID_")
}
CLK_TCK = os.sysconf("SC_CLK_TCK")
# above the tests' port ranges (20000-25999) so a bench never collides with a test run
BASE_PORT = 31000


@dataclass
class Result:
    vehicles: int
    physics_ratio: float  # slowest vehicle's achieved physics rate / its nominal rate
    age_p99_ms: float  # p99 age of the state a position message carries on arrival
    worst_ratio: float
    worst_stream: str
    fleet_cpu: float  # fraction of one core
    cpu_per_vehicle_ms: float  # ms of CPU per second per vehicle
    setpoints_hz: float
    armed: int  # vehicles flying (armed) at the end of the window
    ok: bool


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat", encoding="ascii") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


GPI = M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT


def _count_frames(
    data: bytes, counts: dict[int, int], stamps: list[tuple[float, int]] | None = None
) -> None:
    """Count MAVLink 2 frames by message id without decoding payloads; note the
    (arrival, time_boot_ms) of each GLOBAL_POSITION_INT, the sample's own time."""
    i, n = 0, len(data)
    while i + 12 <= n:
        if data[i] != 0xFD:
            i += 1
            continue
        plen = data[i + 1]
        msgid = data[i + 7] | (data[i + 8] << 8) | (data[i + 9] << 16)
        size = plen + 12 + (13 if data[i + 2] & 1 else 0)
        counts[msgid] = counts.get(msgid, 0) + 1
        if msgid == GPI and stamps is not None and plen >= 4:
            stamps.append((time.monotonic(), int.from_bytes(data[i + 10 : i + 14], "little")))
        if msgid == 0 and plen >= 7:
            counts[-1] = data[i + 16]  # last HEARTBEAT base_mode (bit 128: armed)
        i += size


def run_size(n: int, base: int, warmup: float, window: float, physics_hz: float) -> Result:
    peer_base, bind_base = base, base + n
    gcs_bind, gcs_peer = base + 2 * n, base + 3 * n
    deadline = time.monotonic() + 10.0
    while not ports_free(base, n) and time.monotonic() < deadline:
        time.sleep(0.2)  # a previous size's fleet may still be closing its sockets
    socks: list[socket.socket] = []
    sel = selectors.DefaultSelector()
    for i in range(n):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        s.bind(("127.0.0.1", peer_base + i))
        s.setblocking(False)
        sel.register(s, selectors.EVENT_READ, i)
        socks.append(s)
    cmd = [
        sys.executable, "-m", "sitl_mock.cli", "-n", str(n),
        "--offboard-peer-base", str(peer_base), "--offboard-bind-base", str(bind_base),
        "--gcs-bind-base", str(gcs_bind), "--gcs-peer-port", str(gcs_peer),
        "--bind-host", "127.0.0.1", "--layout", "grid", "--spacing", "10",
        "--physics-hz", str(physics_hz), "--duration", str(warmup + window + 10),
        "--log-level", "WARNING",
    ]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    mavs = [M.MAVLink(None, srcSystem=255, srcComponent=190) for _ in range(n)]
    counts: list[dict[int, int]] = [dict() for _ in range(n)]
    stamps: list[list[tuple[float, int]]] = [[] for _ in range(n)]
    sent = 0
    try:
        time.sleep(1.0 + n / 200.0)  # let it bind
        start = time.monotonic()
        next_sp = start
        armed_at = start + 0.5
        window_start = start + warmup
        cpu0 = None
        measuring = False
        end = window_start + window
        while True:
            now = time.monotonic()
            if now >= end:
                break
            if now >= next_sp:
                t = now - start
                for i, s in enumerate(socks):
                    r = 3.0
                    x, y = r * math.cos(0.3 * t + i), r * math.sin(0.3 * t + i)
                    msg = M.MAVLink_set_position_target_local_ned_message(
                        int(t * 1000), i + 1, 1, 1, 0x09F8, x, y, -5.0, 0, 0, 0, 0, 0, 0, 0, 0
                    )
                    s.sendto(msg.pack(mavs[i]), ("127.0.0.1", bind_base + i))
                    mavs[i].seq = (mavs[i].seq + 1) % 256
                    if measuring:
                        sent += 1
                next_sp += 0.05
                if now >= armed_at and now < window_start:
                    armed_at = now + 1.0  # repeat during warm-up: idempotent, survives loss
                    for i, s in enumerate(socks):
                        for c in (
                            M.MAVLink_command_long_message(i + 1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
                            M.MAVLink_command_long_message(i + 1, 1, 176, 0, 129, 6, 0, 0, 0, 0, 0),
                        ):
                            s.sendto(c.pack(mavs[i]), ("127.0.0.1", bind_base + i))
                            mavs[i].seq = (mavs[i].seq + 1) % 256
            if not measuring and now >= window_start:
                measuring = True
                counts = [dict() for _ in range(n)]
                stamps = [[] for _ in range(n)]
                cpu0 = _cpu_seconds(proc.pid)
                t0 = now
            timeout = max(0.0, min(next_sp, end) - time.monotonic())
            for key, _ in sel.select(timeout):
                s = key.fileobj
                idx = key.data
                while True:
                    try:
                        data = s.recv(65536)  # type: ignore[union-attr]
                    except BlockingIOError:
                        break
                    _count_frames(data, counts[idx], stamps[idx] if measuring else None)
        elapsed = time.monotonic() - t0
        cpu = (_cpu_seconds(proc.pid) - (cpu0 or 0.0)) / elapsed
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
        for s in socks:
            sel.unregister(s)
            s.close()
    armed = sum(1 for c in counts if c.get(-1, 0) & 128)
    worst, worst_name = math.inf, ""
    for i in range(n):
        for msgid, hz in CHECKED.items():
            ratio = counts[i].get(msgid, 0) / elapsed / hz
            if ratio < worst:
                worst, worst_name = ratio, f"{NAMES.get(msgid, msgid)} (vehicle {i + 1})"
    # physics rate each vehicle achieved: distinct sample times of its 50 Hz position stream
    # (one per physics tick at 50 Hz physics); freshness: how much older than the freshest
    # sample a message's state is when it arrives (arrival minus stamp, above its minimum)
    rates, ages = [], []
    for st in stamps:
        if len(st) < 2:
            rates.append(0.0)
            continue
        rates.append(len({ms for _, ms in st}) / elapsed)
        lag = [arr - ms / 1000.0 for arr, ms in st]
        floor = min(lag)
        ages.extend(x - floor for x in lag)
    expect = min(physics_hz, DEFAULT_RATES[GPI][0])
    physics_ratio = min(rates) / expect if rates else 0.0
    age_p99 = float(sorted(ages)[int(0.99 * (len(ages) - 1))] * 1e3) if ages else math.inf
    return Result(
        vehicles=n,
        physics_ratio=physics_ratio,
        age_p99_ms=age_p99,
        worst_ratio=worst,
        worst_stream=worst_name,
        fleet_cpu=cpu,
        cpu_per_vehicle_ms=cpu / n * 1000.0,
        setpoints_hz=sent / elapsed / n,
        armed=armed,
        ok=worst >= 0.9 and armed == n and physics_ratio >= 0.95 and age_p99 < 2000 / physics_hz,
    )


def core_cost(n: int, seconds: float = 3.0, physics_hz: float = 50.0) -> float:
    """CPU ms per vehicle-second of the fleet's work without sockets (ticks + setpoint
    decoding), measured as process time so a busy machine does not distort it."""
    from sitl_mock.faults import FaultState
    from sitl_mock.fleet import FleetConfig, MockFleet
    from sitl_mock.vehicle import GCS_LINK, ONBOARD_LINK, MockVehicle, VehicleConfig

    fleet = MockFleet(FleetConfig(vehicles=n))
    now = 0.0
    fleet.vehicles = [
        MockVehicle(VehicleConfig(sysid=i + 1, start_ned=(0.0, 5.0 * i, 0.0)), now)
        for i in range(n)
    ]
    fleet.faults = [FaultState() for _ in range(n)]
    mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
    addr = ("127.0.0.1", 1)

    def setpoint(i: int) -> bytes:
        m = M.MAVLink_set_position_target_local_ned_message(
            0, i + 1, 1, 1, 0x09F8, 3.0, 0.0, -5.0, 0, 0, 0, 0, 0, 0, 0, 0
        )
        return m.pack(mav)

    frames = [setpoint(i) for i in range(n)]  # pre-packed: only the fleet's cost is timed
    for v in fleet.vehicles:
        v.receive(frames[v.sysid - 1], ONBOARD_LINK, addr, now)
        for c in (
            M.MAVLink_command_long_message(v.sysid, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
            M.MAVLink_command_long_message(v.sysid, 1, 176, 0, 129, 6, 0, 0, 0, 0, 0),
        ):
            v.receive(c.pack(mav), ONBOARD_LINK, addr, now)
    dt = 1.0 / physics_hz
    every = max(1, round(physics_hz / 20.0))

    def run(duration: float) -> None:
        nonlocal now
        for k in range(int(duration * physics_hz)):
            now += dt
            if k % every == 0:
                for v in fleet.vehicles:
                    v.receive(frames[v.sysid - 1], ONBOARD_LINK, addr, now)
            fleet.tick(now, dt)
            for v in fleet.vehicles:
                v.drain(ONBOARD_LINK)
                v.drain(GCS_LINK)

    run(1.0)
    t0 = time.process_time()
    run(seconds)
    return (time.process_time() - t0) / seconds / n * 1000.0


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, nargs="*", default=[50, 100, 150, 200, 250])
    ap.add_argument("--base-port", type=int, default=BASE_PORT)
    ap.add_argument("--warmup", type=float, default=3.0)
    ap.add_argument("--window", type=float, default=5.0)
    ap.add_argument("--physics-hz", type=float, default=50.0)
    if argv is None:  # run by `python -m bench`: its argv is not ours
        argv = sys.argv[1:] if __name__ == "__main__" else []
    args = ap.parse_args(argv)
    rec = results.recorder(__name__)
    print(
        f"mock fleet real-time capacity ({os.cpu_count()} CPUs, shared machine; "
        f"{sys.implementation.name} {sys.version.split()[0]}; physics {args.physics_hz:g} Hz)"
    )
    cost = core_cost(100, physics_hz=args.physics_hz)
    print(
        f"core cost without sockets (100 vehicles flying offboard, 20 Hz setpoints): "
        f"{cost:.2f} CPU ms per vehicle-second -> ~{1000.0 / cost:.0f} vehicles per core"
    )
    print(f"{'vehicles':>8} {'physics':>8} {'age p99 ms':>10} {'worst stream':>12} "
          f"{'fleet CPU':>9} {'CPU/veh ms/s':>12} {'setpts Hz':>9} {'flying':>6}  verdict  worst")  # fmt: skip
    best, cpu_at_best = 0, 0.0
    for n in args.vehicles:
        if not 1 <= n <= 254:
            print(f"{n:>8}  skipped: MAVLink system ids are 8-bit, one link holds <= 254 vehicles")
            continue
        r = run_size(n, args.base_port, args.warmup, args.window, args.physics_hz)
        print(
            f"{r.vehicles:>8} {r.physics_ratio:>8.3f} {r.age_p99_ms:>10.1f} {r.worst_ratio:>12.3f} "
            f"{r.fleet_cpu:>9.2f} {r.cpu_per_vehicle_ms:>12.2f} {r.setpoints_hz:>9.1f} "
            f"{r.armed:>6}  {'OK  ' if r.ok else 'FAIL'}     {r.worst_stream}",
            flush=True,
        )
        if not r.ok:
            break
        best = n
        cpu_at_best = r.fleet_cpu
    rec.record(
        "capacity",
        "mock vehicles kept in real time by one process",
        best,
        "vehicles",
        f"onboard default streams, 20 Hz setpoints each, every vehicle flying; real time = "
        f"each vehicle's physics at >= 95 % of {args.physics_hz:g} Hz, p99 sample age < 2 "
        f"physics periods, every stream >= 90 % of its rate"
        + (f"; fleet process at {cpu_at_best:.2f} cores" if best else ""),
        target=(">=", 250.0),
        readme=True,
    )


if __name__ == "__main__":
    main()
