"""Second-sortie behaviour of the mock as measured on real PX4 (reference 10, 10.1, 10.2).

Virtual time (VehicleHarness): an offboard sortie ends with LAND; PX4 then disarms into
OFFBOARD, refuses the old way of arming with its own words, and lets both measured ways out
arm. Also the events protocol (REQUEST_EVENT from a bounded ring) and the GCS-lost arming
check.
"""

from __future__ import annotations

import pytest

from companion.dialect import mavlink as M
from companion.dialect import px4_events
from sitl_mock.modes import FlightMode
from sitl_mock.testing import VehicleHarness

NAN = float("nan")
ACC = M.MAV_RESULT_ACCEPTED
TMP = M.MAV_RESULT_TEMPORARILY_REJECTED
VEL_MASK = 0x9C7  # velocity + yaw, as MAVSDK sends it
FAST = {"COM_SPOOLUP_TIME": 0.2, "MPC_TKO_RAMP_T": 0.5, "MPC_LAND_SPEED": 1.5}

pytestmark = pytest.mark.px4("§10.1")


def stream(h: VehicleHarness, seconds: float, vz: float = 0.0) -> None:
    """20 Hz velocity setpoints to the vehicle (proof of offboard life)."""
    for _ in range(int(round(seconds / 0.05))):
        h.send(
            M.MAVLink_set_position_target_local_ned_message(
                0, 1, 1, M.MAV_FRAME_LOCAL_NED, VEL_MASK, 0, 0, 0, 0, 0, vz, 0, 0, 0, 0, 0
            )
        )
        h.advance(0.05)


def arm(h: VehicleHarness) -> list:
    return h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, *([NAN] * 6))


def set_mode(h: VehicleHarness, mode: FlightMode) -> list:
    return h.command(M.MAV_CMD_DO_SET_MODE, 1, mode.main, mode.sub)


def events_since(h: VehicleHarness, t: float, link: str = "onboard") -> list:
    return [
        (m._harness_time, px4_events.decode(m.id, m.arguments, m.log_levels))
        for m in h.messages("EVENT", link, since=t)
    ]


def joined_texts(h: VehicleHarness, t: float, link: str = "onboard") -> list[tuple[int, str]]:
    """STATUSTEXTs since ``t`` with chunks joined by id (id 0: a message of its own)."""
    out: list[tuple[int, str]] = []
    open_ids: dict[int, int] = {}
    for m in h.messages("STATUSTEXT", link, since=t):
        if m.id and m.id in open_ids:
            i = open_ids[m.id]
            out[i] = (out[i][0], out[i][1] + m.text)
            continue
        if m.id:
            open_ids[m.id] = len(out)
        out.append((m.severity, m.text))
    return out


def offboard_sortie(h: VehicleHarness) -> float:
    """Hold -> arm -> takeoff -> Hold -> OFFBOARD (streamed) -> LAND, stream stops. Returns the
    time of the LAND ACK; the vehicle is disarmed (by landing) when this returns."""
    assert [a.result for a in arm(h)] == [ACC]
    assert h.command(M.MAV_CMD_NAV_TAKEOFF, *([NAN] * 7))[-1].result == ACC
    assert h.advance(20, until=lambda: h.v.mode == FlightMode.HOLD and h.v.in_air)
    stream(h, 1.0)
    assert set_mode(h, FlightMode.OFFBOARD)[-1].result == ACC
    h.advance(0.05)
    stream(h, 1.0)
    assert h.v.mode == FlightMode.OFFBOARD
    acks = h.command(M.MAV_CMD_NAV_LAND, *([NAN] * 7))
    assert [a.result for a in acks] == [ACC]
    t_land = h.now
    assert h.advance(30, until=lambda: not h.v.armed)
    return t_land


def last_heartbeat(h: VehicleHarness):
    h.advance(1.1)
    return h.messages("HEARTBEAT")[-1]


def test_disarm_after_land_from_offboard_returns_to_offboard():
    h = VehicleHarness(params=FAST)
    offboard_sortie(h)
    assert "Disarmed by landing" in h.statustexts()
    hb = last_heartbeat(h)
    assert (hb.custom_mode, hb.base_mode, hb.system_status) == (393216, 17, 0)
    assert h.v.mode == FlightMode.OFFBOARD and h.v.landed


