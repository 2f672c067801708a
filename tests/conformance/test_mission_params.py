"""Mission and parameter protocol details as a pymavlink client sees them (real UDP).

Reference: px4-mavlink-behaviour.md sections 5, 6 and 9.
"""

from __future__ import annotations

import time

import pytest

from companion.dialect import mavlink as M
from sitl_mock.testing import fleet_in_thread

from .probe import Probe, float_bits, int_of

pytestmark = [pytest.mark.timeout(60), pytest.mark.px4("§5, §6")]

HOME = (47.397742, 8.545594)
MISSION_MODE = 67371008
# shorter real-time phases, same behaviour
FAST = {
    "MIS_TAKEOFF_ALT": 2.0,
    "MPC_TKO_SPEED": 3.0,
    "MPC_TKO_RAMP_T": 0.5,
    "COM_SPOOLUP_TIME": 0.2,
    "MPC_XY_CRUISE": 8.0,
}


def _item(seq: int, command: int, frame: int, lat: float, lon: float, alt: float, p1=0.0, p2=0.0):
    return M.MAVLink_mission_item_int_message(
        1, 1, seq, frame, command, 0, 1, p1, p2, 0.0, float("nan"),
        int(lat * 1e7), int(lon * 1e7), alt, M.MAV_MISSION_TYPE_MISSION,
    )  # fmt: skip


def _upload(p: Probe, items: list) -> tuple[list[int], object, float]:
    """MISSION_COUNT then answer each MISSION_REQUEST_INT; returns (requested seqs, ack,
    COUNT->first request turnaround)."""
    t0 = time.monotonic()
    p.conn.mav.mission_count_send(1, 1, len(items), M.MAV_MISSION_TYPE_MISSION)
    requested: list[int] = []
    turnaround = float("nan")
    seen = 0
    deadline = t0 + 5.0
    while time.monotonic() < deadline:
        reqs = [(t, m) for t, m in p.messages("MISSION_REQUEST_INT", t0)][seen:]
        for t, m in reqs:
            seen += 1
            if not requested:
                turnaround = t - t0
            requested.append(m.seq)
            p.conn.mav.send(items[m.seq])
        acks = p.messages("MISSION_ACK", t0)
        if acks:
            time.sleep(0.3)  # anything after the ACK would be a protocol error
            extra = p.messages("MISSION_REQUEST_INT", acks[0][0] + 0.001)
            return requested + [-1] * len(extra), acks[0][1], turnaround
        time.sleep(0.005)
    raise AssertionError(f"no MISSION_ACK; requested {requested}")


def _mission_current(p: Probe, since: float, timeout: float = 2.5):
    got = p.wait("MISSION_CURRENT", since=since, timeout=timeout)
    assert got is not None, "no MISSION_CURRENT"
    return got[1]


def test_mission_current_and_item_reached_through_a_flight(port_block):
    base = port_block(1)
    north = HOME[0] + 6.0 / 111_195.0
    items = [
        _item(0, M.MAV_CMD_NAV_TAKEOFF, 6, HOME[0], HOME[1], 2.0),
        _item(1, M.MAV_CMD_NAV_WAYPOINT, 6, north, HOME[1], 2.0, 0.0, 1.0),
    ]
    with fleet_in_thread(1, base, params=FAST) as ft, Probe(ft.config.offboard_peer_base) as p:
        p.heartbeat()
        requested, ack, turnaround = _upload(p, items)
        assert requested == [0, 1] and ack.type == M.MAV_MISSION_ACCEPTED
        assert turnaround < 0.1
        mc = _mission_current(p, time.monotonic())
        assert (mc.seq, mc.total, mc.mission_state) == (0, 2, 2)
        t_start = time.monotonic()
        acks = p.command(M.MAV_CMD_MISSION_START, 0, 1)
        assert [a.result for a in acks] == [M.MAV_RESULT_ACCEPTED]
        hb = p.wait("HEARTBEAT", lambda m: m.custom_mode == MISSION_MODE, 2.5, t_start)
        assert hb is not None and hb[1].base_mode == 157
        assert p.wait("MISSION_CURRENT", lambda m: m.mission_state == 3, 2.5, t_start)
        done = p.wait("MISSION_CURRENT", lambda m: m.mission_state == 5, 20.0, t_start)
        assert done is not None, "mission never reported complete"
        assert (done[1].seq, done[1].total) == (1, 2)
        time.sleep(2.3)
        reached = p.messages("MISSION_ITEM_REACHED", t_start)
        seqs = [m.seq for _, m in reached]
        assert seqs[0] == 0 and 1 in seqs
        assert seqs.index(1) > seqs.index(0) and seqs[-1] == 1
        # the last one repeats at ~1 Hz (up to 10 more times)
        last = [t for t, m in reached if m.seq == 1]
        assert 2 <= len(last) <= 11
        gaps = [b - a for a, b in zip(last, last[1:], strict=False)]
        assert all(0.6 <= g <= 1.5 for g in gaps), gaps


