"""Fast framing equals pymavlink byte for byte; parameter store, byte-wise ints, .params files."""

from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.dialect import mavlink as M
from companion.dialect.framing import Framer, spec_for
from sitl_mock.geo import ScalarProjection
from sitl_mock.modes import FlightMode
from sitl_mock.params import (
    INT32,
    REAL32,
    ParamError,
    ParamStore,
    int_to_wire,
    load_params_file,
    parse_param_assignment,
    save_params_file,
    wire_to_int,
)
from sitl_mock.streams import StreamScheduler
from sitl_mock.vehicle import param_value_payload

SAMPLES = [
    M.MAVLink_heartbeat_message(2, 12, 157, 0x04040000, 4, 3),
    M.MAVLink_attitude_message(1234, 0.1, -0.2, 3.0, 0.0, 0.0, 0.5),
    M.MAVLink_attitude_quaternion_message(5, 1.0, 0.0, 0.0, 0.0, 0, 0, 0, [0.0, 0.0, 0.0, 0.0]),
    M.MAVLink_global_position_int_message(99, 473977420, 85455940, 488000, 0, -3, 0, 12, 35999),
    M.MAVLink_odometry_message(
        7,
        1,
        12,
        1.0,
        2.0,
        -3.0,
        [1, 0, 0, 0],
        0.1,
        0.2,
        0.3,
        0,
        0,
        0,
        [math.nan] * 21,
        [math.nan] * 21,
        0,
        0,
        100,
    ),  # fmt: skip
    M.MAVLink_battery_status_message(
        0, 1, 1, 32767, [4000] * 4 + [65535] * 6, 1500, 10, -1, 97, 0, 1, [0, 0, 0, 0], 0, 0
    ),
    M.MAVLink_statustext_message(6, b"Takeoff detected\t", 0, 0),
    M.MAVLink_sys_status_message(1, 2, 3, 250, 16000, 50, 100, 0, 0, 0, 0, 0, 0, 0, 0, 0),
]


@pytest.mark.parametrize("msg", SAMPLES, ids=lambda m: m.get_type())
def test_framer_is_byte_identical_to_pymavlink(msg):
    mine = M.MAVLink(None, srcSystem=7, srcComponent=1)
    ref = M.MAVLink(None, srcSystem=7, srcComponent=1)
    mine.seq = ref.seq = 200
    spec = spec_for(type(msg))
    values = tuple(getattr(msg, "_" + n + "_raw", getattr(msg, n)) for n in msg.fieldnames)
    assert Framer(mine).frame(spec, spec.payload(values)) == msg.pack(ref)
    assert mine.seq == 201


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.floats(-10, 10, allow_nan=False, width=32),
    st.integers(-(2**31), 2**31 - 1),
)
def test_framer_matches_on_random_values(t, f, i):
    msg = M.MAVLink_global_position_int_message(t, i, -i if i > -(2**31) else 0, 0, 0, 0, 0, 0, 0)
    a, b = M.MAVLink(None, 3, 1), M.MAVLink(None, 3, 1)
    spec = spec_for(type(msg))
    vals = tuple(getattr(msg, n) for n in msg.fieldnames)
    assert Framer(a).frame(spec, spec.payload(vals)) == msg.pack(b)
    att = M.MAVLink_attitude_message(t, f, f, f, 0.0, f, 0.0)
    spec = spec_for(type(att))
    b.seq = a.seq
    vals = tuple(getattr(att, n) for n in att.fieldnames)
    assert Framer(a).frame(spec, spec.payload(vals)) == att.pack(b)


def _is_snan_pattern(v: int) -> bool:
    u = v & 0xFFFFFFFF
    return (u & 0x7F800000) == 0x7F800000 and (u & 0x007FFFFF) != 0 and not u & 0x00400000


@given(st.integers(-(2**31), 2**31 - 1))
def test_bytewise_int_wire_bytes_are_exact(v):
    payload = param_value_payload("X", v, INT32, 1, 0)
    assert (payload + bytes(4))[:4] == struct.pack("<i", v)
    if not _is_snan_pattern(v):  # a Python float cannot carry a signalling NaN
        assert wire_to_int(int_to_wire(v)) == v


