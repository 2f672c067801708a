"""An outside checker's view of a vehicle: a pymavlink client that records everything.

A reader thread timestamps every message (time.monotonic) so tests can measure rates,
delays and ordering after the fact instead of racing the stream.
"""

from __future__ import annotations

import math
import struct
import threading
import time
from collections.abc import Callable
from typing import Any

from pymavlink import mavutil

from companion.dialect import mavlink as M

NAN = float("nan")


class Probe:
    """A mavutil ``udpin`` client on 127.0.0.1:port, recording (time, msg) pairs."""

    def __init__(self, port: int, sysid: int = 255, compid: int = 190) -> None:
        self.conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}",
            source_system=sysid,
            source_component=compid,
            dialect="common",
        )
        self.log: list[tuple[float, Any]] = []
        self.last_send = 0.0  # monotonic time taken just before the latest send
        write = self.conn.write

        def timed_write(buf: bytes) -> Any:  # every mav.*_send goes through conn.write
            self.last_send = time.monotonic()
            return write(buf)

        self.conn.write = timed_write  # type: ignore[method-assign]
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"probe-{port}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                m = self.conn.recv_match(blocking=True, timeout=0.05)
            except (OSError, ValueError):
                if self._stop.is_set():
                    return
                continue
            if m is None or m.get_type() == "BAD_DATA":
                continue
            with self._lock:
                self.log.append((time.monotonic(), m))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.conn.close()

    def __enter__(self) -> Probe:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- reading -----------------------------------------------------------------------
    def messages(
        self,
        mtype: str | None = None,
        since: float = 0.0,
        until: float = math.inf,
        src: tuple[int, int] | None = None,
    ) -> list[tuple[float, Any]]:
        with self._lock:
            snap = list(self.log)
        return [
            (t, m)
            for t, m in snap
            if since <= t <= until
            and (mtype is None or m.get_type() == mtype)
            and (src is None or (m.get_srcSystem(), m.get_srcComponent()) == src)
        ]

    def wait(
        self,
        mtype: str,
        cond: Callable[[Any], bool] | None = None,
        timeout: float = 3.0,
        since: float | None = None,
    ) -> tuple[float, Any] | None:
        """First message of ``mtype`` (received after ``since``) satisfying ``cond``.

        ``since=None`` means from this probe's latest send (its time is taken before the
        bytes leave), so a reply that arrives before ``wait`` is called still counts.
        """
        since = self.last_send if since is None else since
        deadline = time.monotonic() + timeout
        while True:
            for t, m in self.messages(mtype, since):
                if cond is None or cond(m):
                    return t, m
            if time.monotonic() > deadline:
                return None
            time.sleep(0.01)

    def heartbeat(self, sysid: int = 1, timeout: float = 3.0, since: float | None = None) -> Any:
        got = self.wait("HEARTBEAT", lambda m: m.get_srcSystem() == sysid, timeout, since)
        assert got is not None, f"no HEARTBEAT from sysid {sysid} within {timeout} s"
        return got[1]

    def texts(self, since: float = 0.0) -> list[tuple[float, str]]:
        return [(t, m.text) for t, m in self.messages("STATUSTEXT", since)]

    # --- sending -----------------------------------------------------------------------
    def command(
        self,
        command: int,
        *params: float,
        target: tuple[int, int] = (1, 1),
        wait: float = 0.6,
        count: int = 1,
        first_within: float = 5.0,
    ) -> list[Any]:
        """COMMAND_LONG; returns the COMMAND_ACKs for it: up to ``first_within`` s for the
        first one, then until ``count`` arrived or ``wait`` s passed after the first (the
        window a duplicate ACK would show in).

        Two windows, so a loaded machine's slow reply is not read as "no ACK"; a test that
        expects none says how long it waits with ``first_within``.
        """
        p = list(params) + [0.0] * (7 - len(params))
        t0 = time.monotonic()
        self.conn.mav.command_long_send(target[0], target[1], command, 0, *p)
        while True:
            got = [(t, m) for t, m in self.messages("COMMAND_ACK", t0) if m.command == command]
            now = time.monotonic()
            if len(got) >= count:
                break
            if not got and now > t0 + first_within:
                break
            if got and now > max(got[0][0] + wait, t0 + wait):
                break
            time.sleep(0.005)
        return [m for _, m in got]

    def set_mode(self, main: int, sub: int = 0, sysid: int = 1) -> list[Any]:
        return self.command(
            M.MAV_CMD_DO_SET_MODE, 129, main, sub, target=(sysid, 1), count=2, wait=0.6
        )

    def arm(self, sysid: int = 1) -> list[Any]:
        return self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, *([NAN] * 6), target=(sysid, 1))

    def gcs_heartbeat(self) -> None:
        self.conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def position_setpoint(self, n: float, e: float, d: float, sysid: int = 1) -> None:
        self.conn.mav.set_position_target_local_ned_send(
            0, sysid, 1, M.MAV_FRAME_LOCAL_NED, 0x9F8, n, e, d, 0, 0, 0, 0, 0, 0, 0, 0
        )


def int_of(value: float) -> int:
    """PX4's byte-wise INT32 parameter encoding, decoded."""
    return struct.unpack("<i", struct.pack("<f", value))[0]


def float_bits(value: int) -> float:
    return struct.unpack("<f", struct.pack("<i", value))[0]


class SetpointStreamer:
    """Streams a LOCAL_NED position setpoint at ``hz`` from a thread (like MAVSDK, 20 Hz)."""

    def __init__(self, probe: Probe, ned: tuple[float, float, float], hz: float = 20.0) -> None:
        self.probe, self.ned, self.period = probe, ned, 1.0 / hz
        self.last_sent = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.probe.position_setpoint(*self.ned)
            self.last_sent = time.monotonic()
            self._stop.wait(self.period)

    def stop(self) -> float:
        """Stop streaming; returns the time the last setpoint was sent."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        return self.last_sent