def test_mission_current_streams_without_a_mission(port_block):
    """Section 9 (measured): MISSION_CURRENT at 1 Hz as 0 / 65535, state 1 with no mission.
    (Section 1 says 'only when a mission exists'; the measurement on real PX4 wins.)"""
    base = port_block(1)
    with fleet_in_thread(1, base) as ft, Probe(ft.config.offboard_peer_base) as p:
        p.heartbeat()
        # the stream starts once the mock has heard us: time it from its first message, not
        # from our HEARTBEAT (on a loaded machine the first one came late: a flaky count)
        first = p.wait("MISSION_CURRENT", None, 3.0, time.monotonic())
        assert first is not None, "no MISSION_CURRENT within 3 s without a mission"
        deadline = time.monotonic() + 5.0
        while len(p.messages("MISSION_CURRENT", first[0])) < 3 and time.monotonic() < deadline:
            time.sleep(0.05)
        got = p.messages("MISSION_CURRENT", first[0])
        assert len(got) >= 3, f"{len(got)} MISSION_CURRENT in 5 s after the first"
        gaps = [b[0] - a[0] for a, b in zip(got, got[1:], strict=False)]
        assert all(0.6 <= g <= 1.5 for g in gaps), gaps  # 1 Hz
        m = got[-1][1]
        assert (m.seq, m.total, m.mission_state) == (0, 65535, 1)


def test_unknown_item_command_aborts_upload_with_unsupported(port_block):
    base = port_block(1)
    items = [
        _item(0, M.MAV_CMD_NAV_TAKEOFF, 6, HOME[0], HOME[1], 5.0),
        _item(1, 31999, 6, HOME[0], HOME[1], 5.0),
        _item(2, M.MAV_CMD_NAV_WAYPOINT, 6, HOME[0], HOME[1], 5.0),
    ]
    with fleet_in_thread(1, base) as ft, Probe(ft.config.offboard_peer_base) as p:
        p.heartbeat()
        requested, ack, _ = _upload(p, items)
        assert ack.type == M.MAV_MISSION_UNSUPPORTED
        assert requested == [0, 1], "transfer must stop at the bad item"
        # nothing stored: a download reports an empty mission
        t0 = time.monotonic()
        p.conn.mav.mission_request_list_send(1, 1, M.MAV_MISSION_TYPE_MISSION)
        got = p.wait("MISSION_COUNT", since=t0, timeout=1.0)
        assert got is not None and got[1].count == 0


# name: (PX4 type, default) from sections 6 and 9
DEFAULTS = {
    "COM_OF_LOSS_T": (M.MAV_PARAM_TYPE_REAL32, 1.0),
    "COM_OBL_RC_ACT": (M.MAV_PARAM_TYPE_INT32, 0),
    "NAV_DLL_ACT": (M.MAV_PARAM_TYPE_INT32, 0),
    "NAV_RCL_ACT": (M.MAV_PARAM_TYPE_INT32, 2),
    "COM_DL_LOSS_T": (M.MAV_PARAM_TYPE_INT32, 10),
    "COM_DISARM_LAND": (M.MAV_PARAM_TYPE_REAL32, 2.0),
    "COM_DISARM_PRFLT": (M.MAV_PARAM_TYPE_REAL32, 10.0),
    "MIS_TAKEOFF_ALT": (M.MAV_PARAM_TYPE_REAL32, 2.5),
    # §6 lists the parameter default, 60; the SIH quadrotor airframe (rc.mc_defaults)
    # sets 30 with param set-default, and that is what its PARAM_VALUE says
    "RTL_RETURN_ALT": (M.MAV_PARAM_TYPE_REAL32, 30.0),
    "MPC_XY_VEL_MAX": (M.MAV_PARAM_TYPE_REAL32, 12.0),
    "MPC_Z_VEL_MAX_UP": (M.MAV_PARAM_TYPE_REAL32, 3.0),
    "MPC_Z_VEL_MAX_DN": (M.MAV_PARAM_TYPE_REAL32, 1.5),
    "MPC_XY_CRUISE": (M.MAV_PARAM_TYPE_REAL32, 5.0),
    "NAV_ACC_RAD": (M.MAV_PARAM_TYPE_REAL32, 2.0),
    "MAV_SYS_ID": (M.MAV_PARAM_TYPE_INT32, 2),  # vehicle index 1
}
QGC_REQUIRED = (
    "BAT_LOW_THR", "BAT_CRIT_THR", "BAT_EMERGEN_THR", "CAL_ACC0_ID", "CAL_GYRO0_ID",
    "CAL_MAG0_ID", "CAL_MAG1_ID", "CAL_MAG2_ID", "CAL_MAG3_ID", "CAL_MAG0_ROT",
    "CAL_MAG1_ROT", "CAL_MAG2_ROT", "CAL_MAG3_ROT", "SENS_DPRES_OFF", "TRIG_MODE",
    "UAVCAN_ENABLE",
)  # fmt: skip


