"""The issue's attacks replayed through the real processes over UDP, and each one refused.

Flight 1: ``companion fly`` (signed by default) on the mock; an attacker forges a neighbour
parked beside vehicle 2 at 100 Hz, a leader 300 m east, one SW_PHASE = ENDING, the autopilot's
own position 8000 km away and its HEARTBEAT (to hijack the agent's sends), and floods every
port with 3000 junk datagrams.
Flight 2: three ``companion run`` agents and ``sitl-mock`` with a key file; the attacker
listens on the bus as a monitor peer, replays captured signed frames seconds later and sends
unsigned ones. Both flights must fly as the baseline does (test_fly.py's thresholds).
"""

from __future__ import annotations

import asyncio
import json
import os
import sys
from pathlib import Path

import pytest

from companion.mission.loader import load_mission
from tests.agent.ports import block
from tests.security.attacker import Attacks, Spy, setpoints_in, sock

MISSION = Path(__file__).parents[1] / "agent" / "quick_line.yaml"
FAST = ["--param", "MPC_LAND_SPEED=1.5", "--param", "COM_DISARM_LAND=1.0"]
ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}


async def _wait(cond, timeout: float, what: str) -> None:
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while not cond():
        if loop.time() > end:
            raise AssertionError(f"{what} not within {timeout} s")
        await asyncio.sleep(0.05)


async def _proc(cmd: str, *args: str) -> asyncio.subprocess.Process:
    """A console script of this venv (``companion``, ``sitl-mock``), as a user runs it."""
    return await asyncio.create_subprocess_exec(
        str(Path(sys.executable).parent / cmd), *args, stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.STDOUT, env=ENV,
    )  # fmt: skip


async def _finish(p: asyncio.subprocess.Process, timeout: float) -> tuple[int, str]:
    try:
        out, _ = await asyncio.wait_for(p.communicate(), timeout)
    except TimeoutError:
        p.kill()
        out, _ = await p.communicate()
        raise AssertionError(f"process did not finish:\n{out.decode()[-3000:]}") from None
    return p.returncode or 0, out.decode()


@pytest.mark.timeout(120)
async def test_forged_neighbour_leader_ending_own_position_hijack_and_flood_are_refused(
    tmp_path,
) -> None:
    p = block()
    mission = load_mission(MISSION)
    spy = Spy(mission.origin.geo())
    spy_sock = await sock(p.gcs_peer, spy.feed)
    hijacked = [0]
    out = await sock(on_data=lambda d, a: hijacked.__setitem__(0, hijacked[0] + setpoints_in(d)))
    atk = Attacks(spy, [p.swarm + i for i in range(3)], p.connect, out)
    report = tmp_path / "fly.json"
    fly = await _proc(
        "companion", "fly", str(MISSION), "--connect-base", str(p.connect),
        "--fleet-bind-base", str(p.fleet), "--gcs-bind-base", str(p.gcs),
        "--gcs-peer-port", str(p.gcs_peer), "--swarm-base", str(p.swarm),
        "--json", str(report), *FAST,
    )  # fmt: skip
    try:
        await _wait(lambda: spy.airborne([1, 2, 3], 3.0), 40, "takeoff")
        await asyncio.sleep(1.5)  # the formation has started
        start = asyncio.get_running_loop().time()
        await atk.peer_flood()
        atk.fake_ending()
        await asyncio.gather(
            atk.fake_neighbour(4.0), atk.fake_leader(4.0), atk.own_position_spoof(1.0),
            atk.heartbeat_hijack(4.0),
        )  # fmt: skip
        atk.fake_ending()
        await asyncio.sleep(0.5)
        reflected = atk.reflected
        code, text = await _finish(fly, 90)
    finally:
        if fly.returncode is None:
            fly.kill()
        atk.close()
        spy_sock.tr.close()
        out.tr.close()
    assert code == 0, text[-3000:]
    s = json.loads(report.read_text())
    for vid, r in s["agents"].items():
        assert r["outcome"] == "completed" and r["reason"] == "route complete", (vid, r)
        assert r["clips"] <= 5, (vid, r)  # nobody was shoved by the fake neighbour
    assert s["collisions"] == 0 and s["min_separation_m"] > mission.safety.warning_radius
    assert spy.max_from_leader(since=start) < 20.0  # nobody followed a leader 300 m east
    assert spy.min_separation(since=start) > mission.safety.warning_radius
    rej = s["rejected"]
    assert rej["swarm_signed"] is True
    swarm = rej["agents"]["2"]["swarm"]["by_source"]
    assert swarm["3"]["unsigned"] >= atk.sent["fake_neighbour"] * 0.9  # UDP on loopback
    assert swarm["1"]["unsigned"] >= 0.9 * (atk.sent["fake_leader"] / 2 + 2)
    assert rej["agents"]["1"]["vehicle_link"]["by_source"]["1"]["address"] >= (
        0.9 * (atk.sent["own_spoof"] + atk.sent["hijack_heartbeat"])
    )
    assert hijacked[0] == 0 and reflected == 0  # no setpoint to the hijacker, no reflection
    print("attack flight 1:", json.dumps({k: s[k] for k in ("min_separation_m",
          "formation_error_rms_m")}), atk.sent, "refused", rej["swarm"]["total"],
          rej["vehicle_link"]["total"])  # fmt: skip


