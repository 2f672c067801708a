"""Helpers for tests that fly against the mock fleet (importable by every test suite).

    from sitl_mock.testing import running_fleet, fleet_ports
    async with running_fleet(3, base_port=20100, params={"COM_OF_LOSS_T": 0.5}) as fleet:
        url = f"udpin://127.0.0.1:{fleet.config.offboard_peer_base}"   # MAVSDK, vehicle 0

Port block for ``base_port`` B and N vehicles (all inside [B, B + 3N]):
  onboard peers (the client listens here)  B .. B+N-1
  onboard binds                            B+N .. B+2N-1
  GCS binds                                B+2N .. B+3N-1
  GCS peer (QGC/pymavlink listens here)    B+3N

``fleet_in_thread`` runs a fleet on its own event loop in a background thread, for
blocking clients such as ``pymavlink.mavutil``.
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
import threading
import time
from collections.abc import AsyncIterator, Callable, Iterator
from dataclasses import replace
from typing import Any, TypedDict

from companion.dialect import mavlink as mavlink2

from .fleet import FleetConfig, MockFleet
from .vehicle import MockVehicle, VehicleConfig


class FleetPorts(TypedDict):
    """The FleetConfig port fields of one port block."""

    offboard_peer_base: int
    offboard_bind_base: int
    gcs_bind_base: int
    gcs_peer_port: int


def fleet_ports(n: int, base_port: int) -> FleetPorts:
    """The FleetConfig port fields for a block starting at ``base_port`` (see module doc)."""
    return {
        "offboard_peer_base": base_port,
        "offboard_bind_base": base_port + n,
        "gcs_bind_base": base_port + 2 * n,
        "gcs_peer_port": base_port + 3 * n,
    }


def block_size(n: int) -> int:
    return 3 * n + 1


def ports_free(base_port: int, n: int, host: str = "127.0.0.1") -> bool:
    """True when every UDP port of the block can be bound right now."""
    socks = []
    try:
        for port in range(base_port, base_port + block_size(n)):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            socks.append(s)
            s.bind((host, port))
        return True
    except OSError:
        return False
    finally:
        for s in socks:
            s.close()


class PortAllocator:
    """Hands out non-overlapping, currently free port blocks inside [lo, hi)."""

    def __init__(self, lo: int, hi: int) -> None:
        self.lo, self.hi = lo, hi
        self._next = lo

    def block(self, n: int) -> int:
        size = block_size(n)
        for _ in range(2):
            while self._next + size <= self.hi:
                base = self._next
                self._next += size
                if ports_free(base, n):
                    return base
            self._next = self.lo
        raise RuntimeError(f"no free UDP block of {size} ports in [{self.lo}, {self.hi})")


def fleet_config(n: int = 1, base_port: int = 20000, **overrides: Any) -> FleetConfig:
    cfg = FleetConfig(vehicles=n, **fleet_ports(n, base_port))
    return replace(cfg, **overrides) if overrides else cfg


@contextlib.asynccontextmanager
async def running_fleet(
    n: int = 1, base_port: int = 20000, **overrides: Any
) -> AsyncIterator[MockFleet]:
    """A started MockFleet on the port block at ``base_port``; stopped on exit."""
    fleet = MockFleet(fleet_config(n, base_port, **overrides))
    await fleet.start()
    try:
        yield fleet
    finally:
        await fleet.stop()


async def wait_until(
    predicate: Callable[[], bool], timeout: float, what: str = "", *, interval: float = 0.02
) -> None:
    """Poll ``predicate`` until true; AssertionError naming ``what`` on timeout."""
    deadline = asyncio.get_running_loop().time() + timeout
    while not predicate():
        if asyncio.get_running_loop().time() > deadline:
            raise AssertionError(f"timed out after {timeout:.1f} s waiting for {what or predicate}")
        await asyncio.sleep(interval)


class FleetThread:
    """A MockFleet running on its own loop in a daemon thread (for blocking clients)."""

    def __init__(self, config: FleetConfig) -> None:
        self.config = config
        self.fleet: MockFleet | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._started = threading.Event()
        self._error: BaseException | None = None

    def start(self, timeout: float = 5.0) -> MockFleet:
        self._thread = threading.Thread(target=self._main, name="sitl-mock-thread", daemon=True)
        self._thread.start()
        if not self._started.wait(timeout):
            raise RuntimeError("mock fleet thread did not start")
        if self._error is not None:
            raise self._error
        assert self.fleet is not None
        return self.fleet

    def _main(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            self.fleet = MockFleet(self.config)
            loop.run_until_complete(self.fleet.start())
        except BaseException as exc:  # surfaced to start()
            self._error = exc
            self._started.set()
            loop.close()
            return
        self._started.set()
        try:
            loop.run_forever()
        finally:
            loop.run_until_complete(self.fleet.stop())
            loop.close()

    def call(self, fn: Callable[[], Any], timeout: float = 5.0) -> Any:
        """Run ``fn`` on the fleet's loop (thread-safe access to vehicles) and return it."""
        assert self._loop is not None
        done = threading.Event()
        box: list[Any] = []

        def run() -> None:
            try:
                box.append(fn())
            except BaseException as exc:  # re-raised in the caller
                box.append(exc)
            done.set()

        self._loop.call_soon_threadsafe(run)
        if not done.wait(timeout):
            raise TimeoutError("fleet loop did not answer")
        if isinstance(box[0], BaseException):
            raise box[0]
        return box[0]

    def stop(self) -> None:
        if self._loop is not None and self._thread is not None:
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(timeout=5.0)


