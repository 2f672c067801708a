"""The unchanged agent in deterministic lockstep (in-memory links + ManualClock + mock vehicles)."""

from __future__ import annotations

import asyncio
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest

from companion.launch.lockstep import fly_lockstep, run_lockstep
from companion.mission.loader import load_mission
from companion.vehicle.vehicle import COMMAND_RETRIES

MISSION = Path(__file__).with_name("quick_line.yaml")


async def test_lockstep_flight_completes_and_is_deterministic() -> None:
    mission = load_mission(MISSION)
    a = await fly_lockstep(mission, max_time_s=90.0)
    b = await fly_lockstep(mission, max_time_s=90.0)
    assert [r.outcome for r in a.results] == ["completed"] * 3
    assert all(r.landed and r.changes for r in a.results)
    # same mission, same seed: the same setpoints and the same trajectories, bit for bit
    assert a.setpoints == b.setpoints
    assert np.array_equal(a.positions, b.positions)
    assert all(len(v) > 100 for v in a.setpoints.values())
    # the formation flew: the leader reached its last waypoint region, nobody came close
    leader_final = a.positions[-1, 0]
    assert np.hypot(leader_final[0] - 28.0, leader_final[1]) < 4.0
    seps = [
        np.linalg.norm(a.positions[:, i] - a.positions[:, j], axis=1).min()
        for i, j in combinations(range(3), 2)
    ]
    assert min(seps) > mission.safety.warning_radius


@pytest.mark.timeout(60)
async def test_agents_still_flying_at_max_time_are_stopped_not_hung() -> None:
    """Agents cancelled at ``max_time_s`` command hold/land and wait for the ACK on the
    lockstep clock; the loop used to stop stepping it, and fly_lockstep hung for ever
    (found by the long agent fuzz)."""
    mission = load_mission(MISSION)
    r = await asyncio.wait_for(fly_lockstep(mission, max_time_s=8.0), 45)
    assert r.results == [] and r.unfinished == [1, 2, 3]
    assert r.times[-1] < 8.0 + 1e-9  # the flight itself stopped at max_time_s


async def test_a_cancelled_agent_step_does_not_outlive_the_agent() -> None:
    """Found by the long agent fuzz: an agent cancelled while it waited at the start gate
    left the gate task pending ('Task was destroyed but it is pending!')."""
    from companion.agent.agent import Agent, AgentConfig
    from companion.clock import ManualClock
    from companion.link.mavlink_link import MavLink
    from companion.link.transports import MemoryTransport
    from companion.vehicle.vehicle import Vehicle

    clock = ManualClock(0.0)
    ours, _ = MemoryTransport.pair("gate")
    link = MavLink(ours, sysid=1, clock=clock)
    agent = Agent(
        load_mission(MISSION), Vehicle(link, 1, clock=clock), config=AgentConfig(1), clock=clock
    )
    gate = asyncio.get_running_loop().create_future()  # a start gate that never opens
    step = asyncio.ensure_future(agent._interruptible(gate))
    await asyncio.sleep(0)
    step.cancel()
    with pytest.raises(asyncio.CancelledError):
        await step
    assert gate.cancelled()  # the step went with the agent


async def test_reported_accuracy_reaches_every_agents_filter(monkeypatch) -> None:
    """Each mock reports its GPS error (ESTIMATOR_STATUS), its agent passes it to its own
    filter and shares it on the swarm bus (SW_PACC), so every neighbour's filter sizes the
    margin for that vehicle from it too."""
    from companion.safety.filter import SeparationFilter

    seen: list[tuple[float, tuple[float, ...]]] = []
    real = SeparationFilter.filter

    def spy(self, pos, vel, u_law, neighbours=None, now=0.0, accuracy=None):
        acc = () if neighbours is None or neighbours.accuracy is None else neighbours.accuracy
        seen.append((accuracy, tuple(float(x) for x in acc)))
        return real(self, pos, vel, u_law, neighbours, now, accuracy)

    monkeypatch.setattr(SeparationFilter, "filter", spy)
    mission = load_mission(MISSION)
    await fly_lockstep(mission, max_time_s=25.0, gps_noise_m=0.6)
    assert seen, "the filter never ran"
    own, theirs = seen[-1]
    assert own == pytest.approx(0.6, abs=1e-6)
    assert len(theirs) == 2 and theirs == pytest.approx((0.6, 0.6), abs=1e-6)


