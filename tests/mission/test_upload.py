"""Upload to the mock fleet over real UDP: read-back equals upload, lossy links, failures
leave the previous mission in place, invalid missions upload nothing."""

from __future__ import annotations

import dataclasses

import pytest

from companion.core.mission_item import MissionItem
from companion.link.mavlink_link import MavLink
from companion.mission import load_mission, upload_cli
from companion.mission import upload as up
from companion.mission.items import VehicleItems, all_vehicle_items
from companion.mission.loader import load_mission_text
from companion.mission.upload import (
    ConnectionSpecError,
    default_connections,
    resolve_connections,
    upload_mission,
    upload_vehicle,
)
from companion.vehicle.mission_transfer import download, verify
from sitl_mock.faults import FaultConfig
from sitl_mock.testing import fleet_in_thread, running_fleet

from .conftest import MISSIONS, PORTS

pytestmark = pytest.mark.timeout(90)


PAIR = """\
name: pair
vehicles:
  - {id: 1, role: leader, start: [0, 0, 0]}
  - {id: 2, start: [-5, 0, 0]}
formation: {leader: 1, shape: line_astern, spacing: 5}
route:
  waypoints:
    - {pos: [20, 0, 8], speed: 3}
    - {pos: [20, 20, 8], hold: 3}
rally_points: [[0, 10, 12]]
geofence:
  inclusion:
    - polygon: [[-30, -30], [60, -30], [60, 60], [-30, 60]]
  exclusion:
    - circle: {center: [40, 40], radius: 5}
end_action: rtl
"""


def conns(mission, base: int) -> dict[int, str]:
    return {vid: f"udpin://127.0.0.1:{base + i}" for i, vid in enumerate(mission.ids)}


def stored(fleet, vid: int) -> dict[int, list[MissionItem]]:
    v = fleet.vehicle(vid)
    return {t: v.mission.items(t) for t in (0, 1, 2)}


def same(actual: list[MissionItem], expected: list[MissionItem]) -> bool:
    """What the vehicle keeps equals what was sent, in the fields PX4 stores for the type
    (a fence reads back with autocontinue 0 and current 1 on seq 0: reference 10.1)."""
    return verify(expected, actual) == []


async def test_upload_then_download_equals() -> None:
    m = load_mission(MISSIONS / "demo.yaml")
    base = PORTS.block(3)
    want = all_vehicle_items(m)
    seen: list[tuple[int, str]] = []
    async with running_fleet(3, base_port=base) as fleet:
        res = await upload_mission(
            m, conns(m, base), progress=lambda v, ph, d, t: seen.append((v, ph))
        )
        assert [r.vehicle_id for r in res] == [1, 2, 3]
        assert all(r.ok for r in res), "\n".join(r.summary() for r in res)
        for vid in m.ids:
            got = stored(fleet, vid)
            for t, items in want[vid].lists().items():
                assert same(got[t], items)
        # read back independently with our own link
        link = MavLink(f"udpin://127.0.0.1:{base + 1}", sysid=254, compid=190)
        await link.start()
        try:
            await link.wait_heartbeat(2, timeout=5)
            back = await download(link, 0, sysid=2)
        finally:
            await link.close()
        assert same(back, want[2].mission)
    assert {ph for _, ph in seen} >= {"mission upload", "geofence read-back"}
    # concurrent, not one after another: vehicle 3 starts before vehicle 1 is done
    order = [v for v, _ in seen]
    assert order.index(3) < len(order) - 1 - order[::-1].index(1)


async def test_upload_over_lossy_link() -> None:
    m2 = load_mission_text(PAIR, "pair.yaml")
    base = PORTS.block(2)
    want = all_vehicle_items(m2)
    async with running_fleet(2, base_port=base, faults=FaultConfig(loss=0.2), seed=3) as fleet:
        res = await upload_mission(m2, conns(m2, base), heartbeat_timeout_s=8)
        assert all(r.ok for r in res), "\n".join(r.summary() for r in res)
        for vid in m2.ids:
            assert same(stored(fleet, vid)[0], want[vid].mission)
            assert same(stored(fleet, vid)[1], want[vid].fence)
            assert same(stored(fleet, vid)[2], want[vid].rally) and want[vid].rally


