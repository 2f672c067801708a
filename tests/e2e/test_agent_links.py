"""``companion run`` over ``tcp://`` and ``serial://`` (a pty pair), with a serial reconnect.

The agent is its own process; the vehicle is the mock, reached through a bridge that plays
mavlink-router's part (TCP server / UART). The agent must reach offboard, fly, survive the
serial cable being pulled and plugged back (setpoints flow again, PX4 stays in offboard),
and hold on SIGTERM.
"""

from __future__ import annotations

import asyncio
import signal
import sys
import time
from pathlib import Path

import pytest

from sitl_mock.fleet import FleetConfig, MockFleet
from tests.agent.ports import block, free_port

from .bridge import PtyBridge, StreamBridge, TcpBridge
from .conftest import FAST_PHASES, assert_clean_output

SOLO = """
name: solo
vehicles: [{id: 1, role: leader, start: [0.0, 0.0, 0.0]}]
formation: {leader: 1, shape: line_abreast, spacing: 5.0}
route: {speed: 2.0, waypoints: [{pos: [200.0, 0.0, 3.0]}]}
guidance: {law: vvf, rate_hz: 20.0, params: {k1: 2.0, s1: 10.0, sm: 30.0}}
takeoff_altitude: 3.0
duration: 60.0
"""
# an unplugged cable for ~1.3 s must not trip PX4's offboard-loss failsafe (1 s by default)
PARAMS = {**FAST_PHASES, "COM_OF_LOSS_T": 4.0}


async def until(pred, timeout: float, what: str) -> None:
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while not pred():
        assert loop.time() < end, f"timed out after {timeout} s: {what}"
        await asyncio.sleep(0.05)


async def fly_over(tmp_path: Path, kind: str) -> dict:
    p = block()
    mission = tmp_path / "solo.yaml"
    mission.write_text(SOLO)
    fleet = MockFleet(
        FleetConfig(
            vehicles=1,
            offboard_bind_base=p.fleet,
            offboard_peer_base=p.connect,
            gcs_bind_base=p.gcs,
            gcs_peer_port=p.gcs_peer,
            params=PARAMS,
        )
    )
    await fleet.start()
    bridge: StreamBridge
    if kind == "tcp":
        bridge = TcpBridge(p.connect, p.fleet)
        await bridge.start()
        url = f"tcp://127.0.0.1:{bridge.port}"
    else:
        bridge = PtyBridge(p.connect, p.fleet, tmp_path / "ttyFC")
        await bridge.start()
        url = f"serial://{bridge.link}:921600"
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "companion.cli", "run", "--connect", url,
        "--mission", str(mission), "--vehicle", "1", "--no-upload",
        "--swarm-port", str(free_port()), "--log-dir", str(tmp_path / "logs"),
        "--telemetry-stale", "3.0",  # the replug gap, plus a loaded 2-core machine
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT,
    )  # fmt: skip
    out: dict = {"bridge": bridge}
    mock = fleet.vehicles[0]
    try:
        await until(lambda: mock.mode.name == "OFFBOARD", 60.0, "agent reaches offboard")
        await until(lambda: mock.position_ned[0] > 2.0, 20.0, "vehicle flies north")
        if isinstance(bridge, PtyBridge):
            n_before = len(bridge.setpoint_times)
            north = float(mock.position_ned[0])
            await bridge.replug(0.3)
            t_plug = time.monotonic()
            await until(lambda: len(bridge.setpoint_times) > n_before, 15.0, "a setpoint again")
            # the first setpoint through the new pty (the bridge stamps with time.monotonic)
            out["resumed_after_s"] = bridge.setpoint_times[n_before] - t_plug
            await until(
                lambda: len(bridge.setpoint_times) > n_before + 20, 15.0, "setpoints after replug"
            )
            await asyncio.sleep(1.0)
            out["mode_after_replug"] = mock.mode.name
            out["north_gain"] = float(mock.position_ned[0]) - north
        assert proc.returncode is None, "the agent exited early"
        proc.send_signal(signal.SIGTERM)
        text, _ = await asyncio.wait_for(proc.communicate(), 20.0)
        await asyncio.sleep(0.3)
        out.update(
            rc=proc.returncode,
            text=text.decode(errors="replace"),
            mode=mock.mode.name,
            armed=mock.armed,
            handler_errors=mock.handler_errors,
            tick_errors=fleet.tick_errors,
            tlog=(tmp_path / "logs" / "vehicle1.tlog").stat().st_size,
        )
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
        bridge.close()
        await fleet.stop()
    return out


def check_common(r: dict) -> None:
    assert r["rc"] == 0, r["text"][-3000:]
    assert_clean_output(r["text"], "companion run")
    assert "vehicle 1: signal" in r["text"]
    assert r["mode"] == "HOLD" and r["armed"]  # --on-signal hold: held in the air
    assert r["handler_errors"] == 0 and r["tick_errors"] == 0
    assert r["tlog"] > 0
    sent = r["bridge"].from_agent
    assert sent["HEARTBEAT"] >= 2 and sent["SET_POSITION_TARGET_LOCAL_NED"] > 40, sent


@pytest.mark.slow
@pytest.mark.timeout(150)
async def test_agent_flies_over_tcp(tmp_path: Path) -> None:
    r = await fly_over(tmp_path, "tcp")
    check_common(r)
    assert r["bridge"].clients == 1


@pytest.mark.slow
@pytest.mark.timeout(150)
async def test_agent_flies_over_serial_and_survives_a_replug(tmp_path: Path) -> None:
    r = await fly_over(tmp_path, "serial")
    check_common(r)
    assert r["bridge"].plugs == 2
    # the transport reopens the device every 1 s: back well before PX4's 4 s offboard loss
    assert r["resumed_after_s"] < 3.0
    assert r["mode_after_replug"] == "OFFBOARD"
    assert r["north_gain"] > 0.5  # still flying the route after the replug
