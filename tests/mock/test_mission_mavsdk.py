"""Mission protocol against the running mock fleet over real UDP on 127.0.0.1.

MAVSDK 4.1's MissionRawAsync as the client (upload, download, clear, geofence, start with
progress), pymavlink's mavutil for the bad-item ACK codes and the lossy-link upload.
Ports: from the suite's helper (tests/agent/ports.py).
"""

from __future__ import annotations

import asyncio
import math
import time

import pytest
from mavsdk.asyncio import Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.component_type import ComponentType
from mavsdk.plugins.mission_raw import MissionItem as RawItem
from mavsdk.plugins.mission_raw import MissionRawError, MissionRawResult
from pymavlink import mavutil

from companion.core.geodesy import DEFAULT_HOME
from companion.core.mission_item import stored_fields
from sitl_mock.faults import FaultConfig
from sitl_mock.modes import FlightMode
from sitl_mock.testing import fleet_in_thread, running_fleet, wait_until
from tests.agent.ports import FLEET

pytestmark = pytest.mark.timeout(90)
PORTS = FLEET
NAN = float("nan")


def ll(n: float, e: float) -> tuple[int, int]:
    lat, lon, _ = DEFAULT_HOME.to_int7([n, e, 0.0])
    return lat, lon


def raw(seq, frame, cmd, p=(0.0, 0.0, 0.0, 0.0), x=0, y=0, z=0.0, current=0, mtype=0):
    return RawItem(seq, frame, cmd, current, 1, p[0], p[1], p[2], p[3], x, y, z, mtype)


def short_mission() -> list[RawItem]:
    x, y = ll(12.0, 6.0)
    return [
        raw(0, 6, 22, (0, 0, 0, NAN), *ll(0.0, 0.0), z=4.0, current=1),
        raw(1, 2, 178, (1.0, 6.0, -1.0, 0.0)),
        raw(2, 6, 16, (0.0, 1.5, 0.0, NAN), x, y, 4.0),
        raw(3, 6, 21, (0, 0, 0, NAN), x, y, 0.0),
    ]


def square_fence(mtype: int = 1, count: float = 4.0) -> list[RawItem]:
    corners = [(-200.0, -200.0), (-200.0, 200.0), (200.0, 200.0), (200.0, -200.0)]
    return [
        raw(i, 5, 5001, (count, 0, 0, 0), *ll(n, e), mtype=mtype)
        for i, (n, e) in enumerate(corners)
    ]


def fields(it) -> tuple:
    return (it.seq, it.frame, it.command, it.autocontinue, it.param1, it.param2, it.param3,
            it.param4, it.x, it.y, it.z, it.mission_type)  # fmt: skip


def same(a, b) -> bool:
    for u, v in zip(fields(a), fields(b), strict=True):
        if isinstance(u, float) and math.isnan(u) and math.isnan(v):
            continue
        if isinstance(u, float) and abs(u - v) <= 1e-4:
            continue
        if u != v:
            return False
    return True


class Client:
    """One MAVSDK ground station connected to vehicle 0 of a fleet."""

    def __init__(self, port: int) -> None:
        self.port = port

    async def __aenter__(self) -> Client:
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        self._m = Mavsdk(cfg)
        await self._m.__aenter__()
        await self._m.add_any_connection(f"udpin://127.0.0.1:{self.port}")
        self.system = await self._m.first_autopilot(timeout_s=5.0)
        assert self.system is not None, "MAVSDK found no autopilot"
        self.mission = MissionRawAsync(self.system)
        return self

    async def __aexit__(self, *exc) -> None:
        await self._m.__aexit__(*exc)


