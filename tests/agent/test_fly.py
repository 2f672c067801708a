"""End to end on the mock fleet over real UDP (ports from tests/agent/ports.py).

To keep the suite short the independent flights run concurrently in one event loop, each
with its own fleet, agents and ports.
"""

from __future__ import annotations

import asyncio
import signal
import sys
from pathlib import Path

import pytest

from companion.agent.agent import Agent, AgentConfig, Phase
from companion.launch.fly import FlyOptions, fly
from companion.link import MavLink
from companion.mission.loader import load_mission
from companion.vehicle import Vehicle
from sitl_mock.faults import FaultConfig
from sitl_mock.fleet import FleetConfig, MockFleet
from tests.agent.ports import block
from tests.e2e.conftest import assert_clean_output

MISSION = Path(__file__).with_name("quick_line.yaml")


FAST_LANDING = {"MPC_LAND_SPEED": 1.5, "COM_DISARM_LAND": 1.0}  # shorter tests, same logic


def opts(**kw) -> FlyOptions:
    p = block()
    return FlyOptions(
        fleet_params=FAST_LANDING,
        connect_base=p.connect,
        fleet_bind_base=p.fleet,
        gcs_bind_base=p.gcs,
        gcs_peer_port=p.gcs_peer,
        swarm_base=p.swarm,
        **kw,
    )


@pytest.mark.slow
async def test_three_agents_fly_line_formation_clean_and_lossy(tmp_path) -> None:
    clean, lossy = await asyncio.gather(
        fly(MISSION, opts(log_dir=tmp_path / "clean")),
        fly(MISSION, opts(faults=FaultConfig(loss=0.2, latency_ms=100.0), seed=7)),
    )
    warning = load_mission(MISSION).safety.warning_radius
    for report in (clean, lossy):
        s = report.summary()
        for vid, r in s["agents"].items():
            assert r["outcome"] == "completed", (vid, r)
            assert r["landed"], vid
            assert r["max_altitude_m"] > 3.0, vid  # took off to ~4 m
            assert r["formation_changes"], vid  # the line-astern change happened
        assert s["collisions"] == 0
        assert s["min_separation_m"] > warning
        for key in ("min_separation_time_s", "per_pair", "formation_error_rms_m", "duration_s"):
            assert key in s
    # logs: a pymavlink-readable tlog and a per-tick CSV per vehicle
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(tmp_path / "clean" / "vehicle2.tlog"))
    kinds = set()
    while (m := conn.recv_match()) is not None:
        kinds.add(m.get_type())
    conn.close()
    assert {"HEARTBEAT", "GLOBAL_POSITION_INT", "SET_POSITION_TARGET_LOCAL_NED"} <= kinds
    lines = (tmp_path / "clean" / "vehicle2_ticks.csv").read_text().splitlines()
    assert lines[0].startswith("t,phase,mode") and len(lines) > 100


SOLO = """
name: solo
vehicles: [{id: 1, role: leader, start: [0.0, 0.0, 0.0]}]
formation: {leader: 1, shape: line_abreast, spacing: 5.0}
route: {speed: 2.0, waypoints: [{pos: [200.0, 0.0, 3.0]}]}
guidance: {law: vvf, rate_hz: 20.0, params: {k1: 2.0, s1: 10.0, sm: 30.0}}
takeoff_altitude: 3.0
duration: 60.0
"""