@pytest.mark.parametrize("answer", ["denied", "silent"])
async def test_a_vehicle_that_refuses_stream_rates_still_flies(monkeypatch, answer) -> None:
    """SET_MESSAGE_INTERVAL DENIED (or never ACKed, as behind a router that drops it): the
    agents log it, keep PX4's default streams and fly the mission; a silent vehicle costs
    one request's retries, not one per stream."""
    from companion.dialect import mavlink as M
    from sitl_mock import commands

    asked: list[float] = []

    def refuse(v, msg, link, now, p, frame, is_int) -> int:
        asked.append(p[0])
        return M.MAV_RESULT_DENIED if answer == "denied" else commands._NO_ACK

    monkeypatch.setitem(commands._HANDLERS, M.MAV_CMD_SET_MESSAGE_INTERVAL, refuse)
    r = await fly_lockstep(load_mission(MISSION), max_time_s=120.0)
    assert [x.outcome for x in r.results] == ["completed"] * 3
    streams = {int(k) for k in asked}
    if answer == "silent":  # the attempts of the first request per agent, nothing more
        assert len(streams) == 1 and len(asked) == 3 * (COMMAND_RETRIES + 1)
    else:
        assert len(streams) > 5


async def test_an_agent_killed_before_the_start_gate_does_not_hold_the_others() -> None:
    """Campaign finding: a vehicle whose agent died during set-up held every other agent at
    the start gate until the lockstep time ran out (29 of the first 46 incomplete agent-engine
    scenarios). The dead agent withdraws; the others fly the formation and complete."""
    from companion.launch.lockstep import LinkFaults

    mission = load_mission(MISSION)
    rep = await fly_lockstep(mission, max_time_s=90.0, link_faults={3: LinkFaults(kill_at=3.0)})
    by_vid = {r.vehicle_id: r.outcome for r in rep.results}
    assert by_vid == {1: "completed", 2: "completed"}
    assert rep.unfinished == [3]


# the killed agent's last hold command gets no ACK: logged, on purpose
@pytest.mark.logged_errors
@pytest.mark.parametrize(("action", "mode", "code"), [("hold", "HOLD", 5), ("return", "RTL", 3)])
async def test_a_killed_agents_vehicle_takes_the_missions_offboard_loss_action(
    action, mode, code
) -> None:
    """Campaign finding 00961: PX4's default offboard-loss action (Position, without RC:
    RTL) flew a killed agent's vehicle home through a formation, unseen by the others. The
    agent sets COM_OBL_RC_ACT from safety.offboard_loss_action before arming; hold leaves the
    vehicle where the swarm bus last put it."""
    from companion.launch.lockstep import LinkFaults, LockstepFleet

    mission = load_mission(MISSION)
    mission.safety.offboard_loss_action = action
    fleet = LockstepFleet(mission)
    rep = await fly_lockstep(
        mission, max_time_s=40.0, fleet=fleet, link_faults={3: LinkFaults(kill_at=14.0)}
    )
    mock = fleet.sims[3].mock
    assert int(mock.p("COM_OBL_RC_ACT")) == code
    assert mock.state.mode.name == mode and mock.state.failsafe
    i = rep.positions.shape[0] - 1
    k = int(np.searchsorted(rep.times, 14.0))
    moved = np.linalg.norm(rep.positions[i, 2, :2] - rep.positions[k, 2, :2])
    if action == "hold":
        assert moved < 5.0  # braked where it was last seen (3 m/s, 1 s COM_OF_LOSS_T)


def test_run_lockstep_flies_the_same_as_asyncio_run() -> None:
    """run_lockstep's loop polls no I/O: a lockstep flight on it is bit for bit the flight on
    asyncio.run's loop, and a real timer (none in lockstep, but allowed) still fires."""
    mission = load_mission(MISSION)
    a = run_lockstep(fly_lockstep(mission, max_time_s=40.0))
    b = asyncio.run(fly_lockstep(mission, max_time_s=40.0))
    assert a.setpoints == b.setpoints and np.array_equal(a.positions, b.positions)
    assert all(len(v) > 100 for v in a.setpoints.values())

    async def timer() -> float:
        loop = asyncio.get_running_loop()
        t0 = loop.time()
        await asyncio.sleep(0.02)
        return loop.time() - t0

    assert run_lockstep(timer()) >= 0.02
