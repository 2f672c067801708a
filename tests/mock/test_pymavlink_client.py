"""pymavlink (mavutil) as the client, for what MAVSDK does not expose. Real UDP, real time.

The fleet runs on its own event loop in a thread (``fleet_in_thread``) because mavutil
blocks.
"""

from __future__ import annotations

import contextlib
import socket
import struct
import time

import pytest
from pymavlink import mavutil

from companion.dialect import mavlink as M
from sitl_mock.params import HASH_CHECK_INDEX, HASH_CHECK_NAME
from sitl_mock.testing import fleet_in_thread

pytestmark = pytest.mark.timeout(60)
NAN = float("nan")


@contextlib.contextmanager
def client(port: int, sysid: int = 255, compid: int = 190):
    conn = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{port}", source_system=sysid, source_component=compid, dialect="common"
    )
    try:
        yield conn
    finally:
        conn.close()


def recv(conn, mtype, timeout: float = 2.0, cond=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = conn.recv_match(
            type=mtype, blocking=True, timeout=max(0.01, deadline - time.monotonic())
        )
        if m is not None and (cond is None or cond(m)):
            return m
    return None


def collect(conn, seconds: float, mtype=None) -> list:
    out = []
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        m = conn.recv_match(type=mtype, blocking=True, timeout=0.05)
        if m is not None:
            out.append(m)
    return out


def test_gcs_port_sees_every_vehicle_and_px4_heartbeat(port_block):
    base = port_block(3)
    with fleet_in_thread(3, base) as ft, client(ft.config.gcs_peer_port) as c:
        beats = [m for m in collect(c, 1.6, "HEARTBEAT") if m.get_srcComponent() == 1]
        assert {m.get_srcSystem() for m in beats} == {1, 2, 3}
        hb = beats[0]
        assert hb.autopilot == M.MAV_AUTOPILOT_PX4 and hb.type == M.MAV_TYPE_QUADROTOR
        assert mavutil.interpret_px4_mode(hb.base_mode, hb.custom_mode) == "LOITER"
        assert hb.system_status == M.MAV_STATE_STANDBY


def test_ports_do_not_collapse_after_ten_vehicles(port_block):
    n = 12
    base = port_block(n)
    with fleet_in_thread(n, base) as ft:
        port = ft.config.offboard_peer_base + 11
        with client(port) as c:
            hb = recv(c, "HEARTBEAT", 2.0)
            assert hb is not None and hb.get_srcSystem() == 12
        assert ft.fleet.ports(11)["onboard_bind"] == ft.config.offboard_bind_base + 11


def test_do_set_mode_is_acked_twice_about_10ms_apart(port_block):
    base = port_block(1)
    with fleet_in_thread(1, base) as ft, client(ft.config.offboard_peer_base) as c:
        assert recv(c, "HEARTBEAT") is not None
        c.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, NAN, 0, 0, 0, 0, 0)
        assert recv(c, "COMMAND_ACK").result == M.MAV_RESULT_ACCEPTED
        c.mav.command_long_send(1, 1, M.MAV_CMD_DO_SET_MODE, 0, 129, 6, 0, 0, 0, 0, 0)
        first = recv(c, "COMMAND_ACK", cond=lambda m: m.command == M.MAV_CMD_DO_SET_MODE)
        t1 = time.monotonic()
        second = recv(c, "COMMAND_ACK", cond=lambda m: m.command == M.MAV_CMD_DO_SET_MODE)
        t2 = time.monotonic()
        assert first.result == M.MAV_RESULT_ACCEPTED
        assert second.result == M.MAV_RESULT_TEMPORARILY_REJECTED  # armed, no setpoints
        assert t2 - t1 < 0.2
        assert first.target_system == 255 and first.target_component == 190


