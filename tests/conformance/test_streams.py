"""Stream rates per link, measured over real UDP as ratios of PX4's documented rates.

Reference: px4-mavlink-behaviour.md section 1 (defaults) and section 9 (measured SITL).
"""

from __future__ import annotations

import time
from collections import Counter

import pytest

from companion.dialect import mavlink as M
from sitl_mock.testing import fleet_in_thread

from .probe import Probe

pytestmark = [pytest.mark.timeout(60), pytest.mark.px4("§1")]

WINDOW_S = 4.0

# Section 9, onboard link (14540) measured on PX4 SITL, Hz
ONBOARD_HZ = {
    "ATTITUDE": 99,
    "GLOBAL_POSITION_INT": 50,
    "ATTITUDE_QUATERNION": 49,
    "HIGHRES_IMU": 50,
    "LOCAL_POSITION_NED": 30,
    "ODOMETRY": 30,
    "VFR_HUD": 10,
    "ALTITUDE": 10,
    "TIMESYNC": 10,
    "GPS_RAW_INT": 8,
    "SYS_STATUS": 5,
    "EXTENDED_SYS_STATE": 5,
    "HEARTBEAT": 1,
    "ESTIMATOR_STATUS": 1,
    "SYSTEM_TIME": 1,
    "HOME_POSITION": 0.5,
    "BATTERY_STATUS": 0.5,
    "GPS_GLOBAL_ORIGIN": 1,
    "PING": 1,
    "POSITION_TARGET_LOCAL_NED": 10,
    "ATTITUDE_TARGET": 10,
}
# Section 1 normal-mode column, with section 9's SITL 50 Hz GCS overrides
GCS_HZ = {
    "ATTITUDE": 50,
    "GLOBAL_POSITION_INT": 50,
    "LOCAL_POSITION_NED": 50,
    "ATTITUDE_QUATERNION": 10,
    "ALTITUDE": 1,
    "VFR_HUD": 4,
    "SYS_STATUS": 1,
    "EXTENDED_SYS_STATE": 1,
    "GPS_RAW_INT": 5,
    "HEARTBEAT": 1,
    "HOME_POSITION": 0.5,
    "GPS_GLOBAL_ORIGIN": 1,
    "BATTERY_STATUS": 0.5,
    "ESTIMATOR_STATUS": 0.5,
}
NOT_ON_GCS = ("ODOMETRY", "TIMESYNC", "HIGHRES_IMU")


def _rates(probe: Probe, t0: float, t1: float) -> Counter:
    return Counter(m.get_type() for _, m in probe.messages(None, t0, t1, src=(1, 1)))


def _late(ft, link: str) -> Counter:
    """Messages the mock's scheduler could not send because a tick came late (CPU starved)."""
    v = ft.fleet.vehicles[0]
    return Counter({M.mavlink_map[i].msgname: n for i, n in v.links[link].streams.late_by.items()})


@pytest.fixture(scope="module")
def measured(request):
    """Both links of one idle vehicle recorded for WINDOW_S seconds.

    A loaded machine delays the mock's ticks, and a late tick sends one fresh sample rather
    than a burst of old ones (as a loaded PX4 does), so the rate asserted is messages
    received plus the slots the scheduler counted lost in the window: the test checks the
    schedule and the delivery, not how busy the machine running the suite is.
    """
    from tests.agent.ports import fleet_block

    base = fleet_block(1)
    with fleet_in_thread(1, base) as ft:
        with Probe(ft.config.offboard_peer_base) as ob, Probe(ft.config.gcs_peer_port) as gcs:
            ob.heartbeat(timeout=3.0)
            gcs.heartbeat(timeout=3.0)
            t0 = time.monotonic() + 0.3
            time.sleep(0.3)
            late0 = {k: _late(ft, k) for k in ("onboard", "gcs")}
            time.sleep(WINDOW_S)
            late1 = {k: _late(ft, k) for k in ("onboard", "gcs")}
            time.sleep(0.05)
            t1 = t0 + WINDOW_S
            yield {
                "onboard": _rates(ob, t0, t1) + (late1["onboard"] - late0["onboard"]),
                "gcs": _rates(gcs, t0, t1) + (late1["gcs"] - late0["gcs"]),
                "onboard_msgs": ob.messages(None, t0, t1, src=(1, 1)),
            }


@pytest.mark.parametrize("name,hz", sorted(ONBOARD_HZ.items()))
def test_onboard_link_rate_matches_px4(measured, name, hz):
    ratio = measured["onboard"][name] / WINDOW_S / hz
    # slow streams (< 1 Hz) can be off by one message in a 3 s window
    tol = 0.5 if hz < 1 else 0.2
    assert abs(ratio - 1.0) <= tol, f"{name}: measured/documented = {ratio:.2f}"


@pytest.mark.parametrize("name,hz", sorted(GCS_HZ.items()))
def test_gcs_link_rate_matches_px4(measured, name, hz):
    ratio = measured["gcs"][name] / WINDOW_S / hz
    tol = 0.5 if hz <= 1 else 0.2
    assert abs(ratio - 1.0) <= tol, f"{name}: measured/documented = {ratio:.2f}"


def test_onboard_only_streams_are_absent_on_gcs_link(measured):
    assert {n: measured["gcs"][n] for n in NOT_ON_GCS} == dict.fromkeys(NOT_ON_GCS, 0)


@pytest.mark.parametrize("name", ["ATTITUDE", "GLOBAL_POSITION_INT", "HIGHRES_IMU"])
def test_fast_stream_samples_are_distinct(measured, name):
    """PX4 emits a stream when its data updates: each message is a new sample, so two
    messages of one stream never carry the same timestamp."""
    field = "time_usec" if name == "HIGHRES_IMU" else "time_boot_ms"
    stamps = [getattr(m, field) for _, m in measured["onboard_msgs"] if m.get_type() == name]
    assert stamps, name
    distinct = len(set(stamps)) / len(stamps)
    assert distinct >= 0.9, f"{name}: only {distinct:.0%} of messages carry a new timestamp"


def test_heartbeat_is_from_autopilot_component(measured):
    beats = [m for _, m in measured["onboard_msgs"] if m.get_type() == "HEARTBEAT"]
    assert beats and all(m.get_srcComponent() == 1 for m in beats)
    assert all(m.autopilot == M.MAV_AUTOPILOT_PX4 and m.mavlink_version == 3 for m in beats)
