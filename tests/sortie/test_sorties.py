"""Two sorties back to back on the same mock vehicles, through the real CLIs over UDP.

One mock fleet (PX4-like: the mode after disarming is restored, OFFBOARD included) lives for
the whole test, as PX4 SITL instances that are not rebooted. Sortie 1 is a `companion fly
--no-mock` process. Between the sorties: `companion upload` puts the mission (with its
geofence) on the vehicles from a ground station and verifies it against what the mock keeps,
as PX4 does; the old way of arming (straight away after the landing from OFFBOARD) is refused
with PX4's reason; an operator leaves vehicle 1 in Mission and vehicle 2 in RTL (vehicle 3
stays in the OFFBOARD PX4 restored). Sortie 2 is three restarted agents (`companion run
--no-upload`, one process each), which must fly what was uploaded.
"""

from __future__ import annotations

import asyncio
import json
import sys
from pathlib import Path

import pytest

from companion.dialect import mavlink
from companion.link import MavLink
from companion.mission.items import vehicle_items
from companion.mission.loader import load_mission
from companion.vehicle import CommandDenied, Vehicle
from companion.vehicle.mission_transfer import verify
from sitl_mock.fleet import FleetConfig, MockFleet
from tests.agent.ports import block

pytestmark = [
    pytest.mark.timeout(240),
    pytest.mark.slow,
    pytest.mark.px4("§10"),
]  # ~90 s: `make sortie`
MISSION = Path(__file__).parents[1] / "agent" / "quick_line.yaml"
FAST_LANDING = {"MPC_LAND_SPEED": 1.5, "COM_DISARM_LAND": 1.0}  # shorter, same logic
# on a loaded 2-core machine the in-test mock can stall > 0.5 s: this test is about arming
LOADED = ("--telemetry-stale", "2.0")


async def cli(*args: str, timeout: float = 120.0) -> tuple[int, str]:
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "companion.cli", *args,
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT,
    )  # fmt: skip
    try:
        out, _ = await asyncio.wait_for(proc.communicate(), timeout)
    except TimeoutError:
        proc.kill()
        out, _ = await proc.communicate()
        return -9, out.decode()
    return int(proc.returncode or 0), out.decode()


async def wait_for(pred, timeout: float, what: str) -> None:
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while not pred():
        assert loop.time() < end, f"timed out: {what}"
        await asyncio.sleep(0.05)


async def test_second_sortie_after_landing_upload_operator_and_agent_restart(tmp_path) -> None:
    mission = load_mission(MISSION)
    p = block()
    starts = [tuple(float(c) for c in s) for s in mission.start_ned()]
    fleet = MockFleet(
        FleetConfig(
            vehicles=3, offboard_bind_base=p.fleet, offboard_peer_base=p.connect,
            gcs_bind_base=p.gcs, gcs_peer_port=p.gcs_peer, home=mission.origin.geo(),
            start_positions=[(n, e, min(d, 0.0)) for n, e, d in starts], params=FAST_LANDING,
        )
    )  # fmt: skip
    await fleet.start()
    gcs: list[MavLink] = []
    try:
        # --- sortie 1: companion fly against the running vehicles --------------------------
        rc, text = await cli(
            "fly", str(MISSION), "--no-mock", "--connect-base", str(p.connect),
            "--swarm-base", str(p.swarm), "--json", str(tmp_path / "s1.json"), *LOADED,
        )  # fmt: skip
        assert rc == 0, text
        s1 = json.loads((tmp_path / "s1.json").read_text())
        assert all(r["outcome"] == "completed" and r["landed"] for r in s1["agents"].values()), s1
        await wait_for(lambda: not any(v.armed for v in fleet.vehicles), 10.0, "disarmed")
        # PX4 restored the mode it had before LAND: OFFBOARD (reference 10.1)
        await wait_for(
            lambda: all(v.mode.name == "OFFBOARD" for v in fleet.vehicles), 3.0, "OFFBOARD"
        )

        # --- a ground station uploads (PX4 answers the last sender: one GCS at a time) -----
        urls = [a for k in range(3) for a in ("--connect", f"udpout://127.0.0.1:{p.gcs + k}")]
        rc, text = await cli("upload", str(MISSION), "--no-progress", *urls)
        assert rc == 0, text
        assert "FAILED" not in text and "differs" not in text, text

        # --- the old way: arm straight away -> TEMPORARILY_REJECTED with PX4's reason ------
        vehicles = []
        for k, vid in enumerate(mission.ids):
            link = await MavLink(
                f"udpout://127.0.0.1:{p.gcs + k}", sysid=255, compid=190,
                mav_type=mavlink.MAV_TYPE_GCS,
            ).start()  # fmt: skip
            gcs.append(link)
            vehicles.append(Vehicle(link, vid))
        for v in vehicles:
            await v.wait_connected(5.0)
        with pytest.raises(CommandDenied) as info:
            await vehicles[0].command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
        refusal = info.value
        assert refusal.result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
        assert "offboard" in refusal.hints, str(refusal)
        assert "in OFFBOARD without setpoints" in str(refusal)
        assert "Arming denied: Resolve system health failures first" in str(refusal)
        assert not fleet.vehicles[0].armed

        # --- an operator leaves v1 in Mission, v2 in RTL (v3 stays in OFFBOARD) -----------
        await vehicles[0].set_mode("mission")
        await vehicles[1].set_mode("rtl")
        modes = [v.mode.name for v in fleet.vehicles]
        assert modes == ["MISSION", "RTL", "OFFBOARD"], modes
        for v in vehicles:
            v.close()

        # --- sortie 2: three restarted agents, flying what was uploaded ---------------------
        ports = [p.swarm + k for k in range(3)]
        runs = []
        for k, vid in enumerate(mission.ids):
            peers = ",".join(f"127.0.0.1:{q}" for q in ports if q != ports[k])
            runs.append(
                cli(
                    "run",
                    "--connect",
                    f"udpin://127.0.0.1:{p.connect + k}",
                    "--mission",
                    str(MISSION),
                    "--vehicle",
                    str(vid),
                    "--no-upload",
                    "--peers",
                    peers,
                    "--swarm-port",
                    str(ports[k]),
                    *LOADED,
                    "--log-dir",
                    str(tmp_path / "logs"),
                    "--json",
                    str(tmp_path / f"r{vid}.json"),
                )  # fmt: skip
            )
        outs = await asyncio.gather(*runs)
        for (rc, text), vid in zip(outs, mission.ids, strict=True):
            assert rc == 0, text
            r = json.loads((tmp_path / f"r{vid}.json").read_text())
            assert r["outcome"] == "completed" and r["landed"] and r["ticks"] > 100, r
            assert r["max_altitude_m"] > 3.0
        for k, vid in enumerate(mission.ids):
            want = vehicle_items(mission, vid).lists()
            got = fleet.vehicles[k].mission
            for mtype, items in want.items():
                assert verify(items, got.items(mtype)) == [], (vid, mtype)
    finally:
        for link in gcs:
            await link.close()
        await fleet.stop()
