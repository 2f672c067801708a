"""N agents in one process, fed by a real mock fleet: setpoint gaps with telemetry decoded.

``sitl-mock`` runs N vehicles in its own process and sends each agent PX4's default onboard
streams (about 395 messages/s per vehicle, reference section 9), so decoding is part of the
agents' load, as on a real companion computer serving several vehicles. The agents are the
ones ``companion fly`` runs (``companion.launch.fly.fly`` with the mock outside, neighbours
through the in-process table): arm, take off, fly the formation, land. The figures are the
intervals between one vehicle's setpoints while in formation (PX4's offboard failsafe fires
after COM_OF_LOSS_T = 1 s without one; the target is a max gap under 250 ms) and the share
of its ticks each agent made.
"""

from __future__ import annotations

import asyncio
import os
import subprocess
import sys
import time

import numpy as np

from bench import results
from bench.bench_agent import bench_mission
from companion.launch.fly import FlyOptions, fly

BASE = 32000  # above the tests' port ranges; N <= 200 vehicles use BASE .. BASE + 4 N
FORMATION_S = 8.0


def _mock(n: int, peer: int, starts: np.ndarray, duration: float) -> subprocess.Popen[bytes]:
    cmd = [
        sys.executable, "-m", "sitl_mock.cli", "-n", str(n),
        "--offboard-peer-base", str(peer), "--offboard-bind-base", str(peer + n),
        "--gcs-bind-base", str(peer + 2 * n), "--gcs-peer-port", str(peer + 3 * n),
        "--bind-host", "127.0.0.1", "--duration", str(duration), "--log-level", "WARNING",
        "--param", "MIS_TAKEOFF_ALT=10",
    ]  # fmt: skip
    for s in starts:
        cmd += ["--start", f"{s[0]:.3f},{s[1]:.3f}"]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def run(n: int) -> dict[str, float]:
    mission = bench_mission(n)
    mission = mission.model_copy(update={"duration": FORMATION_S})
    mock = _mock(n, BASE, mission.start_ned(), 120.0 + n)
    try:
        time.sleep(1.5 + n / 100.0)  # the fleet binds its sockets
        opts = FlyOptions(
            connect_base=BASE,
            start_fleet=False,
            swarm="local",
            upload=False,
            duration_s=FORMATION_S,
        )
        cpu0, wall0 = time.process_time(), time.perf_counter()
        report = asyncio.run(fly(mission, opts))
        cpu = (time.process_time() - cpu0) / (time.perf_counter() - wall0)
    finally:
        mock.terminate()
        try:
            mock.wait(timeout=10)
        except subprocess.TimeoutExpired:
            mock.kill()
    outcomes = [f"{r.outcome}: {r.reason}" for r in report.results]
    flew = [t for t in report.setpoint_times.values() if len(t) > 2]
    if len(flew) < n:  # an honest failure: the process could not even bring them up
        reasons = sorted({o.split(": ", 1)[-1].split(":")[0] for o in outcomes})
        print(f"  only {len(flew)} of {n} agents flew a formation; outcomes: {reasons[:5]}")
        return {
            "p50_ms": float("inf"),
            "p999_ms": float("inf"),
            "max_ms": float("inf"),
            "tick_share": 0.0,
            "cpu": cpu,
            "completed": sum(r.outcome == "completed" for r in report.results),
        }
    gaps = np.concatenate([np.diff(np.asarray(t)) for t in flew])
    period = 1.0 / mission.guidance.rate_hz
    share = min(r.ticks / max(1.0, r.formation_time_s / period) for r in report.results if r.ticks)
    return {
        "p50_ms": float(np.median(gaps) * 1e3),
        "p999_ms": float(np.percentile(gaps, 99.9) * 1e3),
        "max_ms": float(gaps.max() * 1e3),
        "tick_share": float(share),
        "cpu": cpu,
        "completed": sum(r.outcome == "completed" for r in report.results),
    }


def main() -> None:
    rec = results.recorder(__name__)
    print(f"{os.cpu_count()} cores; agents in this process, the mock fleet in another")
    print(f"{'agents':>7} {'p50 ms':>7} {'p99.9 ms':>9} {'max gap ms':>11} {'min tick share':>15} "
          f"{'CPU':>5} {'completed':>9}")  # fmt: skip
    for n in (10, 100):
        r = run(n)
        print(
            f"{n:>7} {r['p50_ms']:>7.1f} {r['p999_ms']:>9.1f} {r['max_ms']:>11.1f} "
            f"{r['tick_share']:>15.2f} {r['cpu']:>5.0%} {r['completed']:>9}"
        )
        rec.record(
            f"max_gap_{n}",
            f"max setpoint gap, {n} agents in one process",
            r["max_ms"],
            "ms",
            f"vvf formation at 20 Hz, each agent decoding its vehicle's PX4 onboard streams "
            f"from a {n}-vehicle sitl-mock (another process), neighbours in-process",
            target=("<", 250.0),
            readme=n == 100,
        )


if __name__ == "__main__":
    main()
