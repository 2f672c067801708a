"""The lockstep loop: determinism, stalls, limits, fence, mixed airframes, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from companion.mission.loader import MissionError
from companion.sim import SimResult, simulate
from companion.sim.testing import SlotTracker

from .conftest import write


def test_same_seed_same_numbers_and_seed_matters(swap_yaml) -> None:
    a = simulate(swap_yaml, seed=4, pos_noise_std=0.3)
    b = simulate(swap_yaml, seed=4, pos_noise_std=0.3)
    c = simulate(swap_yaml, seed=5, pos_noise_std=0.3)
    assert isinstance(a, SimResult)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.commands, b.commands)
    assert a.metrics["min_separation_m"] == b.metrics["min_separation_m"]
    assert a.metrics["formation_error_rms_m"] == b.metrics["formation_error_rms_m"]
    assert not np.array_equal(a.positions, c.positions)


def test_result_shapes_and_api(swap_yaml) -> None:
    r = simulate(swap_yaml, duration=5.0)
    T = len(r.times)
    assert r.times[0] == 0.0 and r.times[-1] == pytest.approx(5.0)
    assert r.positions.shape == r.velocities.shape == r.commands.shape == (T, 3, 3)
    assert list(r.ids) == [1, 2, 3]
    assert r.metrics["duration_s"] == pytest.approx(5.0)
    assert set(r.metrics["per_pair"]) == {"1-2", "1-3", "2-3"}
    # the minimum is that of the recorded positions, refined between samples: no larger than
    # the sampled minimum, smaller by at most one step of relative motion, and next to it
    rel = r.positions[:, 0] - r.positions[:, 1]
    d = np.linalg.norm(rel, axis=1)
    step = np.linalg.norm(np.diff(rel, axis=0), axis=1).max()
    pair = r.metrics["per_pair"]["1-2"]
    assert d.min() - step <= pair["min_m"] <= d.min() + 1e-12
    assert abs(pair["time_s"] - r.times[np.argmin(d)]) <= r.dt + 1e-9


def test_head_on_swap_collides_without_avoidance(swap_yaml) -> None:
    r = simulate(swap_yaml, avoidance=False, safety_filter=False)
    assert r.avoidance is False
    assert r.metrics["collisions"] >= 1
    assert r.metrics["collision_pairs"] == ["1-2"]
    # and the formation is reached in the end: slots hold, error small
    assert r.metrics["formation_error_final_m"] < 0.1


STALL = """
name: stall
vehicles:
  - {id: 1, start: [0, 0, 10], stalled_at: 2.0}
  - {id: 2, start: [0, 20, 10]}
formation:
  leader: virtual
  shape: custom
  offsets: {1: [30, 0, 0], 2: [30, 20, 0]}
route: {start: [0, 0, 10]}
guidance: {law: sim_slot, rate_hz: 20}
duration: 12
"""


def test_stalled_vehicle_stops_and_no_longer_counts(tmp_path) -> None:
    r = simulate(write(tmp_path, STALL))
    k = int(np.searchsorted(r.times, 6.0))
    # after the stall the command is zero and the drone has come to rest and stays put
    assert np.all(r.commands[r.times >= 2.0, 0] == 0.0)
    assert np.linalg.norm(r.velocities[k:, 0], axis=1).max() < 1e-3
    assert np.ptp(r.positions[k:, 0, 0]) < 1e-3
    assert r.positions[-1, 0, 0] < 25.0  # it never reached its slot 30 m north
    assert r.positions[-1, 1, 0] == pytest.approx(30.0, abs=0.5)  # the other did
    assert not r.formation_mask[-1, 0] and r.formation_mask[-1, 1]
    assert r.metrics["formation_error_final_m"] < 0.5  # the stalled one is excluded


LIMITS = """
name: limits
vehicles:
  - {id: 1, start: [0, 0, 10]}
formation:
  leader: virtual
  shape: custom
  offsets: {1: [200, 0, 30]}
route: {start: [0, 0, 10]}
guidance: {law: sim_slot, rate_hz: 20}
safety: {max_speed_xy: 3.0, max_speed_up: 1.0}
geofence:
  inclusion: [{circle: {center: [0, 0], radius: 40}}]
  max_alt: 25
