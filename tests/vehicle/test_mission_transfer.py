"""Mission transfer client against the fake PX4, clean and 20 % lossy."""

from __future__ import annotations

import math

import pytest

from companion.link import MavLink
from companion.vehicle import MissionItem, MissionTransferError, Vehicle
from companion.vehicle import mission_transfer as mt
from tests.agent.ports import free_port
from tests.vehicle.fake_px4 import FakePx4


def mission(n: int, mission_type: int = 0) -> list[MissionItem]:
    items = []
    for i in range(n):
        items.append(
            MissionItem(
                seq=i, frame=6, command=16 if mission_type == 0 else 5100, current=int(i == 0),
                param1=float(i), param2=2.0, param4=math.nan,
                x=473977420 + 100 * i, y=85455940 - 50 * i, z=10.0 + i, mission_type=mission_type,
            )
        )  # fmt: skip
    return items


async def setup(port: int, loss: float = 0.0):
    fake = await FakePx4(port, loss=loss, seed=port).start()
    link = await MavLink(f"udpout://127.0.0.1:{port}", sysid=1, heartbeat_hz=2.0).start()
    v = Vehicle(link, 1)
    await v.wait_connected(timeout=5.0)
    return fake, link, v


async def test_upload_download_roundtrip_with_progress() -> None:
    fake, link, v = await setup(free_port())
    try:
        items = mission(6)
        seen: list[tuple[int, int]] = []
        await mt.upload(v, items, 0, progress=lambda d, n: seen.append((d, n)))
        assert seen[-1] == (6, 6) and len(fake.mission[0]) == 6
        back = await mt.download(link, 0, sysid=1)  # via the link, naming the vehicle
        assert mt.verify(items, back) == []
        rally = mission(2, 2)
        await mt.upload_verified(v, rally, 2)
        assert len(fake.mission[2]) == 2 and len(fake.mission[0]) == 6
        await mt.clear(v, 0)
        assert fake.mission[0] == [] and await mt.download(v, 0) == []
    finally:
        v.close()
        await link.close()
        fake.close()


async def test_rejected_item_names_ack_code() -> None:
    fake, link, v = await setup(free_port())
    try:
        items = mission(3)
        bad = [items[0], MissionItem(seq=1, frame=9, command=16), items[2]]
        with pytest.raises(MissionTransferError) as info:
            await mt.upload(v, bad, 0)
        assert info.value.code_name == "MAV_MISSION_UNSUPPORTED_FRAME"
        # a refusal says what the autopilot said with it: here nothing, and that is said
        assert "PX4 sent no STATUSTEXT or EVENT within 0.5 s" in str(info.value)
        fake.reject_words = [("text", 3, "Mission rejected: unsupported frame")]
        with pytest.raises(MissionTransferError) as info:  # the same refusal, with words
            await mt.upload(link, bad, 0, sysid=1)
        assert '"Mission rejected: unsupported frame" (STATUSTEXT error)' in str(info.value)
    finally:
        v.close()
        await link.close()
        fake.close()


async def test_bad_input_rejected_before_sending() -> None:
    fake, link, v = await setup(free_port())
    try:
        with pytest.raises(ValueError, match="seq 5"):
            await mt.upload(v, [MissionItem(seq=5, frame=6, command=16)], 0)
        with pytest.raises(ValueError, match="mission_type 0, uploading type 1"):
            await mt.upload(v, mission(1), 1)
        assert fake._upload is None
    finally:
        v.close()
        await link.close()
        fake.close()


async def test_lossy_link_upload_and_readback() -> None:
    fake, link, v = await setup(free_port(), loss=0.2)
    try:
        items = mission(8)
        await mt.upload(v, items, 0, timeout_s=0.25)
        back = await mt.download(v, 0, timeout_s=0.25)
        assert mt.verify(items, back) == []
        fence = mission(4, 1)
        await mt.upload_verified(v, fence, 1, timeout_s=0.25)
        assert len(fake.mission[1]) == 4
    finally:
        v.close()
        await link.close()
        fake.close()