def test_old_way_of_arming_after_landing_is_refused_with_px4_reason():
    """Arm straight away after a landing from OFFBOARD: refused, and PX4's words say why."""
    h = VehicleHarness(params=FAST)
    offboard_sortie(h)
    h.advance(1.0)
    t0 = h.now
    acks = arm(h)
    assert [a.result for a in acks] == [TMP]
    h.advance(0.3)
    # the critical STATUSTEXT, in PX4's two chunks, on the offboard link
    chunks = [m for m in h.messages("STATUSTEXT", since=t0)]
    assert [m.text for m in chunks] == ["Arming denied: Resolve system health failures firs", "t\t"]
    assert {m.severity for m in chunks} == {2} and len({m.id for m in chunks}) == 1
    assert chunks[0].id != 0 and [m.chunk_seq for m in chunks] == [0, 1]
    assert joined_texts(h, t0) == [(2, "Arming denied: Resolve system health failures first\t")]
    names = [e.name for _, e in events_since(h, t0)]
    assert names[0] == "commander_arm_denied_resolve_failures"
    assert "check_modes_offboard_signal" in names
    denied = events_since(h, t0)[0][1]
    assert denied.level == "critical" and denied.text == px4_events.BY_NAME[names[0]].text
    summary = [e for _, e in events_since(h, t0) if e.name == "commander_arming_check_summary"]
    assert summary, names
    assert summary[-1].args["error"] == px4_events.HEALTH_SYSTEM
    assert "offboard" not in px4_events.mode_names(summary[-1].args["can_run"])
    assert "loiter" in px4_events.mode_names(summary[-1].args["can_arm"])
    # the GCS link hears the same text and events
    assert joined_texts(h, t0, "gcs") == joined_texts(h, t0)
    assert [e.name for _, e in events_since(h, t0, "gcs")] == names
    # nothing else changed: still disarmed on the ground in OFFBOARD
    assert not h.v.armed and h.v.landed and h.v.mode == FlightMode.OFFBOARD


def test_no_offboard_signal_event_about_a_second_after_land_before_disarm():
    h = VehicleHarness(params=FAST)
    t_land = offboard_sortie(h)
    offs = [t for t, e in events_since(h, t_land) if e.name == "check_modes_offboard_signal"]
    assert offs, "no check_modes_offboard_signal after LAND"
    t_disarm = next(t for t, _, text in h.v.statustexts if text == "Disarmed by landing")
    assert 0.8 <= offs[0] - t_land <= 1.3  # COM_OF_LOSS_T after the last setpoint
    assert offs[0] < t_disarm
    decoded = next(e for t, e in events_since(h, t_land) if e.name == "check_modes_offboard_signal")
    assert decoded.text == "No offboard signal" and decoded.level == "error"
    assert px4_events.mode_names(decoded.args["modes"]) == ["offboard"]


def test_way_out_1_hold_first_then_arm_stays_on_ground():
    h = VehicleHarness(params=FAST)
    offboard_sortie(h)
    h.advance(1.0)
    t0 = h.now
    acks = set_mode(h, FlightMode.HOLD)
    assert [a.result for a in acks] == [ACC, ACC]  # PX4 ACKs DO_SET_MODE twice
    hb = last_heartbeat(h)
    assert (hb.custom_mode, hb.base_mode) == (FlightMode.HOLD.custom_mode, 29)
    assert hb.system_status == M.MAV_STATE_STANDBY
    assert h.messages("STATUSTEXT", since=t0) == []
    t1 = h.now
    assert [a.result for a in arm(h)] == [ACC]
    assert "Armed by external command" in [t for _, t in joined_texts(h, t1)][0]
    h.advance(3.0)
    assert h.v.armed and h.v.landed
    armed_by = [e for _, e in events_since(h, t1) if e.name == "commander_armed_by"]
    assert armed_by and armed_by[0].text == "Armed by external command"


def test_way_out_2_stream_first_then_arm_climbs_in_offboard_and_lands_back_into_it():
    h = VehicleHarness(params=FAST)
    offboard_sortie(h)
    h.advance(1.0)
    stream(h, 1.0)
    t0 = h.now
    acks = arm(h)
    assert [a.result for a in acks] == [ACC]
    summary = [
        e for _, e in events_since(h, t0 - 1.2) if e.name == "commander_arming_check_summary"
    ]
    assert summary and "offboard" in px4_events.mode_names(summary[-1].args["can_run"])
    assert summary[-1].args["error"] == 0
    stream(h, 6.0, vz=-1.0)
    assert h.v.mode == FlightMode.OFFBOARD and h.v.in_air and h.v.altitude > 1.0
    assert h.command(M.MAV_CMD_NAV_LAND, *([NAN] * 7))[-1].result == ACC
    assert h.advance(40, until=lambda: not h.v.armed)
    assert h.v.mode == FlightMode.OFFBOARD


