"""MissionServer driven with real MAVLink 2 bytes (encode -> pack -> parse) both ways."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.core.mission_item import (
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
    MissionItem,
)
from companion.dialect import mavlink as mavlink2
from sitl_mock import geofence
from sitl_mock import mission_server as ms
from sitl_mock.mission_server import MissionServer

SYSID, COMPID = 3, 1
GCS = (255, 190)
LAT, LON = 473977420, 85455940


class Wire:
    """A client and a server joined by packed bytes, with a controllable clock."""

    def __init__(self, max_items: int = 500, src: tuple[int, int] = GCS) -> None:
        self.now = 100.0
        self.inbox: list[mavlink2.MAVLink_message] = []
        self.changes: list[tuple[int, str]] = []
        self._srv_pack = mavlink2.MAVLink(None, srcSystem=SYSID, srcComponent=COMPID)
        self._cli_parse = mavlink2.MAVLink(None)
        self._srv_parse = mavlink2.MAVLink(None)
        self.srv = MissionServer(
            self._deliver,
            SYSID,
            COMPID,
            max_items,
            on_change=lambda t, k: self.changes.append((t, k)),
        )
        self.set_client(src)

    def set_client(self, src: tuple[int, int]) -> None:
        self.cli = mavlink2.MAVLink(None, srcSystem=src[0], srcComponent=src[1])

    def _deliver(self, msg) -> None:
        data = msg.pack(self._srv_pack)
        self.inbox.extend(self._cli_parse.parse_buffer(data) or [])

    def send(self, msg) -> bool:
        parsed = self._srv_parse.parse_buffer(msg.pack(self.cli)) or []
        assert len(parsed) == 1
        return self.srv.handle(parsed[0], self.now)

    def tick(self, dt: float) -> None:
        self.now += dt
        self.srv.poll(self.now)

    def take(self, kind: str | None = None) -> list:
        """Pop received messages (optionally only those of one type; STATUSTEXT dropped)."""
        out = [m for m in self.inbox if m.get_type() != "STATUSTEXT"]
        self.inbox.clear()
        if kind is not None:
            assert all(m.get_type() == kind for m in out), [m.get_type() for m in out]
        return out

    def one(self, kind: str):
        got = self.take(kind)
        assert len(got) == 1, got
        return got[0]

    # client-side message builders
    def count(self, n: int, mission_type: int = 0) -> bool:
        return self.send(self.cli.mission_count_encode(SYSID, COMPID, n, mission_type))

    def item(self, it: MissionItem, current: int | None = None) -> bool:
        return self.send(
            self.cli.mission_item_int_encode(
                SYSID, COMPID, it.seq, it.frame, it.command,
                it.current if current is None else current, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, it.mission_type,
            )
        )  # fmt: skip

    def upload(self, items: list[MissionItem], mission_type: int = 0) -> int:
        """Full upload answering every request; returns the final ACK type."""
        self.count(len(items), mission_type)
        while True:
            msgs = self.take()
            assert len(msgs) == 1, msgs
            m = msgs[0]
            if m.get_type() == "MISSION_ACK":
                assert m.mission_type == mission_type
                assert (m.target_system, m.target_component) == (
                    self.cli.srcSystem,
                    self.cli.srcComponent,
                )
                return m.type
            assert m.get_type() == "MISSION_REQUEST_INT"
            assert m.mission_type == mission_type
            self.item(items[m.seq])

    def download(self, mission_type: int = 0, use_int: bool = True) -> list:
        self.send(self.cli.mission_request_list_encode(SYSID, COMPID, mission_type))
        c = self.one("MISSION_COUNT")
        assert c.mission_type == mission_type
        got = []
        for seq in range(c.count):
            if use_int:
                self.send(self.cli.mission_request_int_encode(SYSID, COMPID, seq, mission_type))
                got.append(self.one("MISSION_ITEM_INT"))
            else:
                self.send(self.cli.mission_request_encode(SYSID, COMPID, seq, mission_type))
                got.append(self.one("MISSION_ITEM"))
        self.send(self.cli.mission_ack_encode(SYSID, COMPID, 0, mission_type))
        assert self.take() == []
        return got


def wp(seq: int, dn: int = 0, de: int = 0, alt: float = 10.0, **kw) -> MissionItem:
    args = dict(seq=seq, frame=6, command=16, x=LAT + dn, y=LON + de, z=alt)
    args.update(kw)
    return MissionItem(**args)


def mission(n: int = 4) -> list[MissionItem]:
    items = [MissionItem(0, 6, 22, current=1, x=LAT, y=LON, z=15.0, param4=float("nan"))]
    items += [
        wp(i, dn=1000 * i, de=-700 * i, alt=10.0 + i, param1=2.0, param2=3.0)
        for i in range(1, n - 1)
    ]
    items.append(MissionItem(n - 1, 2, 20))
    return items


def from_int_msg(m, mission_type: int = 0) -> MissionItem:
    return MissionItem(
        m.seq, m.frame, m.command, m.current, m.autocontinue, m.param1, m.param2, m.param3,
        m.param4, m.x, m.y, m.z, m.mission_type,
    )  # fmt: skip


# ---------------------------------------------------------------- upload / download


def test_upload_then_download_equals_upload_with_nan_params():
    w = Wire()
    items = mission(5) + [
        MissionItem(5, 2, 178, param1=1.0, param2=7.5, param3=float("nan"), param4=float("nan")),
        MissionItem(6, 2, 177, param1=1.0, param2=2.0),
        MissionItem(7, 3, 19, param1=5.0, x=LAT, y=LON, z=20.0),
        MissionItem(8, 0, 21, x=LAT + 5, y=LON - 5, z=488.0, param4=float("nan")),
    ]
    assert w.upload(items) == ms.ACCEPTED
    assert w.changes == [(MISSION_TYPE_MISSION, "upload")]
    assert w.srv.version == 1 and w.srv.has_valid_mission
    stored = w.srv.items(MISSION_TYPE_MISSION)
    assert all(a.same_as(b) for a, b in zip(stored, items, strict=True))
    down = [from_int_msg(m) for m in w.download()]
    assert len(down) == len(items)
    for a, b in zip(down, items, strict=True):
        assert a.same_as(b), a.differences(b)
    assert math.isnan(down[0].param4) and math.isnan(down[5].param3)
    assert [m.current for m in down] == [1] + [0] * (len(items) - 1)
    assert w.srv.state == ms.IDLE


def test_download_in_float_mode_converts_int_frames_and_degrees():
    w = Wire()
    items = mission(3)
    assert w.upload(items) == ms.ACCEPTED
    down = w.download(use_int=False)
    assert [m.frame for m in down] == [3, 3, 2]
    assert down[1].x == pytest.approx((LAT + 1000) * 1e-7, abs=1e-6)
    assert down[1].y == pytest.approx((LON - 700) * 1e-7, abs=1e-6)
    assert down[1].z == pytest.approx(11.0)


def test_float_mission_item_upload_is_accepted_and_requests_switch_to_float():
    w = Wire()
    w.count(2)
    assert w.one("MISSION_REQUEST_INT").seq == 0
    w.send(
        w.cli.mission_item_encode(
            SYSID, COMPID, 0, 3, 22, 1, 1, 0, 0, 0, 0, 47.3977420, 8.5455940, 12.0
        )
    )
    req = w.one("MISSION_REQUEST")  # PX4 answers float items with float requests
    assert req.seq == 1
    w.send(w.cli.mission_item_encode(SYSID, COMPID, 1, 2, 20, 0, 1, 0, 0, 0, 0, 0, 0, 0))
    assert w.one("MISSION_ACK").type == ms.ACCEPTED
    st = w.srv.items()
    # MISSION_ITEM carries float32 degrees: ~4e-6 deg (40 degE7) resolution at this latitude
    assert abs(st[0].x - LAT) <= 40 and abs(st[0].y - LON) <= 40 and st[0].z == 12.0


def test_float_item_in_int_only_frame_is_unsupported_frame():
    w = Wire()
    w.count(1)
    w.take()
    w.send(w.cli.mission_item_encode(SYSID, COMPID, 0, 6, 16, 1, 1, 0, 0, 0, 0, 47.39, 8.54, 10.0))
    assert w.one("MISSION_ACK").type == ms.UNSUPPORTED_FRAME


def test_count_zero_clears_and_is_accepted():
    w = Wire()
    assert w.upload(mission(3)) == ms.ACCEPTED
    w.count(0)
    assert w.one("MISSION_ACK").type == ms.ACCEPTED
    assert w.srv.items() == [] and not w.srv.has_valid_mission
    assert w.changes[-1] == (MISSION_TYPE_MISSION, "clear")


# ---------------------------------------------------------------- ACK codes for bad input


@pytest.mark.parametrize(
    ("bad", "code"),
    [
        (MissionItem(1, 1, 16, x=10, y=10, z=-5.0), ms.UNSUPPORTED_FRAME),  # LOCAL_NED
        (MissionItem(1, 4, 16), ms.UNSUPPORTED_FRAME),  # LOCAL_ENU
        (MissionItem(1, 6, 31337, x=LAT, y=LON), ms.UNSUPPORTED),  # unknown command
        (MissionItem(1, 6, 20, x=LAT, y=LON), ms.UNSUPPORTED),  # RTL only in frame 2
        (MissionItem(1, 3, 178, param2=5.0), ms.UNSUPPORTED),  # CHANGE_SPEED only in frame 2
        (MissionItem(1, 2, 16), ms.UNSUPPORTED),  # waypoint needs a global frame
        (MissionItem(1, 2, 201, param1=3.0), ms.INVALID_PARAM1),  # ROI mode
        (MissionItem(1, 6, 5001, param1=4.0, x=LAT, y=LON), ms.ERROR),  # fence item in mission
    ],
)
def test_bad_item_aborts_with_px4_code_and_keeps_previous_mission(bad, code):
    w = Wire()
    good = mission(4)
    assert w.upload(good) == ms.ACCEPTED
    v = w.srv.version
    items = [MissionItem(0, 6, 22, current=1, x=LAT, y=LON, z=10.0), bad, wp(2)]
    assert w.upload(items) == code
    assert w.srv.state == ms.IDLE
    assert w.srv.version == v
    assert all(a.same_as(b) for a, b in zip(w.srv.items(), good, strict=True))
    # transfer aborted: a further item is answered with ERROR, not taken
    w.item(wp(2))
    assert w.one("MISSION_ACK").type == ms.ERROR
    assert len(w.srv.items()) == 4


def test_too_many_items_no_space():
    w = Wire(max_items=3)
    w.count(4)
    ack = w.one("MISSION_ACK")
    assert ack.type == ms.NO_SPACE and w.srv.state == ms.IDLE


def test_new_count_mid_transfer_is_error_and_the_transfer_goes_on_like_px4():
    """PX4's handle_mission_count in GETLIST past item 0: 'WPM: REJ. CMD: Busy', ACK ERROR,
    and the transfer continues (a late duplicate of the sender's own COUNT must not end it)."""
    w = Wire()
    items = mission(4)
    assert w.upload(items) == ms.ACCEPTED
    w.count(3)
    w.take()
    w.item(wp(0, alt=50.0))
    assert w.one("MISSION_REQUEST_INT").seq == 1
    w.count(3)
    assert w.one("MISSION_ACK").type == ms.ERROR
    assert w.srv.state != ms.IDLE
    assert all(a.same_as(b) for a, b in zip(w.srv.items(), items, strict=True))  # nothing half
    w.item(wp(1, alt=51.0))
    assert w.one("MISSION_REQUEST_INT").seq == 2
    w.item(wp(2, alt=52.0))
    assert w.one("MISSION_ACK").type == ms.ACCEPTED
    assert [i.z for i in w.srv.items()] == [50.0, 51.0, 52.0]


def test_count_from_another_client_mid_transfer_is_error_and_first_transfer_goes_on():
    w = Wire()
    w.count(2)
    w.take()
    w.set_client((254, 1))
    w.count(5)
    ack = w.one("MISSION_ACK")
    assert ack.type == ms.ERROR and (ack.target_system, ack.target_component) == (254, 1)
    w.set_client(GCS)
    w.item(wp(0))
    assert w.one("MISSION_REQUEST_INT").seq == 1
    w.item(wp(1))
    assert w.one("MISSION_ACK").type == ms.ACCEPTED


def test_item_beyond_count_is_invalid_sequence():
    w = Wire()
    w.count(2)
    w.take()
    w.item(wp(5))
    assert w.one("MISSION_ACK").type == ms.INVALID_SEQUENCE
    assert w.srv.state == ms.IDLE and w.srv.items() == []


def test_out_of_order_item_is_ignored_like_px4():
    w = Wire()
    w.count(3)
    w.take()
    w.item(wp(1))  # expected 0
    assert w.take() == []
    w.item(wp(0))
    assert w.one("MISSION_REQUEST_INT").seq == 1


def test_item_with_no_transfer_is_error():
    w = Wire()
    w.item(wp(0))
    assert w.one("MISSION_ACK").type == ms.ERROR


def test_duplicate_last_item_after_lost_ack_is_acked_again():
    w = Wire()
    items = [wp(0), wp(1)]
    assert w.upload(items) == ms.ACCEPTED
    w.item(items[1])  # client never saw the ACK and resends the last item
    assert w.one("MISSION_ACK").type == ms.ACCEPTED
    assert w.srv.version == 1


def test_wrong_mission_type_item_is_error_and_the_transfer_goes_on_like_px4():
    """PX4 (handle_mission_item_both): 'Unexpected mission type': ERROR, nothing else changes."""
    w = Wire()
    w.count(2, MISSION_TYPE_MISSION)
    w.take()
    w.item(wp(0, mission_type=MISSION_TYPE_RALLY, command=5100))
    assert w.one("MISSION_ACK").type == ms.ERROR
    assert w.srv.state != ms.IDLE
    w.item(wp(0))
    assert w.one("MISSION_REQUEST_INT").seq == 1
    w.item(wp(1))
    assert w.one("MISSION_ACK").type == ms.ACCEPTED


def test_misaddressed_and_foreign_messages_not_consumed():
    w = Wire()
    assert not w.send(w.cli.mission_count_encode(SYSID + 1, COMPID, 3, 0))
    assert not w.send(w.cli.mission_count_encode(SYSID, 42, 3, 0))
    assert not w.send(w.cli.heartbeat_encode(6, 8, 0, 0, 0))
    assert w.take() == [] and w.srv.state == ms.IDLE
    assert w.send(w.cli.mission_count_encode(SYSID, 0, 1, 0))  # broadcast component accepted
    req = w.one("MISSION_REQUEST_INT")
    assert (req.target_system, req.target_component) == GCS


# ---------------------------------------------------------------- retries and timeouts


def test_lost_request_is_repeated_after_250ms_and_upload_completes():
    w = Wire()
    items = mission(3)
    w.count(3)
    assert w.one("MISSION_REQUEST_INT").seq == 0
    w.tick(0.1)
    assert w.take() == []  # not yet
    w.tick(0.2)  # 300 ms since the request: re-request
    assert w.one("MISSION_REQUEST_INT").seq == 0
    w.item(items[0])
    assert w.one("MISSION_REQUEST_INT").seq == 1
    # this request is "lost": the client does not answer; the server asks again
    w.tick(0.3)
    assert w.one("MISSION_REQUEST_INT").seq == 1
    w.item(items[1])
    w.take()
    w.item(items[2])
    assert w.one("MISSION_ACK").type == ms.ACCEPTED
    w.tick(1.0)
    assert w.take() == []  # idle: no more requests


def test_repeated_count_before_first_item_re_requests_item_zero():
    w = Wire()
    w.count(2)
    w.take()
    w.count(2)  # our request was lost, the client repeats its COUNT
    assert w.one("MISSION_REQUEST_INT").seq == 0
    # PX4 looks at neither the count nor the type of a COUNT before item 0: a late duplicate
    # of an earlier COUNT (or another list) re-requests item 0 of the transfer under way
    w.count(3, MISSION_TYPE_FENCE)
    r = w.one("MISSION_REQUEST_INT")
    assert (r.seq, r.mission_type) == (0, MISSION_TYPE_MISSION)
    w.item(wp(0))
    assert w.one("MISSION_REQUEST_INT").seq == 1
    w.item(wp(1))
    assert w.one("MISSION_ACK").type == ms.ACCEPTED
    assert len(w.srv.items()) == 2


def test_upload_aborts_after_5s_silence_and_keeps_old_mission():
    w = Wire()
    old = mission(3)
    assert w.upload(old) == ms.ACCEPTED
    w.count(4)
    w.take()
    w.item(wp(0, alt=99.0))
    w.take()
    for _ in range(24):  # 4.8 s of polls at 0.2 s: requests keep coming
        w.tick(0.2)
    assert len(w.take("MISSION_REQUEST_INT")) >= 10
    assert w.srv.state == ms.GETLIST
    w.tick(0.5)
    w.take()
    assert w.srv.state == ms.IDLE
    assert all(a.same_as(b) for a, b in zip(w.srv.items(), old, strict=True))
    w.item(wp(1))
    assert w.one("MISSION_ACK").type == ms.ERROR
    w.tick(1.0)
    assert w.take() == []


def test_download_times_out_and_next_list_request_works():
    w = Wire()
    w.upload(mission(3))
    w.send(w.cli.mission_request_list_encode(SYSID, COMPID, 0))
    w.take()
    w.tick(5.5)
    assert w.srv.state == ms.IDLE
    assert len(w.download()) == 3


def test_download_repeat_request_resends_and_unexpected_seq_errors():
    w = Wire()
    w.upload(mission(4))
    w.send(w.cli.mission_request_list_encode(SYSID, COMPID, 0))
    w.take()
    w.send(w.cli.mission_request_int_encode(SYSID, COMPID, 0, 0))
    w.send(w.cli.mission_request_int_encode(SYSID, COMPID, 0, 0))  # item 0 got lost
    assert [m.seq for m in w.take("MISSION_ITEM_INT")] == [0, 0]
    w.send(w.cli.mission_request_int_encode(SYSID, COMPID, 3, 0))  # skips ahead
    assert w.one("MISSION_ACK").type == ms.ERROR
    assert w.srv.state == ms.IDLE


def test_request_without_transfer_is_silently_ignored():
    w = Wire()
    w.upload(mission(3))
    assert w.send(w.cli.mission_request_int_encode(SYSID, COMPID, 0, 0))
    assert w.take() == []


def test_mission_ack_cancel_stops_upload():
    w = Wire()
    w.count(3)
    w.take()
    w.send(w.cli.mission_ack_encode(SYSID, COMPID, ms.OPERATION_CANCELLED, 0))
    assert w.srv.state == ms.IDLE
    w.tick(1.0)
    assert w.take() == []


# ---------------------------------------------------------------- types, clear, set current


def fence_items() -> list[MissionItem]:
    sq = [(0, 0), (0, 20000), (20000, 20000), (20000, 0)]
    poly = [
        MissionItem(i, 5, 5001, param1=4.0, x=LAT + dn, y=LON + de, mission_type=1)
        for i, (dn, de) in enumerate(sq)
    ]
    circle = MissionItem(4, 5, 5004, param1=30.0, x=LAT + 10000, y=LON + 10000, mission_type=1)
    return poly + [circle]


def test_mission_fence_and_rally_are_stored_separately():
    w = Wire()
    m = mission(3)
    f = fence_items()
    r = [MissionItem(0, 6, 5100, x=LAT, y=LON, z=30.0, mission_type=2)]
    assert w.upload(m) == ms.ACCEPTED
    assert w.upload(f, MISSION_TYPE_FENCE) == ms.ACCEPTED
    assert w.upload(r, MISSION_TYPE_RALLY) == ms.ACCEPTED
    assert [len(w.srv.items(t)) for t in (0, 1, 2)] == [3, 5, 1]
    assert [w.srv.version_of(t) for t in (0, 1, 2)] == [1, 1, 1]
    down_f = [from_int_msg(x) for x in w.download(MISSION_TYPE_FENCE)]
    # fence points come back as PX4 stores them (reference 10.1; test_px4_readback.py)
    stored = [geofence.as_px4_stores(x) for x in f]
    assert all(a.same_as(b) for a, b in zip(down_f, stored, strict=True))
    assert [x.current for x in down_f] == [1, 0, 0, 0, 0]
    w.send(w.cli.mission_clear_all_encode(SYSID, COMPID, MISSION_TYPE_FENCE))
    ack = w.one("MISSION_ACK")
    assert (ack.type, ack.mission_type) == (ms.ACCEPTED, MISSION_TYPE_FENCE)
    assert [len(w.srv.items(t)) for t in (0, 1, 2)] == [3, 0, 1]
    w.send(w.cli.mission_clear_all_encode(SYSID, COMPID, 255))
    assert w.one("MISSION_ACK").type == ms.ACCEPTED
    assert [len(w.srv.items(t)) for t in (0, 1, 2)] == [0, 0, 0]


@pytest.mark.parametrize(
    ("mutate", "code"),
    [
        (lambda f: [f[0].__class__(**{**f[0].__dict__, "param1": 2.0})] + f[1:], ms.INVALID_PARAM1),
        (lambda f: f[:3] + f[4:], ms.INVALID_PARAM1),  # polygon cut short by a circle
        (lambda f: f[:4] + [f[4].__class__(**{**f[4].__dict__, "param1": 0.0})], ms.INVALID_PARAM1),
        (lambda f: f[:4] + [f[4].__class__(**{**f[4].__dict__, "command": 16})], ms.UNSUPPORTED),
        (lambda f: f[:4] + [f[4].__class__(**{**f[4].__dict__, "frame": 2})], ms.UNSUPPORTED_FRAME),
    ],
)
def test_bad_fence_rejected_and_old_fence_kept(mutate, code):
    w = Wire()
    good = fence_items()
    assert w.upload(good, MISSION_TYPE_FENCE) == ms.ACCEPTED
    bad = [MissionItem(**{**it.__dict__, "seq": i}) for i, it in enumerate(mutate(fence_items()))]
    assert w.upload(bad, MISSION_TYPE_FENCE) == code
    kept = [geofence.as_px4_stores(it) for it in good]
    assert all(a.same_as(b) for a, b in zip(w.srv.items(MISSION_TYPE_FENCE), kept, strict=True))


def test_rally_point_checks():
    w = Wire()
    ok = [MissionItem(0, 6, 5100, x=LAT, y=LON, z=30.0, mission_type=2)]
    assert w.upload(ok, MISSION_TYPE_RALLY) == ms.ACCEPTED
    assert w.upload([MissionItem(0, 6, 16, x=LAT, y=LON, mission_type=2)], 2) == ms.UNSUPPORTED
    assert w.upload([MissionItem(0, 1, 5100, mission_type=2)], 2) == ms.UNSUPPORTED_FRAME
    assert len(w.srv.items(2)) == 1


def test_unknown_mission_type_rejected():
    w = Wire()
    w.count(2, mission_type=7)
    assert w.one("MISSION_ACK").type == ms.INVALID
    with pytest.raises(ValueError, match="mission_type"):
        w.srv.items(7)


def test_set_current_replies_mission_current_and_marks_download():
    w = Wire()
    w.upload(mission(4))
    assert w.srv.current_seq == 0
    w.send(w.cli.mission_set_current_encode(SYSID, COMPID, 2))
    cur = w.one("MISSION_CURRENT")
    assert (cur.seq, cur.total, cur.mission_state) == (2, 4, 2)
    assert w.srv.current_seq == 2 and w.changes[-1] == (0, "current")
    assert [m.current for m in w.download()] == [0, 0, 1, 0]
    w.send(w.cli.mission_set_current_encode(SYSID, COMPID, 9))  # not in list: ignored
    assert w.take() == [] and w.srv.current_seq == 2


def test_mission_current_without_mission_is_px4_no_mission_form():
    w = Wire()
    m = w.srv.mission_current_msg()
    assert (m.seq, m.total, m.mission_state) == (0, 65535, 1)
    w.upload(mission(3))
    m = w.srv.mission_current_msg()
    assert (m.seq, m.total, m.mission_state) == (0, 3, 2)
    assert w.srv.mission_current_msg(3).mission_state == 3


def test_has_valid_mission_rejects_jump_to_missing_item():
    w = Wire()
    items = [wp(0), MissionItem(1, 2, 177, param1=7.0, param2=1.0)]
    assert w.upload(items) == ms.ACCEPTED  # PX4 accepts at upload; feasibility fails at start
    assert not w.srv.has_valid_mission


def test_constructor_rejects_bad_ids():
    with pytest.raises(ValueError, match="sysid"):
        MissionServer(lambda m: None, 0, 1)


# ---------------------------------------------------------------- property: lossy uploads


class LossyWire(Wire):
    """Wire whose datagrams are dropped by a seeded coin, both directions."""

    def __init__(self, rnd, loss: float) -> None:
        self.rnd, self.loss = rnd, loss
        super().__init__()

    def _deliver(self, msg) -> None:
        if self.rnd.random() >= self.loss:
            super()._deliver(msg)

    def send(self, msg) -> bool:
        if self.rnd.random() < self.loss:
            return False
        return super().send(msg)


@settings(max_examples=40, deadline=None)
@given(
    st.integers(1, 25),
    st.floats(0.0, 0.5),
    st.randoms(use_true_random=False),
)
def test_lossy_upload_is_all_or_nothing_and_completes_with_client_retries(n, loss, rnd):
    w = LossyWire(rnd, loss)
    old = mission(3)
    w.srv.store(MISSION_TYPE_MISSION, old)
    new = [wp(i, dn=10 * i, alt=5.0 + i) for i in range(n)]
    w.count(n)
    last_sent, last_item, result, restarts = w.now, None, None, 0
    for _ in range(4000):  # 0.05 s steps: at most 200 s of virtual time
        stored = w.srv.items()
        assert stored == old or stored == new  # never a half-applied list
        for m in w.take():
            if m.get_type() == "MISSION_ACK" and m.type == ms.ACCEPTED:
                result = m.type
            elif m.get_type() == "MISSION_ACK":  # e.g. the vehicle timed out: start again
                restarts += 1
                w.count(n)
                last_item, last_sent = None, w.now
            else:
                assert m.get_type() == "MISSION_REQUEST_INT"
                last_item = m.seq
                w.item(new[m.seq])
                last_sent = w.now
        if result is not None:
            break
        if w.now - last_sent > 0.6:  # client timeout: repeat what it sent last
            if last_item is None:
                w.count(n)
            else:
                w.item(new[last_item])
            last_sent = w.now
        w.tick(0.05)
    assert result == ms.ACCEPTED
    assert w.srv.items() == new
    assert restarts <= 5