async def test_mavsdk_upload_download_roundtrip_clear_and_bad_items():
    base = PORTS.block(1)
    async with running_fleet(1, base) as fleet, Client(base) as c:
        srv = fleet.vehicle(1).mission
        items = short_mission()
        await c.mission.upload_mission(items)
        assert len(srv.items(0)) == 4 and srv.has_valid_mission
        down = await c.mission.download_mission()
        assert len(down) == len(items)
        for a, b in zip(down, items, strict=True):
            assert same(a, b), (fields(a), fields(b))
        assert math.isnan(down[0].param4)
        version = srv.version

        with pytest.raises(MissionRawError) as exc:  # LOCAL_NED frame
            await c.mission.upload_mission([raw(0, 1, 16, current=1)])
        assert exc.value.result == MissionRawResult.UNSUPPORTED
        with pytest.raises(MissionRawError):  # RTL in a global frame
            await c.mission.upload_mission([raw(0, 6, 20, x=1, y=1, current=1)])
        assert srv.version == version  # failed uploads left the mission alone
        down = await c.mission.download_mission()
        assert [d.command for d in down] == [22, 178, 16, 21]

        await c.mission.clear_mission()
        assert srv.items(0) == [] and not srv.has_valid_mission
        assert await c.mission.download_mission() == []


async def test_mavsdk_geofence_upload_validated():
    base = PORTS.block(1)
    async with running_fleet(1, base) as fleet, Client(base) as c:
        srv = fleet.vehicle(1).mission
        await c.mission.upload_geofence(square_fence())
        assert [it.command for it in srv.items(1)] == [5001] * 4
        with pytest.raises(MissionRawError) as exc:
            await c.mission.upload_geofence(square_fence(count=2.0)[:2])
        assert exc.value.result == MissionRawResult.INVALID_ARGUMENT
        assert len(srv.items(1)) == 4  # the good fence stays
        fence = await c.mission.download_geofence()
        assert [f.command for f in fence] == [5001] * 4
        # as PX4 stores a fence (reference 10.1): autocontinue 0, current 1 on seq 0, the rest kept
        kept = stored_fields(1)
        for got, sent in zip(fence, square_fence(), strict=True):
            assert [getattr(got, f) for f in kept] == [getattr(sent, f) for f in kept]
            assert got.autocontinue == 0 and got.current == (1 if got.seq == 0 else 0)


def _mavutil_upload(conn, items, timeout: float = 20.0, retry_s: float = 0.6) -> tuple[int, int]:
    """A client upload with the client-side retries a lossy link needs.

    Returns (ACK type, number of item requests the vehicle sent)."""
    target = (1, 1)
    deadline = time.monotonic() + timeout
    conn.mav.mission_count_send(*target, len(items), 0)
    last_sent = time.monotonic()
    last_seq = None
    requests = 0
    while time.monotonic() < deadline:
        m = conn.recv_match(
            type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
            timeout=0.1,
            blocking=True,
        )
        if m is None:
            if time.monotonic() - last_sent > retry_s:  # our COUNT or the final ACK got lost
                if last_seq is None:
                    conn.mav.mission_count_send(*target, len(items), 0)
                else:
                    it = items[last_seq]
                    conn.mav.mission_item_int_send(*target, *it)
                last_sent = time.monotonic()
            continue
        if m.get_type() == "MISSION_ACK":
            return m.type, requests
        requests += 1
        last_seq = m.seq
        conn.mav.mission_item_int_send(*target, *items[m.seq])
        last_sent = time.monotonic()
    raise AssertionError("upload did not finish")


def _items_tuples(n: int) -> list[tuple]:
    out = []
    for i in range(n):
        x, y = ll(5.0 * i, 0.0)
        out.append((i, 6, 16 if i else 22, 1 if i == 0 else 0, 1, 0.0, 0.0, 0.0, NAN, x, y, 5.0, 0))
    return out


def test_mavutil_bad_items_get_px4_ack_codes():
    base = PORTS.block(1)
    with fleet_in_thread(1, base) as ft:
        conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{base}", source_system=255, source_component=190, dialect="common"
        )
        try:
            assert conn.wait_heartbeat(timeout=5) is not None
            good = _items_tuples(3)
            assert _mavutil_upload(conn, good)[0] == 0
            cases = [
                ((0, 1, 16, 1, 1, 0, 0, 0, 0, 0, 0, -5.0, 0), 2),  # UNSUPPORTED_FRAME
                ((0, 6, 31000, 1, 1, 0, 0, 0, 0, 1, 1, 5.0, 0), 3),  # UNSUPPORTED
                ((0, 3, 178, 1, 1, 1, 5, 0, 0, 0, 0, 0, 0), 3),  # CHANGE_SPEED not in frame 2
            ]
            for bad, code in cases:
                assert _mavutil_upload(conn, [bad, good[1]])[0] == code
            conn.mav.mission_count_send(1, 1, 600, 0)  # > 500 items
            ack = conn.recv_match(type="MISSION_ACK", timeout=2, blocking=True)
            assert ack is not None and ack.type == 4  # NO_SPACE
            stored = ft.call(lambda: ft.fleet.vehicle(1).mission.items(0))
            assert [it.command for it in stored] == [22, 16, 16]
        finally:
            conn.close()


