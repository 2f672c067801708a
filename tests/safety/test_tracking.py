"""TrackingMonitor: a vehicle deaf to its setpoints is told apart from one that is slow."""

from __future__ import annotations

import numpy as np

from companion.safety.tracking import TrackingMonitor

DT = 0.05


def _run(m: TrackingMonitor, seconds: float, cmd, vel_of_t, t0: float = 0.0) -> list[float]:
    """Feed ``seconds`` of ticks; the times at which the state flipped."""
    flips = []
    for k in range(int(round(seconds / DT))):
        t = t0 + k * DT
        if m.update(t, np.asarray(cmd, float), np.asarray(vel_of_t(t), float)):
            flips.append(round(t, 2))
    return flips


def test_a_deaf_vehicle_is_flagged_after_for_s_and_cleared_when_it_follows_again():
    m = TrackingMonitor()
    assert _run(m, 2.9, [3.0, 0.0, 0.0], lambda t: [0.0, 0.0, 0.0]) == []
    assert m.tracking  # 2.9 s is not yet 3 s
    m = TrackingMonitor()
    flips = _run(m, 5.0, [3.0, 0.0, 0.0], lambda t: [0.1 * np.sin(t), 0.0, 0.0])
    assert flips == [3.0] and not m.tracking
    # it follows again: flagged back after for_s of a match
    flips = _run(m, 5.0, [3.0, 0.0, 0.0], lambda t: [2.8, 0.0, 0.0], t0=5.0)
    assert flips == [8.0] and m.tracking


def test_a_vehicle_chasing_a_swinging_command_is_not_flagged():
    """apf under latency: the command reverses every second; the vehicle lags but moves."""
    m = TrackingMonitor()

    def vel(t):
        return [2.5 * np.sin(np.pi * (t - 0.4)), 0.0, 0.0]

    flips = []
    for k in range(400):
        t = k * DT
        cmd = [4.0 * np.sign(np.sin(np.pi * t)) or 4.0, 0.0, 0.0]
        if m.update(t, np.array(cmd), np.array(vel(t))):
            flips.append(t)
    assert flips == [] and m.tracking


def test_speed_capped_below_the_command_and_small_errors_are_not_flagged():
    m = TrackingMonitor()
    assert _run(m, 10.0, [8.0, 0.0, 0.0], lambda t: [5.0, 0.0, 0.0]) == []  # PX4's cap
    assert _run(m, 10.0, [1.5, 0.0, 0.0], lambda t: [0.0, 0.0, 0.0]) == []  # under tolerance
    assert m.tracking


def test_nan_never_flips_and_restarts_the_count():
    m = TrackingMonitor()
    _run(m, 2.5, [3.0, 0.0, 0.0], lambda t: [0.0, 0.0, 0.0])
    assert not m.update(2.5, np.array([np.nan, 0, 0]), np.zeros(3))
    assert _run(m, 2.9, [3.0, 0.0, 0.0], lambda t: [0.0, 0.0, 0.0], t0=2.55) == []
    assert m.tracking