async def test_verify_reports_differences() -> None:
    a = mission(2)
    b = [a[0], MissionItem(**{**a[1].__dict__, "z": 99.0})]
    diffs = mt.verify(a, b)
    assert diffs == ["item 1 (MAV_CMD_NAV_WAYPOINT): z uploaded 11.0, read back 99.0"]
    assert "count" in mt.verify(a, a[:1])[0]


def test_verify_compares_what_px4_keeps_per_mission_type() -> None:
    import dataclasses

    sent = [
        MissionItem(
            seq=i, frame=0, command=5001, autocontinue=1, param1=4.0, param3=7.0, param4=9.0,
            x=473977420 + i, y=85455940, z=15.0, mission_type=1,
        )
        for i in range(4)
    ]  # fmt: skip
    # as PX4 stores them (reference 10.1): GLOBAL_INT, autocontinue 0, p3/p4 zero, current on 0
    kept = [
        dataclasses.replace(
            it, frame=5, autocontinue=0, param3=0.0, param4=0.0, current=int(it.seq == 0)
        )
        for it in sent
    ]
    assert mt.verify(sent, kept) == []
    moved = [*kept[:2], dataclasses.replace(kept[2], y=85455941), kept[3]]
    assert mt.verify(sent, moved) == [
        "item 2 (MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION): y uploaded 85455940, read back 85455941"
    ]
    # mission items and rally points are kept field for field: autocontinue counts there
    wps = mission(2)
    assert mt.verify(wps, [wps[0], dataclasses.replace(wps[1], autocontinue=0)]) == [
        "item 1 (MAV_CMD_NAV_WAYPOINT): autocontinue uploaded 1, read back 0"
    ]
    rally = mission(1, 2)
    assert mt.verify(rally, [dataclasses.replace(rally[0], frame=5)])


async def test_upload_and_download_survive_a_silence_longer_than_their_tries() -> None:
    """The vehicle says nothing for 4 s in the middle of a transfer (a telemetry freeze):
    11 windows of 0.25 s all fall in it, which used to end the transfer; a window in which
    the vehicle sent nothing for 1.5 s is not a try (companion/vehicle/tries.py)."""
    import asyncio

    fake, link, v = await setup(free_port())
    try:
        items = mission(8)
        loop = asyncio.get_running_loop()

        def mute(done: int, _n: int) -> None:
            if done == 3 and fake.mute_until < 0:
                fake.mute_until = loop.time() + 4.0

        await mt.upload(v, items, 0, timeout_s=0.25, progress=mute)
        assert len(fake.mission[0]) == 8
        fake.mute_until = loop.time() + 4.0
        back = await mt.download(v, 0, timeout_s=0.25)
        assert mt.verify(items, back) == []
        assert loop.time() >= fake.mute_until
    finally:
        v.close()
        await link.close()
        fake.close()


async def test_an_empty_upload_outlasts_fifteen_lost_acks() -> None:
    """An empty list (the campaign's rally points) is one COUNT answered by one ACK: nothing
    else retries it. At 24 % loss each way 11 tries all failed once in about 12000 (campaign
    scenario 00423: "rally upload to sysid 6: no answer after 11 tries"); transfers try 21
    times now, as parameter requests do (each window the vehicle talked in counts)."""
    fake, link, v = await setup(free_port())
    try:
        fake.mission[2] = mission(2, 2)
        fake.drop["MISSION_ACK"] = 15
        await mt.upload(v, [], 2, timeout_s=0.1)
        assert fake.mission[2] == [] and fake.drop["MISSION_ACK"] == 0
        fake.drop["MISSION_ACK"] = 21  # more than every try: a clear error, not a hang
        with pytest.raises(MissionTransferError, match="rally upload to sysid 1: no answer"):
            await mt.upload(v, [], 2, timeout_s=0.1)
    finally:
        v.close()
        await link.close()
        fake.close()