def test_param_list_read_set_rules_like_px4(port_block):
    base = port_block(2)
    with fleet_in_thread(2, base) as ft, Probe(ft.config.offboard_peer_base + 1) as p:
        p.heartbeat(sysid=2)
        p.conn.target_system = 2
        values = _param_list_for(p, 2)
        assert values[0].param_id == "_HASH_CHECK" and values[0].param_index == 65535
        count = values[1].param_count
        assert {m.param_count for m in values} == {count}, "param_count must be constant"
        assert sorted(m.param_index for m in values[1:]) == list(range(count))
        by = {m.param_id: m for m in values[1:]}
        for name, (ptype, default) in DEFAULTS.items():
            m = by[name]
            assert m.param_type == ptype, name
            got = int_of(m.param_value) if ptype == M.MAV_PARAM_TYPE_INT32 else m.param_value
            assert got == pytest.approx(default), name
        assert [n for n in QGC_REQUIRED if n not in by] == []
        assert any(n.startswith("SENS_BOARD_") for n in by)
        # unknown name: no reply; wrong type: no reply and unchanged; right type: echo
        t0 = time.monotonic()
        p.conn.mav.param_request_read_send(2, 1, b"NO_SUCH_PARAM", -1)
        p.conn.mav.param_set_send(2, 1, b"NO_SUCH_PARAM", 1.0, M.MAV_PARAM_TYPE_REAL32)
        p.conn.mav.param_set_send(2, 1, b"COM_OBL_RC_ACT", 3.0, M.MAV_PARAM_TYPE_REAL32)
        p.conn.mav.param_set_send(2, 1, b"COM_OF_LOSS_T", float_bits(3), M.MAV_PARAM_TYPE_INT32)
        time.sleep(0.6)
        assert p.messages("PARAM_VALUE", t0) == []
        t1 = time.monotonic()
        p.conn.mav.param_set_send(2, 1, b"COM_OBL_RC_ACT", float_bits(3), M.MAV_PARAM_TYPE_INT32)
        echo = p.wait("PARAM_VALUE", lambda m: m.param_id == "COM_OBL_RC_ACT", 1.0, t1)
        assert echo is not None
        assert echo[1].param_type == M.MAV_PARAM_TYPE_INT32 and int_of(echo[1].param_value) == 3
        assert (
            echo[1].param_count == count and echo[1].param_index == by["COM_OBL_RC_ACT"].param_index
        )
        # read by index
        t2 = time.monotonic()
        p.conn.mav.param_request_read_send(2, 1, b"", by["COM_OF_LOSS_T"].param_index)
        got = p.wait("PARAM_VALUE", lambda m: m.param_id == "COM_OF_LOSS_T", 1.0, t2)
        assert got is not None and got[1].param_value == pytest.approx(1.0)
        # the other vehicle is untouched, and mis-addressed requests are ignored
        assert ft.call(lambda: ft.fleet.vehicles[0].params["COM_OBL_RC_ACT"]) == 0
        t3 = time.monotonic()
        p.conn.mav.param_request_read_send(1, 1, b"COM_OF_LOSS_T", -1)
        time.sleep(0.4)
        assert p.messages("PARAM_VALUE", t3) == []


def _param_list_for(p: Probe, sysid: int) -> list:
    t0 = time.monotonic()
    p.conn.mav.param_request_list_send(sysid, 1)
    last_n, quiet = 0, time.monotonic()
    while time.monotonic() - t0 < 5.0:
        n = len(p.messages("PARAM_VALUE", t0))
        if n != last_n:
            last_n, quiet = n, time.monotonic()
        elif n and time.monotonic() - quiet > 0.4:
            break
        time.sleep(0.02)
    return [m for _, m in p.messages("PARAM_VALUE", t0, src=(sysid, 1))]