def test_mavutil_upload_survives_20_percent_loss():
    base = PORTS.block(1)
    with fleet_in_thread(1, base, faults=FaultConfig(loss=0.2), seed=3) as ft:
        conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{base}", source_system=255, source_component=190, dialect="common"
        )
        try:
            assert conn.wait_heartbeat(timeout=5) is not None
            items = _items_tuples(30)
            ack, requests = _mavutil_upload(conn, items, timeout=40.0)
            assert ack == 0
            assert requests > len(items)  # lost items/requests were asked for again
            stored = ft.call(lambda: ft.fleet.vehicle(1).mission.items(0))
            assert len(stored) == 30
            assert [(s.x, s.y) for s in stored] == [(it[9], it[10]) for it in items]
        finally:
            conn.close()


async def test_mavsdk_upload_survives_20_percent_loss():
    base = PORTS.block(1)
    async with running_fleet(1, base, faults=FaultConfig(loss=0.2), seed=5) as fleet:
        async with Client(base) as c:
            items = short_mission() * 1
            for attempt in range(3):  # MAVSDK's own retries cover most losses; allow re-runs
                try:
                    await c.mission.upload_mission(items)
                    break
                except MissionRawError:
                    if attempt == 2:
                        raise
            srv = fleet.vehicle(1).mission
            assert [it.command for it in srv.items(0)] == [22, 178, 16, 21]


# PX4 parameters that shorten the real-time flight (same phases, quicker)
QUICK = {"MPC_TKO_SPEED": 3.0, "MPC_LAND_SPEED": 2.0, "MPC_LAND_ALT2": 1.0, "COM_SPOOLUP_TIME": 0.2}


async def test_mavsdk_start_mission_progress_to_the_end():
    base = PORTS.block(1)
    async with running_fleet(1, base, params=QUICK) as fleet, Client(base) as c:
        v = fleet.vehicle(1)
        items = short_mission()
        await c.mission.upload_mission(items)
        action = ActionAsync(c.system)
        await wait_until(lambda: v.mission.has_valid_mission, 2.0, what="mission stored")
        await action.arm()
        await c.mission.start_mission()
        seen: list[tuple[int, int]] = []

        async def watch() -> None:
            async for p in c.mission.subscribe_mission_progress():
                seen.append((p.current, p.total))
                if p.total == len(items) and p.current >= p.total:
                    return

        await asyncio.wait_for(watch(), timeout=45.0)
        currents = [cur for cur, tot in seen if tot == len(items)]
        assert currents == sorted(currents), seen  # progress only moves forward
        assert currents[-1] == len(items)
        assert len(set(currents)) >= 3
        # the vehicle landed at the LAND item's position
        assert math.hypot(v.pos[0] - 12.0, v.pos[1] - 6.0) < 2.5
        await wait_until(lambda: v.landed, 10.0, what="landed")


async def test_mavsdk_set_current_item_and_rally_points():
    base = PORTS.block(1)
    async with running_fleet(1, base) as fleet, Client(base) as c:
        srv = fleet.vehicle(1).mission
        await c.mission.upload_mission(short_mission())
        await c.mission.set_current_mission_item(2)
        assert srv.current_seq == 2
        down = await c.mission.download_mission()
        assert [d.current for d in down] == [0, 0, 1, 0]
        rally = [raw(0, 6, 5100, (0, 0, 0, 0), *ll(30.0, -20.0), z=25.0, mtype=2)]
        await c.mission.upload_rally_points(rally)
        assert [it.command for it in srv.items(2)] == [5100]
        back = await c.mission.download_rallypoints()
        assert len(back) == 1 and same(back[0], rally[0])
        assert len(srv.items(0)) == 4  # each type stored on its own


