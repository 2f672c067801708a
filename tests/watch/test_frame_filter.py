"""The GCS link's pre-decode filter: what watch drops unread, what it must never drop."""

from __future__ import annotations

import asyncio

from companion.clock import ManualClock
from companion.dialect import mavlink
from companion.watch.model import FleetModel
from companion.watch.sources import FrameFilter


def _codec(sysid: int, compid: int = 1) -> mavlink.MAVLink:
    return mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)


def _heartbeat(c) -> bytes:
    return c.heartbeat_encode(2, 12, 0, 0, 4, 3).pack(c)


def _position(c, lat: int = 473977420) -> bytes:
    return c.global_position_int_encode(0, lat, 85455940, 498000, 10000, 0, 0, 0, 0).pack(c)


def _param(c) -> bytes:
    return c.param_value_encode(b"MPC_XY_VEL_MAX", 12.0, 9, 1, 0).pack(c)


def _decoded(chunks: list[bytes]) -> list[tuple[int, str]]:
    parser = mavlink.MAVLink(None)
    out = []
    for data in chunks:
        for m in parser.parse_buffer(data) or []:
            out.append((m.get_srcSystem(), m.get_type()))
    return out


def test_unread_messages_are_dropped_read_ones_pass_whole_and_positions_are_throttled() -> None:
    clock = ManualClock()
    got: list[bytes] = []
    f = FrameFilter(FleetModel().wanted, lambda data, addr: got.append(data), clock)
    v1, v2 = _codec(1), _codec(2)
    # one datagram holding several frames, as a router batches them
    f(_heartbeat(v1) + _param(v1) + _position(v1) + _position(v2), ("127.0.0.1", 1))
    assert _decoded(got) == [
        (1, "HEARTBEAT"),
        (1, "GLOBAL_POSITION_INT"),
        (2, "GLOBAL_POSITION_INT"),
    ]
    assert f.dropped == 1
    got.clear()
    f(_position(v1), None)  # 0 s later: vehicle 1's next fix is within the 40 ms throttle
    assert got == [] and f.dropped == 2
    asyncio.run(clock.advance(0.05))
    f(_position(v1) + _heartbeat(v2), None)
    assert _decoded(got) == [(1, "GLOBAL_POSITION_INT"), (2, "HEARTBEAT")]


def test_bytes_that_are_not_whole_frames_are_passed_on_for_the_link_to_count() -> None:
    got: list[bytes] = []
    f = FrameFilter(FleetModel().wanted, lambda data, addr: got.append(data), ManualClock())
    hb = _heartbeat(_codec(3))
    garbage = b"\x00\x01not mavlink"
    f(garbage, None)
    f(hb + hb[:7], None)  # a whole frame, then a cut one: the tail goes on untouched
    assert got == [garbage, hb + hb[:7]]
    assert f.dropped == 0


async def test_the_gcs_link_filters_udp_datagrams() -> None:
    from companion.watch.sources import GcsSource

    src = await GcsSource("udpin://127.0.0.1:0", FleetModel(), ManualClock()).start()
    try:
        assert isinstance(src.link.transport.on_receive, FrameFilter)
        assert src.port > 0
    finally:
        await src.close()
