"""A byte-stream <-> UDP bridge in front of one mock vehicle, as mavlink-router puts one in
front of a flight controller: a TCP server, or the master side of a pty (a "UART").

The mock speaks UDP; the agent under test connects with ``tcp://`` or ``serial://``. Stream
bytes are cut into whole MAVLink frames (the mock takes one frame sequence per datagram);
every frame from the agent is counted by message type, so a test sees what really crossed.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import time
import tty
from collections import Counter
from pathlib import Path

from companion.dialect import mavlink


class _Udp(asyncio.DatagramProtocol):
    def __init__(self, bridge: StreamBridge) -> None:
        self.bridge = bridge

    def datagram_received(self, data: bytes, addr) -> None:
        self.bridge.to_stream(data)


class StreamBridge:
    """UDP side: binds the vehicle's peer port, sends to its bind port."""

    def __init__(self, peer_port: int, vehicle_port: int) -> None:
        self.peer_port, self.vehicle_port = peer_port, vehicle_port
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self._udp: asyncio.DatagramTransport | None = None
        self.from_agent: Counter[str] = Counter()
        self.setpoint_times: list[float] = []

    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        self._udp, _ = await loop.create_datagram_endpoint(
            lambda: _Udp(self), local_addr=("127.0.0.1", self.peer_port)
        )

    def from_stream(self, chunk: bytes) -> None:
        """Agent -> vehicle: whole frames only, one datagram per chunk's frames."""
        msgs = self._parser.parse_buffer(chunk) or []
        frames = []
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                continue
            self.from_agent[m.get_type()] += 1
            if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
                self.setpoint_times.append(time.monotonic())
            frames.append(bytes(m.get_msgbuf()))
        if frames and self._udp is not None:
            self._udp.sendto(b"".join(frames), ("127.0.0.1", self.vehicle_port))

    def to_stream(self, data: bytes) -> None:  # vehicle -> agent
        raise NotImplementedError

    def close(self) -> None:
        if self._udp is not None:
            self._udp.close()


class TcpBridge(StreamBridge):
    """A TCP server on 127.0.0.1 (a port from the OS) for one client at a time."""

    def __init__(self, peer_port: int, vehicle_port: int) -> None:
        super().__init__(peer_port, vehicle_port)
        self._server: asyncio.Server | None = None
        self._writer: asyncio.StreamWriter | None = None
        self.clients = 0

    async def start(self) -> None:
        await super().start()
        self._server = await asyncio.start_server(self._serve, "127.0.0.1", 0)

    @property
    def port(self) -> int:
        assert self._server is not None
        return int(self._server.sockets[0].getsockname()[1])

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.clients += 1
        self._writer = writer
        try:
            while chunk := await reader.read(4096):
                self.from_stream(chunk)
        finally:
            self._writer = None
            writer.close()

    def to_stream(self, data: bytes) -> None:
        if self._writer is not None and not self._writer.is_closing():
            self._writer.write(data)

    def close(self) -> None:
        super().close()
        if self._writer is not None:
            self._writer.close()
        if self._server is not None:
            self._server.close()


class PtyBridge(StreamBridge):
    """A pty pair; the agent opens ``link`` (a symlink to the slave, like /dev/serial/by-id).

    ``replug()`` is a cable pulled and plugged back: the pair is destroyed (the agent's reads
    fail), a new pair is made and the symlink points at it.
    """

    def __init__(self, peer_port: int, vehicle_port: int, link: Path) -> None:
        super().__init__(peer_port, vehicle_port)
        self.link = link
        self._master: int | None = None
        self._slave: int | None = None
        self.plugs = 0

    async def start(self) -> None:
        await super().start()
        self._plug()

    def _plug(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)  # no echo of vehicle bytes back to us before the agent opens it
        os.set_blocking(master, False)
        tmp = self.link.with_name(self.link.name + ".new")
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        tmp.symlink_to(os.ttyname(slave))
        os.replace(tmp, self.link)
        self._master, self._slave = master, slave
        asyncio.get_running_loop().add_reader(master, self._readable)
        self.plugs += 1

    def _unplug(self) -> None:
        if self._master is None:
            return
        asyncio.get_running_loop().remove_reader(self._master)
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)  # type: ignore[arg-type]
        self._master = self._slave = None
        with contextlib.suppress(FileNotFoundError):
            self.link.unlink()

    async def replug(self, unplugged_s: float) -> None:
        self._unplug()
        await asyncio.sleep(unplugged_s)
        self._plug()

    def _readable(self) -> None:
        try:
            chunk = os.read(self._master, 4096)  # type: ignore[arg-type]
        except (BlockingIOError, OSError):
            return  # EIO: nobody has the slave open yet
        if chunk:
            self.from_stream(chunk)

    def to_stream(self, data: bytes) -> None:
        if self._master is None:
            return
        with contextlib.suppress(BlockingIOError, OSError):
            os.write(self._master, data)  # a full buffer drops, as a UART overrun would

    def close(self) -> None:
        super().close()
        self._unplug()
