"""CPU per vehicle: ``companion fly`` beside a bare MAVSDK offboard loop, on the same mock.

What a user would pick instead of this stack is MAVSDK. Both fly three mock vehicles started
the same way (``sitl-mock`` in its own process, PX4 SITL port layout):

- MAVSDK 4.1 (its C++ core in-process), one instance, one connection per vehicle: arm, take
  off, then a bare offboard loop of 20 Hz velocity setpoints with position/velocity telemetry
  subscribed per vehicle, nothing else.
- ``companion fly missions/demo.yaml --no-mock``: one agent per vehicle with its law, swarm
  bus and recorder.

Each client runs in its own process; its user+system CPU time is read from /proc over the same
window of steady offboard flight (all three vehicles in OFFBOARD, seen on the mock's GCS link).
The figure is the share of one core per vehicle; the ratio companion / MAVSDK has a target of
at most 1x.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

from bench import results
from companion.dialect import mavlink as M
from companion.mission.loader import load_mission

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / "missions" / "demo.yaml"
BASE = 31600  # above the tests' port ranges
WINDOW_S = 10.0
CLK_TCK = os.sysconf("SC_CLK_TCK")
OFFBOARD_MAIN = 6


def _cpu(pid: int) -> float:
    with open(f"/proc/{pid}/stat", encoding="ascii") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def _ports(n: int) -> dict[str, int]:
    return {
        "peer": BASE,
        "bind": BASE + 20,
        "gcs_bind": BASE + 40,
        "gcs_peer": BASE + 60,
        "swarm": BASE + 80,
    }


def _start_mock(n: int, ports: dict[str, int], duration: float) -> subprocess.Popen[bytes]:
    mission = load_mission(DEMO)
    o = mission.origin
    cmd = [
        sys.executable, "-m", "sitl_mock.cli", "-n", str(n),
        "--offboard-peer-base", str(ports["peer"]), "--offboard-bind-base", str(ports["bind"]),
        "--gcs-bind-base", str(ports["gcs_bind"]), "--gcs-peer-port", str(ports["gcs_peer"]),
        "--bind-host", "127.0.0.1", "--home", f"{o.lat},{o.lon},{o.alt}",
        "--duration", str(duration), "--log-level", "WARNING",
    ]  # fmt: skip
    for v in sorted(mission.vehicles, key=lambda v: v.id)[:n]:
        cmd += ["--start", f"{v.start[0]},{v.start[1]}"]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _wait_offboard(gcs_port: int, n: int, timeout: float) -> bool:
    """Listen on the mock's GCS link until all n vehicles' HEARTBEATs say armed OFFBOARD."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", gcs_port))
    s.settimeout(0.5)
    mav = M.MAVLink(None)
    mav.robust_parsing = True
    seen: dict[int, bool] = {}
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            try:
                data = s.recv(4096)
            except TimeoutError:
                continue
            for m in mav.parse_buffer(data) or []:
                if m.get_type() == "HEARTBEAT" and m.autopilot == M.MAV_AUTOPILOT_PX4:
                    main = (m.custom_mode >> 16) & 0xFF
                    armed = bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
                    seen[m.get_srcSystem()] = armed and main == OFFBOARD_MAIN
            if len(seen) >= n and all(seen.values()):
                return True
        return False
    finally:
        s.close()


def _measure(client: subprocess.Popen[bytes], gcs_port: int, n: int) -> float:
    """Share of one core the client process used per vehicle over the steady window."""
    if not _wait_offboard(gcs_port, n, 90.0):
        raise RuntimeError("the vehicles never all reached OFFBOARD")
    time.sleep(2.0)  # the switch itself is not steady flight
    c0, t0 = _cpu(client.pid), time.monotonic()
    time.sleep(WINDOW_S)
    if client.poll() is not None:
        raise RuntimeError(f"client exited during the window (code {client.returncode})")
    return (_cpu(client.pid) - c0) / (time.monotonic() - t0) / n


def _stop(*procs: subprocess.Popen[bytes]) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()


