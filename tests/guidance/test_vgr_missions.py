"""The paper's three VGR experiments flown closed-loop: the qualitative claims, our numbers.

Flown at 10 Hz control (the missions say 20 Hz) to keep the suite quick; the margins below
hold at both rates.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from companion.mission.loader import load_mission
from companion.sim import simulate
from companion.sim.engine import SimResult

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
DT = 0.1


def run(name: str, **kw) -> SimResult:
    return simulate(MISSIONS / f"{name}.yaml", dt=DT, **kw, safety_filter=False)


def wingman_error(r: SimResult) -> np.ndarray:
    """(T, N-1) distance of each wingman to the slot the law is steering it to."""
    return np.linalg.norm(r.positions - r.slot_positions, axis=2)[:, 1:]


@pytest.mark.parametrize("name", ["vgr_line_abreast", "vgr_canyon", "vgr_collision"])
def test_missions_load_with_reference_claims(name):
    m = load_mission(MISSIONS / f"{name}.yaml")
    assert m.guidance.law == "vgr"
    assert m.reference is not None and m.reference.paper == "virtual-guidance-route.txt"
    assert m.reference.claims
    assert all(v.airframe == "fixed_wing" for v in m.vehicles)


def test_line_abreast_joins_and_holds_through_the_turn():
    r = run("vgr_line_abreast")
    m = r.metrics
    assert m["collisions"] == 0
    assert m["min_separation_m"] >= 150.0  # never inside the paper's safety distance
    e = wingman_error(r)
    t = r.times
    lead_track = np.degrees(np.arctan2(r.velocities[:, 0, 1], r.velocities[:, 0, 0]))
    straight = (t > 80.0) & (np.abs(lead_track) < 0.5) & (t < 115.0)
    mid_turn = (lead_track > 20.0) & (lead_track < 70.0)
    assert straight.sum() > 100 and mid_turn.sum() > 100
    assert e[straight].max() < 5.0  # joined from km away, holding the 300 m line
    assert np.sqrt((e[mid_turn] ** 2).mean()) < 5.0  # the coordinated turn at 170 m/s
    assert e[mid_turn].max() < 12.0
    assert e[-100:].max() < 5.0  # settled again after the turn


def test_collision_manoeuvre_violates_threshold_only_without_avoidance():
    without = run("vgr_collision", avoidance=False, duration=60.0).metrics
    with_ca = run("vgr_collision", avoidance=True, duration=60.0).metrics
    assert without["min_separation_m"] < 150.0  # the paper: ~110 m, threshold violated
    assert with_ca["min_separation_m"] >= 150.0  # the paper: ~165 m, kept safe
    assert with_ca["min_separation_m"] > without["min_separation_m"] + 50.0
    assert with_ca["collisions"] == 0
    assert with_ca["min_separation_pair"] == "2-4"  # the swapping pair is the close one


def test_canyon_morphs_to_line_astern_and_reforms():
    r = run("vgr_canyon")
    m = r.metrics
    assert m["obstacle_violations"] == 0
    assert m["collisions"] == 0 and m["min_separation_m"] >= 150.0
    lead = r.positions[:, 0, :2]
    inside = (lead[:, 0] > 15300.0) & (lead[:, 0] < 19700.0)
    assert inside.sum() > 100
    # line-astern in the canyon: everybody in the 400 m gap, strung out along the track
    east = r.positions[inside][:, :, 1]
    north_rel = r.positions[inside][:, :, 0] - lead[inside][:, None, 0]
    assert np.abs(east).max() < 200.0
    assert (north_rel.max(axis=1) - north_rel.min(axis=1)).min() > 600.0
    # re-formed: back on the line-abreast slots at the end
    assert m["formation_error_final_m"] < 5.0
    spread = r.positions[-1, :, 1] - r.positions[-1, 0, 1]
    assert np.sort(spread) == pytest.approx([-300.0, 0.0, 300.0, 600.0], abs=5.0)


def test_canyon_without_avoidance_hits_the_walls():
    m = run("vgr_canyon", avoidance=False, duration=110.0).metrics
    assert m["obstacle_violations"] > 0


def test_small_plane_line_abreast_with_rescaled_parameters():
    """The same join at 17 m/s and 30 m spacing with ``params_for_speed``: it still holds."""
    from companion.guidance.vgr import params_for_speed

    f = 0.1
    m = load_mission(MISSIONS / "vgr_line_abreast.yaml").model_copy(deep=True)
    for v in m.vehicles:
        v.start = (v.start[0] * f, v.start[1] * f, 100.0 + (v.start[2] - 3000.0) * f)
        v.start_speed = 17.0
    m.formation.spacing = 30.0
    for w in m.route.waypoints[:1]:
        w.pos = (w.pos[0] * f, w.pos[1] * f, 100.0)
    m.route.waypoints = m.route.waypoints[:1]
    m.guidance.params = params_for_speed(17.0, leader_speed=17.0)
    m.dynamics = {"fixed_wing": {"v_min": 11.0, "v_max": 26.0, "psi_dot_max": 0.17453}}
    m.safety.collision_radius, m.safety.warning_radius, m.safety.min_separation = 2.0, 15.0, 25.0
    m.takeoff_altitude = 100.0
    r = simulate(m, dt=DT, duration=110.0, safety_filter=False)
    assert r.metrics["collisions"] == 0 and r.metrics["min_separation_m"] >= 15.0
    assert wingman_error(r)[-100:].max() < 1.0
