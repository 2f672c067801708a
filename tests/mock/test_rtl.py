"""PX4's return altitude (reference 10) and the auto-land speed, as the mock flies them."""

from __future__ import annotations

import math

import pytest

from companion.core.mission_item import MissionItem
from companion.dialect import mavlink as M
from sitl_mock.modes import FlightMode
from sitl_mock.params import MULTICOPTER_DEFAULTS, ParamStore
from sitl_mock.rtl import descend_altitude, land_speed, return_altitude
from sitl_mock.testing import VehicleHarness
from tests.mock.test_mission_vehicle_flight import at, upload

pytestmark = pytest.mark.px4("§10")
NAN = float("nan")
# The SIH quadrotor's parameters: PX4's defaults (RTL_MIN_DIST 10, cone 45, NAV_ACC_RAD 2)
# with its airframe's RTL_RETURN_ALT 30 and RTL_DESCEND_ALT 10 (rc.mc_defaults)
P = ParamStore(MULTICOPTER_DEFAULTS)


@pytest.mark.parametrize(
    ("dist", "alt", "want"),
    [
        (28.0, 6.0, 30.0),  # outside RTL_MIN_DIST: RTL_RETURN_ALT
        (28.0, 70.0, 70.0),  # never below the current altitude
        (6.0, 1.0, 6.0),  # on the 45 degree cone: dist / tan(45)
        (3.0, 1.0, 4.0),  # cone 3 m, but never below 2 * NAV_ACC_RAD outside it
        (1.0, 0.5, 2.0),  # within NAV_ACC_RAD: 2 * dist
        (1.0, 3.0, 3.0),  # ... but not below where it is
    ],
)
def test_return_altitude_follows_px4s_rule(dist, alt, want) -> None:
    assert return_altitude(dist, alt, P) == pytest.approx(want)


def test_return_altitude_without_a_cone_and_on_a_vertical_one() -> None:
    """RTL_CONE_ANG 0 is PX4's standard return (RTL_RETURN_ALT even right above home) and 90
    is clamped to 89 degrees, so close in only the 2 * NAV_ACC_RAD floor is left."""
    no_cone = ParamStore({**MULTICOPTER_DEFAULTS, "RTL_CONE_ANG": 0})
    assert return_altitude(1.0, 0.5, no_cone) == pytest.approx(30.0)
    assert return_altitude(28.0, 40.0, no_cone) == pytest.approx(40.0)
    vertical = ParamStore({**MULTICOPTER_DEFAULTS, "RTL_CONE_ANG": 90})
    assert return_altitude(8.0, 1.0, vertical) == pytest.approx(4.0)
    assert return_altitude(8.0, 1.0, P) == pytest.approx(8.0)  # the 45 degree cone


def test_descend_altitude_is_rtl_descend_alt_never_above_the_return() -> None:
    """On arrival PX4 descends to RTL_DESCEND_ALT, never above the return altitude."""
    assert descend_altitude(30.0, P) == pytest.approx(10.0)
    assert descend_altitude(6.0, P) == pytest.approx(6.0)


def test_airframes_carry_px4s_rtl_defaults() -> None:
    """The multicopter gets rc.mc_defaults' RTL_RETURN_ALT 30 and RTL_DESCEND_ALT 10, the
    fixed wing keeps the parameters' own defaults (60 and 30)."""
    mc = VehicleHarness().v.params
    assert (mc["RTL_RETURN_ALT"], mc["RTL_DESCEND_ALT"]) == (30.0, 10.0)
    fw = VehicleHarness(airframe="fixed_wing").v.params
    assert (fw["RTL_RETURN_ALT"], fw["RTL_DESCEND_ALT"]) == (60.0, 30.0)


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
    differs="RTL item 28 m from home at 6 m: PX4 was on the ground 56 s later; the mock, "
    "at the same 30 m return altitude (the SIH airframe's RTL_RETURN_ALT) and PX4's "
    "speeds, takes ~40 s. Its velocity loop reaches MPC_Z_V_AUTO_UP/MPC_XY_CRUISE/"
    "MPC_Z_V_AUTO_DN almost at once and it detects the landing 0.3 s after touch-down, "
    "where PX4's jerk-limited trajectory (MPC_JERK_AUTO, MPC_ACC_HOR) and its land "
    "detector take longer; how PX4's 56 s split into phases was not measured",
)
def test_rtl_item_28m_out_returns_at_rtl_return_alt_and_lands() -> None:
    """Reference 10's sortie: RTL item 28 m from home at 6 m. The mock climbs to the SIH
    airframe's RTL_RETURN_ALT 30 m, comes back and lands in ~40 s; PX4 took 56 s."""
    seconds, peak = _rtl_item_landing(VehicleHarness(), 28.0, 6.0)
    assert peak == pytest.approx(30.0, abs=1.0)
    assert 36.0 <= seconds <= 44.0, seconds


def test_rtl_mode_descends_to_rtl_descend_alt_before_it_lands() -> None:
    """RTL mode 28 m out at 6 m climbs to 30 m where it is, returns at 30 m, descends to
    RTL_DESCEND_ALT 10 m and only then lands, with no wait at RTL_LAND_DELAY 0."""
    h = VehicleHarness()
    items = [
        MissionItem(0, 6, 22, 1, 1, 0, 0, 0, NAN, *at(h, 0, 0), 6.0),
        MissionItem(1, 6, 17, 0, 1, 0, 0, 0, NAN, *at(h, 28.0, 0), 6.0),  # LOITER_UNLIM
    ]
    assert upload(h, items) == M.MAV_MISSION_ACCEPTED
    assert h.command(M.MAV_CMD_MISSION_START, 0, 1)[-1].result == M.MAV_RESULT_ACCEPTED
    assert h.advance(60.0, until=lambda: math.hypot(*h.v.pos[:2]) > 27.0 and h.v.vel[0] < 0.1)
    assert h.command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH)[-1].result == M.MAV_RESULT_ACCEPTED
    seen: dict[str, tuple[float, float]] = {}  # phase -> (altitude, distance from home) on entry

    def track() -> bool:
        seen.setdefault(h.v.rtl_phase, (h.v.altitude, math.hypot(*h.v.pos[:2])))
        return h.v.landed

    assert h.advance(80.0, until=track)
    assert h.v.mode == FlightMode.RTL or not h.v.armed
    assert list(seen) == ["climb", "return", "descend", "loiter", "land"]
    assert seen["return"][0] == pytest.approx(30.0, abs=1.0)  # climbed where it was
    assert seen["return"][1] > 26.0
    assert seen["descend"][0] == pytest.approx(30.0, abs=1.0)  # arrived at 30 m
    assert seen["land"][0] == pytest.approx(10.0, abs=1.0)  # landing starts at 10 m
    assert seen["land"][1] < 2.0
    assert any("land at destination" in t for t in h.statustexts())


def test_rtl_item_near_home_stays_low() -> None:
    """Inside RTL_MIN_DIST PX4 returns on the cone, so a close RTL does not climb to 30 m."""
    seconds, peak = _rtl_item_landing(VehicleHarness(), 6.0, 4.0)
    assert peak < 6.5 and math.isfinite(seconds)
    assert seconds < 20.0, seconds