def run_mavsdk(n: int = 3) -> float:
    ports = _ports(n)
    mock = _start_mock(n, ports, 120.0)
    client = subprocess.Popen(
        [sys.executable, "-m", "bench.bench_vs_mavsdk", "--mavsdk-child", str(n)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,  # MAVSDK logs every STATUSTEXT at debug level
    )
    try:
        return _measure(client, ports["gcs_peer"], n)
    finally:
        _stop(client, mock)


def run_companion(n: int = 3, streams: str = "lean") -> float:
    ports = _ports(n)
    mock = _start_mock(n, ports, 180.0)
    client = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "companion.cli",
            "fly",
            str(DEMO),
            "--no-mock",
            "--connect-base",
            str(ports["peer"]),
            "--swarm-base",
            str(ports["swarm"]),
            "--streams",
            streams,
        ],  # fmt: skip
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        return _measure(client, ports["gcs_peer"], n)
    finally:
        _stop(client, mock)


async def _mavsdk_child(n: int) -> None:
    """The MAVSDK side: arm, take off, then 20 Hz velocity setpoints with telemetry."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.offboard import OffboardAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    from mavsdk.plugins.offboard import VelocityNedYaw

    ports = _ports(n)
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        for i in range(n):
            await m.add_any_connection(f"udpin://127.0.0.1:{ports['peer'] + i}")
        systems: list = []
        while len(systems) < n:
            systems = [s for s in await m.get_systems() if await s.has_autopilot()]
            await asyncio.sleep(0.1)
        latest: list[object] = [None] * n

        async def follow(k: int, tel: TelemetryAsync) -> None:
            async for pv in tel.subscribe_position_velocity_ned():
                latest[k] = pv

        tasks = []
        offs = []
        for k, s in enumerate(systems):
            act, off, tel = ActionAsync(s), OffboardAsync(s), TelemetryAsync(s)
            tasks.append(asyncio.ensure_future(follow(k, tel)))
            await act.arm()
            await act.takeoff()
            offs.append(off)
        await asyncio.sleep(8.0)  # takeoff to MIS_TAKEOFF_ALT and Hold
        for off in offs:
            await off.set_velocity_ned(VelocityNedYaw(0.5, 0.0, 0.0, 0.0))
            await off.start()
        period, t_next = 0.05, asyncio.get_running_loop().time()
        while True:
            for off in offs:
                await off.set_velocity_ned(VelocityNedYaw(0.5, 0.0, 0.0, 0.0))
            t_next += period
            await asyncio.sleep(max(0.0, t_next - asyncio.get_running_loop().time()))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mavsdk-child", type=int, default=0, help=argparse.SUPPRESS)
    if argv is None:
        argv = sys.argv[1:] if __name__ == "__main__" else []
    args = ap.parse_args(argv)
    if args.mavsdk_child:
        asyncio.run(_mavsdk_child(args.mavsdk_child))
        return
    rec = results.recorder(__name__)
    n = 3
    print(f"3 mock vehicles in one sitl-mock process; CPU over {WINDOW_S:g} s of offboard flight")
    mav = run_mavsdk(n)
    print(f"  MAVSDK bare offboard loop: {mav * 100:.2f} % of a core per vehicle")
    comp = run_companion(n)
    print(f"  companion fly (law, swarm bus, recorder): {comp * 100:.2f} % of a core per vehicle")
    full = run_companion(n, streams="px4")
    print(f"  companion fly --streams px4 (PX4's onboard defaults): {full * 100:.2f} %")
    rec.record(
        "mavsdk_cpu_per_vehicle",
        "MAVSDK 4.1 bare offboard loop, CPU per vehicle",
        mav * 100,
        "% of a core",
        "3 mock vehicles, 20 Hz velocity setpoints, position/velocity subscribed",
    )
    rec.record(
        "companion_cpu_per_vehicle",
        "companion fly, CPU per vehicle",
        comp * 100,
        "% of a core",
        "demo.yaml on 3 mock vehicles, law + swarm bus + recorder, --streams lean (default)",
    )
    rec.record(
        "companion_cpu_px4_streams",
        "companion fly --streams px4, CPU per vehicle",
        full * 100,
        "% of a core",
        "as above with PX4's default onboard streams (~395 messages/s per vehicle) decoded",
    )
    rec.record(
        "companion_vs_mavsdk",
        "companion fly CPU / a bare MAVSDK offboard loop's, per vehicle",
        comp / mav,
        "x",
        "same sitl-mock fleet of 3, same steady offboard window",
        target=("<=", 1.0),
        readme=True,
    )


if __name__ == "__main__":
    main()