@pytest.mark.timeout(120)
async def test_replayed_and_unsigned_frames_are_refused_by_companion_run(tmp_path) -> None:
    p = block()
    mission = load_mission(MISSION)
    key = tmp_path / "swarm.key"
    key.write_bytes(os.urandom(32))
    key.chmod(0o600)
    spy = Spy(mission.origin.geo())
    spy_sock = await sock(p.gcs_peer, spy.feed)
    captured: list[tuple[float, bytes]] = []
    loop = asyncio.get_running_loop()
    monitor = await sock(on_data=lambda d, a: captured.append((loop.time(), d)))
    mport = monitor.tr.get_extra_info("sockname")[1]
    o = mission.origin
    mock = await _proc(
        "sitl-mock", "--vehicles", "3", "--home", f"{o.lat},{o.lon},{o.alt}",
        "--start", "0,0", "--start", "0,6", "--start", "0,-6",
        "--offboard-bind-base", str(p.fleet), "--offboard-peer-base", str(p.connect),
        "--gcs-bind-base", str(p.gcs), "--gcs-peer-port", str(p.gcs_peer),
        "--log-level", "WARNING", *FAST,
    )  # fmt: skip
    swarm = [p.swarm + i for i in range(3)]
    agents = []
    for i in range(3):
        peers = [f"{j + 1}@127.0.0.1:{swarm[j]}" for j in range(3) if j != i]
        if i == 0:
            peers.append(f"127.0.0.1:{mport}")  # a monitor on the bus (a GCS, or the attacker)
        agents.append(await _proc(
            "companion", "run", "--connect", f"udpin://127.0.0.1:{p.connect + i}",
            "--mission", str(MISSION), "--vehicle", str(i + 1), "--swarm-port", str(swarm[i]),
            "--peers", ",".join(peers), "--swarm-key", str(key), "--log-dir", str(tmp_path),
            "--json", str(tmp_path / f"run{i + 1}.json"),
        ))  # fmt: skip
    atk = Attacks(spy, swarm, p.connect, await sock())
    replayed = 0
    try:
        await _wait(lambda: spy.airborne([1, 2, 3], 3.0), 60, "takeoff")
        await asyncio.sleep(1.0)
        start = loop.time()
        end = start + 4.0
        while loop.time() < end:  # replay what agent 1 signed two seconds ago, at 20 Hz
            old = [d for t, d in captured if t < loop.time() - 2.0][-4:]
            for d in old:
                for port in swarm[1:]:
                    atk.out.tr.sendto(d, ("127.0.0.1", port))
                    replayed += 1
            await asyncio.sleep(0.05)
        await atk.fake_leader(1.0)  # unsigned
        results = [await _finish(a, 90) for a in agents]
    finally:
        for a in agents:
            if a.returncode is None:
                a.kill()
        mock.terminate()
        await _finish(mock, 10)
        for s in (spy_sock, monitor, atk.out):
            s.tr.close()
    for i, (code, text) in enumerate(results):
        assert code == 0, (i + 1, text[-2000:])
    assert replayed > 100 and spy.max_from_leader(since=start) < 20.0
    assert spy.min_separation(since=start) > mission.safety.warning_radius
    for vid in (2, 3):
        r = json.loads((tmp_path / f"run{vid}.json").read_text())
        assert r["outcome"] == "completed", r
        by1 = r["rejected"]["swarm"]["by_source"]["1"]
        assert by1["replayed"] >= 0.9 * replayed / 2, by1
        assert by1["unsigned"] >= 0.9 * atk.sent["fake_leader"] / 2, by1
    first = json.loads((tmp_path / "run1.json").read_text())
    assert first["rejected"]["swarm_signed"] is True and first["outcome"] == "completed"
    assert (tmp_path / "swarm.key.1.timestamp").exists()  # timestamps kept beside the key
