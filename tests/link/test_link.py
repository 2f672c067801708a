"""MavLink over real UDP on 127.0.0.1, TCP, a pty and memory pairs."""

from __future__ import annotations

import asyncio
import os

import pytest
from pymavlink import mavutil

from companion.clock import ManualClock
from companion.dialect import mavlink
from companion.link import MavLink, MemoryTransport, TlogWriter
from companion.link.transports import SerialTransport, TcpTransport, UdpTransport
from tests.agent.ports import free_port


class Peer(asyncio.DatagramProtocol):
    """A raw pymavlink UDP peer with its own sysid."""

    def __init__(self, sysid: int) -> None:
        self.codec = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.codec.robust_parsing = True
        self.received: list = []
        self.tr = None

    def datagram_received(self, data, addr):
        self.received.extend(
            m for m in self.codec.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"
        )

    def raw(self, data: bytes, port: int) -> None:
        self.tr.sendto(data, ("127.0.0.1", port))

    def send(self, msg, port: int) -> None:
        self.raw(msg.pack(self.codec), port)

    def heartbeat(self, port: int) -> None:
        self.send(self.codec.heartbeat_encode(2, 12, 1, 0, 3), port)


async def peer(sysid: int, port: int = 0) -> Peer:
    p = Peer(sysid)
    p.tr, _ = await asyncio.get_running_loop().create_datagram_endpoint(
        lambda: p, local_addr=("127.0.0.1", port)
    )
    return p


async def until(cond, timeout: float = 3.0) -> None:
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while not cond():
        if loop.time() > end:
            raise AssertionError("condition not met in time")
        await asyncio.sleep(0.01)


