"""Each agent failsafe, decided tick by tick against a stub vehicle on a ManualClock.

The stub records what the agent sends and commands; telemetry is set by the test, so every
verdict is deterministic. The live behaviour (real UDP, the mock) is in test_fly.py.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from companion.agent.agent import Agent, AgentConfig, Phase
from companion.agent.swarm import LocalSwarm, SwarmState
from companion.clock import ManualClock
from companion.mission.loader import load_mission
from companion.safety.failsafe import Action, FailsafeConfig, Verdict
from companion.vehicle.modes import FlightMode
from companion.vehicle.telemetry import Telemetry

MISSION = Path(__file__).with_name("quick_line.yaml")


class StubLink:
    def add_raw_hook(self, fn):
        return lambda: None


class StubVehicle:
    """Just what the agent touches; commands are recorded, never sent."""

    def __init__(self, clock: ManualClock, sysid: int) -> None:
        self.clock, self.sysid, self.link = clock, sysid, StubLink()
        self.telemetry = Telemetry(sysid)
        self.setpoints: list[tuple[float, float, float]] = []
        self.commands: list[str] = []

    def set_velocity_ned(self, vn, ve, vd, yaw_rad=None, yaw_rate=0.0) -> None:
        self.setpoints.append((vn, ve, vd))

    async def hold(self) -> None:
        self.commands.append("hold")

    async def land(self) -> None:
        self.commands.append("land")

    async def return_to_launch(self) -> None:
        self.commands.append("rtl")


def place(v: StubVehicle, origin, ned, now: float, mode=FlightMode.OFFBOARD) -> None:
    t = v.telemetry
    lat, lon, alt = origin.to_geodetic(np.asarray(ned, dtype=float))
    t.lat_deg, t.lon_deg, t.alt_amsl_m = float(lat), float(lon), float(alt)
    t.t_global = t.t_local = now
    t.velocity_ned = (0.0, 0.0, 0.0)
    t.flight_mode, t.armed = mode, True


def make(vid: int = 2, fs: FailsafeConfig | None = None, law_params=None, safety_filter=None):
    mission = load_mission(MISSION)
    clock = ManualClock(100.0)
    swarms = LocalSwarm.group(mission.ids, clock)
    v = StubVehicle(clock, vid)
    cfg = AgentConfig(
        vehicle_id=vid,
        failsafe=fs or FailsafeConfig(),
        law_params=law_params,
        safety_filter=safety_filter,
    )
    agent = Agent(mission, v, config=cfg, swarm=swarms[vid], clock=clock)  # type: ignore[arg-type]
    agent.phase = Phase.FORMATION
    return mission, clock, swarms, v, agent


def publish(swarms, vid: int, ned, phase: int = Phase.FORMATION) -> None:
    swarms[vid].publish(SwarmState(vid, np.asarray(ned, float), np.zeros(3), phase=phase))


def fly_ready(mission, clock, swarms, v, own=(0.0, 6.0, -4.0)) -> None:
    place(v, mission.origin.geo(), own, clock.now())
    publish(swarms, 1, (0.0, 0.0, -4.0))
    publish(swarms, 3, (0.0, -6.0, -4.0))


def test_normal_tick_sends_one_finite_setpoint() -> None:
    mission, clock, swarms, v, agent = make()
    fly_ready(mission, clock, swarms, v)
    assert agent._tick(0.0) is None
    assert len(v.setpoints) == 1 and all(math.isfinite(x) for x in v.setpoints[0])


def test_own_telemetry_stale_stops_and_holds_at_once_without_a_rejoin() -> None:
    """fault_hold_max_s 0: a stale own position fails safe on the tick it is seen."""
    mission, clock, swarms, v, agent = make(fs=FailsafeConfig(fault_hold_max_s=0.0))
    fly_ready(mission, clock, swarms, v)
    assert agent._tick(0.0) is None
    clock._now += 0.8  # no position for 0.8 s > 0.5 s
    publish(swarms, 1, (0.0, 0.0, -4.0))
    publish(swarms, 3, (0.0, -6.0, -4.0))
    verdict = agent._tick(0.8)
    assert verdict is not None and verdict.action is Action.HOLD and "stale" in verdict.reason
    assert len(v.setpoints) == 1  # nothing sent on the failing tick


def _tick_for(agent, v, mission, clock, swarms, seconds: float, fresh: bool, dt: float = 0.1):
    """Tick every dt for ``seconds``, own telemetry fresh or frozen; neighbours keep talking."""
    verdicts = []
    for _ in range(round(seconds / dt)):
        clock._now += dt
        if fresh:
            place(v, mission.origin.geo(), (0.0, 6.0, -4.0), clock.now())
        publish(swarms, 1, (0.0, 0.0, -4.0))
        publish(swarms, 3, (0.0, -6.0, -4.0))
        verdicts.append(agent._tick(clock.now()))
    return verdicts


def test_brief_telemetry_freeze_hovers_then_rejoins() -> None:
    """Frozen 3 s (the issue's fault): hover with zero setpoints, never a failsafe; the law
    flies again only after the telemetry has been fresh for rejoin_after_s (2 s)."""
    mission, clock, swarms, v, agent = make()
    fly_ready(mission, clock, swarms, v)
    assert agent._tick(0.0) is None
    assert _tick_for(agent, v, mission, clock, swarms, 3.0, fresh=False) == [None] * 30
    assert all(sp == (0.0, 0.0, 0.0) for sp in v.setpoints[-25:])  # hovering, offboard alive
    n = len(v.setpoints)
    assert _tick_for(agent, v, mission, clock, swarms, 1.9, fresh=True) == [None] * 19
    assert all(sp == (0.0, 0.0, 0.0) for sp in v.setpoints[n:])  # good, but not 2 s yet
    assert _tick_for(agent, v, mission, clock, swarms, 0.3, fresh=True) == [None] * 3
    assert v.setpoints[-1] != (0.0, 0.0, 0.0)  # back in formation, flying its law
    assert (agent.fault_hold.holds, agent.fault_hold.rejoins) == (1, 1)
    assert agent._result("completed", "").rejoins == 1


def test_long_telemetry_freeze_ends_in_the_failsafe() -> None:
    mission, clock, swarms, v, agent = make(fs=FailsafeConfig(fault_hold_max_s=4.0))
    fly_ready(mission, clock, swarms, v)
    assert agent._tick(0.0) is None
    verdicts = _tick_for(agent, v, mission, clock, swarms, 5.0, fresh=False)
    stop = next(i for i, x in enumerate(verdicts) if x is not None)
    # stale from 0.5 s on (t = 0.6 is the first stale tick), held for 4 s: fails at ~4.6 s
    assert 44 <= stop <= 46, stop
    assert verdicts[stop].action is Action.HOLD and "stale" in verdicts[stop].reason
    assert re.search(r"held 4\.[01] s", verdicts[stop].reason)  # 4 s, to the tick


def test_a_flapping_link_does_not_rejoin_on_one_good_sample() -> None:
    mission, clock, swarms, v, agent = make()
    fly_ready(mission, clock, swarms, v)
    assert agent._tick(0.0) is None
    for _ in range(4):  # 1 s frozen, 1 s fresh, four times: never 2 s of good data
        _tick_for(agent, v, mission, clock, swarms, 1.0, fresh=False)
        _tick_for(agent, v, mission, clock, swarms, 1.0, fresh=True)
    assert agent.fault_hold.rejoins == 0
    assert all(sp == (0.0, 0.0, 0.0) for sp in v.setpoints[-60:])


async def test_finish_on_failsafe_commands_hold() -> None:
    mission, clock, swarms, v, agent = make()
    v.telemetry.armed = True
    res = await agent._finish(Verdict(Action.HOLD, "own telemetry stale"))
    assert res.outcome == "failsafe" and v.commands == ["hold"]


@pytest.mark.parametrize("bad", ["raise", "nan"])
def test_law_failure_stops_and_holds(bad: str) -> None:
    mission, clock, swarms, v, agent = make()
    fly_ready(mission, clock, swarms, v)

    def broken(state, who=None):
        if bad == "raise":
            raise RuntimeError("boom")
        out = type("O", (), {})()
        out.velocity, out.yaw = np.array([[math.nan, 0.0, 0.0]]), None
        return out

    agent.runtime.law.compute = broken  # type: ignore[method-assign]
    verdict = agent._tick(0.0)
    assert verdict is not None and verdict.action is Action.HOLD
    assert "guidance failed" in verdict.reason
    assert v.setpoints == []


async def test_operator_mode_change_wins() -> None:
    mission, clock, swarms, v, agent = make()
    fly_ready(mission, clock, swarms, v)
    agent._t0 = clock.now()  # offboard confirmed, the formation loop started
    assert agent._tick(0.0) is None
    v.telemetry.flight_mode = FlightMode.LAND  # a ground station switched to Land:
    v.telemetry.t_heartbeat = clock.now()  # the HEARTBEAT that says so
    verdict = agent._tick(0.05)
    assert verdict is not None and verdict.action is Action.YIELD
    res = await agent._finish(verdict)
    assert res.outcome == "operator"
    assert v.commands == [] and len(v.setpoints) == 1  # stood down, commanded nothing


def test_a_mode_from_before_offboard_was_confirmed_is_no_takeover() -> None:
    """Every HEARTBEAT after PX4 ACCEPTED offboard was lost (Vehicle._confirm took the
    ACCEPTED): the last one still says HOLD. That is no operator's takeover: the agent flies;
    the first newer HEARTBEAT that still says HOLD is one, and it stands down."""
    mission, clock, swarms, v, agent = make()
    fly_ready(mission, clock, swarms, v)
    v.telemetry.flight_mode = FlightMode.HOLD
    v.telemetry.t_heartbeat = clock.now() - 6.0
    agent._t0 = clock.now()
    assert agent._tick(0.0) is None and len(v.setpoints) == 1
    v.telemetry.t_heartbeat = agent._t0 + 0.01
    verdict = agent._tick(0.05)
    assert verdict is not None and verdict.action is Action.YIELD


@pytest.mark.parametrize("safety_filter", [False, True])
def test_geofence_clips_setpoint_and_counts(safety_filter: bool) -> None:
    mission, clock, swarms, v, agent = make(vid=1, safety_filter=safety_filter)
    # leader next to the north fence (x = 70) flying toward its waypoint far north
    agent.runtime.waypoints = np.array([[200.0, 0.0, -4.0]])
    place(v, mission.origin.geo(), (69.0, 0.0, -4.0), clock.now())
    publish(swarms, 2, (60.0, 6.0, -4.0))
    publish(swarms, 3, (60.0, -6.0, -4.0))
    assert agent._tick(0.0) is None
    assert v.setpoints[-1][0] <= 1.0 / agent.limits.limiter.lookahead_s + 1e-6
    if safety_filter:  # the filter's fence barrier (1 m margin): at 1 m it stops
        assert v.setpoints[-1][0] <= 1e-6
        assert agent.filter is not None and agent.filter.interventions == 1
    else:  # the limiter alone clips it
        assert agent.filter is None
        assert agent.limits.fence_clips == 1


def test_altitude_ceiling_clips_climb() -> None:
    mission, clock, swarms, v, agent = make(vid=1)
    agent.runtime.waypoints = np.array([[10.0, 0.0, -60.0]])  # a waypoint above the 20 m ceiling
    place(v, mission.origin.geo(), (0.0, 0.0, -19.9), clock.now())
    assert agent._tick(0.0) is None
    assert -v.setpoints[-1][2] <= 0.1 / agent.limits.limiter.lookahead_s + 1e-6


def test_stale_neighbour_avoided_then_lost_widens_guard() -> None:
    fs = FailsafeConfig(neighbour_stale_s=0.5, neighbour_keep_s=2.0, neighbour_lost_action="widen")
    mission, clock, swarms, v, agent = make(vid=2, fs=fs)
    fly_ready(mission, clock, swarms, v)
    publish(swarms, 3, (0.0, 7.5, -4.0))  # vehicle 3 right next to us, then it goes silent
    for k in range(5):  # 3 s: stale after 0.5 s, lost after 2 s
        clock._now += 0.6
        place(v, mission.origin.geo(), (0.0, 6.0, -4.0), clock.now())
        publish(swarms, 1, (0.0, 0.0, -4.0))
        assert agent._tick(0.6 * (k + 1)) is None
    # lost: guard radius widened to 2 x min_separation (8 m) around its last known position,
    # so no velocity component toward it (it is due east of us) remains
    assert v.setpoints[-1][1] <= 1e-9
    assert agent.limits.guard_clips >= 1


def test_neighbour_lost_hold_when_configured() -> None:
    """neighbour_lost_action "hold": a lost neighbour hovers us (a fault), then fails safe
    after fault_hold_max_s, unless it is heard again."""
    fs = FailsafeConfig(
        neighbour_stale_s=0.5, neighbour_keep_s=1.0, neighbour_lost_action="hold",
        fault_hold_max_s=3.0,
    )  # fmt: skip
    mission, clock, swarms, v, agent = make(vid=2, fs=fs)
    fly_ready(mission, clock, swarms, v)
    assert agent._tick(0.0) is None
    clock._now += 1.5
    place(v, mission.origin.geo(), (0.0, 6.0, -4.0), clock.now())
    publish(swarms, 1, (0.0, 0.0, -4.0))  # vehicle 3 silent for 1.5 s
    assert agent._tick(1.5) is None and v.setpoints[-1] == (0.0, 0.0, 0.0)
    clock._now += 3.0
    place(v, mission.origin.geo(), (0.0, 6.0, -4.0), clock.now())
    publish(swarms, 1, (0.0, 0.0, -4.0))
    verdict = agent._tick(4.5)
    assert verdict is not None and verdict.action is Action.HOLD and "[3]" in verdict.reason


def test_lost_leader_heard_again_is_rejoined() -> None:
    mission, clock, swarms, v, agent = make(vid=2)
    fly_ready(mission, clock, swarms, v)
    assert agent._tick(0.0) is None
    for _ in range(60):  # the leader silent for 6 s (> neighbour_keep_s 5 s): hover
        clock._now += 0.1
        place(v, mission.origin.geo(), (0.0, 6.0, -4.0), clock.now())
        publish(swarms, 3, (0.0, -6.0, -4.0))
        assert agent._tick(clock.now()) is None
    assert v.setpoints[-1] == (0.0, 0.0, 0.0) and "leader 1 lost" in agent.fault_hold.reason
    assert _tick_for(agent, v, mission, clock, swarms, 2.2, fresh=True) == [None] * 22
    assert agent.fault_hold.rejoins == 1 and v.setpoints[-1] != (0.0, 0.0, 0.0)


@pytest.mark.parametrize("on_signal", ["hold", "land"])
async def test_signal_stops_with_configured_action(on_signal: str) -> None:
    mission, clock, swarms, v, agent = make(fs=FailsafeConfig(on_signal=on_signal))
    fly_ready(mission, clock, swarms, v)
    assert agent._tick(0.0) is None
    agent.request_stop("SIGTERM")
    verdict = agent._tick(0.05)
    assert verdict is not None
    res = await agent._finish(verdict)
    assert res.outcome == "signal" and v.commands == [on_signal]


def test_bad_failsafe_config_names_field() -> None:
    with pytest.raises(ValueError, match="telemetry_stale_s"):
        FailsafeConfig(telemetry_stale_s=-1)
    with pytest.raises(ValueError, match="fault_hold_max_s"):
        FailsafeConfig(fault_hold_max_s=math.nan)
    with pytest.raises(ValueError, match="neighbour_lost_action"):
        FailsafeConfig(neighbour_lost_action="pray")


def test_vehicle_not_in_mission_rejected() -> None:
    mission = load_mission(MISSION)
    clock = ManualClock()
    with pytest.raises(ValueError, match="vehicle 9 is not in mission"):
        Agent(mission, StubVehicle(clock, 9), config=AgentConfig(vehicle_id=9), clock=clock)  # type: ignore[arg-type]


async def test_operator_mode_change_before_formation_stands_down() -> None:
    import asyncio

    from companion.agent.agent import OperatorTookOver

    mission, clock, swarms, v, agent = make()
    v.telemetry.flight_mode = FlightMode.TAKEOFF
    never: asyncio.Future[None] = asyncio.get_running_loop().create_future()
    task = asyncio.ensure_future(agent._interruptible(never, watch_mode=True))
    await clock.advance(0.2)
    assert not task.done()  # taking off / holding: the agent's own modes
    v.telemetry.flight_mode = FlightMode.RTL  # the operator hits RTL while we wait
    for _ in range(5):
        await clock.advance(0.1)
    with pytest.raises(OperatorTookOver, match="RTL"):
        await task
    assert never.cancelled()  # the waiting step was abandoned
    res = await agent._finish(Verdict(Action.YIELD, "x"))
    assert res.outcome == "operator" and v.commands == []


def test_follower_without_leader_holds() -> None:
    mission, clock, swarms, v, agent = make(vid=3)
    place(v, mission.origin.geo(), (0.0, -6.0, -4.0), clock.now())
    publish(swarms, 2, (0.0, 6.0, -4.0))  # the other follower, but no leader
    verdict = agent._tick(0.0)
    assert verdict is not None and verdict.action is Action.HOLD and "leader 1" in verdict.reason
    assert v.setpoints == []


def test_a_neighbour_unheard_past_the_forget_time_stays_in_the_filter() -> None:
    """Campaign finding 00961: a killed agent's vehicle hovers (offboard-loss hold) for as
    long as the mission lasts. After neighbour_forget_s the law no longer uses it, but the
    filter keeps it at its last state, non-cooperative: it may still be there."""
    mission, clock, swarms, v, agent = make()
    fly_ready(mission, clock, swarms, v)
    assert agent.filter is not None
    seen: list = []
    real = agent.filter.filter

    def spy(p, vel, cmd, nb, now, acc):
        seen.append(nb)
        return real(p, vel, cmd, nb, now, acc)

    agent.filter.filter = spy  # type: ignore[method-assign]
    forget = agent.fs.neighbour_forget_s
    clock._now += forget + 5.0  # vehicle 3 said nothing since; the leader and we go on
    place(v, mission.origin.geo(), (0.0, 6.0, -4.0), clock.now())
    publish(swarms, 1, (0.0, 0.0, -4.0))
    assert agent._tick(clock.now()) is None
    nb = seen[-1]
    k = [i for i, p in enumerate(nb.pos) if np.allclose(p, (0.0, -6.0, -4.0))]
    assert len(k) == 1, nb.pos  # vehicle 3, at its last position
    assert nb.age[k[0]] == pytest.approx(forget + 5.0) and not nb.cooperative[k[0]]
