"""PX4's return altitude (reference 10) and the auto-land speed, as the mock flies them."""

from __future__ import annotations

import math

import pytest

from companion.dialect import mavlink as M
from companion.vehicle.mission_item import MissionItem
from sitl_mock.params import ParamStore
from sitl_mock.rtl import land_speed, return_altitude
from sitl_mock.testing import VehicleHarness
from tests.mock.test_mission_vehicle_flight import at, upload

pytestmark = pytest.mark.px4("§10")
NAN = float("nan")
P = ParamStore({})  # PX4 defaults: RTL_RETURN_ALT 60, RTL_MIN_DIST 10, cone 45, NAV_ACC_RAD 2


@pytest.mark.parametrize(
    ("dist", "alt", "want"),
    [
        (28.0, 6.0, 60.0),  # outside RTL_MIN_DIST: RTL_RETURN_ALT
        (28.0, 70.0, 70.0),  # never below the current altitude
        (6.0, 1.0, 6.0),  # on the 45 degree cone: dist / tan(45)
        (3.0, 1.0, 4.0),  # cone 3 m, but never below 2 * NAV_ACC_RAD outside it
        (1.0, 0.5, 2.0),  # within NAV_ACC_RAD: 2 * dist
        (1.0, 3.0, 3.0),  # ... but not below where it is
    ],
)
def test_return_altitude_follows_px4s_rule(dist, alt, want) -> None:
    assert return_altitude(dist, alt, P) == pytest.approx(want)


def test_land_speed_is_linear_between_the_land_altitudes() -> None:
    assert land_speed(20.0, P) == pytest.approx(1.5)  # MPC_Z_V_AUTO_DN above MPC_LAND_ALT1
    assert land_speed(7.5, P) == pytest.approx((1.5 + 0.7) / 2)
    assert land_speed(2.0, P) == pytest.approx(0.7)  # MPC_LAND_SPEED below MPC_LAND_ALT2


def _rtl_item_landing(h: VehicleHarness, north: float, alt: float) -> tuple[float, float]:
    """Fly takeoff -> waypoint ``north`` m away at ``alt`` -> RTL item; (seconds from the RTL
    item to the ground, highest altitude)."""
    items = [
        MissionItem(0, 6, 22, 1, 1, 0, 0, 0, NAN, *at(h, 0, 0), alt),
        MissionItem(1, 6, 16, 0, 1, 0.0, 0.0, 0, NAN, *at(h, north, 0), alt),
        MissionItem(2, 2, 20, 0, 1, 0, 0, 0, 0),
    ]
    assert upload(h, items) == M.MAV_MISSION_ACCEPTED
    assert h.command(M.MAV_CMD_MISSION_START, 0, 2)[-1].result == M.MAV_RESULT_ACCEPTED
    start: list[float] = []
    peak = 0.0

    def landed() -> bool:
        nonlocal peak
        peak = max(peak, h.v.altitude)
        ex = h.v.mission_executor
        if not start and ex is not None and ex.current_seq == 2:
            start.append(h.now)
        return bool(start) and h.v.landed

    assert h.advance(120.0, until=landed)
    return h.now - start[0], peak


@pytest.mark.px4(
    "§10",
    differs="RTL item 28 m from home at 6 m: PX4 was on the ground ~56 s later, the mock "
    "takes ~70 s (it climbs to RTL_RETURN_ALT 60 m at MPC_Z_V_AUTO_UP and comes down at "
    "MPC_Z_V_AUTO_DN/MPC_LAND_SPEED, which cannot take less than ~58 s: PX4 must have "
    "returned lower or descended faster; needs PX4's altitude trace of that return)",
)
def test_rtl_item_28m_out_returns_at_rtl_return_alt_and_lands() -> None:
    """Reference 10's sortie: RTL item 28 m from home at 6 m. The mock climbs to 60 m, comes
    back and lands in ~70 s; PX4 was on the ground after ~56 s (docs/conformance.md, D5)."""
    seconds, peak = _rtl_item_landing(VehicleHarness(), 28.0, 6.0)
    assert peak == pytest.approx(60.0, abs=1.0)
    assert 55.0 <= seconds <= 75.0, seconds


def test_rtl_item_near_home_stays_low() -> None:
    """Inside RTL_MIN_DIST PX4 returns on the cone, so a close RTL does not climb to 60 m."""
    seconds, peak = _rtl_item_landing(VehicleHarness(), 6.0, 4.0)
    assert peak < 6.5 and math.isfinite(seconds)
    assert seconds < 20.0, seconds
