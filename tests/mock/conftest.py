"""Fixtures for the mock-fleet tests: free UDP port blocks in this suite's range."""

from __future__ import annotations

import pytest

from tests.agent.ports import fleet_block


@pytest.fixture
def port_block():
    """Returns a function n -> base port of a free block for an n-vehicle fleet."""
    return fleet_block


FAST_FLIGHT = {
    "MIS_TAKEOFF_ALT": 2.0,
    "MPC_TKO_SPEED": 3.0,
    "MPC_TKO_RAMP_T": 0.5,
    "COM_SPOOLUP_TIME": 0.2,
    "MPC_Z_VEL_MAX_DN": 3.0,
    "MPC_Z_V_AUTO_DN": 3.0,
    "MPC_LAND_SPEED": 2.5,
    "MPC_LAND_ALT2": 1.0,
    "MPC_XY_CRUISE": 8.0,
    "RTL_RETURN_ALT": 5.0,
    "RTL_DESCEND_ALT": 3.0,
    "COM_DISARM_LAND": 0.5,
}


@pytest.fixture
def fast_flight_params():
    """PX4 parameters that shorten real-time flights (same behaviour, quicker phases)."""
    return dict(FAST_FLIGHT)
