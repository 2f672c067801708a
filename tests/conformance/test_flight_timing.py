"""Real-time flight behaviour an outside checker times: takeoff, land/disarm, auto-disarm,
offboard-loss and data-link-loss failsafes, RTL climb. Real UDP, real clock.

Reference: px4-mavlink-behaviour.md sections 2, 3, 4 and 9 ("Measured on real PX4").
Timing tolerances are generous (shared 2-core machine) but tight enough to tell the
documented PX4 figure from a different behaviour.
"""

from __future__ import annotations

import math
import time

import pytest

from companion.dialect import mavlink as M
from sitl_mock.testing import fleet_in_thread

from .probe import NAN, Probe, SetpointStreamer

pytestmark = [pytest.mark.timeout(60), pytest.mark.px4("§9")]

ACC = M.MAV_RESULT_ACCEPTED
HOLD, TAKEOFF, RTL, OFFBOARD = 50593792, 33816576, 84148224, 393216


def _first_text(p: Probe, fragment: str, since: float) -> float | None:
    for t, text in p.texts(since):
        if fragment in text:
            return t
    return None


def _mode_time(p: Probe, custom: int, since: float, sysid: int = 1) -> float | None:
    for t, m in p.messages("HEARTBEAT", since, src=(sysid, 1)):
        if m.custom_mode == custom:
            return t
    return None


@pytest.mark.slow
def test_takeoff_land_and_both_auto_disarms_follow_px4_timings(port_block):
    """Vehicle 1: NaN takeoff -> AUTO.TAKEOFF -> Hold at MIS_TAKEOFF_ALT -> land ->
    'Disarmed by landing' COM_DISARM_LAND after 'Landing detected'. Meanwhile vehicle 2
    is armed on the ground and must auto-disarm after COM_DISARM_PRFLT (set to 5 s; PX4 took 11.8 s for 10 s)."""
    base = port_block(2)
    with (
        fleet_in_thread(2, base, vehicle_params={1: {"COM_DISARM_PRFLT": 5.0}}) as ft,
        Probe(ft.config.offboard_peer_base) as p,
        Probe(ft.config.offboard_peer_base + 1) as p2,
    ):
        p.heartbeat()
        p2.heartbeat(sysid=2)
        assert [a.result for a in p2.arm(sysid=2)] == [ACC]
        t_arm2 = time.monotonic()
        assert [a.result for a in p.arm()] == [ACC]
        t0 = time.monotonic()
        acks = p.command(M.MAV_CMD_NAV_TAKEOFF, *([NAN] * 7), count=2, wait=0.5)
        assert [a.result for a in acks] == [ACC], "TAKEOFF is ACKed once"
        # HEARTBEAT is 1 Hz: the first one after the ACK must already show AUTO.TAKEOFF
        first = p.wait("HEARTBEAT", lambda m: m.get_srcSystem() == 1, 1.5, t0)
        assert first is not None and first[1].custom_mode == TAKEOFF
        # PX4 reports landed_state TAKEOFF once the land detector says airborne
        assert p.wait("EXTENDED_SYS_STATE", lambda m: m.landed_state == 3, 4.0, t0)
        hold = p.wait(
            "HEARTBEAT", lambda m: m.custom_mode == HOLD and m.get_srcSystem() == 1, 15.0, t0
        )
        assert hold is not None
        t_detect = _first_text(p, "Takeoff detected", t0)
        assert t_detect is not None and 0.8 <= t_detect - t0 <= 3.0, "Takeoff detected ~1.7 s"
        pos = p.wait("GLOBAL_POSITION_INT", since=hold[0], timeout=1.0)[1]
        assert pos.relative_alt / 1000 == pytest.approx(2.5, abs=0.3)
        ess = p.wait("EXTENDED_SYS_STATE", since=hold[0], timeout=1.0)[1]
        assert ess.landed_state == M.MAV_LANDED_STATE_IN_AIR
        t_hold = hold[0] - t0
        # land (a faster descent than the 0.7 m/s default keeps the test short)
        t_set = time.monotonic()  # before the send, so a quick echo is not missed
        p.conn.mav.param_set_send(1, 1, b"MPC_LAND_SPEED", 2.0, 9)
        assert p.wait("PARAM_VALUE", lambda m: m.param_id == "MPC_LAND_SPEED", 1.0, t_set)
        t1 = time.monotonic()
        acks = p.command(M.MAV_CMD_NAV_LAND, *([NAN] * 7), count=2, wait=0.5)
        assert [a.result for a in acks] == [ACC], "LAND is ACKed once"
        assert p.wait("EXTENDED_SYS_STATE", lambda m: m.landed_state == 4, 1.5, t1)
        disarmed = p.wait(
            "HEARTBEAT",
            lambda m: m.get_srcSystem() == 1 and not m.base_mode & 128,
            20.0,
            t1,
        )
        assert disarmed is not None
        t_landed = _first_text(p, "Landing detected", t1)
        t_disarm = _first_text(p, "Disarmed by landing", t1)
        assert t_landed is not None and t_disarm is not None
        assert t_disarm - t_landed == pytest.approx(2.0, abs=0.4)
        # vehicle 2: the preflight auto-disarm (default COM_DISARM_PRFLT 10 s)
        off2 = p2.wait(
            "HEARTBEAT", lambda m: m.get_srcSystem() == 2 and not m.base_mode & 128, 15.0, t_arm2
        )
        assert off2 is not None
        t_text2 = _first_text(p2, "Disarmed by auto preflight disarming", t_arm2)
        t_off2 = (t_text2 if t_text2 is not None else off2[0]) - t_arm2
        print(
            f"takeoff detected {t_detect - t0:.2f} s, Hold {hold[0] - t0:.2f} s, "
            f"land->disarm {t_disarm - t_landed:.2f} s, preflight disarm {t_off2:.2f} s"
        )
        # PX4: 11.8 s for the 10 s default, i.e. COM_DISARM_PRFLT plus up to ~2 s
        assert 4.8 <= t_off2 <= 7.5, f"preflight disarm after {t_off2:.1f} s (COM_DISARM_PRFLT 5)"
        # takeoff to 2.5 m reaches Hold at ~7 s on PX4 SIH (section 9)
        assert 4.5 <= t_hold <= 9.5, f"Hold after {t_hold:.1f} s"