def test_param_set_of_snan_pattern_int_is_bit_exact():
    from companion.dialect.framing import MessageSpec
    from sitl_mock.testing import VehicleHarness

    h = VehicleHarness()
    value = -4194305  # 0xFFBFFFFF: a signalling-NaN bit pattern
    spec = MessageSpec(
        M.MAVLINK_MSG_ID_PARAM_SET,
        "PARAM_SET",
        struct.Struct("<iBB16sB"),
        bytes((M.MAVLink_param_set_message.crc_extra,)),
        (0, 1, 2, 3, 4),
        (False,) * 5,
    )
    frame = Framer(h.mav).frame(spec, spec.payload((value, 1, 1, b"CAL_ACC0_ID", INT32)))
    h.send_bytes(frame)
    assert h.v.params["CAL_ACC0_ID"] == value
    echo = [m for m in h.messages("PARAM_VALUE") if m.param_id == "CAL_ACC0_ID"][-1]
    assert echo.get_msgbuf()[10:14] == struct.pack("<i", value)


def test_param_store_types_and_errors():
    s = ParamStore({"COM_OF_LOSS_T": "0.5", "NAV_DLL_ACT": 2})
    assert s["COM_OF_LOSS_T"] == pytest.approx(0.5) and s["NAV_DLL_ACT"] == 2
    assert s.param("COM_OBL_RC_ACT").ptype == INT32
    assert s.param("MPC_XY_VEL_MAX").ptype == REAL32
    with pytest.raises(ParamError, match="NOPE"):
        ParamStore({"NOPE": 1})
    with pytest.raises(ParamError, match="NAV_DLL_ACT is an integer"):
        s.set("NAV_DLL_ACT", 1.5)
    before = s.as_dict()
    with pytest.raises(ParamError):
        s.update({"NAV_DLL_ACT": 1, "BAD_NAME": 2})
    assert s.as_dict() == before  # nothing half-applied
    h0 = s.hash()
    s.set("MIS_TAKEOFF_ALT", 5.0)
    assert s.hash() != h0
    assert s.set_from_wire("MIS_TAKEOFF_ALT", 3.0, INT32) is None  # wrong type
    assert s.set_from_wire("NAV_DLL_ACT", int_to_wire(3), INT32).value == 3
    names = s.names()
    assert names == sorted(names)
    for required in (
        "MAV_SYS_ID", "MAV_1_CONFIG", "MAV_1_MODE", "MAV_1_RATE", "SER_TEL2_BAUD", "GF_ACTION",
        "GF_MAX_HOR_DIST", "GF_MAX_VER_DIST", "NAV_ACC_RAD", "MPC_XY_CRUISE", "RTL_RETURN_ALT",
        "BAT_LOW_THR", "CAL_ACC0_ID", "CAL_GYRO0_ID", "CAL_MAG0_ID", "CAL_MAG3_ROT",
        "SENS_BOARD_ROT", "SENS_DPRES_OFF", "TRIG_MODE", "UAVCAN_ENABLE", "COM_DISARM_PRFLT",
    ):  # fmt: skip
        assert required in s


def test_params_file_roundtrip_and_errors(tmp_path):
    s = ParamStore({"COM_OF_LOSS_T": 0.25, "NAV_DLL_ACT": 3})
    path = tmp_path / "v.params"
    save_params_file(path, [(1, s)])
    loaded = load_params_file(path)
    assert loaded["COM_OF_LOSS_T"] == pytest.approx(0.25) and loaded["NAV_DLL_ACT"] == 3
    assert len(loaded) == len(s)
    bad = tmp_path / "bad.params"
    bad.write_text("1\t1\tNAV_DLL_ACT\t2\n", encoding="utf-8")
    with pytest.raises(ParamError, match=r"bad.params:1: expected 5 columns"):
        load_params_file(bad)
    bad.write_text("1\t1\tNAV_DLL_ACT\t2.0\t9\n", encoding="utf-8")
    with pytest.raises(ParamError, match="type 9 in the file but PX4 type 6"):
        load_params_file(bad)
    two = tmp_path / "two.params"
    two.write_text("1\t1\tNAV_DLL_ACT\t1\t6\n2\t1\tNAV_DLL_ACT\t2\t6\n", encoding="utf-8")
    assert load_params_file(two, sysid=2) == {"NAV_DLL_ACT": 2}
    assert parse_param_assignment("COM_OF_LOSS_T=0.5") == ("COM_OF_LOSS_T", "0.5")
    with pytest.raises(ParamError):
        parse_param_assignment("COM_OF_LOSS_T")