@contextlib.contextmanager
def fleet_in_thread(n: int = 1, base_port: int = 20000, **overrides: Any) -> Iterator[FleetThread]:
    ft = FleetThread(fleet_config(n, base_port, **overrides))
    ft.start()
    try:
        yield ft
    finally:
        ft.stop()


def wait_blocking(predicate: Callable[[], bool], timeout: float, interval: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()


class VehicleHarness:
    """Drive one sans-IO MockVehicle in virtual time with a pymavlink 'client' (no sockets).

    ``send`` feeds a message as one datagram; replies are parsed into ``inbox[link]``.
    ``advance`` steps physics/logic in fixed ``dt`` increments of virtual time.
    """

    def __init__(
        self, dt: float = 0.02, client_sysid: int = 255, client_compid: int = 190, **cfg: Any
    ):
        self.M = mavlink2
        self.now = 0.0
        self.dt = dt
        self.vehicle = MockVehicle(VehicleConfig(**cfg), self.now)
        self.mav = mavlink2.MAVLink(None, srcSystem=client_sysid, srcComponent=client_compid)
        self.parsers = {
            name: mavlink2.MAVLink(None, srcSystem=client_sysid, srcComponent=client_compid)
            for name in self.vehicle.links
        }
        for p in self.parsers.values():
            p.robust_parsing = True
        self.inbox: dict[str, list[Any]] = {name: [] for name in self.vehicle.links}

    @property
    def v(self) -> MockVehicle:
        return self.vehicle

    def pack(self, msg) -> bytes:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return buf

    def send(self, msg, link: str = "onboard") -> None:
        self.send_bytes(self.pack(msg), link)

    def send_bytes(self, data: bytes, link: str = "onboard") -> None:
        self.vehicle.receive(data, link, ("127.0.0.1", 40000), self.now)
        self.collect()

    def collect(self) -> None:
        for name in self.vehicle.links:
            for d in self.vehicle.drain(name):
                # pymavlink messages are plain objects: the arrival time is stamped on them
                msgs: list[Any] = self.parsers[name].parse_buffer(d) or []
                for m in msgs:
                    m._harness_time = self.now
                    self.inbox[name].append(m)

    def advance(self, seconds: float, until: Callable[[], bool] | None = None) -> bool:
        """Step for ``seconds`` of virtual time (or until ``until()``); True if it held."""
        end = self.now + seconds
        while self.now < end - 1e-9:
            self.now = round(self.now + self.dt, 9)
            self.vehicle.step(self.now)
            self.collect()
            if until is not None and until():
                return True
        return until() if until is not None else True

    def messages(self, mtype: str, link: str = "onboard", since: float = -1.0) -> list[Any]:
        return [
            m
            for m in self.inbox[link]
            if m.get_type() == mtype and getattr(m, "_harness_time", 0.0) >= since
        ]

    def clear(self) -> None:
        for box in self.inbox.values():
            box.clear()

    def command(self, command: int, *params: float, link: str = "onboard", target=None, compid=1):
        """COMMAND_LONG to the vehicle; returns the COMMAND_ACKs received for it."""
        p = list(params) + [0.0] * (7 - len(params))
        sysid = self.vehicle.sysid if target is None else target
        start = len(self.inbox[link])
        self.send(self.M.MAVLink_command_long_message(sysid, compid, command, 0, *p), link)
        self.advance(0.05)
        return [
            m
            for m in self.inbox[link][start:]
            if m.get_type() == "COMMAND_ACK" and m.command == command
        ]

    def statustexts(self) -> list[str]:
        return [t for _, _, t in self.vehicle.statustexts]
