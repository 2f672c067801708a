"""The suite's one source of test ports (UDP and TCP on 127.0.0.1), safe under pytest-xdist.

Why not bind port 0 everywhere: a mock fleet needs a block of consecutive ports (its port
plan is base + offsets, like PX4 SITL's), which the OS does not hand out. So tests take
ports from 20000-29999, below Linux's ephemeral range (32768-60999: a bind(0) or an outgoing
socket never lands here), and:

- each xdist worker owns its own slice of that space (``PYTEST_XDIST_WORKER`` gwN of
  ``PYTEST_XDIST_WORKER_COUNT``), so two workers can never be handed the same port;
- within a slice, ports are handed out in order and never twice per process until the slice
  wraps, and every port is checked free (UDP and TCP bind) before it is handed out, so a
  second run on the same machine (CI next to a developer) skips what the first one holds;
- the starting point in the slice depends on the process id, so two runs rarely even meet.

Benchmarks use ports outside this space (bench/ takes 31000-31999).
"""

from __future__ import annotations

import os
import socket
from dataclasses import dataclass

LO, HI = 20000, 30000  # [LO, HI)


def _slice() -> tuple[int, int]:
    """This process's [lo, hi): the whole space, or the xdist worker's share of it."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1") or 1)
    if not worker.startswith("gw") or count <= 1:
        return LO, HI
    k = int(worker[2:])
    size = (HI - LO) // count
    return LO + k * size, LO + (k + 1) * size


def _free(port: int) -> bool:
    for kind in (socket.SOCK_DGRAM, socket.SOCK_STREAM):
        s = socket.socket(socket.AF_INET, kind)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
        finally:
            s.close()
    return True


class _Cursor:
    def __init__(self) -> None:
        self.lo, self.hi = _slice()
        self.next = self.lo + (os.getpid() * 7919) % (self.hi - self.lo)

    def span(self, size: int) -> int:
        """First of ``size`` consecutive ports, all free now, none handed out before."""
        width = self.hi - self.lo
        for _ in range(2 * width // size + 2):
            if self.next + size > self.hi:
                self.next = self.lo
            base = self.next
            self.next += size
            if all(_free(base + j) for j in range(size)):
                return base
        raise RuntimeError(f"no {size} free consecutive ports in {self.lo}-{self.hi - 1}")


_CURSOR = _Cursor()


def span(size: int) -> int:
    """First port of ``size`` consecutive free ports (a real process's whole port plan)."""
    return _CURSOR.span(size)


def free_port(*_old_range: int) -> int:
    """One free port. (Callers once passed their folder's range; it is ignored now.)"""
    return _CURSOR.span(1)


def fleet_block(n: int) -> int:
    """Base port of a free block for an n-vehicle mock fleet (``sitl_mock.testing`` plan)."""
    from sitl_mock.testing import block_size

    return _CURSOR.span(block_size(n))


class FleetPorts:
    """``.block(n)``: the fleet_block above, for fixtures that hand out an allocator."""

    @staticmethod
    def block(n: int) -> int:
        return fleet_block(n)


FLEET = FleetPorts()


@dataclass(frozen=True)
class Ports:
    """One agent scenario's ports (up to 3 vehicles), 13 consecutive ports from ``base``."""

    base: int

    connect = property(lambda self: self.base)  # agents listen here (+i)
    fleet = property(lambda self: self.base + 3)  # mock onboard links bind here (+i)
    gcs = property(lambda self: self.base + 6)  # mock GCS links bind here (+i)
    gcs_peer = property(lambda self: self.base + 9)
    swarm = property(lambda self: self.base + 10)  # swarm bus (+i)


def block() -> Ports:
    """A free 13-port block laid out as ``Ports``."""
    return Ports(_CURSOR.span(13))
