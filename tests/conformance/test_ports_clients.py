"""PX4 SITL port conventions, reply-to-speaker links, and MAVSDK 4.1 against the
`sitl-mock` console script (as an outside checker runs it). Real UDP on 127.0.0.1.

Reference: px4-mavlink-behaviour.md sections 7, 8 and "Minimum conformance".
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.offboard import OffboardError
from mavsdk.plugins.telemetry import FlightMode, LandedState

from companion.dialect import mavlink as M
from sitl_mock.testing import fleet_in_thread
from tests.e2e.conftest import assert_clean_output

from .probe import Probe

pytestmark = [pytest.mark.timeout(60), pytest.mark.px4("§7, §8")]


def test_vehicle_eleven_and_up_keep_their_own_ports(port_block):
    n = 11
    base = port_block(n)
    with fleet_in_thread(n, base) as ft:
        cfg = ft.config
        with Probe(cfg.offboard_peer_base + 10) as ob, Probe(cfg.gcs_peer_port) as gcs:
            ob.heartbeat(sysid=11)
            time.sleep(1.2)
            assert {m.get_srcSystem() for _, m in ob.messages("HEARTBEAT")} == {11}
            assert {m.get_srcSystem() for _, m in gcs.messages("HEARTBEAT")} == set(range(1, n + 1))
            # each GCS link is its own endpoint: a command to sysid 11 on the shared GCS
            # port is answered by vehicle 11 only
            acks = gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=(11, 1))
            assert [(a.get_srcSystem(), a.result) for a in acks] == [(11, 0)]
            assert [i for i, v in enumerate(ft.fleet.vehicles) if ft.call(lambda v=v: v.armed)] == [
                10
            ]


def test_datagrams_come_from_the_bind_ports(port_block):
    base = port_block(2)
    with fleet_in_thread(2, base) as ft:
        cfg = ft.config
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.bind(("127.0.0.1", cfg.offboard_peer_base + 1))
            s.settimeout(2.0)
            _, addr = s.recvfrom(2048)
            assert addr == ("127.0.0.1", cfg.offboard_bind_base + 1)
        finally:
            s.close()


def test_each_link_replies_to_whoever_spoke_to_it(port_block):
    base = port_block(1)
    other = port_block(1)  # a free port for a second client
    with fleet_in_thread(1, base) as ft:
        cfg = ft.config
        with Probe(cfg.offboard_peer_base) as a, Probe(other) as b:
            a.heartbeat()
            # b speaks first to the onboard bind port: the link now answers b
            b.conn.port.sendto(
                b.conn.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(
                    b.conn.mav
                ),
                ("127.0.0.1", cfg.offboard_bind_base),
            )
            b.heartbeat(timeout=2.0)
            t_switch = time.monotonic() + 0.1
            time.sleep(1.2)
            assert b.messages("ATTITUDE", t_switch), "new peer gets the streams"
            assert a.messages("ATTITUDE", t_switch) == [], "old peer still gets streams"
            # the GCS link is unaffected and still sends to its configured peer
            with Probe(cfg.gcs_peer_port) as g:
                g.heartbeat()


def _output(log) -> str:
    """What the process wrote so far (pread: the shared file offset stays where it writes)."""
    return os.pread(log.fileno(), 1 << 20, 0).decode(errors="replace")


def _wait_started(proc: subprocess.Popen, log, n: int, timeout: float = 60.0) -> None:
    """Until sitl-mock printed its n port lines (it does once every socket is bound): the
    start-up (imports on a loaded machine) is not part of any reply window measured after."""
    end = time.monotonic() + timeout
    while _output(log).count("sysid ") < n:
        assert proc.poll() is None, f"sitl-mock exited ({proc.returncode}):\n{_output(log)}"
        assert time.monotonic() < end, f"sitl-mock not started in {timeout} s:\n{_output(log)}"
        time.sleep(0.05)


@contextlib.contextmanager
def sitl_mock_process(n: int, base: int, *extra: str) -> Iterator[subprocess.Popen]:
    """`sitl-mock` as a separate process on a test port block (like an outside checker)."""
    root = Path(__file__).resolve().parents[2]
    cmd = [
        sys.executable, "-m", "sitl_mock.cli", "--vehicles", str(n),
        "--offboard-peer-base", str(base), "--offboard-bind-base", str(base + n),
        "--gcs-bind-base", str(base + 2 * n), "--gcs-peer-port", str(base + 3 * n),
        "--bind-host", "127.0.0.1", "--duration", "50", *extra,
    ]  # fmt: skip
    env = dict(os.environ, PYTHONPATH=str(root))
    # output to a file, not a pipe nobody reads (a full pipe would block the mock)
    with tempfile.TemporaryFile() as log:
        proc = subprocess.Popen(cmd, cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT)
        ok = False
        try:
            _wait_started(proc, log, n)
            yield proc
            ok = True
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5)
            if ok:
                assert_clean_output(_output(log), "sitl-mock")


async def _first(gen, pred, timeout: float):
    async def run():
        async for item in gen:
            if pred(item):
                return item
        return None

    try:
        return await asyncio.wait_for(run(), timeout)
    finally:
        await gen.aclose()


async def test_mavsdk_sees_the_cli_fleet_like_px4_sitl(port_block):
    """Minimum conformance 2, 6, 9 and 12 through MAVSDK 4.1, the CLI in its own process."""
    n = 2
    base = port_block(n)
    with sitl_mock_process(n, base) as proc:
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(cfg) as m:
            await m.add_any_connection(f"udpin://127.0.0.1:{base + 1}")
            t0 = time.monotonic()
            s = await m.first_autopilot(timeout_s=5)
            assert proc.poll() is None, "the sitl-mock process exited"
            # both sides are listening (the mock's ports are bound): PX4's figure is 'within
            # 2 s of listening'; 1 Hz heartbeats plus a loaded machine's scheduling
            assert time.monotonic() - t0 < 4.0
            assert await s.get_system_id() == 2
            tel, act, off = TelemetryAsync(s), ActionAsync(s), OffboardAsync(s)
            assert await _first(tel.subscribe_health_all_ok(), bool, 4.0)
            assert await _first(tel.subscribe_flight_mode(), lambda x: True, 2.0) == FlightMode.HOLD
            landed = await _first(tel.subscribe_landed_state(), lambda x: True, 2.0)
            assert landed == LandedState.ON_GROUND
            assert not await _first(tel.subscribe_in_air(), lambda x: True, 2.0)
            home = await _first(
                tel.subscribe_home(), lambda h: h.latitude_deg == h.latitude_deg, 4.0
            )
            assert home.latitude_deg == pytest.approx(47.397742, abs=1e-5)
            # mode changes while disarmed are accepted and show in the heartbeat
            await act.return_to_launch()
            mode = await _first(
                tel.subscribe_flight_mode(), lambda x: x == FlightMode.RETURN_TO_LAUNCH, 3.0
            )
            assert mode == FlightMode.RETURN_TO_LAUNCH
            # arm() from RTL: MAVSDK switches to Hold first, then arms
            await act.arm()
            assert await _first(tel.subscribe_armed(), bool, 3.0)
            assert await _first(tel.subscribe_flight_mode(), lambda x: x == FlightMode.HOLD, 3.0)
            # offboard.start without a setpoint fails
            with pytest.raises(OffboardError):
                await off.start()
            await act.disarm()
            assert not await _first(tel.subscribe_armed(), lambda a: not a, 3.0)
        assert proc.poll() is None
