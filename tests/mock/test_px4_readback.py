"""What a download returns after an upload, as measured on PX4 (reference 10 and 10.1).

Fence points: command, param1, param2, x, y, z kept; frame GLOBAL_INT, autocontinue 0,
param3/param4 0, ``current`` 1 on seq 0. Mission items and rally points: field for field.
"""

from __future__ import annotations

import pytest

from companion.core.mission_item import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, MissionItem
from sitl_mock import mission_server as ms

from .test_mission_server import LAT, LON, Wire, from_int_msg

NAN = float("nan")


pytestmark = pytest.mark.px4("§10.1")


def polygon(frame: int, autocontinue: int, z: float = 0.0, p3: float = 0.0, p4: float = 0.0):
    sq = [(0, 0), (0, 20000), (20000, 20000), (20000, 0)]
    return [
        MissionItem(i, frame, 5001, 0, autocontinue, 4.0, 0.0, p3, p4, LAT + dn, LON + de, z, 1)
        for i, (dn, de) in enumerate(sq)
    ]


def fields(m) -> tuple:
    return (m.frame, m.command, m.current, m.autocontinue, m.param1, m.param2, m.param3, m.param4)


def test_fence_sent_in_frame_0_with_autocontinue_reads_back_as_px4_stores_it():
    w = Wire()
    sent = polygon(frame=0, autocontinue=1)
    assert w.upload(sent, MISSION_TYPE_FENCE) == ms.ACCEPTED
    down = w.download(MISSION_TYPE_FENCE)
    assert [fields(m) for m in down] == [
        (5, 5001, 1 if i == 0 else 0, 0, 4.0, 0.0, 0.0, 0.0) for i in range(4)
    ]
    assert [(m.x, m.y, m.z) for m in down] == [(it.x, it.y, it.z) for it in sent]


def test_fence_param3_param4_zeroed_z_and_group_kept():
    w = Wire()
    sent = polygon(frame=5, autocontinue=0, z=15.0, p3=7.0, p4=9.0)
    sent = [MissionItem(**{**it.__dict__, "param2": 1.0}) for it in sent]  # inclusion group 1
    assert w.upload(sent, MISSION_TYPE_FENCE) == ms.ACCEPTED
    down = w.download(MISSION_TYPE_FENCE)
    assert {(m.param3, m.param4) for m in down} == {(0.0, 0.0)}
    assert {(m.z, m.param2, m.param1) for m in down} == {(15.0, 1.0, 4.0)}
    circle = [MissionItem(0, 6, 5004, 0, 1, 30.0, 0.0, 3.0, 4.0, LAT, LON, 20.0, 1)]
    assert w.upload(circle, MISSION_TYPE_FENCE) == ms.ACCEPTED
    (c,) = w.download(MISSION_TYPE_FENCE)
    assert fields(c) == (6, 5004, 1, 0, 30.0, 0.0, 0.0, 0.0) and c.z == 20.0


def test_mission_and_rally_items_read_back_field_for_field():
    w = Wire()
    mission = [
        MissionItem(0, 6, 22, 1, 1, 0.0, 0.0, 0.0, NAN, LAT, LON, 10.0),
        MissionItem(1, 6, 16, 0, 1, 2.0, 3.0, 0.0, NAN, LAT + 3000, LON, 10.0),
        MissionItem(2, 2, 178, 0, 1, 1.0, 4.0, -1.0, 0.0, 0, 0, 0.0),
        MissionItem(3, 6, 19, 0, 1, 5.0, 0.0, 0.0, NAN, LAT + 6000, LON, 10.0),
        MissionItem(4, 2, 20, 0, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0),
    ]
    assert w.upload(mission) == ms.ACCEPTED
    got = [from_int_msg(m) for m in w.download()]
    assert all(a.same_as(b) for a, b in zip(got, mission, strict=True))
    rally = [MissionItem(0, 6, 5100, 1, 1, 0.0, 0.0, 0.0, 0.0, LAT, LON, 30.0, 2)]
    assert w.upload(rally, MISSION_TYPE_RALLY) == ms.ACCEPTED
    got = [from_int_msg(m, 2) for m in w.download(MISSION_TYPE_RALLY)]
    assert got[0].same_as(rally[0])