def test_mavutil_float_mission_item_upload_and_download():
    """Older clients (MISSION_ITEM with float degrees) work as with PX4."""
    base = PORTS.block(1)
    with fleet_in_thread(1, base) as ft:
        conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{base}", source_system=255, source_component=190, dialect="common"
        )
        try:
            assert conn.wait_heartbeat(timeout=5) is not None
            pts = [(47.3977420, 8.5455940, 10.0), (47.3980000, 8.5460000, 12.0)]
            conn.mav.mission_count_send(1, 1, len(pts), 0)
            got_ack = None
            deadline = time.monotonic() + 10
            while got_ack is None and time.monotonic() < deadline:
                m = conn.recv_match(
                    type=["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"],
                    timeout=1,
                    blocking=True,
                )
                if m is None:
                    continue
                if m.get_type() == "MISSION_ACK":
                    got_ack = m.type
                    break
                lat, lon, alt = pts[m.seq]
                conn.mav.mission_item_send(
                    1, 1, m.seq, 3, 16, int(m.seq == 0), 1, 0, 0, 0, 0, lat, lon, alt
                )
            assert got_ack == 0
            stored = ft.call(lambda: ft.fleet.vehicle(1).mission.items(0))
            assert [(s.frame, s.command) for s in stored] == [(3, 16), (3, 16)]
            assert abs(stored[1].x - 473980000) <= 40 and abs(stored[1].y - 85460000) <= 40
            conn.mav.mission_request_list_send(1, 1, 0)
            cnt = conn.recv_match(type="MISSION_COUNT", timeout=3, blocking=True)
            assert cnt is not None and cnt.count == 2
            conn.mav.mission_request_send(1, 1, 0, 0)
            first = conn.recv_match(type="MISSION_ITEM", timeout=3, blocking=True)
            assert first is not None and first.seq == 0 and first.current == 1
            conn.mav.mission_request_send(1, 1, 1, 0)
            item = conn.recv_match(type="MISSION_ITEM", timeout=3, blocking=True)
            assert item is not None and item.seq == 1 and item.frame == 3
            assert abs(item.x - 47.398) < 1e-5 and abs(item.y - 8.546) < 1e-5 and item.z == 12.0
            conn.mav.mission_ack_send(1, 1, 0, 0)
        finally:
            conn.close()


async def test_mavsdk_uploaded_fence_breach_triggers_gf_action_rtl():
    base = PORTS.block(1)
    params = {**QUICK, "GF_ACTION": 3, "RTL_RETURN_ALT": 6.0}
    async with running_fleet(1, base, params=params) as fleet, Client(base) as c:
        v = fleet.vehicle(1)
        corners = [(-10.0, -10.0), (-10.0, 10.0), (10.0, 10.0), (10.0, -10.0)]
        fence = [
            raw(i, 5, 5001, (4.0, 0, 0, 0), *ll(n, e), mtype=1) for i, (n, e) in enumerate(corners)
        ]
        await c.mission.upload_geofence(fence)
        out = ll(40.0, 0.0)
        await c.mission.upload_mission(
            [
                raw(0, 6, 22, (0, 0, 0, NAN), *ll(0.0, 0.0), z=4.0, current=1),
                raw(1, 6, 16, (0, 1.0, 0, NAN), *out, 4.0),
            ]
        )
        await ActionAsync(c.system).arm()
        await c.mission.start_mission()
        await wait_until(lambda: v.mode == FlightMode.RTL, 30.0, what="RTL on fence breach")
        assert any("Geofence breached" in t for _, _, t in v.statustexts)
        assert 9.0 < v.pos[0] < 25.0  # left the 10 m square, then turned back
        await wait_until(lambda: v.landed, 30.0, what="landed at home")
        assert math.hypot(v.pos[0], v.pos[1]) < 2.5