async def test_rejected_upload_keeps_previous_and_rolls_back() -> None:
    m = load_mission(MISSIONS / "demo.yaml")
    base = PORTS.block(1)
    good = all_vehicle_items(m)[1]
    async with running_fleet(1, base_port=base) as fleet:
        link = MavLink(f"udpin://127.0.0.1:{base}", sysid=255, compid=190)
        await link.start()
        try:
            first = await upload_vehicle(link, "u", good)
            assert first.ok
            # a new, valid fence, then a mission PX4 refuses (an item in the local frame):
            # the mission keeps the old one, and the fence already replaced is rolled back
            new_fence = [dataclasses.replace(i, x=i.x + 100) for i in good.fence]
            new_mission = [dataclasses.replace(i, z=i.z + 5.0) for i in good.mission]
            bad = [dataclasses.replace(new_mission[0], frame=1)] + new_mission[1:]
            res = await upload_vehicle(link, "u", VehicleItems(1, bad, new_fence, []))
            assert not res.ok and res.message == "mission failed"
            names = [r.name for r in res.lists]
            assert names == ["geofence", "rally", "mission"]
            assert "rolled back" in res.lists[0].message and not res.lists[0].ok
            assert "UNSUPPORTED_FRAME" in res.lists[2].message
            assert "keeps its previous mission" in res.lists[2].message
            got = stored(fleet, 1)
            assert same(got[0], good.mission)
            assert same(got[1], good.fence)  # the new fence was put back to the old one
            # a fence PX4 refuses (a 2-vertex polygon): nothing after it is touched
            bad_fence = [dataclasses.replace(i, param1=2.0) for i in good.fence[:2]]
            res = await upload_vehicle(link, "u", VehicleItems(1, new_mission, bad_fence, []))
            assert not res.ok and [r.name for r in res.lists] == ["geofence"]
            assert "keeps its previous geofence" in res.lists[0].message
            assert same(stored(fleet, 1)[0], good.mission)
            assert same(stored(fleet, 1)[1], good.fence)
        finally:
            await link.close()


async def test_read_back_mismatch_restores_previous(monkeypatch: pytest.MonkeyPatch) -> None:
    m = load_mission(MISSIONS / "demo.yaml")
    base = PORTS.block(1)
    good = all_vehicle_items(m)[1]
    changed = [dataclasses.replace(i, param1=i.param1 + 1.0) for i in good.mission]
    async with running_fleet(1, base_port=base) as fleet:
        link = MavLink(f"udpin://127.0.0.1:{base}", sysid=255, compid=190)
        await link.start()
        try:
            assert (await upload_vehicle(link, "u", good)).ok
            calls = {"n": 0}
            real_verify = up.verify

            def flaky_verify(expected, actual):
                # the first read-back of the mission list "differs"
                if expected and expected[0].mission_type == 0:
                    calls["n"] += 1
                    if calls["n"] == 1:
                        return ["item 0: param1: 1.0 != 2.0"]
                return real_verify(expected, actual)

            monkeypatch.setattr(up, "verify", flaky_verify)
            res = await upload_vehicle(link, "u", VehicleItems(1, changed, good.fence, []))
            assert not res.ok
            mission_result = res.lists[-1]
            assert mission_result.name == "mission"
            assert "read-back differs" in mission_result.message
            assert "previous mission (6 items) was put back" in mission_result.message
            assert same(stored(fleet, 1)[0], good.mission)
        finally:
            await link.close()


async def test_no_heartbeat_uploads_nothing() -> None:
    m1 = load_mission_text(PAIR, "pair.yaml")
    port = PORTS.block(1)
    url = f"udpin://127.0.0.1:{port}"
    res = await upload_mission(m1, {1: url, 2: url}, heartbeat_timeout_s=0.5)
    assert [r.vehicle_id for r in res] == [1, 2]
    assert all(not r.ok and "nothing uploaded" in r.message for r in res)


def test_connection_specs() -> None:
    m = load_mission(MISSIONS / "demo.yaml")
    assert default_connections(m) == {
        1: "udpin://0.0.0.0:14540",
        2: "udpin://0.0.0.0:14541",
        3: "udpin://0.0.0.0:14542",
    }
    assert set(resolve_connections(m, ["udpin://0.0.0.0:14550"]).values()) == {
        "udpin://0.0.0.0:14550"
    }
    r = resolve_connections(m, ["2=udpout://10.0.0.2:14540"])
    assert r[2] == "udpout://10.0.0.2:14540" and r[1] == "udpin://0.0.0.0:14540"
    bad_specs = (["a", "b"], ["9=udpin://0.0.0.0:1"], ["x=udpin://0.0.0.0:1"], ["udp://h:1"])
    for bad in bad_specs:
        with pytest.raises(ConnectionSpecError):
            resolve_connections(m, bad)


def test_upload_cli_against_fleet(capsys: pytest.CaptureFixture[str]) -> None:
    base = PORTS.block(3)
    with fleet_in_thread(3, base_port=base) as ft:
        urls = [f"udpin://127.0.0.1:{base + i}" for i in range(3)]
        args = [str(MISSIONS / "demo.yaml"), "--no-progress", "--timeout", "5"]
        for u in urls:
            args += ["--connect", u]
        assert upload_cli.main(args) == 0
        out = capsys.readouterr().out
        assert "all 3 vehicles uploaded and verified" in out
        assert ft.call(lambda: len(ft.fleet.vehicle(3).mission.items(0))) == 6
        # two URLs for three vehicles is a usage error; nothing is sent
        assert (
            upload_cli.main(
                [str(MISSIONS / "demo.yaml"), "--connect", urls[0], "--connect", urls[1]]
            )
            == 2
        )
