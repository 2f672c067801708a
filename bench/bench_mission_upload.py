"""What `companion validate` and `companion upload` cost: validation per mission file, item
conversion, and a whole verified upload (backup + upload + read-back of mission, fence and
rally lists) to the mock fleet over loopback UDP, clean and at 20 % loss each way.

Upload times are wall-clock on this machine; the loss figure is also given as a ratio to the
clean upload, which is what to compare across machines.
"""

from __future__ import annotations

import asyncio
import os
import platform
import statistics
import time
from pathlib import Path

from bench import results
from companion.mission import all_vehicle_items, check_file, load_mission
from companion.mission.upload import upload_mission
from sitl_mock.faults import FaultConfig
from sitl_mock.testing import running_fleet

MISSIONS = Path(__file__).resolve().parents[1] / "missions"
BASE_PORT = 31700  # bench ports: 31000-31999, outside the tests' 20000-29999


def _median(fn, n: int = 5) -> float:
    runs = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


async def _upload(loss: float, seed: int, step: float = 0.6) -> tuple[float, bool, int]:
    m = load_mission(MISSIONS / "demo.yaml")
    n_items = sum(
        len(v.mission) + len(v.fence) + len(v.rally) for v in all_vehicle_items(m).values()
    )
    faults = FaultConfig(loss=loss) if loss else None
    async with running_fleet(3, base_port=BASE_PORT, faults=faults, seed=seed):
        conns = {vid: f"udpin://127.0.0.1:{BASE_PORT + i}" for i, vid in enumerate(m.ids)}
        t0 = time.perf_counter()
        res = await upload_mission(m, conns, heartbeat_timeout_s=8, step_timeout_s=step)
        return time.perf_counter() - t0, all(r.ok for r in res), n_items


def main() -> None:
    rec = results.recorder(__name__)
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}"
    )
    print(f"{'step':44} {'time':>10} {'note':>28}")
    for name in ("demo.yaml", "show_transition.yaml", "fixedwing_canyon.yaml"):
        path = MISSIONS / name
        if not path.exists():
            continue
        t = _median(lambda p=path: check_file(p))
        m = load_mission(path)
        print(f"{'validate ' + name:44} {t * 1e3:8.1f} ms {len(m.vehicles):>18} vehicles")
    m = load_mission(MISSIONS / "demo.yaml")
    t = _median(lambda: all_vehicle_items(m), 20)
    print(f"{'convert demo.yaml to items (3 vehicles)':44} {t * 1e3:8.2f} ms")
    clean = [asyncio.run(_upload(0.0, s)) for s in range(3)]
    t_clean = statistics.median(c[0] for c in clean)
    n = clean[0][2]
    ok = all(c[1] for c in clean)
    rec.record(
        "upload_clean",
        "verified upload of demo.yaml to 3 vehicles, no loss",
        t_clean if ok else float("inf"),
        "s",
        "real UDP to the mock fleet",
        target=("<", 2.0),
    )
    print(
        f"{'upload+verify demo, 3 vehicles, no loss':44} {t_clean * 1e3:8.0f} ms "
        f"{f'{n} items, verified={ok}':>28}"
    )
    for step in (0.6, 0.25):
        t_lossy, ok_lossy, _ = asyncio.run(_upload(0.2, 7, step))
        label = f"upload+verify demo, 20 % loss, step {step:g} s"
        note = f"x{t_lossy / t_clean:.0f} of clean, verified={ok_lossy}"
        print(f"{label:44} {t_lossy * 1e3:8.0f} ms {note:>28}")
        rec.record(
            f"upload_lossy_step_{step:g}",
            "verified upload of demo.yaml to 3 vehicles, 20 % loss",
            t_lossy if ok_lossy else float("inf"),
            "s",
            f"real UDP to the mock fleet, 20 % loss each way, retry step {step:g} s",
            target=("<", 30.0),
        )


if __name__ == "__main__":
    main()