def test_mode_encoding_matches_px4_table():
    table = {
        FlightMode.MANUAL: 65536,
        FlightMode.ALTCTL: 131072,
        FlightMode.POSCTL: 196608,
        FlightMode.OFFBOARD: 393216,
        FlightMode.READY: 17039360,
        FlightMode.TAKEOFF: 33816576,
        FlightMode.HOLD: 50593792,
        FlightMode.MISSION: 67371008,
        FlightMode.RTL: 84148224,
        FlightMode.LAND: 100925440,
    }
    for mode, cm in table.items():
        assert mode.custom_mode == cm
        assert FlightMode.from_custom_mode(cm) == mode
    assert (FlightMode.HOLD.base_mode(False), FlightMode.HOLD.base_mode(True)) == (29, 157)
    assert (FlightMode.OFFBOARD.base_mode(False), FlightMode.OFFBOARD.base_mode(True)) == (17, 145)
    assert (FlightMode.POSCTL.base_mode(False), FlightMode.POSCTL.base_mode(True)) == (81, 209)
    assert FlightMode.from_main_sub(4, 0) == FlightMode.MISSION
    with pytest.raises(ValueError):
        FlightMode.parse("warp")


def test_stream_scheduler_rates_and_interval_semantics():
    s = StreamScheduler("onboard", 0.0)
    total: dict[int, int] = {}
    t = 0.0
    for _ in range(500):  # 10 s at 50 Hz
        t += 0.02
        for msgid, n in s.due(t):
            total[msgid] = total.get(msgid, 0) + n
    assert total[M.MAVLINK_MSG_ID_ATTITUDE] == pytest.approx(1000, abs=3)
    assert total[M.MAVLINK_MSG_ID_HEARTBEAT] == pytest.approx(10, abs=1)
    s.set_interval(M.MAVLINK_MSG_ID_ATTITUDE, -1, t)
    assert s.interval_us(M.MAVLINK_MSG_ID_ATTITUDE) == -1
    s.set_interval(M.MAVLINK_MSG_ID_ATTITUDE, 0, t)
    assert s.interval_us(M.MAVLINK_MSG_ID_ATTITUDE) == 10000


def test_a_stream_never_outruns_px4s_mavlink_loop():
    """SET_MESSAGE_INTERVAL 1 µs (a fuzzer found it: 20000 HEARTBEATs per physics tick froze
    the mock) is accepted and read back as asked, but sent at most once per PX4 mavlink loop
    (MAVLINK_MIN_INTERVAL 1.5 ms): ~667 Hz."""
    s = StreamScheduler("onboard", 0.0)
    s.set_interval(M.MAVLINK_MSG_ID_HEARTBEAT, 1, 0.0)
    assert s.interval_us(M.MAVLINK_MSG_ID_HEARTBEAT) == 1
    sent, t = 0, 0.0
    for _ in range(50):  # 1 s at 50 Hz
        t += 0.02
        sent += sum(n for msgid, n in s.due(t) if msgid == M.MAVLINK_MSG_ID_HEARTBEAT)
    assert 600 <= sent <= 700, sent


def test_scalar_projection_matches_geodesy():
    from companion.core.geodesy import DEFAULT_HOME

    p = ScalarProjection(DEFAULT_HOME)
    for ned in [(0.0, 0.0, 0.0), (120.5, -33.2, -10.0), (-2500.0, 4000.0, 5.0)]:
        lat, lon, alt = DEFAULT_HOME.to_geodetic(ned)
        mine = p.to_geodetic(*ned)
        assert mine[0] == pytest.approx(float(lat), abs=1e-10)
        assert mine[1] == pytest.approx(float(lon), abs=1e-10)
        assert mine[2] == pytest.approx(float(alt))
        back = p.to_ned(*mine)
        assert back == pytest.approx(ned, abs=1e-6)