duration: 40
"""


def test_speed_caps_and_fence_clip(tmp_path) -> None:
    r = simulate(write(tmp_path, LIMITS), safety_filter=False)
    h = np.hypot(r.commands[:, 0, 0], r.commands[:, 0, 1])
    assert h.max() <= 3.0 + 1e-9
    assert (-r.commands[:, 0, 2]).max() <= 1.0 + 1e-9
    # the slot is far outside the fence: the vehicle is held inside it, and below max_alt
    assert np.linalg.norm(r.positions[:, 0, :2], axis=1).max() < 40.5
    assert (-r.positions[:, 0, 2]).max() < 25.5
    assert r.positions[-1, 0, 0] > 35.0  # it did go as far as the fence lets it
    assert r.metrics["geofence_violations"] == 0
    assert r.metrics["fence_clipped_samples"] > 0


MIXED = """
name: mixed
vehicles:
  - {id: 1, airframe: fixed_wing, start: [0, 0, 100], start_speed: 20}
  - {id: 2, start: [0, 50, 10]}
formation:
  leader: virtual
  shape: custom
  offsets: {1: [0, 0, 90], 2: [0, 50, 0]}
route:
  start: [0, 0, 10]
  speed: 5
  waypoints: [{pos: [500, 0, 10]}]
dynamics:
  fixed_wing: {v_min: 15.0, v_max: 25.0}
guidance: {law: sim_slot, rate_hz: 10}
duration: 20
"""


def test_mixed_airframes_each_use_their_model(tmp_path) -> None:
    r = simulate(write(tmp_path, MIXED))
    fw = np.linalg.norm(r.velocities[:, 0], axis=1)
    assert fw.min() >= 15.0 - 1e-6 and fw.max() <= 25.0 + 1e-6  # mission's overrides
    mc = np.linalg.norm(r.velocities[:, 1], axis=1)
    assert mc[0] == 0.0 and mc.max() < 12.5  # multicopter from rest, PX4 default cap
    assert r.positions[-1, 1, 0] > 50.0  # followed the virtual leader north


def test_formation_change_is_logged_and_measured(tmp_path) -> None:
    text = STALL.replace(", stalled_at: 2.0", "").replace(
        "  offsets: {1: [30, 0, 0], 2: [30, 20, 0]}",
        "  offsets: {1: [30, 0, 0], 2: [30, 20, 0]}\n"
        "  changes: [{at_time: 6.0, offsets: {1: [0, 0, 0], 2: [0, 20, 0]}}]",
    )
    r = simulate(write(tmp_path, text), duration=20)
    assert [round(c[0], 6) for c in r.changes] == [6.0]
    man = r.metrics["manoeuvres"]
    assert len(man) == 1 and man[0]["time_s"] == pytest.approx(6.0)
    assert man[0]["recovery_time_s"] is not None and 0 < man[0]["recovery_time_s"] < 14


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"law": "no_such_law"}, "guidance.law"),
        ({"params": {"bogus": 1}}, "guidance.params"),
        ({"duration": -1.0}, "duration"),
        ({"dt": 0.0}, "dt"),
    ],
)
def test_bad_options_rejected_before_running(swap_yaml, kwargs, field) -> None:
    with pytest.raises(MissionError) as exc:
        simulate(swap_yaml, **kwargs)
    assert str(swap_yaml) == exc.value.path
    assert any(field in p for p in exc.value.problems), exc.value.problems


def test_vehicle_inside_obstacle_rejected(tmp_path) -> None:
    text = STALL + "obstacles: [{type: sphere, center: [0, 20, 10], radius: 3}]\n"
    with pytest.raises(MissionError) as exc:
        simulate(write(tmp_path, text))
    (problem,) = exc.value.problems
    # file:line field: reason, the line being vehicle 2's entry in the file
    assert problem.startswith(f"{tmp_path / 'm.yaml'}:5 vehicles[1].start:"), problem
    assert "inside obstacles[0] (sphere)" in problem


def test_unknown_dynamics_parameter_rejected(tmp_path) -> None:
    text = MIXED.replace("v_min: 15.0", "v_minimum: 15.0")
    with pytest.raises(MissionError) as exc:
        simulate(write(tmp_path, text))
    assert any("dynamics.fixed_wing" in p and "v_minimum" in p for p in exc.value.problems)


def test_law_diagnostics_recorded_on_request(swap_yaml) -> None:
    plain = simulate(swap_yaml, duration=3.0, safety_filter=False)
    assert plain.info == {}
    r = simulate(swap_yaml, duration=3.0, record_info=True, safety_filter=False)
    avoiding = r.info["avoiding"]
    assert avoiding.shape == (len(r.times), 3)
    # 1 and 2 pass within the test law's 3 m radius; 3 is never near anyone
    assert avoiding[:, :2].any() and not avoiding[:, 2].any()


class OwnLeaderLaw(SlotTracker):
    """Flies its own virtual leader at 1 m/s north and reports it, as IAPF does."""

    name = "own_leader"

    def compute(self, state, who=None):
        out = super().compute(state, who)
        leader = np.array([min(state.t * 1.0, 10.0), 0.0, -10.0])
        out.leader_pos = leader
        out.slots = leader[None, :] + state.slot_offset * np.array([1, 1, -1])
        return out


OWN = """
name: own
vehicles:
  - {id: 1, start: [0, 0, 10]}
