"""What leaves the mock vehicle: per-link datagrams, silenced by a freeze fault or a reboot.

``Outbox`` owns the vehicle's "silent" fault flag and its reboot window: while rebooting
nothing is sent or received, except the reboot command's own ACK, queued before the reboot
began, which still goes out once on each link.
"""

from __future__ import annotations

from collections.abc import Mapping

from .link import Address, VehicleLink

REBOOT_S = 2.0  # PX4 SITL is silent for ~2 s, then boots again with the same parameters


class Outbox:
    def __init__(self, links: Mapping[str, VehicleLink]) -> None:
        self.links = links
        self.silent = False  # freeze fault: the vehicle sends nothing
        self.reboot_until: float | None = None
        self.reboot_flush: set[str] = set()  # links still to send what was queued before reboot

    def begin_reboot(self, now: float) -> None:
        self.reboot_until = now + REBOOT_S
        self.reboot_flush = set(self.links)  # the ACK leaves before the vehicle goes silent

    def drain(self, link: str) -> list[bytes]:
        """Datagrams waiting on ``link`` (empty while frozen/rebooting)."""
        lk = self.links[link]
        if self.reboot_until is not None and link in self.reboot_flush:
            # the reboot command's ACK (queued before the reboot began) still goes out
            self.reboot_flush.discard(link)
            return [] if self.silent else lk.drain()
        if self.silent or self.reboot_until is not None:
            lk.discard()
            return []
        return lk.drain()

    def outgoing(self) -> list[tuple[str, Address, bytes]]:
        out = []
        for name, lk in self.links.items():
            for d in self.drain(name):
                out.append((name, lk.destination, d))
        return out