def test_sortie_events_in_px4_order_and_decodable():
    h = VehicleHarness(params=FAST)
    offboard_sortie(h)
    names = h.v.events.names()
    for name in (
        "commander_armed_by",
        "navigator_takeoff_default_alt",
        "commander_takeoff_detected",
        "commander_landing_current_pos",
        "commander_landing_detected",
        "commander_disarmed_by",
    ):
        assert name in names, name
    order = [names.index(n) for n in ("commander_armed_by", "commander_takeoff_detected")]
    assert order == sorted(order)
    assert names.index("commander_landing_detected") < names.index("commander_disarmed_by")
    decoded = [e for _, e in events_since(h, 0.0)]
    assert all(e.known for e in decoded)
    by_name = {e.name: e for e in decoded}
    assert by_name["commander_disarmed_by"].text == "Disarmed by landing"
    assert by_name["navigator_takeoff_default_alt"].text == "Using default takeoff altitude: 2.50 m"
    h.advance(1.1)
    seqs = [m.sequence for m in h.messages("EVENT")]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    cur = h.messages("CURRENT_EVENT_SEQUENCE")
    assert cur and cur[-1].sequence == h.v.events.latest_sequence


def test_request_event_resends_from_ring_and_reports_what_is_gone():
    h = VehicleHarness()
    h.advance(0.5)
    rep = h.v.events
    for _ in range(rep.capacity + 5):  # push the oldest events out of the ring
        rep.emit("commander_takeoff_detected", now=h.now)
    h.collect()
    h.clear()
    latest = rep.latest_sequence
    t0 = h.now
    h.send(M.MAVLink_request_event_message(1, 1, latest - 1, latest))
    again = h.messages("EVENT", since=t0)
    assert [m.sequence for m in again] == [latest - 1, latest]
    h.clear()
    t1 = h.now
    h.send(M.MAVLink_request_event_message(1, 1, 0, 2))
    errors = h.messages("RESPONSE_EVENT_ERROR", since=t1)
    assert len(errors) == 1 and errors[0].sequence == 0
    assert errors[0].reason == M.MAV_EVENT_ERROR_REASON_UNAVAILABLE
    assert errors[0].sequence_oldest_available == latest - rep.capacity + 1
    assert (errors[0].target_system, errors[0].target_component) == (255, 190)
    assert h.messages("EVENT", since=t1) == []
    # mis-addressed: ignored
    h.clear()
    t2 = h.now
    h.send(M.MAVLink_request_event_message(7, 1, latest, latest))
    assert (
        h.messages("EVENT", since=t2) == [] and h.messages("RESPONSE_EVENT_ERROR", since=t2) == []
    )


def gcs_heartbeat(h: VehicleHarness) -> None:
    h.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3), "gcs")


@pytest.mark.parametrize("dll_act", [0, 2])
def test_gcs_link_lost_blocks_arming_only_with_nav_dll_act(dll_act):
    h = VehicleHarness(params={"NAV_DLL_ACT": dll_act, "COM_DL_LOSS_T": 3})
    gcs_heartbeat(h)
    h.advance(3.5)  # silent for longer than COM_DL_LOSS_T
    assert h.v.gcs_link.lost and "Connection to ground station lost" in h.statustexts()
    t0 = h.now
    acks = arm(h)
    if dll_act == 0:
        assert [a.result for a in acks] == [ACC]
        return
    assert [a.result for a in acks] == [TMP]
    h.advance(0.2)
    texts = [t for _, t in joined_texts(h, t0)]
    assert texts == [
        "Preflight Fail: No connection to the ground control station\t",
        "Arming denied: Resolve system health failures first\t",
    ]
    names = [e.name for _, e in events_since(h, t0)]
    assert names[0] == "commander_arm_denied_resolve_failures"
    assert "check_rc_dl_no_dllink" in names
    assert not h.v.armed
    # a GCS comes back: regained (text and event), and arming works again
    t1 = h.now
    gcs_heartbeat(h)
    h.advance(0.3)
    assert "commander_dl_regained" in [e.name for _, e in events_since(h, t1)]
    assert [a.result for a in arm(h)] == [ACC]


def test_mode_memory_keeps_user_modes_only():
    h = VehicleHarness(params=FAST)
    # RTL selected by the user is kept; LAND and TAKEOFF are not
    assert set_mode(h, FlightMode.RTL)[-1].result == ACC
    assert set_mode(h, FlightMode.LAND)[-1].result == ACC
    assert h.command(M.MAV_CMD_NAV_TAKEOFF, *([NAN] * 7))[-1].result == ACC
    assert h.v.mode_memory.mode == FlightMode.RTL
    assert set_mode(h, FlightMode.HOLD)[-1].result == ACC
    # a failsafe's mode is not a user selection
    assert [a.result for a in arm(h)] == [ACC]
    assert h.command(M.MAV_CMD_NAV_TAKEOFF, *([NAN] * 7))[-1].result == ACC
    assert h.advance(20, until=lambda: h.v.mode == FlightMode.HOLD and h.v.in_air)
    h.v.set_mode(FlightMode.LAND, h.now, reason="failsafe")
    assert h.advance(30, until=lambda: not h.v.armed)
    assert h.v.mode == FlightMode.HOLD


def test_event_ids_are_px4_name_hashes():
    for spec in px4_events.EVENTS.values():
        assert px4_events.event_id(spec.name) == spec.id, spec.name
