"""MAVLink telemetry logs (.tlog): each packet prefixed by an 8-byte big-endian µs timestamp.

The format pymavlink's ``mavutil.mavlink_connection("x.tlog")`` and QGroundControl read.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Append packets to a .tlog; ``sysids`` keeps only packets from/to those systems."""

    def __init__(
        self,
        path: str | Path,
        *,
        sysids: set[int] | None = None,
        wall_time: Callable[[], float] = time.time,
    ) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f: BinaryIO | None = open(self.path, "wb")  # noqa: SIM115 (closed in close())
        self.sysids = sysids
        self.wall_time = wall_time
        self.packets = 0

    def write(self, packet: bytes, direction: str = "rx", sysid: int = 0) -> None:
        """Hook signature of ``MavLink.add_raw_hook``."""
        if self._f is None or (self.sysids is not None and sysid not in self.sysids):
            return
        self._f.write(_STAMP.pack(int(self.wall_time() * 1e6)))
        self._f.write(packet)
        self.packets += 1

    def flush(self) -> None:
        if self._f is not None:
            self._f.flush()

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None
