"""Byte transports under a MAVLink link: UDP, TCP, serial and in-memory, all asyncio, no threads.

A transport moves opaque chunks. Datagram transports hand over whole datagrams with the
sender's address (so the link can parse each sender separately and route replies by
sysid); stream transports hand over chunks with ``addr=None``.

Why not asyncio's defaults: a datagram transport calls ``recvfrom(256 KiB)`` per datagram
(CPython's ``max_size``), which costs an mmap per packet; MAVLink frames are <= 280 bytes,
so we shrink it to 2048.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import random
from collections.abc import Callable
from typing import Any

from companion.link.url import Endpoint, parse_url

log = logging.getLogger(__name__)

DATAGRAM_MAX_SIZE = 2048
Receiver = Callable[[bytes, Any], None]


class TransportError(OSError):
    """A transport that cannot be opened or used; names the endpoint."""


class Transport:
    """Base class: ``on_receive(data, addr)`` is called for every chunk that arrives."""

    is_datagram = True

    def __init__(self) -> None:
        self.on_receive: Receiver = lambda data, addr: None
        self.on_state: Callable[[bool], None] = lambda up: None
        self.bytes_in = 0
        self.bytes_out = 0
        self.rx_errors = 0  # chunks whose receiver raised (logged and counted; tests require 0)
        self.closed = False

    async def open(self) -> None:
        raise NotImplementedError

    def send(self, data: bytes, addr: Any = None) -> None:
        """Send one chunk; ``addr`` picks a peer on multi-peer transports, None = all."""
        raise NotImplementedError

    def peers(self) -> list[Any]:
        return []

    def learn(self, addr: Any, now: float) -> None:
        """The link saw a valid frame from ``addr`` (datagram transports reply to it)."""

    def expire(self, now: float) -> None:
        """Forget learned peers silent for too long (datagram transports)."""

    def close(self) -> None:
        self.closed = True

    def _deliver(self, data: bytes, addr: Any) -> None:
        self.bytes_in += len(data)
        try:
            self.on_receive(data, addr)
        except Exception:  # a bad consumer must not kill the transport
            self.rx_errors += 1
            log.exception("receiver raised on %d bytes from %r", len(data), addr)


class _DatagramProtocol(asyncio.DatagramProtocol):
    def __init__(self, owner: UdpTransport) -> None:
        self.owner = owner

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.owner._on_datagram(data, addr)

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable etc.: a peer not listening yet is normal on loopback.
        self.owner.send_errors += 1


class UdpTransport(Transport):
    """``udpin`` binds and replies to the peers it has learned; ``udpout`` sends to one peer.

    Like PX4 and mavlink-router, a udpin endpoint learns peers from incoming traffic, but only
    from senders of a valid MAVLink frame (the link calls ``learn``), at most ``max_peers`` of
    them, and it forgets one that has been silent for ``peer_ttl_s`` (the link calls
    ``expire``): junk datagrams cannot turn a broadcast into a reflector. Peers added with
    ``add_peer`` (configured) are permanent.
    """

    def __init__(
        self,
        mode: str,
        host: str,
        port: int,
        *,
        bind_port: int = 0,
        max_peers: int = 16,
        peer_ttl_s: float = 10.0,
    ) -> None:
        super().__init__()
        if mode not in ("in", "out"):
            raise ValueError(f"UDP mode must be 'in' or 'out', not {mode!r}")
        if max_peers < 0 or not peer_ttl_s > 0:
            raise ValueError(
                f"UDP max_peers must be >= 0 and peer_ttl_s > 0 ({max_peers}, {peer_ttl_s})"
            )
        self.mode, self.host, self.port, self.bind_port = mode, host, port, bind_port
        self.max_peers, self.peer_ttl_s = max_peers, peer_ttl_s
        self._transport: asyncio.DatagramTransport | None = None
        self._peers: dict[Any, None] = {}  # configured, permanent
        self._learned: dict[Any, float] = {}  # address -> clock time of its last valid frame
        self.send_errors = 0
        self.peers_refused = 0
        if mode == "out":
            self._peers[(host, port)] = None

    async def open(self) -> None:
        loop = asyncio.get_running_loop()
        try:
            if self.mode == "in":
                tr, _ = await loop.create_datagram_endpoint(
                    lambda: _DatagramProtocol(self), local_addr=(self.host, self.port)
                )
            else:
                tr, _ = await loop.create_datagram_endpoint(
                    lambda: _DatagramProtocol(self), local_addr=("0.0.0.0", self.bind_port)
                )
        except OSError as exc:
            where = f"udp{self.mode}://{self.host}:{self.port}"
            raise TransportError(exc.errno, f"cannot open {where}: {exc.strerror}") from exc
        if hasattr(tr, "max_size"):
            tr.max_size = DATAGRAM_MAX_SIZE
        self._transport = tr
        self.on_state(True)

    @property
    def local_port(self) -> int:
        if self._transport is None:
            return 0
        return int(self._transport.get_extra_info("sockname")[1])

    def _on_datagram(self, data: bytes, addr: Any) -> None:
        self._deliver(data, addr)

    def add_peer(self, host: str, port: int) -> None:
        self._peers[(host, port)] = None

    def learn(self, addr: Any, now: float) -> None:
        if addr is None or addr in self._peers:
            return
        if addr in self._learned or len(self._learned) < self.max_peers:
            self._learned[addr] = now
            return
        self.expire(now)
        if len(self._learned) < self.max_peers:
            self._learned[addr] = now
        else:
            self.peers_refused += 1

    def expire(self, now: float) -> None:
        old = [a for a, t in self._learned.items() if now - t > self.peer_ttl_s]
        for a in old:
            del self._learned[a]

    def peers(self) -> list[Any]:
        return list(self._peers) + [a for a in self._learned if a not in self._peers]

    def send(self, data: bytes, addr: Any = None) -> None:
        tr = self._transport
        if tr is None or self.closed:
            return
        targets = (addr,) if addr is not None else self.peers()
        for a in targets:
            try:
                tr.sendto(data, a)
                self.bytes_out += len(data)
            except OSError:
                self.send_errors += 1

    def close(self) -> None:
        super().close()
        if self._transport is not None:
            self._transport.close()
            self._transport = None


class TcpTransport(Transport):
    """TCP client that reconnects with back-off when the connection drops."""

    is_datagram = False

    def __init__(self, host: str, port: int, *, reconnect_s: float = 1.0) -> None:
        super().__init__()
        self.host, self.port, self.reconnect_s = host, port, reconnect_s
        self._writer: asyncio.StreamWriter | None = None
        self._task: asyncio.Task[None] | None = None
        self._connected = asyncio.Event()
        self.reconnects = 0

    async def open(self) -> None:
        await self._connect_once()
        self._task = asyncio.get_running_loop().create_task(self._run())

    async def _connect_once(self) -> asyncio.StreamReader:
        try:
            reader, writer = await asyncio.open_connection(self.host, self.port)
        except OSError as exc:
            raise TransportError(
                exc.errno, f"cannot connect tcp://{self.host}:{self.port}: {exc.strerror}"
            ) from exc
        self._writer = writer
        self._reader = reader
        self._connected.set()
        self.on_state(True)
        return reader

    async def _run(self) -> None:
        reader = self._reader
        while not self.closed:
            try:
                chunk = await reader.read(4096)
            except (ConnectionError, OSError):
                chunk = b""
            if chunk:
                self._deliver(chunk, None)
                continue
            # EOF or error: drop and reconnect
            self._drop()
            while not self.closed:
                await asyncio.sleep(self.reconnect_s)
                try:
                    reader = await self._connect_once()
                    self.reconnects += 1
                    break
                except TransportError:
                    continue

    def _drop(self) -> None:
        if self._writer is not None:
            with contextlib.suppress(Exception):
                self._writer.close()
        self._writer = None
        self._connected.clear()
        self.on_state(False)

    def send(self, data: bytes, addr: Any = None) -> None:
        if self._writer is None or self.closed:
            return
        try:
            self._writer.write(data)
            self.bytes_out += len(data)
        except (ConnectionError, OSError):
            self._drop()

    def close(self) -> None:
        super().close()
        if self._task is not None:
            self._task.cancel()
        if self._writer is not None:
            with contextlib.suppress(Exception):
                self._writer.close()
        self._writer = None


_BAUD_NAMES = (
    9600,
    19200,
    38400,
    57600,
    115200,
    230400,
    460800,
    500000,
    576000,
    921600,
    1000000,
    1500000,
    2000000,
    3000000,
)


class SerialTransport(Transport):
    """A UART through a non-blocking fd with ``add_reader``: chunked reads, no pyserial thread."""

    is_datagram = False
    CHUNK = 4096

    def __init__(self, device: str, baud: int, *, reopen_s: float = 1.0) -> None:
        super().__init__()
        self.device, self.baud, self.reopen_s = device, baud, reopen_s
        self._fd: int | None = None
        self._out = bytearray()
        self._reopen: asyncio.Task[None] | None = None

    async def open(self) -> None:
        self._open_fd()

    def _open_fd(self) -> None:
        import termios
        import tty

        if self.baud not in _BAUD_NAMES:
            raise TransportError(0, f"serial://{self.device}: unsupported baud {self.baud}")
        try:
            fd = os.open(self.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as exc:
            raise TransportError(exc.errno, f"cannot open {self.device}: {exc.strerror}") from exc
        try:
            if os.isatty(fd):
                tty.setraw(fd)
                attrs = termios.tcgetattr(fd)
                speed = getattr(termios, f"B{self.baud}")
                attrs[4] = attrs[5] = speed
                attrs[2] |= termios.CLOCAL | termios.CREAD
                termios.tcsetattr(fd, termios.TCSANOW, attrs)
        except (termios.error, AttributeError, OSError) as exc:
            os.close(fd)
            raise TransportError(0, f"cannot configure {self.device}: {exc}") from exc
        self._fd = fd
        asyncio.get_running_loop().add_reader(fd, self._readable)
        self.on_state(True)

    def _readable(self) -> None:
        fd = self._fd
        if fd is None:
            return
        try:
            chunk = os.read(fd, self.CHUNK)
        except BlockingIOError:
            return
        except OSError:
            chunk = b""
        if chunk:
            self._deliver(chunk, None)
        else:
            self._lost()

    def _writable(self) -> None:
        fd = self._fd
        if fd is None:
            return
        try:
            n = os.write(fd, self._out)
        except BlockingIOError:
            return
        except OSError:
            self._lost()
            return
        del self._out[:n]
        if not self._out:
            asyncio.get_running_loop().remove_writer(fd)

    def send(self, data: bytes, addr: Any = None) -> None:
        fd = self._fd
        if fd is None or self.closed:
            return
        self.bytes_out += len(data)
        if self._out:
            self._out += data
            return
        try:
            n = os.write(fd, data)
        except BlockingIOError:
            n = 0
        except OSError:
            self._lost()
            return
        if n < len(data):
            self._out += data[n:]
            asyncio.get_running_loop().add_writer(fd, self._writable)

    def _close_fd(self) -> None:
        fd, self._fd = self._fd, None
        if fd is None:
            return
        loop = asyncio.get_running_loop()
        loop.remove_reader(fd)
        loop.remove_writer(fd)
        with contextlib.suppress(OSError):
            os.close(fd)
        self._out.clear()

    def _lost(self) -> None:
        self._close_fd()
        self.on_state(False)
        if not self.closed and self._reopen is None:
            self._reopen = asyncio.get_running_loop().create_task(self._reopen_loop())

    async def _reopen_loop(self) -> None:
        try:
            while not self.closed and self._fd is None:
                await asyncio.sleep(self.reopen_s)
                with contextlib.suppress(TransportError):
                    self._open_fd()
        finally:
            self._reopen = None

    def close(self) -> None:
        super().close()
        if self._reopen is not None:
            self._reopen.cancel()
        self._close_fd()


class MemoryTransport(Transport):
    """One end of an in-memory pair: what one end sends, the other receives on the next loop turn."""

    def __init__(self, name: str = "memory") -> None:
        super().__init__()
        self.name = name
        self.other: MemoryTransport | None = None

    @classmethod
    def pair(cls, name: str = "memory") -> tuple[MemoryTransport, MemoryTransport]:
        a, b = cls(name + ":a"), cls(name + ":b")
        a.other, b.other = b, a
        return a, b

    async def open(self) -> None:
        self.on_state(True)

    def peers(self) -> list[Any]:
        return [self.other.name] if self.other is not None else []

    def send(self, data: bytes, addr: Any = None) -> None:
        other = self.other
        if other is None or self.closed or other.closed:
            return
        self.bytes_out += len(data)
        asyncio.get_running_loop().call_soon(other._deliver, bytes(data), self.name)


class FaultyTransport(Transport):
    """Wraps a transport with seeded loss and added latency in both directions (for tests)."""

    def __init__(
        self, inner: Transport, *, loss: float = 0.0, latency_s: float = 0.0, seed: int = 0
    ) -> None:
        super().__init__()
        if not 0.0 <= loss < 1.0:
            raise ValueError(f"loss must be in [0, 1), got {loss}")
        if latency_s < 0:
            raise ValueError(f"latency_s must be >= 0, got {latency_s}")
        self.inner, self.loss, self.latency_s = inner, loss, latency_s
        self.is_datagram = inner.is_datagram
        self._rng = random.Random(seed)
        self.dropped = 0
        inner.on_receive = self._inbound
        inner.on_state = lambda up: self.on_state(up)

    async def open(self) -> None:
        await self.inner.open()

    def _later(self, fn: Callable[..., None], *args: Any) -> None:
        if self.latency_s > 0:
            asyncio.get_running_loop().call_later(self.latency_s, fn, *args)
        else:
            fn(*args)

    def _inbound(self, data: bytes, addr: Any) -> None:
        if self._rng.random() < self.loss:
            self.dropped += 1
            return
        self._later(self._deliver_if_open, data, addr)

    def _deliver_if_open(self, data: bytes, addr: Any) -> None:
        if not self.closed:
            self._deliver(data, addr)

    def send(self, data: bytes, addr: Any = None) -> None:
        if self.closed:
            return
        if self._rng.random() < self.loss:
            self.dropped += 1
            return
        self.bytes_out += len(data)
        self._later(self._send_if_open, data, addr)

    def _send_if_open(self, data: bytes, addr: Any) -> None:
        if not self.closed:
            self.inner.send(data, addr)

    def peers(self) -> list[Any]:
        return self.inner.peers()

    def learn(self, addr: Any, now: float) -> None:
        self.inner.learn(addr, now)

    def expire(self, now: float) -> None:
        self.inner.expire(now)

    def close(self) -> None:
        super().close()
        self.inner.close()


_MEMORY_REGISTRY: dict[str, list[MemoryTransport]] = {}


def memory_endpoint(name: str) -> MemoryTransport:
    """``memory://name``: the first call creates a pair and returns end a, the second end b."""
    ends = _MEMORY_REGISTRY.get(name)
    if ends is None:
        a, b = MemoryTransport.pair(name)
        _MEMORY_REGISTRY[name] = [b]
        return a
    end = ends.pop()
    del _MEMORY_REGISTRY[name]
    return end


def make_transport(url_or_endpoint: str | Endpoint) -> Transport:
    """A transport for a connection string (not yet opened: ``await t.open()``)."""
    ep = parse_url(url_or_endpoint) if isinstance(url_or_endpoint, str) else url_or_endpoint
    if ep.scheme == "udpin":
        return UdpTransport("in", ep.host, ep.port)
    if ep.scheme == "udpout":
        return UdpTransport("out", ep.host, ep.port)
    if ep.scheme == "tcp":
        return TcpTransport(ep.host, ep.port)
    if ep.scheme == "serial":
        return SerialTransport(ep.device, ep.baud)
    return memory_endpoint(ep.host)
