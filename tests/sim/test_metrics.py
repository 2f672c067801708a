"""Metrics on hand-made trajectories whose answers are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.mission.schema import Mission
from companion.sim import metrics
from companion.sim.metrics import compute_metrics, formation_metrics, motion_metrics


def mission(**extra) -> Mission:
    base = {
        "name": "m",
        "vehicles": [{"id": 1}, {"id": 2, "start": [5, 0, 0]}],
        "safety": {"collision_radius": 1.0, "warning_radius": 3.0, "min_separation": 1.0},
    }
    base.update(extra)
    return Mission.model_validate(base)


def oscillating_pair(dt: float = 0.05, t_end: float = 20.0):
    """B oscillates along north 0.5..10.5 m from A: closest (0.5 m) at t = 5 and 15 s."""
    t = np.arange(0.0, t_end + dt / 2, dt)
    pos = np.zeros((len(t), 2, 3))
    pos[:, 1, 0] = 5.0 * np.cos(2 * math.pi * (t - 5.0) / 10.0 + math.pi) + 5.5
    vel = np.gradient(pos, t, axis=0)
    return t, pos, vel


def test_min_separation_time_and_collision_events() -> None:
    t, pos, vel = oscillating_pair()
    m = compute_metrics(t, pos, vel, [1, 2], mission())
    assert m["min_separation_m"] == pytest.approx(0.5, abs=1e-9)
    assert m["min_separation_time_s"] == pytest.approx(5.0, abs=1e-9)
    assert m["min_separation_pair"] == "1-2"
    assert m["per_pair"]["1-2"]["min_m"] == pytest.approx(0.5, abs=1e-9)
    # dips below 1 m and below 3 m twice each: two pair-events of each kind
    assert m["collisions"] == 2
    assert m["warning_intrusions"] == 2
    assert m["collision_pairs"] == ["1-2"]
    assert m["duration_s"] == pytest.approx(20.0)
    # first below 1 m: 5 cos(x) + 5.5 < 1 first at the sample after t = 5 - acos(0.9)*10/(2 pi)
    first = 5.0 - math.acos(0.9) * 10 / (2 * math.pi)
    assert m["first_collision_time_s"] == pytest.approx(first, abs=0.01)
    assert m["final_min_separation_m"] == pytest.approx(10.5)


def test_crossing_between_samples_is_caught() -> None:
    """Two fast vehicles swap sides between two samples 1 s apart: at both samples they are
    2 m apart, but their straight paths pass 0.5 m apart at t = 0.5 s."""
    t = np.array([0.0, 1.0, 2.0])
    pos = np.zeros((3, 2, 3))
    pos[:, 0, 0] = [-1.0, 1.0, 3.0]  # vehicle 1 north at 2 m/s
    pos[:, 0, 1] = 0.5
    pos[:, 1, 0] = [1.0, -1.0, -3.0]  # vehicle 2 south at 2 m/s
    m = compute_metrics(t, pos, np.zeros_like(pos), [1, 2], mission())
    assert m["separation_interpolated"] is True
    assert m["min_separation_m"] == pytest.approx(0.5)
    assert m["min_separation_time_s"] == pytest.approx(0.5)
    assert m["collisions"] == 1 and m["warning_intrusions"] == 1
    # enters the 1 m sphere when 4 |t - 0.5| = sqrt(1 - 0.25)
    assert m["first_collision_time_s"] == pytest.approx(0.5 - math.sqrt(0.75) / 4)
    sampled = metrics.separation_metrics(t, pos, [1, 2], 1.0, 3.0, interpolate=False)
    assert sampled["collisions"] == 0  # what sampling alone would have said
    assert sampled["min_separation_m"] == pytest.approx(math.hypot(2.0, 0.5))


def test_pair_inside_at_start_counts_once_and_far_pairs_none() -> None:
    t = np.arange(0, 5.0, 0.1)
    pos = np.zeros((len(t), 3, 3))
    pos[:, 1, 0] = 0.4  # 1 and 2 overlap the whole time
    pos[:, 2, 0] = 50.0
    m = compute_metrics(
        t,
        pos,
        np.zeros_like(pos),
        [7, 3, 9],
        mission(vehicles=[{"id": 7}, {"id": 3, "start": [5, 0, 0]}, {"id": 9, "start": [9, 0, 0]}]),
    )
    assert m["collisions"] == 1
    assert m["collision_pairs"] == ["3-7"]  # smaller id first
    assert set(m["per_pair"]) == {"3-7", "7-9", "3-9"}
    assert m["per_pair"]["7-9"]["min_m"] == pytest.approx(50.0)


def test_tree_path_agrees_with_dense(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(3)
    T, n = 60, 40
    pos = np.cumsum(rng.normal(0, 0.4, (T, n, 3)), axis=0) + rng.uniform(0, 12, (1, n, 3))
    t = np.arange(T) * 0.1
    dense = metrics.separation_metrics(t, pos, range(1, n + 1), 1.0, 3.0, interpolate=False)
    monkeypatch.setattr(metrics, "DENSE_MAX", 2)
    tree = metrics.separation_metrics(t, pos, range(1, n + 1), 1.0, 3.0)
    assert tree["min_separation_m"] == pytest.approx(dense["min_separation_m"])
    assert tree["min_separation_time_s"] == pytest.approx(dense["min_separation_time_s"])
    assert tree["min_separation_pair"] == dense["min_separation_pair"]
    assert tree["collisions"] == dense["collisions"]
    assert tree["warning_intrusions"] == dense["warning_intrusions"]
    assert tree["collision_pairs"] == dense["collision_pairs"]
    np.testing.assert_allclose(tree["separation_series_m"], dense["separation_series_m"])
    # every pair that came within the tracking radius has the dense pair's minimum
    assert tree["per_pair"]
    for key, v in tree["per_pair"].items():
        assert v["min_m"] == pytest.approx(dense["per_pair"][key]["min_m"])
        assert v["time_s"] == pytest.approx(dense["per_pair"][key]["time_s"])
    close = {k for k, v in dense["per_pair"].items() if v["min_m"] < 6.0}
    assert close == set(tree["per_pair"])


def test_formation_convergence_recovery_and_excursion() -> None:
    t = np.round(np.arange(0, 20.0, 0.1), 10)
    err = np.zeros(len(t))
    err[t < 3.0] = 5.0
    err[(t >= 10.0) & (t < 12.0)] = 4.0  # after the change at 10 s
    err[(t >= 15.0) & (t < 16.0)] = 2.0  # a detour
    pos = np.zeros((len(t), 2, 3))
    slots = pos.copy()
    slots[:, 1, 1] = err  # vehicle 2 off its slot by err; vehicle 1 exact
    f = formation_metrics(t, pos, slots, changes=[(10.0, "line")], tolerance_m=1.0)
    assert f["convergence_time_s"] == pytest.approx(3.0)
    # reached the new shape 2 s after the change; settled for good only after the detour
    assert f["manoeuvres"] == [
        {
            "time_s": pytest.approx(10.0),
            "shape": "line",
            "reached_time_s": pytest.approx(2.0),
            "recovery_time_s": pytest.approx(6.0),
        }
    ]
    assert f["recovery_time_s"] == pytest.approx(6.0)
    assert len(f["excursions"]) == 1
    assert f["excursions"][0]["start_s"] == pytest.approx(15.0)
    assert f["excursions"][0]["recovery_s"] == pytest.approx(1.0)
    assert f["excursions"][0]["peak_error_m"] == pytest.approx(2.0)
    rms = math.sqrt((err**2).sum() / (2 * len(t)))
    assert f["formation_error_rms_m"] == pytest.approx(rms)
    assert f["formation_error_max_m"] == pytest.approx(5.0)


def test_formation_never_settling_reports_none_and_mask_excludes() -> None:
    t = np.arange(0, 5.0, 0.1)
    pos = np.zeros((len(t), 2, 3))
    slots = pos.copy()
    slots[:, 0, 0] = 100.0  # vehicle 1 (masked, e.g. the leader) far off
    slots[:, 1, 0] = np.where(t < 4.9, 0.0, 3.0)  # vehicle 2 bad at the last sample
    mask = np.ones((len(t), 2), dtype=bool)
    mask[:, 0] = False
    f = formation_metrics(t, pos, slots, mask=mask, tolerance_m=1.0)
    assert f["convergence_time_s"] is None
    assert f["formation_error_max_m"] == pytest.approx(3.0)


def test_motion_path_energy_arrival() -> None:
    t = np.arange(0, 10.0 + 1e-9, 0.1)
    n = len(t)
    a = 0.5
    pos = np.zeros((n, 2, 3))
    vel = np.zeros((n, 2, 3))
    pos[:, 0, 0] = 2.0 * t  # constant 2 m/s
    vel[:, 0, 0] = 2.0
    pos[:, 1, 1] = 0.5 * a * t**2  # constant acceleration a
    vel[:, 1, 1] = a * t
    goals = np.array([[10.0, 0, 0], [0, 0.5 * a * 6.0**2, 0]])  # reached at 5 s and 6 s
    mm = motion_metrics(t, pos, vel, [1, 2], goals=goals, arrival_radius=1e-6)
    assert mm["path_length_m"]["1"] == pytest.approx(20.0)
    assert mm["path_length_m"]["2"] == pytest.approx(0.5 * a * 100.0, rel=1e-6)
    assert mm["energy_proxy"]["1"] == pytest.approx(0.0, abs=1e-9)
    assert mm["energy_proxy"]["2"] == pytest.approx(a * a * 10.0, rel=1e-6)
    assert mm["arrival_time_s"]["1"] == pytest.approx(5.0)
    assert mm["arrival_time_s"]["2"] == pytest.approx(6.0)
    assert mm["arrival_time_spread_s"] == pytest.approx(1.0)
    assert mm["path_length_to_arrival_m"]["1"] == pytest.approx(10.0)
    assert mm["path_length_to_arrival_m"]["2"] == pytest.approx(9.0, rel=1e-6)
    assert mm["flight_time_s"] == pytest.approx(6.0)


def test_obstacle_and_geofence_violations() -> None:
    m = mission(
        obstacles=[{"type": "cylinder", "center": [10, 0], "radius": 2.0}],
        geofence={"inclusion": [{"circle": {"center": [0, 0], "radius": 15.0}}]},
    )
    t = np.arange(0, 20.0 + 1e-9, 0.1)
    pos = np.zeros((len(t), 2, 3))
    pos[:, 0, 0] = t  # vehicle 1 flies north through the cylinder and out of the fence
    pos[:, 1, 1] = 5.0  # vehicle 2 stays clear, 5 m east of the origin
    out = compute_metrics(t, pos, np.zeros_like(pos), [1, 2], m)
    assert out["obstacle_violations"] == 1
    assert out["obstacle_violation_vehicles"] == [1]
    assert out["min_obstacle_clearance_m"] == pytest.approx(-2.0)
    assert out["min_obstacle_clearance_vehicle"] == 1
    assert out["geofence_violations"] == 1
    assert out["geofence_violation_vehicles"] == [1]
    assert out["min_geofence_margin_m"] == pytest.approx(-5.0)


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"positions": np.zeros((3, 2))}, "positions"),
        ({"velocities": np.zeros((3, 2, 2))}, "velocities"),
        ({"ids": [1]}, "ids"),
        ({"times": np.array([0.0, 0.2, 0.1])}, "increasing"),
    ],
)
def test_bad_arrays_are_named(bad, match) -> None:
    args = {
        "times": np.arange(3) * 0.1,
        "positions": np.zeros((3, 2, 3)),
        "velocities": np.zeros((3, 2, 3)),
        "ids": [1, 2],
    }
    args.update(bad)
    with pytest.raises(ValueError, match=match):
        compute_metrics(args["times"], args["positions"], args["velocities"], args["ids"], None)


def test_a_collision_in_an_early_chunk_keeps_every_pairs_minimum() -> None:
    """A first collision in one chunk of samples must not change which pairs the next chunks
    score (the colliding pairs' indices once replaced the all-pairs index: an IndexError with
    more than one colliding pair, silently wrong per-pair minima with one)."""
    n_t = metrics.CHUNK * 3
    t = np.arange(n_t) * 0.05
    pos = np.zeros((n_t, 4, 3))
    pos[:, 1, 0] = 10.0  # 1-2 far apart, then 3-4 collide early, all drift apart later
    pos[:, 2, 1] = 20.0
    pos[:, 3, 1] = np.where(t < 2.0, 20.3, 60.0)
    pos[:, 0, 1] = np.where(t < 2.0, 0.0, -5.0 + 0.0 * t)
    pos[-1, 0, 0] = 9.0  # the 1-2 pair's closest moment: the last sample, in the last chunk
    out = metrics.separation_metrics(t, pos, [1, 2, 3, 4], 1.0, 3.0)
    assert out["collisions"] == 1 and out["min_separation_m"] == pytest.approx(0.3)
    want = float(np.linalg.norm(pos[:, 0] - pos[:, 1], axis=1).min())
    assert out["per_pair"]["1-2"]["min_m"] == pytest.approx(want, abs=1e-6)
    # two pairs colliding at once in an early chunk: used to raise IndexError
    pos[:, 1, :] = pos[:, 0, :] + np.where(t < 2.0, 0.2, 30.0)[:, None] * np.array([1, 0, 0])
    assert metrics.separation_metrics(t, pos, [1, 2, 3, 4], 1.0, 3.0)["collisions"] == 2
