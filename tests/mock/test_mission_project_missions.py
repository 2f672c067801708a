"""Every mission in missions/ converts to items the mock accepts and can fly.

Guards the seam between the mission converter (companion.mission.items) and the mock's
mission server/executor/fence: an item the converter emits but PX4 (and so the mock) would
reject shows up here, not on the field.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from companion.mission.items import all_vehicle_items
from companion.mission.loader import load_mission
from companion.vehicle.mission_transfer import verify
from sitl_mock import mission_server as ms
from sitl_mock.geofence import FenceChecker
from sitl_mock.mission_executor import MissionExecutor

from .test_mission_executor import fly
from .test_mission_server import Wire

MISSIONS = sorted((Path(__file__).resolve().parents[2] / "missions").glob("*.yaml"))


def _first_is_multicopter(path: Path) -> bool:
    m = load_mission(path)
    vid = next(iter(all_vehicle_items(m)))
    return next(v for v in m.vehicles if v.id == vid).airframe == "multicopter"


# fixed-wing missions start in the air and need the vehicle's own launch: flown elsewhere
MC_MISSIONS = [p for p in MISSIONS if _first_is_multicopter(p)]


def test_there_are_project_missions():
    assert len(MISSIONS) >= 3 and len(MC_MISSIONS) >= 2


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.stem)
def test_project_mission_uploads_and_builds(path: Path):
    mission = load_mission(path)
    per_vehicle = all_vehicle_items(mission)
    assert per_vehicle
    for vid, vi in list(per_vehicle.items())[:3]:  # the lists differ only by slot
        w = Wire()
        for mission_type, items in vi.lists().items():
            if items:
                assert w.upload(items, mission_type) == ms.ACCEPTED, (vid, mission_type)
                stored = w.srv.items(mission_type)
                assert verify(items, stored, mission_type) == []  # what PX4 keeps per type
        assert w.srv.has_valid_mission
        home = mission.origin.geo()
        airframe = next(v.airframe for v in mission.vehicles if v.id == vid)
        ex = MissionExecutor(w.srv.items(0), home, {}, airframe)
        ex.start(0.0, np.zeros(3))
        tgt = ex.step(0.0, np.zeros(3), np.zeros(3))
        assert np.all(np.isfinite(tgt.position_ned))
        if vi.fence:
            assert FenceChecker.from_items(w.srv.items(1), home).enabled


@pytest.mark.parametrize("path", MC_MISSIONS, ids=lambda p: p.stem)
def test_first_vehicle_of_project_mission_flies_to_its_end(path: Path):
    """Closed loop (executor + shared dynamics): every item reached in order, up to the end
    or the final unlimited loiter."""
    mission = load_mission(path)
    vid, vi = next(iter(all_vehicle_items(mission).items()))
    vehicle = next(v for v in mission.vehicles if v.id == vid)
    airframe = vehicle.airframe
    start = (vehicle.start[0], vehicle.start[1], -vehicle.start[2])
    ex = MissionExecutor(vi.mission, mission.origin.geo(), {}, airframe)
    f = fly(ex, airframe, t_max=1500.0, start=start, dt=0.2)
    reached = f.reached()
    assert reached == sorted(reached) and len(set(reached)) == len(reached)
    last = vi.mission[-1]
    if last.command == 17:  # LOITER_UNLIM: stays on it
        assert ex.current_seq == last.seq and ex.state == 3
        assert reached == list(range(last.seq))
    else:
        assert ex.state == 5 and reached == list(range(len(vi.mission)))