async def _solo(tmp_path: Path, action: str) -> dict:
    p = block()
    path = tmp_path / f"solo_{action}.yaml"
    path.write_text(SOLO)
    mission = load_mission(path)
    fleet = MockFleet(
        FleetConfig(
            vehicles=1,
            offboard_bind_base=p.fleet,
            offboard_peer_base=p.connect,
            gcs_bind_base=p.gcs,
            gcs_peer_port=p.gcs_peer,
            home=mission.origin.geo(),
        )
    )
    await fleet.start()
    link = await MavLink(f"udpin://127.0.0.1:{p.connect}", sysid=1).start()
    gcs = None
    vehicle = Vehicle(link, 1)
    agent = Agent(mission, vehicle, config=AgentConfig(vehicle_id=1, upload=False))
    task = asyncio.ensure_future(agent.run())
    out: dict = {}
    try:
        loop = asyncio.get_running_loop()
        end = loop.time() + 40
        while agent.phase != Phase.FORMATION or len(agent.setpoint_times) < 30:
            assert loop.time() < end and not task.done(), f"no formation flight: {agent.phase}"
            await asyncio.sleep(0.05)
        mock = fleet.vehicles[0]
        if action == "kill":
            link.transport.close()  # the agent process dies: not one more byte leaves it
            task.cancel()
            t_kill = loop.time()
            while mock.mode.name == "OFFBOARD" and loop.time() - t_kill < 5.0:
                await asyncio.sleep(0.05)
            out["after_s"] = loop.time() - t_kill
            out["mode"] = mock.mode.name
            out["failsafe"] = mock.failsafe
        else:
            # an operator switches to Hold from a ground station on the GCS link
            gcs = await MavLink(f"udpout://127.0.0.1:{p.gcs}", sysid=255, compid=190).start()
            g = Vehicle(gcs, 1)
            await g.wait_connected(5.0)
            await g.set_mode("hold")
            result = await asyncio.wait_for(task, 10.0)
            sent = vehicle.setpoints_sent
            await asyncio.sleep(1.5)
            out["outcome"] = result.outcome
            out["mode_after"] = mock.mode.name
            out["setpoints_after"] = vehicle.setpoints_sent - sent
            g.close()
    finally:
        if not task.done():
            task.cancel()
        await asyncio.gather(task, return_exceptions=True)
        vehicle.close()
        await link.close()
        if gcs is not None:
            await gcs.close()
        await fleet.stop()
    return out


async def _cli_sigterm(tmp_path: Path) -> dict:
    """``companion run`` as its own process; SIGTERM mid-flight -> Hold and a clean exit."""
    p = block()
    path = tmp_path / "solo_cli.yaml"
    path.write_text(SOLO)
    mission = load_mission(path)
    fleet = MockFleet(
        FleetConfig(
            vehicles=1,
            offboard_bind_base=p.fleet,
            offboard_peer_base=p.connect,
            gcs_bind_base=p.gcs,
            gcs_peer_port=p.gcs_peer,
            home=mission.origin.geo(),
        )
    )
    await fleet.start()
    logs = tmp_path / "cli_logs"
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "companion.cli", "run", "--connect",
        f"udpin://127.0.0.1:{p.connect}", "--mission", str(path), "--vehicle", "1",
        "--no-upload", "--log-dir", str(logs),
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT,
    )  # fmt: skip
    out: dict = {}
    try:
        loop = asyncio.get_running_loop()
        mock = fleet.vehicles[0]
        end = loop.time() + 45
        while mock.mode.name != "OFFBOARD":
            assert loop.time() < end and proc.returncode is None, "CLI agent never reached offboard"
            await asyncio.sleep(0.1)
        await asyncio.sleep(1.0)
        proc.send_signal(signal.SIGTERM)
        text, _ = await asyncio.wait_for(proc.communicate(), 15.0)
        await asyncio.sleep(0.3)
        out = {
            "rc": proc.returncode,
            "text": text.decode(),
            "mode": mock.mode.name,
            "armed": mock.armed,
        }
        out["tlog"] = (logs / "vehicle1.tlog").stat().st_size
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
        await fleet.stop()
    return out


@pytest.mark.slow
async def test_killed_agent_px4_failsafe_operator_takeover_and_sigterm(tmp_path) -> None:
    killed, operator, cli = await asyncio.gather(
        _solo(tmp_path, "kill"), _solo(tmp_path, "operator"), _cli_sigterm(tmp_path)
    )
    assert cli["rc"] == 0, cli["text"]
    assert_clean_output(cli["text"], "companion run")
    assert "vehicle 1: signal" in cli["text"]
    assert cli["mode"] == "HOLD" and cli["armed"]  # held in the air, as --on-signal hold says
    assert cli["tlog"] > 0
    # COM_OF_LOSS_T = 1 s, then COM_OBL_RC_ACT, which the agent set to the mission's
    # safety.offboard_loss_action (hold) before arming
    assert killed["mode"] == "HOLD" and killed["failsafe"]
    assert 0.9 <= killed["after_s"] <= 4.0
    assert operator["outcome"] == "operator"
    assert operator["mode_after"] == "HOLD"  # the agent did not fight for offboard
    assert operator["setpoints_after"] == 0
