"""The rendered bundle is what runs: its .params load into the mock over the MAVLink
parameter protocol, and its systemd ExecStart + env file fly the demo mission on the mock."""

from __future__ import annotations

import asyncio
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from companion.deploy.fleet import load_fleet
from companion.deploy.render import render_fleet
from companion.link.mavlink_link import MavLink
from companion.mission import load_mission
from companion.vehicle.vehicle import Vehicle
from sitl_mock.params import load_params_file
from sitl_mock.testing import fleet_ports, running_fleet
from tests.agent.ports import fleet_block, span
from tests.e2e.conftest import assert_clean_output

from .conftest import param_rows

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "deploy" / "fleet.example.yaml"
BIN = Path(sys.executable).parent


def env_file(path: Path) -> dict[str, str]:
    out = {}
    for line in path.read_text().splitlines():
        if line and not line.startswith("#"):
            k, _, v = line.partition("=")
            out[k] = v
    return out


def exec_start_argv(unit: Path, env: dict[str, str], install_dir: str) -> list[str]:
    """ExecStart as systemd runs it: split into words, then each ${VAR} word becomes one
    argument holding the variable's value (systemd's rule for the braced form)."""
    line = next(x for x in unit.read_text().splitlines() if x.startswith("ExecStart="))
    words = shlex.split(line.removeprefix("ExecStart="))
    argv = []
    for w in words:
        m = re.fullmatch(r"\$\{(\w+)\}", w)
        argv.append(env[m.group(1)] if m else w)
    # the companion's venv is this machine's .venv
    assert argv[0] == f"{install_dir}/venv/bin/companion"
    argv[0] = str(BIN / "companion")
    return argv


async def test_params_file_loads_into_mock_and_reads_back(tmp_path):
    bundles = render_fleet(load_fleet(EXAMPLE), EXAMPLE, tmp_path / "out")
    b = bundles[1]  # vehicle 2
    rows = param_rows(b.directory / f"px4-vehicle-{b.vehicle_id}.params")
    assert len(rows) >= 10
    # the mock's strict loader knows every name with PX4's type (what --param-file does)
    assert set(load_params_file(b.directory / f"px4-vehicle-{b.vehicle_id}.params")) == {
        r.name for r in rows
    }
    base = fleet_block(3)
    ports = fleet_ports(3, base)
    async with running_fleet(3, base):
        link = await MavLink(
            f"udpin://127.0.0.1:{ports['offboard_peer_base'] + 1}", sysid=2, compid=190
        ).start()
        vehicle = Vehicle(link, 2)
        try:
            await vehicle.wait_connected(timeout=10)
            for r in rows:
                await vehicle.set_param(r.name, r.value, param_type=r.type)
            for r in rows:
                got = await vehicle.get_param(r.name)
                if r.type == 6:
                    assert got == r.value, r.name
                else:
                    assert got == pytest.approx(r.value, rel=1e-6), r.name
        finally:
            vehicle.close()
            await link.close()


@pytest.mark.slow
@pytest.mark.timeout(300)
async def test_rendered_agent_config_flies_demo_mission_on_mock(tmp_path):
    fleet = load_fleet(EXAMPLE)
    bundles = render_fleet(fleet, EXAMPLE, tmp_path / "out")
    mission = load_mission(bundles[0].directory / "mission.yaml")
    n = len(bundles)
    ports = fleet_ports(n, fleet_block(n))
    swarm_base = span(n)
    home = mission.origin
    mock_cmd = [
        str(BIN / "sitl-mock"),
        "--vehicles",
        str(n),
        "--home",
        f"{home.lat},{home.lon},{home.alt}",
        "--offboard-peer-base",
        str(ports["offboard_peer_base"]),
        "--offboard-bind-base",
        str(ports["offboard_bind_base"]),
        "--gcs-bind-base",
        str(ports["gcs_bind_base"]),
        "--gcs-peer-port",
        str(ports["gcs_peer_port"]),
        "--duration",
        "240",
        *("--param=MPC_TKO_SPEED=3", "--param=MPC_LAND_SPEED=2.5", "--param=COM_DISARM_LAND=0.5"),
    ]
    for vid in sorted(mission.ids):
        nn, e, _ = mission.vehicle(vid).start
        mock_cmd.append(f"--start={nn},{e},0")  # '=' form: the value may start with '-'

    procs: list[subprocess.Popen] = []
    try:
        procs.append(subprocess.Popen(mock_cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT))
        await asyncio.sleep(1.0)
        assert procs[0].poll() is None, procs[0].communicate()[0].decode()
        for k, b in enumerate(sorted(bundles, key=lambda b: b.vehicle_id)):
            env = env_file(b.directory / "agent.env")
            assert env["COMPANION_VEHICLE"] == str(b.vehicle_id)
            # on the bench the mock replaces the UART / router and the peers are local
            env.update(
                COMPANION_CONNECT=f"udpin://127.0.0.1:{ports['offboard_peer_base'] + k}",
                COMPANION_MISSION=str(b.directory / "mission.yaml"),
                COMPANION_SWARM_PORT=str(swarm_base + k),
                COMPANION_PEERS=",".join(f"127.0.0.1:{swarm_base + j}" for j in range(n) if j != k),
                COMPANION_LOG_DIR=str(tmp_path / f"logs{b.vehicle_id}"),
                COMPANION_SWARM_BIND="127.0.0.1",  # the fleet's address is not on this machine
                COMPANION_SWARM_KEY=str(b.directory / "swarm.key"),  # the bundle's fleet key
            )
            argv = exec_start_argv(
                b.directory / "companion-agent.service", env, fleet.fleet.install_dir
            )
            # four real-time processes on a shared 2-core machine (next to an xdist worker):
            # a half-second scheduling stall is the machine, not the link the unit configures
            argv += ["--telemetry-stale", "2.0"]
            procs.append(
                subprocess.Popen(
                    argv,
                    stdout=subprocess.PIPE,
                    stderr=subprocess.STDOUT,
                    env={**os.environ, "PYTHONUNBUFFERED": "1"},
                )
            )
        outputs = []
        for p in procs[1:]:
            out, _ = await asyncio.to_thread(p.communicate, timeout=240)
            outputs.append((p.returncode, out.decode(errors="replace")))
        for (rc, out), b in zip(outputs, sorted(bundles, key=lambda b: b.vehicle_id), strict=True):
            assert rc == 0, out[-2000:]
            assert_clean_output(out, f"agent of vehicle {b.vehicle_id}")
            assert f"vehicle {b.vehicle_id}: completed" in out, out[-2000:]
            assert list((tmp_path / f"logs{b.vehicle_id}").glob("*.tlog")), "no telemetry log"
        procs[0].terminate()
        mock_out, _ = await asyncio.to_thread(procs[0].communicate, timeout=20)
        assert_clean_output(mock_out.decode(errors="replace"), "sitl-mock")
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