def _fly_offboard_north(p: Probe, north: float, alt: float) -> SetpointStreamer:
    sp = SetpointStreamer(p, (north, 0.0, -alt))
    time.sleep(1.1)  # >2 Hz for at least 1 s before switching (PX4 docs)
    assert [a.result for a in p.arm()] == [ACC]
    acks = p.set_mode(6, 0)
    assert [a.result for a in acks] == [ACC, ACC]
    return sp


def test_offboard_loss_failsafe_rtl_timing_status_and_climb(port_block):
    base = port_block(1)
    params = {"RTL_RETURN_ALT": 8.0, "RTL_DESCEND_ALT": 3.0}
    with fleet_in_thread(1, base, params=params) as ft, Probe(ft.config.offboard_peer_base) as p:
        p.heartbeat()
        sp = _fly_offboard_north(p, 12.0, 3.0)
        hb = p.wait("HEARTBEAT", lambda m: m.custom_mode == OFFBOARD and m.base_mode & 128, 2.5)
        assert hb is not None and hb[1].base_mode == 145
        assert hb[1].system_status == M.MAV_STATE_ACTIVE
        ok = p.wait(
            "LOCAL_POSITION_NED", lambda m: m.x > 11.0 and m.z < -2.5, 12.0, time.monotonic()
        )
        assert ok is not None, "offboard position setpoint not reached"
        t_last = sp.stop()
        t_fs = _first_text(p, "Failsafe activated", t_last)
        deadline = time.monotonic() + 4.0
        while (t_fs is None or _mode_time(p, RTL, t_last) is None) and time.monotonic() < deadline:
            time.sleep(0.05)
            t_fs = _first_text(p, "Failsafe activated", t_last)
        assert t_fs is not None, "no 'Failsafe activated'"
        assert t_fs - t_last == pytest.approx(1.05, abs=0.25)
        t_rtl_text = _first_text(p, "RTL: start return", t_last)
        assert t_rtl_text is not None and t_rtl_text - t_last == pytest.approx(1.1, abs=0.3)
        t_rtl = _mode_time(p, RTL, t_last)
        assert t_rtl is not None and t_rtl - t_last <= 2.3, "HEARTBEAT AUTO.RTL 1.2-1.9 s"
        print(
            f"offboard loss: Failsafe text {t_fs - t_last:.2f} s, RTL text "
            f"{t_rtl_text - t_last:.2f} s, RTL heartbeat {t_rtl - t_last:.2f} s"
        )
        rtl_hb = [m for t, m in p.messages("HEARTBEAT", t_rtl, src=(1, 1))][0]
        assert rtl_hb.system_status == M.MAV_STATE_CRITICAL
        assert rtl_hb.base_mode == 157
        # RTL climbs to RTL_RETURN_ALT before it comes back
        got = p.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > 7500, 8.0, t_last)
        assert got is not None, "RTL did not climb to RTL_RETURN_ALT"
        climbed = got[0]
        before = [m for _, m in p.messages("LOCAL_POSITION_NED", t_last, climbed)]
        assert min(m.x for m in before) > 10.5, "returned before reaching RTL_RETURN_ALT"