formation: {leader: virtual, shape: custom, offsets: {1: [0, 0, 0]}}
route:
  start: [0, 0, 10]
  speed: 10
  waypoints: [{pos: [10, 0, 10], acceptance_radius: 0.5}]
guidance: {law: own_leader, rate_hz: 10}
duration: 20
"""


def test_law_flying_its_own_leader_sets_route_time_and_slots(tmp_path, monkeypatch) -> None:
    from companion.guidance import LAW_REGISTRY

    monkeypatch.setitem(LAW_REGISTRY, "own_leader", f"{__name__}:OwnLeaderLaw")
    r = simulate(write(tmp_path, OWN))
    # the runtime's reference (10 m/s) is done after ~1 s; the law's own leader after 9.5 s
    assert r.metrics["flight_time_s"] == pytest.approx(9.5, abs=0.11)
    # the recorded slots are the law's, not the runtime's
    k = int(np.searchsorted(r.times, 5.0))
    assert r.slot_positions[k, 0, 0] == pytest.approx(5.0)


def test_large_fleet_uses_the_tree_metrics_and_ids_beyond_mavlink(tmp_path) -> None:
    """300 vehicles (ids past MAVLink's 254: fine offline) on a 2 m grid for 2 s."""
    from companion.mission.schema import Mission, Vehicle
    from companion.sim import metrics

    n, cols = 300, 20
    base = {k: f.default for k, f in Vehicle.model_fields.items() if k != "id"}
    vehicles = [
        Vehicle.model_construct(
            **{**base, "id": i + 1, "start": (2.0 * (i // cols), 2.0 * (i % cols), 20.0)}
        )
        for i in range(n)
    ]
    m = Mission.model_validate(
        {
            "name": "big",
            "vehicles": vehicles,
            "formation": {"leader": "virtual", "shape": "grid", "spacing": 1.0},
            "guidance": {"law": "sim_slot", "rate_hz": 10},
            "safety": {"collision_radius": 0.5, "warning_radius": 1.5, "min_separation": 1.0},
        }
    )
    # slots 1 m apart, starts 2 m apart: the test law's pull packs them, its push spreads them
    r = simulate(m, duration=2.0, params={"kp": 1.0})
    assert n > metrics.DENSE_MAX and r.positions.shape == (21, n, 3)
    md = r.metrics
    assert md["separation_interpolated"] is False and md["per_pair_radius_m"] == 3.0
    # the fleet-wide minimum per sample is exact: check it against brute force at the end
    last = r.positions[-1]
    d = np.linalg.norm(last[:, None] - last[None], axis=2)
    np.fill_diagonal(d, np.inf)
    assert md["final_min_separation_m"] == pytest.approx(d.min())
    assert md["min_separation_m"] <= d.min()
    assert all(int(a) <= n and int(b) <= n for a, b in (k.split("-") for k in md["per_pair"]))


class SeededParams(SlotTracker.Params):  # type: ignore[misc, valid-type]
    seed: int = 0


class SeededLaw(SlotTracker):
    name = "seeded"
    Params = SeededParams


def test_explicit_seed_reaches_a_law_with_a_seed_parameter(swap_yaml, monkeypatch) -> None:
    from companion.guidance import LAW_REGISTRY

    monkeypatch.setitem(LAW_REGISTRY, "seeded", f"{__name__}:SeededLaw")
    assert simulate(swap_yaml, law="seeded", duration=1, seed=7).law_object.params.seed == 7
    assert simulate(swap_yaml, law="seeded", duration=1).law_object.params.seed == 0
    fixed = simulate(swap_yaml, law="seeded", duration=1, seed=7, params={"seed": 2})
    assert fixed.law_object.params.seed == 2  # the caller's own choice wins


class BrokenLaw(SlotTracker):
    """Fails 1 s into the run, like a law hitting a bug mid-flight."""

    name = "broken"

    def compute(self, state, who=None):
        if state.t >= 1.0:
            raise ZeroDivisionError("boom")
        return super().compute(state, who)


def test_a_law_failing_mid_run_is_reported_with_its_time(swap_yaml, monkeypatch) -> None:
    from companion.guidance import LAW_REGISTRY
    from companion.sim import SimulationError

    monkeypatch.setitem(LAW_REGISTRY, "broken", f"{__name__}:BrokenLaw")
    with pytest.raises(SimulationError, match=r"law 'broken' failed at t = 1\.000 s.*boom"):
        simulate(swap_yaml, law="broken")
