"""The mock's airframe and environment faults: wind the velocity loop must learn, and a
mid-air stall (the vehicle hovers where it is, deaf to commands, still talking)."""

from __future__ import annotations

import math

import pytest

from companion.dialect import mavlink as M
from sitl_mock.faults import FaultConfig, FaultConfigError
from sitl_mock.modes import FlightMode
from sitl_mock.testing import VehicleHarness
from tests.mock.test_vehicle_core import _velocity_setpoint, arm_and_takeoff, stream_until


def _offboard(h: VehicleHarness, vn: float) -> None:
    h.send(_velocity_setpoint(h, vn, 0.0, 0.0))
    acks = h.command(M.MAV_CMD_DO_SET_MODE, 129, 6, 0)
    assert acks[-1].result == M.MAV_RESULT_ACCEPTED and h.v.mode == FlightMode.OFFBOARD


def test_steady_wind_drifts_the_vehicle_then_its_loop_learns_it():
    h = VehicleHarness()
    arm_and_takeoff(h)
    _offboard(h, 0.0)
    h.v.state.wind = (0.0, 3.0, 0.0)  # a 3 m/s wind from the west comes up
    stream_until(h, 1.0, lambda: _velocity_setpoint(h, 0.0, 0.0, 0.0))
    drift = h.v.velocity_ned[1]
    # blown east before the loop has learnt the wind, by about tau / drag_tau of it (the
    # loop fights the push), never at the wind's own speed
    m = h.v.model
    assert 0.5 * 3.0 * m.tau / m.drag_tau < drift < 1.5 * 3.0 * m.tau / m.drag_tau
    stream_until(h, 25.0, lambda: _velocity_setpoint(h, 0.0, 0.0, 0.0))
    assert abs(h.v.velocity_ned[1]) < 0.05  # learnt: holds over ground again
    assert h.v.state.wind_est[1] == pytest.approx(3.0, abs=0.1)


def test_stalled_vehicle_hovers_deaf_to_setpoints_and_keeps_reporting():
    h = VehicleHarness()
    arm_and_takeoff(h)
    _offboard(h, 2.0)
    stream_until(h, 3.0, lambda: _velocity_setpoint(h, 2.0, 0.0, 0.0))
    assert h.v.velocity_ned[0] == pytest.approx(2.0, abs=0.1)
    h.v.state.stall_at = h.now
    stream_until(h, 3.0, lambda: _velocity_setpoint(h, 2.0, 0.0, -1.0))  # brakes to a hover
    here = h.v.position_ned
    t0 = h.now
    stream_until(h, 5.0, lambda: _velocity_setpoint(h, 2.0, 0.0, -1.0))
    assert math.dist(h.v.position_ned, here) < 0.05  # told 2 m/s north and up: goes nowhere
    assert math.hypot(*h.v.velocity_ned) < 0.05
    h.v.state.wind = (2.0, 0.0, 0.0)  # a gust front: pushed off, it comes back to its point
    stream_until(h, 2.0, lambda: _velocity_setpoint(h, 2.0, 0.0, -1.0))
    assert math.dist(h.v.position_ned, here) > 0.05
    stream_until(h, 20.0, lambda: _velocity_setpoint(h, 2.0, 0.0, -1.0))
    assert math.dist(h.v.position_ned, here) < 0.05
    assert h.v.armed and h.v.in_air  # still flying, in its mode, not failed safe
    assert h.v.mode == FlightMode.OFFBOARD
    assert h.messages("LOCAL_POSITION_NED", since=t0)  # still talking


def test_fault_config_checks_wind_and_stall():
    with pytest.raises(FaultConfigError, match="wind"):
        FaultConfig(wind=(float("nan"), 0.0))
    with pytest.raises(FaultConfigError, match="stall_at"):
        FaultConfig(stall_at=-1.0)
    assert FaultConfig(wind=(2.0, -1.0), stall_at=30.0).stall_at == 30.0