def test_datalink_loss_triggers_nav_dll_act_after_com_dl_loss_t(port_block):
    base = port_block(1)
    params = {"NAV_DLL_ACT": 2, "COM_DL_LOSS_T": 3, "MIS_TAKEOFF_ALT": 2.0}
    with (
        fleet_in_thread(1, base, params=params) as ft,
        Probe(ft.config.gcs_peer_port) as gcs,
    ):
        gcs.heartbeat()
        gcs.gcs_heartbeat()
        assert [a.result for a in gcs.arm()] == [ACC]
        gcs.command(M.MAV_CMD_NAV_TAKEOFF, *([NAN] * 7))
        t_last = time.monotonic()
        for _ in range(3):  # a GCS heartbeat at 1 Hz while it climbs
            gcs.gcs_heartbeat()
            t_last = time.monotonic()
            time.sleep(1.0)
        assert ft.call(lambda: ft.fleet.vehicles[0].in_air)
        got = gcs.wait(
            "HEARTBEAT", lambda m: m.custom_mode == RTL and m.get_srcSystem() == 1, 6.0, t_last
        )
        assert got is not None, "no RTL after data-link loss"
        print(f"data-link loss: RTL heartbeat {got[0] - t_last:.2f} s after the last GCS beat")
        assert 3.0 <= got[0] - t_last <= 3.0 + 1.5, f"RTL after {got[0] - t_last:.1f} s"
        assert got[1].system_status == M.MAV_STATE_CRITICAL
        t_text = _first_text(gcs, "Connection to ground station lost", t_last)
        assert t_text is not None and t_text - t_last == pytest.approx(3.0, abs=0.4)


def test_long_statustext_chunks_share_id_and_end_in_tab(port_block):
    base = port_block(1)
    text = "Preflight Fail: " + "x" * 70 + " end"
    with fleet_in_thread(1, base) as ft, Probe(ft.config.offboard_peer_base) as p:
        p.heartbeat()
        ft.call(lambda: ft.fleet.vehicles[0].fail_arming_check(text))
        t0 = time.monotonic()
        assert [a.result for a in p.arm()] == [M.MAV_RESULT_TEMPORARILY_REJECTED]
        time.sleep(0.2)
        texts = [m for _, m in p.messages("STATUSTEXT", t0)]
        # the check's own text first, then PX4's "Arming denied: Resolve ..." (its own id)
        chunks = [m for m in texts if m.id == texts[0].id]
        assert len(chunks) >= 2
        assert len({m.id for m in chunks}) == 1 and chunks[0].id != 0
        assert [m.chunk_seq for m in chunks] == list(range(len(chunks)))
        assert "".join(m.text for m in chunks) == text + "\t"
        # a short one: id 0, one message, trailing tab
        t1 = time.monotonic()
        ft.call(lambda: ft.fleet.vehicles[0].fail_arming_check(None))
        p.arm()
        time.sleep(0.2)
        short = [m for _, m in p.messages("STATUSTEXT", t1)]
        assert short and all(m.text.endswith("\t") and m.id == 0 for m in short)
        assert not math.isnan(short[0].severity)
