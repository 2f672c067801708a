"""UDP port blocks inside this suite's range (22300-22699), checked free before use.

Two runs of these tests on one machine (two engineers, or CI next to a developer) would
otherwise collide on fixed ports; a block is picked at random among the free ones.
"""

from __future__ import annotations

import random
import socket
from dataclasses import dataclass

BASE, BLOCK, COUNT = 22300, 20, 20
_taken: set[int] = set()


@dataclass(frozen=True)
class Ports:
    """One scenario's ports (up to 3 vehicles)."""

    k: int

    @property
    def base(self) -> int:
        return BASE + BLOCK * self.k

    connect = property(lambda self: self.base)  # agents listen here (+i)
    fleet = property(lambda self: self.base + 3)  # mock onboard links bind here (+i)
    gcs = property(lambda self: self.base + 6)  # mock GCS links bind here (+i)
    gcs_peer = property(lambda self: self.base + 9)
    swarm = property(lambda self: self.base + 10)  # swarm bus (+i)


def _free(port: int) -> bool:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind(("127.0.0.1", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def block() -> Ports:
    ks = [k for k in range(COUNT) if k not in _taken]
    random.shuffle(ks)
    for k in ks:
        p = Ports(k)
        if all(_free(p.base + j) for j in range(13)):
            _taken.add(k)
            return p
    raise RuntimeError("no free UDP port block in 22300-22699")


_given: set[int] = set()


def free_port(lo: int, hi: int) -> int:
    """A UDP port in [lo, hi] that is free now (random, never the same twice per process)."""
    ports = [p for p in range(lo, hi + 1) if p not in _given]
    random.shuffle(ports)
    for port in ports:
        if _free(port):
            _given.add(port)
            return port
    raise RuntimeError(f"no free UDP port in {lo}-{hi}")