async def test_udpin_routes_by_sysid_and_counts_garbage() -> None:
    port = free_port()
    link = await MavLink(f"udpin://127.0.0.1:{port}", sysid=200, heartbeat_hz=0).start()
    a, b = await peer(1), await peer(2)
    try:
        got: dict[int, list] = {1: [], 2: []}
        link.add_handler(lambda m: got[1].append(m), sysid=1)
        link.add_handler(lambda m: got[2].append(m), sysid=2)
        a.heartbeat(port)
        b.heartbeat(port)
        a.raw(b"\x00garbage\xfd\x09\xff\xff" * 4, port)
        a.heartbeat(port)
        await until(lambda: len(got[1]) >= 2 and len(got[2]) >= 1)
        assert link.stats.rx_bad >= 1
        assert link.alive(1) and link.alive(2)
        # a command to sysid 2 goes only to peer b; a broadcast to both
        link.send(link.codec.command_long_encode(2, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        link.send(link.codec.heartbeat_encode(18, 8, 0, 0, 4))
        await until(lambda: len(b.received) >= 2 and len(a.received) >= 1)
        await asyncio.sleep(0.05)
        assert [m.get_type() for m in a.received] == ["HEARTBEAT"]
        assert {m.get_type() for m in b.received} == {"HEARTBEAT", "COMMAND_LONG"}
        assert b.received[0].get_srcSystem() == 200 and b.received[0].get_srcComponent() == 191
    finally:
        await link.close()
        a.tr.close()
        b.tr.close()


async def test_udpin_uses_small_datagram_buffer() -> None:
    t = UdpTransport("in", "127.0.0.1", free_port())
    await t.open()
    try:
        inner = t._transport
        if hasattr(type(inner), "max_size"):  # CPython selector transport (not uvloop)
            assert inner.max_size == 2048
    finally:
        t.close()


async def test_heartbeat_out_and_link_loss_detection() -> None:
    port = free_port()
    p = await peer(7, port)
    link = await MavLink(
        f"udpout://127.0.0.1:{port}", sysid=7, heartbeat_hz=5.0, link_timeout_s=0.6
    ).start()
    events: list[tuple[int, bool]] = []
    link.on_link_change(lambda s, up: events.append((s, up)))
    try:
        await asyncio.sleep(0.65)
        hbs = [m for m in p.received if m.get_type() == "HEARTBEAT"]
        assert 2 <= len(hbs) <= 6
        assert hbs[0].type == mavlink.MAV_TYPE_ONBOARD_CONTROLLER
        port = link.transport.local_port
        p.heartbeat(port)
        await until(lambda: link.alive(7))
        assert await link.wait_heartbeat(7, timeout=0.5) == 7
        await until(lambda: not link.alive(7), timeout=3.0)
        assert events == [(7, True), (7, False)]
        p.heartbeat(port)  # comes back: reported again
        await until(lambda: link.alive(7))
        assert events[-1] == (7, True)
    finally:
        await link.close()
        p.tr.close()


async def test_wait_heartbeat_times_out_with_clear_message() -> None:
    link = await MavLink(f"udpin://127.0.0.1:{free_port()}", heartbeat_hz=0).start()
    try:
        with pytest.raises(TimeoutError, match="sysid 9"):
            await link.wait_heartbeat(9, timeout=0.2)
    finally:
        await link.close()


async def test_memory_pair_with_manual_clock_and_tlog(tmp_path) -> None:
    clock = ManualClock()
    ta, tb = MemoryTransport.pair()
    a = await MavLink(ta, sysid=1, compid=1, clock=clock, heartbeat_hz=1.0).start()
    b = await MavLink(tb, sysid=1, compid=191, clock=clock, heartbeat_hz=0).start()
    log = TlogWriter(tmp_path / "v1.tlog")
    b.add_raw_hook(log.write)
    try:
        for _ in range(3):
            await clock.advance(1.0)
            await asyncio.sleep(0)
        b.send(b.codec.statustext_encode(6, b"hello"))
        await asyncio.sleep(0)
        assert b.alive(1)
        assert b.systems[1].compid == 1
    finally:
        await a.close()
        await b.close()
        log.close()
    conn = mavutil.mavlink_connection(str(tmp_path / "v1.tlog"))
    types = []
    while (m := conn.recv_match()) is not None:
        types.append(m.get_type())
    conn.close()
    assert types.count("HEARTBEAT") >= 3
    assert "STATUSTEXT" in types


async def test_tcp_reconnects_after_server_drops() -> None:
    conns: list[asyncio.StreamWriter] = []
    codec = mavlink.MAVLink(None, srcSystem=3, srcComponent=1)

    async def serve(reader, writer):
        conns.append(writer)
        writer.write(codec.heartbeat_encode(2, 12, 1, 0, 3).pack(codec))
        await writer.drain()
        await reader.read(100)

    server = await asyncio.start_server(serve, "127.0.0.1", 0)  # TCP: any free port
    t = TcpTransport("127.0.0.1", server.sockets[0].getsockname()[1], reconnect_s=0.1)
    link = await MavLink(t, sysid=250, heartbeat_hz=0).start()
    try:
        await until(lambda: link.alive(3))
        conns[0].close()
        await until(lambda: len(conns) >= 2)
        await until(lambda: t.reconnects >= 1)
        assert link.stats.rx_packets >= 2
    finally:
        await link.close()
        server.close()
        await server.wait_closed()


async def test_serial_over_pty_reads_chunks() -> None:
    master, slave = os.openpty()
    name = os.ttyname(slave)
    codec = mavlink.MAVLink(None, srcSystem=4, srcComponent=1)
    link = await MavLink(SerialTransport(name, 921600), sysid=250, heartbeat_hz=0).start()
    try:
        burst = b"".join(codec.heartbeat_encode(2, 12, 1, 0, 3).pack(codec) for _ in range(20))
        os.write(master, b"\x01\x02junk" + burst)
        await until(lambda: link.stats.rx_packets >= 20)
        assert link.alive(4)
        link.send_heartbeat()
        await asyncio.sleep(0.05)
        data = os.read(master, 1024)
        assert data[0] == 0xFD  # MAVLink 2 frame
    finally:
        await link.close()
        os.close(master)
        os.close(slave)