def test_misaddressed_commands_get_no_ack(port_block):
    base = port_block(2)
    with fleet_in_thread(2, base) as ft, client(ft.config.offboard_peer_base) as c:
        assert recv(c, "HEARTBEAT") is not None
        c.mav.command_long_send(2, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        c.mav.command_long_send(1, 42, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        assert recv(c, "COMMAND_ACK", timeout=0.6) is None
        assert not ft.call(lambda: ft.fleet.vehicles[0].armed)
        assert not ft.call(lambda: ft.fleet.vehicles[1].armed)


def test_param_list_hash_first_bytewise_ints_and_set_rules(port_block):
    base = port_block(1)
    with (
        fleet_in_thread(1, base, params={"NAV_DLL_ACT": 2}) as ft,
        client(ft.config.offboard_peer_base) as c,
    ):
        assert recv(c, "HEARTBEAT") is not None
        c.mav.param_request_list_send(1, 1)
        values = []
        deadline = time.monotonic() + 3.0
        expected = ft.call(lambda: len(ft.fleet.vehicles[0].params))
        while time.monotonic() < deadline and len(values) < expected + 1:
            m = recv(c, "PARAM_VALUE", 0.5)
            if m is not None:
                values.append(m)
        assert values[0].param_id == HASH_CHECK_NAME and values[0].param_index == HASH_CHECK_INDEX
        assert {m.param_count for m in values} == {expected}
        assert sorted(m.param_index for m in values[1:]) == list(range(expected))
        by_name = {m.param_id: m for m in values[1:]}
        dll = by_name["NAV_DLL_ACT"]
        assert dll.param_type == M.MAV_PARAM_TYPE_INT32
        assert struct.unpack("<i", struct.pack("<f", dll.param_value))[0] == 2  # byte-wise
        assert by_name["COM_OF_LOSS_T"].param_value == pytest.approx(1.0)
        # read by name and by index
        c.mav.param_request_read_send(1, 1, b"COM_DL_LOSS_T", -1)
        m = recv(c, "PARAM_VALUE", cond=lambda m: m.param_id == "COM_DL_LOSS_T")
        assert struct.unpack("<i", struct.pack("<f", m.param_value))[0] == 10
        c.mav.param_request_read_send(1, 1, b"", m.param_index)
        assert recv(c, "PARAM_VALUE", cond=lambda x: x.param_index == m.param_index).param_id == (
            "COM_DL_LOSS_T"
        )
        # unknown name, and a set with the wrong type: no reply at all
        c.mav.param_request_read_send(1, 1, b"NO_SUCH_PARAM", -1)
        c.mav.param_set_send(1, 1, b"COM_DL_LOSS_T", 5.0, M.MAV_PARAM_TYPE_REAL32)
        assert recv(c, "PARAM_VALUE", 0.6) is None
        assert ft.call(lambda: ft.fleet.vehicles[0].params["COM_DL_LOSS_T"]) == 10
        # a correct set is echoed with the same type and value
        wire = struct.unpack("<f", struct.pack("<i", 7))[0]
        c.mav.param_set_send(1, 1, b"COM_DL_LOSS_T", wire, M.MAV_PARAM_TYPE_INT32)
        echo = recv(c, "PARAM_VALUE", cond=lambda x: x.param_id == "COM_DL_LOSS_T")
        assert echo.param_type == M.MAV_PARAM_TYPE_INT32
        assert struct.unpack("<i", struct.pack("<f", echo.param_value))[0] == 7


def test_garbage_datagrams_are_counted_and_vehicle_keeps_working(port_block):
    base = port_block(1)
    with fleet_in_thread(1, base) as ft, client(ft.config.offboard_peer_base) as c:
        assert recv(c, "HEARTBEAT") is not None
        bind = ("127.0.0.1", ft.config.offboard_bind_base)
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            for junk in (
                b"\x00" * 300,
                b"\xfd\xff" + b"\xaa" * 100,
                bytes(range(256)),
                b"\xfe\x01",
            ):
                s.sendto(junk, bind)
        finally:
            s.close()
        time.sleep(0.2)
        bad = ft.call(lambda: ft.fleet.vehicles[0].links["onboard"].stats.rx_bad)
        assert bad >= 3
        c.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        assert recv(c, "COMMAND_ACK").result == M.MAV_RESULT_ACCEPTED


def test_set_message_interval_changes_measured_rate(port_block):
    base = port_block(1)
    with fleet_in_thread(1, base) as ft, client(ft.config.offboard_peer_base) as c:
        assert recv(c, "HEARTBEAT") is not None
        c.mav.command_long_send(
            1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, M.MAVLINK_MSG_ID_VFR_HUD, 40000, 0, 0, 0, 0, 0
        )
        assert recv(c, "COMMAND_ACK").result == M.MAV_RESULT_ACCEPTED
        time.sleep(0.2)
        msgs = collect(c, 2.0, "VFR_HUD")
        assert len(msgs) / 2.0 == pytest.approx(25.0, rel=0.2)  # default 10 Hz
        c.mav.command_long_send(
            1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0
        )
        av = recv(c, "AUTOPILOT_VERSION")
        assert av is not None and av.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT


def test_link_replies_to_whoever_spoke_last(port_block):
    base = port_block(1)
    with fleet_in_thread(1, base) as ft:
        other = port_block(1)  # an unrelated free port for a second client
        with client(other) as c:
            # c listens on `other`; speak to the vehicle's GCS bind port from it
            c.port.sendto(
                c.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(
                    c.mav
                ),
                ("127.0.0.1", ft.config.gcs_bind_base),
            )
            hb = recv(c, "HEARTBEAT", 2.0, cond=lambda m: m.get_srcSystem() == 1)
            assert hb is not None
