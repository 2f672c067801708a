"""The issue's six faulty flights of missions/demo.yaml, on the real agent stack in lockstep.

Each row of issue 18's table (``sitl-mock`` fault flags + ``companion fly``) becomes a seeded
lockstep flight: the unchanged agents, swarm bus and failsafes against mock vehicles, faults on
every vehicle's link (``LinkFaults``), the safety filter on. With the filter, every flight
must finish with no collision and no pair closer than keep_out, and the vehicle whose
telemetry froze for 3 s must rejoin, not end in a failsafe.

The suite flies the two that used to fail (200 ms latency: a collision; the frozen vehicle:
never rejoined) and the worst link; ``FAULT_FLIGHTS=all`` (``make faults``) flies all six.
"""

from __future__ import annotations

import os
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest

from companion.launch.lockstep import LinkFaults, fly_lockstep
from companion.mission.loader import load_mission

DEMO = Path(__file__).resolve().parents[2] / "missions" / "demo.yaml"
ALL = os.environ.get("FAULT_FLIGHTS", "") == "all"

# name: (faults per vehicle id -> LinkFaults kwargs, GPS noise m, in the suite)
FLIGHTS = {
    "none": (lambda vid: {}, 0.0, False),
    "loss_20": (lambda vid: {"loss": 0.2}, 0.0, False),
    "latency_200_jitter_50": (lambda vid: {"latency_s": 0.2, "jitter_s": 0.05}, 0.0, True),
    "loss_10_latency_100_gps_0.5": (lambda vid: {"loss": 0.1, "latency_s": 0.1}, 0.5, False),
    "telemetry_frozen_3s_at_35s": (
        lambda vid: {"freeze": (35.0, 38.0)} if vid == 2 else {},
        0.0,
        True,
    ),
    "loss_30_latency_300_jitter_100": (
        lambda vid: {"loss": 0.3, "latency_s": 0.3, "jitter_s": 0.1},
        0.0,
        True,
    ),
}


def _min_separation(positions: np.ndarray) -> float:
    n = positions.shape[1]
    return min(
        float(np.linalg.norm(positions[:, i] - positions[:, j], axis=1).min())
        for i, j in combinations(range(n), 2)
    )


@pytest.mark.parametrize("name", [n for n, (_, _, short) in FLIGHTS.items() if ALL or short])
async def test_faulty_flight_completes_apart(name: str) -> None:
    mission = load_mission(DEMO)
    faults_of, gps, _ = FLIGHTS[name]
    faults = {
        vid: LinkFaults(seed=100 + vid, **faults_of(vid)) for vid in mission.ids if faults_of(vid)
    }
    r = await fly_lockstep(
        mission, max_time_s=150.0, link_faults=faults, gps_noise_m=gps, safety_filter=True
    )
    outcomes = {x.vehicle_id: (x.outcome, x.reason) for x in r.results}
    assert not r.unfinished, (name, r.unfinished)
    assert all(o == "completed" for o, _ in outcomes.values()), (name, outcomes)
    # positions are the mocks' true ones: no collision, nobody inside keep_out
    keep_out = mission.safety.warning_radius
    sep = _min_separation(r.positions)
    assert sep >= keep_out, (name, sep, keep_out)
    if name.startswith("telemetry_frozen"):
        frozen = next(x for x in r.results if x.vehicle_id == 2)
        assert frozen.fault_holds >= 1 and frozen.rejoins == frozen.fault_holds, frozen
