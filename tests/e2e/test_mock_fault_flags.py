"""``sitl-mock``'s fault flags from the command line, each showing its effect on the wire.

One real ``sitl-mock`` process per case and an outside pymavlink client on the vehicle's
offboard port. The clean case pins what each fault changes: quick ACKs, no duplicates, no
reordering, a still GPS, no silence.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from companion.core.geodesy import DEFAULT_HOME
from companion.dialect import mavlink as M
from tests.conformance.probe import Probe

from .conftest import sitl_mock


def _rtts(p: Probe, count: int) -> list[float]:
    """Round trips of REQUEST_MESSAGE(AUTOPILOT_VERSION) -> COMMAND_ACK, one at a time."""
    out = []
    for _ in range(count):
        t0 = time.monotonic()  # before the send
        p.conn.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
        got = p.wait("COMMAND_ACK", lambda m: m.command == M.MAV_CMD_REQUEST_MESSAGE, 3.0, since=t0)
        assert got is not None, "no COMMAND_ACK"
        out.append(got[0] - t0)
        time.sleep(0.05)
    return out


def _reorders(p: Probe, since: float) -> int:
    boots = [m.time_boot_ms for _, m in p.messages("ATTITUDE", since)]
    return sum(1 for a, b in zip(boots, boots[1:], strict=False) if b < a)


def _gps_north_east(p: Probe, since: float) -> np.ndarray:
    fixes = [m for _, m in p.messages("GPS_RAW_INT", since)]
    ned = [DEFAULT_HOME.to_ned(m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3) for m in fixes]
    return np.array(ned)[:, :2]


def _largest_gap(p: Probe) -> tuple[float, float]:
    """(start, length) of the longest silence between two messages of any kind."""
    times = [t for t, _ in p.messages()]
    gaps = [(b - a, a) for a, b in zip(times, times[1:], strict=False)]
    length, start = max(gaps)
    return start - times[0], length


def test_clean_mock_is_quick_ordered_single_still_and_never_silent() -> None:
    with sitl_mock(1) as mp, Probe(mp.ports["offboard_peer_base"]) as p:
        p.heartbeat(timeout=10.0)
        t0 = time.monotonic()
        rtts = _rtts(p, 5)
        time.sleep(1.5)
        # quick: well under the 300 ms round trip the --latency-ms case asserts as its minimum
        assert statistics.median(rtts) < 0.05 and max(rtts) < 0.25, rtts
        assert _reorders(p, t0) == 0
        seqs = [m.get_seq() for _, m in p.messages("HEARTBEAT", t0)]
        assert len(seqs) == len(set(seqs)) >= 1
        ne = _gps_north_east(p, t0)
        assert np.ptp(ne, axis=0).max() < 0.05  # a parked vehicle's GPS stays put
        assert _largest_gap(p)[1] < 1.0  # a loaded machine's stall, not the 1.5 s freeze


def test_latency_ms_delays_both_directions() -> None:
    """--latency-ms 150 is one-way, each way: a command's ACK comes >= 300 ms later."""
    with sitl_mock(1, "--latency-ms", "150") as mp, Probe(mp.ports["offboard_peer_base"]) as p:
        p.heartbeat(timeout=10.0)
        rtts = _rtts(p, 5)
        assert all(0.29 <= r <= 1.0 for r in rtts), rtts


def test_jitter_ms_spreads_delays_and_reorders_the_stream() -> None:
    """--jitter-ms 80 on 100 ms: round trips spread, and 100 Hz ATTITUDE arrives out of order."""
    flags = ("--latency-ms", "100", "--jitter-ms", "80")
    with sitl_mock(1, *flags) as mp, Probe(mp.ports["offboard_peer_base"]) as p:
        p.heartbeat(timeout=10.0)
        t0 = time.monotonic()
        rtts = _rtts(p, 10)
        assert min(rtts) >= 0.035 and max(rtts) <= 0.6, rtts  # 2 x (100 +- 80) ms + the machine
        assert max(rtts) - min(rtts) > 0.04, rtts
        assert _reorders(p, t0) > 10


def test_duplicate_delivers_every_datagram_twice() -> None:
    with sitl_mock(1, "--duplicate", "1.0") as mp, Probe(mp.ports["offboard_peer_base"]) as p:
        p.heartbeat(timeout=10.0)
        t0 = time.monotonic()
        time.sleep(3.5)
        seqs = [m.get_seq() for _, m in p.messages("HEARTBEAT", t0)]
        inner = list(dict.fromkeys(seqs))[1:-1]  # the window's edges may cut a pair
        assert len(inner) >= 1
        counts = {s: seqs.count(s) for s in inner}
        assert set(counts.values()) == {2}, counts


def test_gps_noise_scatters_a_parked_vehicles_fixes() -> None:
    with sitl_mock(1, "--gps-noise", "2.0") as mp, Probe(mp.ports["offboard_peer_base"]) as p:
        p.heartbeat(timeout=10.0)
        t0 = time.monotonic()
        time.sleep(3.0)
        ne = _gps_north_east(p, t0)
        assert len(ne) >= 15
        std = statistics.pstdev(ne[:, 0].tolist())
        assert 0.8 <= std <= 4.0, std  # std-dev 2 m asked for


def test_freeze_at_for_silences_the_vehicle_then_it_resumes() -> None:
    flags = ("--freeze-at", "2.0", "--freeze-for", "1.5")
    with sitl_mock(1, *flags) as mp, Probe(mp.ports["offboard_peer_base"]) as p:
        p.heartbeat(timeout=10.0)
        time.sleep(5.0)
        start, length = _largest_gap(p)
        assert 1.2 <= length <= 2.5, length  # 1.5 s asked for, plus a loaded machine
        assert 0.5 <= start <= 3.0, start
        last = p.messages("HEARTBEAT")[-1][0]
        assert time.monotonic() - last < 1.5, "the vehicle did not come back"


def test_dropout_at_removes_the_vehicle_for_good() -> None:
    with sitl_mock(1, "--dropout-at", "2.0") as mp, Probe(mp.ports["offboard_peer_base"]) as p:
        p.heartbeat(timeout=10.0)
        time.sleep(4.5)
        t_last = p.messages()[-1][0]
        assert time.monotonic() - t_last > 1.5, "still sending after the dropout"
        t0 = time.monotonic()
        p.conn.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
        assert p.wait("COMMAND_ACK", timeout=1.0, since=t0) is None, "a dropped vehicle answered"
        assert mp.proc.poll() is None, "the mock process itself must keep running"
