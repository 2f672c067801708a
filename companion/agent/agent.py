"""One agent flies one vehicle's part of a formation mission.

Sequence: wait for the vehicle and its health -> upload its mission items, geofence and rally
points (the vehicle then has a fallback plan and PX4 enforces the fence) -> arm -> take off
-> wait for the formation (start gate) -> offboard -> the clocked control loop -> end action.

The loop is deadline based (``next += period``; a late tick never shifts later ones; whole
missed periods are skipped and counted) and each tick does exactly: latest own telemetry and
neighbour table -> ``MissionRuntime.formation_state`` -> guidance law -> ``SetpointLimits`` ->
the separation filter (``companion.safety.filter``, unless ``safety.filter`` is off) -> one
SET_POSITION_TARGET_LOCAL_NED. Any failsafe stops the stream first, then commands
hold/land; an operator's mode change makes the agent stand down without commanding anything.
The vehicle steps around the formation (upload, take-off, braking, the end action, the
failsafe stop) are ``steps``; what the agent is told and reports, ``config``.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections import deque
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

import numpy as np

from companion.agent import steps
from companion.agent.config import AgentConfig, AgentResult, OperatorTookOver
from companion.agent.csvlog import TickCsv
from companion.agent.frames import ScalarFrame
from companion.agent.neighbour_table import NeighbourTable, TableRules, build_table
from companion.agent.phase import Phase
from companion.agent.swarm import ROLE_FOLLOWER, ROLE_LEADER, Swarm, SwarmState
from companion.clock import Clock
from companion.link.tlog import TlogWriter
from companion.mission.runtime import MissionRuntime
from companion.mission.schema import Mission
from companion.safety.failsafe import (
    Action,
    FaultHold,
    Verdict,
    check_neighbours,
    check_own_telemetry,
)
from companion.safety.filter import SeparationFilter
from companion.safety.limits import SetpointLimits
from companion.safety.plausibility import OwnTelemetryGate
from companion.safety.tracking import TrackingMonitor
from companion.vehicle.arming import arm_when_ready
from companion.vehicle.errors import VehicleError
from companion.vehicle.modes import FlightMode
from companion.vehicle.px4_actions import OFFBOARD_LOSS_ACTIONS
from companion.vehicle.streams import request_streams
from companion.vehicle.vehicle import Vehicle

log = logging.getLogger(__name__)
_ZERO3 = np.zeros(3)
ACCURACY_FRESH_S = 5.0  # s: an older ESTIMATOR_STATUS accuracy is not used (PX4 sends 1 Hz)


class Agent:
    """One vehicle's agent; ``await agent.run()`` flies the mission and returns an AgentResult."""

    def __init__(
        self,
        mission: Mission,
        vehicle: Vehicle,
        *,
        config: AgentConfig,
        swarm: Swarm | None = None,
        clock: Clock | None = None,
        start_gate: Callable[[], Awaitable[None]] | None = None,
    ) -> None:
        if config.vehicle_id not in mission.ids:
            raise ValueError(
                f"vehicle {config.vehicle_id} is not in mission {mission.name!r} (ids {mission.ids})"
            )
        self.mission, self.vehicle, self.config, self.swarm = mission, vehicle, config, swarm
        self.clock: Clock = clock or vehicle.clock
        self.vid = config.vehicle_id
        self.mv = mission.vehicle(self.vid)
        self.origin = mission.origin.geo()
        self._frame = ScalarFrame(self.origin)
        self.rate_hz = float(config.rate_hz or mission.guidance.rate_hz)
        if not (math.isfinite(self.rate_hz) and 0 < self.rate_hz <= 200):
            raise ValueError(f"agent rate must be in (0, 200] Hz, got {self.rate_hz}")
        self.period = 1.0 / self.rate_hz
        self.runtime = MissionRuntime(mission, config.law, config.law_params)
        self._mission_order = [int(i) for i in self.runtime.ids]
        self._law_prepared = False
        self._mission_id_set = frozenset(self._mission_order)
        self._own_row = self._mission_order.index(self.vid)
        self.limits = SetpointLimits.from_mission(mission)
        self.own_gate = OwnTelemetryGate.for_mission(mission, self.vid, self._frame.to_ned)
        vehicle.telemetry.gate = self.own_gate  # implausible own samples are never stored
        use_filter = (
            mission.safety.filter.enabled if config.safety_filter is None else config.safety_filter
        )
        # the braking barriers assume a vehicle that can stop: multicopters only
        self.filter = (
            SeparationFilter.from_mission(mission)
            if use_filter and self.mv.airframe == "multicopter"
            else None
        )
        self._filters_too = frozenset(v.id for v in mission.vehicles if v.airframe == "multicopter")
        self.fs = config.failsafe
        self.fault_hold = FaultHold.of(self.fs)
        self._last_tick_at = -math.inf  # own samples refused after this are this tick's fault
        self.start_gate = start_gate
        self.phase = Phase.CONNECT
        self.stream_refusals: list[str] = []  # streams PX4 kept at its default rate
        self.leader_id = mission.leader_id()
        self.role = ROLE_LEADER if self.leader_id == self.vid else ROLE_FOLLOWER
        self.priority = float(self.mv.priority)
        self.health = float(self.mv.health)
        self.tracking = TrackingMonitor()
        self._sent = np.zeros(3)  # the velocity setpoint of the last tick (flown or hold)
        self._deaf_events = 0
        self.last_cmd = np.zeros(3)
        self.last_slot = np.full(3, np.nan)
        # bounded: hours of flight must not grow memory (the last ~80 min at 20 Hz are kept)
        self.setpoint_times: deque[float] = deque(maxlen=100_000)
        self.tick_costs: deque[float] = deque(maxlen=100_000)
        self.overruns = 0
        self.ticks = 0
        self.max_altitude = 0.0
        self._stop_reason: str | None = None
        self._stop_event = asyncio.Event()
        self._t0 = 0.0
        self._csv: TickCsv | None = None
        self._tlog: TlogWriter | None = None
        self._remove_hook: Callable[[], None] | None = None
        self.result: AgentResult | None = None

    def _enter(self, phase: Phase) -> None:
        self.phase = phase
        log.info("vehicle %d: %s at %.2f s", self.vid, phase.name, self.clock.now())

    # --- external control ----------------------------------------------------------------
    @property
    def _signal_action(self) -> Action:
        """What a stop request (SIGINT/SIGTERM, a cancelled agent) commands: failsafe.on_signal."""
        return Action.HOLD if self.fs.on_signal == "hold" else Action.LAND

    def request_stop(self, reason: str = "signal") -> None:
        """Ask the agent to stop (SIGINT/SIGTERM): it holds or lands per failsafe.on_signal."""
        self._stop_reason = reason
        self._stop_event.set()

    # --- state -----------------------------------------------------------------------------
    def own_state(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(pos, vel) in the mission frame and the position's age in seconds."""
        t = self.vehicle.telemetry
        now = self.clock.now()
        if t.t_global > -math.inf:
            pos = np.array(self._frame.to_ned(t.lat_deg, t.lon_deg, t.alt_amsl_m))
            age = now - t.t_global
        else:
            pos, age = np.full(3, np.nan), math.inf
        v = t.velocity_ned if now - t.t_local < 0.5 else t.velocity_global_ned
        vel = np.array([x if x == x else 0.0 for x in v])  # NaN (not yet known) -> 0
        return pos, vel, age

    def position_accuracy(self) -> float:
        """The vehicle's reported 1-std position accuracy (m; NaN when none in the last
        ACCURACY_FRESH_S): it sizes this vehicle's margin in every separation filter."""
        t = self.vehicle.telemetry
        if self.clock.now() - t.t_estimator > ACCURACY_FRESH_S:
            return math.nan
        return t.position_accuracy_m

    def _publish(self, pos: np.ndarray, vel: np.ndarray, force: bool = False) -> None:
        # Never share a stale position as a fresh one: a receiver ages a neighbour by when it
        # heard it, so an agent whose own telemetry froze would otherwise keep announcing where
        # its vehicle was, as new, while the vehicle moves on (campaign finding: a pair came to
        # 1.4 m during a 3 s freeze). Silent instead, it ages on every neighbour's bus and
        # their filters widen its bubble and take the avoidance on themselves.
        if self.clock.now() - self.vehicle.telemetry.t_global > self.fs.telemetry_stale_s:
            return
        if self.swarm is not None and math.isfinite(pos[0] + pos[1] + pos[2]):
            self.swarm.publish(
                SwarmState(
                    self.vid,
                    pos,
                    vel,
                    self.role,
                    self.priority,
                    self.health,
                    int(self.phase),
                    self.position_accuracy(),
                ),
                force=force,
            )

    # --- the run ---------------------------------------------------------------------------
    async def _publisher(self) -> None:
        """Keep the neighbours informed in every phase (the control loop publishes too)."""
        while True:
            pos, vel, _ = self.own_state()
            self._publish(pos, vel)
            await self.clock.sleep(0.1)

    async def run(self) -> AgentResult:
        self._open_logs()
        pub = asyncio.ensure_future(self._publisher()) if self.swarm is not None else None
        try:
            result = await self._run()
        except asyncio.CancelledError:
            await steps.safe_stop(self.vehicle, self._signal_action, self.vid)
            result = self._result("signal", "cancelled")
            raise
        except (VehicleError, TimeoutError, OSError) as exc:
            log.error("vehicle %d: %s", self.vid, exc)
            await steps.safe_stop(self.vehicle, Action.HOLD, self.vid)
            result = self._result("error", str(exc))
        finally:
            if pub is not None:
                pub.cancel()
            self._close_logs()
        self.result = result
        return result

    async def _run(self) -> AgentResult:
        v = self.vehicle
        self._enter(Phase.CONNECT)
        # streams first, at the first HEARTBEAT: the health wait then decodes only what is read
        await self._interruptible(v.wait_connected(self.config.ready_timeout_s))
        if self._stop_reason:
            return await self._stopped_early()
        streams = request_streams(v, self.config.streams, self.vid, self.rate_hz)
        self.stream_refusals = await self._interruptible(streams) or []
        if self._stop_reason:
            return await self._stopped_early()
        await self._interruptible(v.wait_ready(self.config.ready_timeout_s))
        if self._stop_reason:
            return await self._stopped_early()
        if self.config.upload:
            self._enter(Phase.UPLOAD)
            await self._interruptible(steps.upload(v, self.mission, self.vid))
            if self._stop_reason:
                return await self._stopped_early()
        airborne = v.telemetry.armed and v.telemetry.in_air  # e.g. the agent was restarted
        try:
            obl = self.mission.safety.offboard_loss_action
            if obl != "keep":
                # if this agent dies, PX4 acts without it: hold keeps the vehicle where the
                # swarm last saw it (an unseen RTL flew through a formation: 00961). Set in
                # the air too: a restarted agent's vehicle may carry PX4's default
                code = OFFBOARD_LOSS_ACTIONS[obl]
                await self._interruptible(v.set_param("COM_OBL_RC_ACT", code))
                if self._stop_reason:
                    return await self._stopped_early()
            if not airborne:
                # the take-off altitude is set before arming: PX4 disarms COM_DISARM_PRFLT
                # (10 s) after arming without a take-off, and over a lossy link the parameter
                # round trips alone can take that long (a campaign finding)
                alt = float(self.mission.takeoff_altitude)
                await self._interruptible(v.set_param("MIS_TAKEOFF_ALT", alt))
                if self._stop_reason:
                    return await self._stopped_early()
                self._enter(Phase.ARM)
                # from whatever state it was left in; TEMPORARILY_REJECTED is retried
                await self._interruptible(arm_when_ready(v, self.config.ready_timeout_s))
                if self._stop_reason:
                    return await self._stopped_early()
                self._enter(Phase.TAKEOFF)
                alt, tmo = float(self.mission.takeoff_altitude), self.config.takeoff_timeout_s
                await self._interruptible(
                    steps.takeoff(v, self.clock, alt, tmo, self.vid), watch_mode=True
                )
                if self._stop_reason:
                    return await self._stopped_early()
            self._enter(Phase.WAIT)
            if self.start_gate is not None:
                await self._interruptible(self._gate(), watch_mode=True)
                if self._stop_reason:
                    return await self._stopped_early()
            await self._interruptible(
                v.start_offboard(prestream_s=self.config.prestream_s, rate_hz=self.rate_hz),
                watch_mode=True,
            )
        except OperatorTookOver as exc:
            return await self._finish(Verdict(Action.YIELD, str(exc)))
        if self._stop_reason:
            return await self._stopped_early()
        self._enter(Phase.FORMATION)
        verdict = await self._formation_loop()
        return await self._finish(verdict)

    async def _interruptible(self, aw: Awaitable[Any], *, watch_mode: bool = False) -> Any:
        """Run a step but return early (result None) when a stop is requested.

        With ``watch_mode`` a flight mode the agent did not ask for (an operator's Land/RTL/
        Position, or a PX4 failsafe) ends the step with OperatorTookOver: never fight it.
        """
        task = asyncio.ensure_future(aw)
        stop = asyncio.ensure_future(self._stop_event.wait())
        watch = (
            asyncio.ensure_future(steps.watch_mode(self.vehicle, self.clock))
            if watch_mode
            else None
        )
        waiting = {task, stop} | ({watch} if watch is not None else set())
        try:
            done, _ = await asyncio.wait(waiting, return_when=asyncio.FIRST_COMPLETED)
        except BaseException:  # we were cancelled: the step must not outlive us (it leaked)
            task.cancel()
            raise
        finally:
            stop.cancel()
            if watch is not None:
                watch.cancel()
        if task in done:
            return task.result()
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await task
        if watch is not None and watch in done and not watch.cancelled():
            raise OperatorTookOver(watch.result())
        return None

    async def _gate(self) -> None:
        # keep publishing while we wait so the others see us
        assert self.start_gate is not None
        await self.start_gate()

    # --- control loop --------------------------------------------------------------------
    async def _formation_loop(self) -> Verdict:
        period = self.period
        self._t0 = self.clock.now()
        limit = (
            self.config.duration_s if self.config.duration_s is not None else self.mission.duration
        )
        # first tick now (the stream must not pause after the offboard switch), then on a
        # grid shifted by phase_offset_s so agents sharing a process do not all tick at once
        deadline = self._t0
        gap = (self.config.phase_offset_s % period) or period  # to the first grid point
        perf = time.perf_counter
        while True:
            c0 = perf()
            verdict = self._tick(deadline - self._t0)
            self.tick_costs.append(perf() - c0)
            if verdict is not None:
                return verdict
            if self.runtime.route_done:
                return Verdict(Action.CONTINUE, "route complete")
            if self.clock.now() - self._t0 >= limit:
                return Verdict(Action.CONTINUE, f"mission duration {limit:g} s reached")
            deadline += gap
            gap = period
            now = self.clock.now()
            if now > deadline + period:
                missed = int((now - deadline) / period)
                self.overruns += missed
                deadline += missed * period
            await self.clock.sleep_until(deadline)

    @property
    def _rules(self) -> TableRules:
        fs = self.fs
        return TableRules(
            stale_s=fs.neighbour_stale_s,
            keep_s=fs.neighbour_keep_s,
            forget_s=fs.neighbour_forget_s,
            guard_r=self.limits.guard_radius_m,
            widened_r=fs.widen_factor * self.mission.safety.min_separation,
            known=self._mission_id_set,
            filters_too=self._filters_too,
            leader_id=self.leader_id,
        )

    def _tick(self, t: float) -> Verdict | None:
        """One control step; returns a verdict when the loop must end."""
        self.ticks += 1
        now = self.clock.now()
        if self._stop_reason:
            act = self._signal_action
            return Verdict(act, f"stop requested ({self._stop_reason})")
        tel = self.vehicle.telemetry
        # a mode seen only in a HEARTBEAT from before offboard was confirmed is no evidence of
        # a takeover: with every HEARTBEAT lost after PX4 ACCEPTED offboard (Vehicle._confirm),
        # the last one still says the old mode (campaign finding: 6 s without one, 20 % loss)
        if tel.flight_mode is not FlightMode.OFFBOARD and tel.t_heartbeat >= self._t0:
            return Verdict(Action.YIELD, f"mode changed to {tel.flight_mode.value} by operator/PX4")
        pos, vel, age = self.own_state()
        if -pos[2] > self.max_altitude:
            self.max_altitude = float(-pos[2])
        v = check_own_telemetry(self.fs, age)
        refused = self.own_gate.refused_since(self._last_tick_at)
        self._last_tick_at = now
        if v.stop or refused:  # never fly on a stale or refused sample: hover, then rejoin
            why = v.reason if v.stop else "own telemetry refused by the plausibility gate"
            return self._hold_through(now, self.fault_hold.update(now, why), why, None)
        self._check_tracking(now, vel)
        # neighbours: the law's rows, the limiter's guards, the filter's rows
        if self.swarm is not None:
            tab = build_table(self.vid, (pos, vel, age), self.swarm.neighbours, now, self._rules)
            if tab.leader_done:
                return Verdict(Action.CONTINUE, tab.leader_done)
        else:
            tab = NeighbourTable(rows={self.vid: (pos, vel, age)})
        # a lost leader (or, with "hold", neighbour): hover, rejoin
        lost, rows, ages = tab.leader_lost, tab.rows, tab.ages
        if self.leader_id is not None and self.leader_id != self.vid and self.leader_id not in ages:
            return Verdict(Action.HOLD, f"leader {self.leader_id} not heard on the swarm bus")
        if len(rows) == len(self._mission_order):
            ids_arr = None
            order = self._mission_order
            me = self._own_row
        else:
            order = [i for i in self._mission_order if i in rows]
            ids_arr = np.array(order)
            me = order.index(self.vid)
        P = np.array([rows[i][0] for i in order])
        V = np.array([rows[i][1] for i in order])
        A = np.array([rows[i][2] for i in order])
        v = check_neighbours(self.fs, ages)
        if v.stop and lost is None:
            lost = v.reason
        held = self.fault_hold.update(now, lost)
        if held != "fly":
            return self._hold_through(now, held, lost or self.fault_hold.reason, (pos, vel))
        try:
            if not self._law_prepared:  # planners plan from the mission's start: one plan
                self.runtime.law.prepare(self.runtime.start_state(self.period))
                self._law_prepared = True
            state = self.runtime.formation_state(t, self.period, P, V, ids=ids_arr, age=A)
            out = self.runtime.law.compute(state, np.array([me]))
            cmd = np.asarray(out.velocity, dtype=float).reshape(-1, 3)[0]
            yaw = None
            if out.yaw is not None:
                y = float(np.asarray(out.yaw, dtype=float).reshape(-1)[0])
                yaw = y if math.isfinite(y) else None
            if self.filter is not None:
                cmd = self.filter.filter(
                    pos, vel, cmd, tab.filter_neighbours(), now, self.position_accuracy()
                ).velocity
            cmd, rep = self.limits.apply(
                now,
                pos,
                cmd,
                np.array(tab.guard_pos) if tab.guard_pos else None,
                np.array(tab.guard_r) if tab.guard_r else None,
            )
        except Exception as exc:  # the law (or its inputs) failed: never send a guess
            act = Action.HOLD if self.fs.law_error_action == "hold" else Action.LAND
            return Verdict(act, f"guidance failed: {type(exc).__name__}: {exc}")
        self.vehicle.set_velocity_ned(float(cmd[0]), float(cmd[1]), float(cmd[2]), yaw)
        self._sent = cmd
        self.setpoint_times.append(now)
        self.last_cmd = cmd
        self.last_slot = state.slot_pos[me]
        self._publish(pos, vel)
        if self._csv is not None:
            self._csv.row(
                t, self.phase, pos, vel, cmd, self.last_slot, ages, rep.any, tel.flight_mode.value
            )
        return None

    def _hold_through(
        self, now: float, state: str, why: str, publish: tuple[np.ndarray, np.ndarray] | None
    ) -> Verdict | None:
        """A data fault this tick, or the wait for good data after one (``FaultHold``): hover
        and keep offboard alive; fail safe only when the hold outlasts ``fault_hold_max_s``."""
        if state == "failsafe":
            since = self.fault_hold.since
            held = now - since if since is not None else 0.0
            return Verdict(Action.HOLD, f"{why} (held {held:.1f} s)")
        self.vehicle.set_velocity_ned(0.0, 0.0, 0.0)
        self._sent = _ZERO3
        if publish is not None:
            self._publish(*publish)
        return None

    def _check_tracking(self, now: float, vel: np.ndarray) -> None:
        """A vehicle deaf to its setpoints is nobody's cooperating partner: health 0 on the
        swarm bus while it is (TrackingMonitor), its mission health once it follows again."""
        if not self.tracking.update(now, self._sent, vel):
            return
        if self.tracking.tracking:
            self.health = float(self.mv.health)
            log.warning("vehicle %d: follows its setpoints again", self.vid)
        else:
            self.health = 0.0
            self._deaf_events += 1
            log.warning(
                "vehicle %d: not following its setpoints for %.0f s: health 0 on the swarm bus "
                "(its neighbours avoid it alone)",
                self.vid,
                self.tracking.for_s,
            )

    # --- endings -----------------------------------------------------------------------------
    async def _finish(self, verdict: Verdict) -> AgentResult:
        if verdict.action is Action.CONTINUE:  # normal end of the formation phase
            self._enter(Phase.ENDING)
            await steps.brake(self.vehicle, self.clock, self.period)
            await steps.end_action(
                self.vehicle, self.mission.end_action, self.config.land_timeout_s
            )
            self._enter(Phase.DONE)
            return self._result("completed", verdict.reason)
        if verdict.action is Action.YIELD:
            self._enter(Phase.OPERATOR)
            log.warning("vehicle %d: %s; standing down", self.vid, verdict.reason)
            return self._result("operator", verdict.reason)
        self._enter(Phase.FAILSAFE)
        log.warning("vehicle %d failsafe: %s -> %s", self.vid, verdict.reason, verdict.action.value)
        await steps.safe_stop(self.vehicle, verdict.action, self.vid)
        outcome = "signal" if self._stop_reason else "failsafe"
        return self._result(outcome, verdict.reason)

    async def _stopped_early(self) -> AgentResult:
        await steps.safe_stop(self.vehicle, self._signal_action, self.vid)
        return self._result(
            "signal", f"stop requested ({self._stop_reason}) in phase {self.phase.name}"
        )

    def _result(self, outcome: str, reason: str) -> AgentResult:
        return AgentResult(
            vehicle_id=self.vid,
            outcome=outcome,
            reason=reason,
            ticks=self.ticks,
            overruns=self.overruns,
            clips=self.limits.clips,
            formation_time_s=(self.setpoint_times[-1] - self._t0) if self.setpoint_times else 0.0,
            landed=not self.vehicle.telemetry.armed,
            max_altitude_m=self.max_altitude,
            changes=list(self.runtime.change_log),
            filter_interventions=self.filter.interventions if self.filter is not None else 0,
            filter_infeasible=self.filter.infeasible_events if self.filter is not None else 0,
            fault_holds=self.fault_hold.holds,
            rejoins=self.fault_hold.rejoins,
            not_tracking=self._deaf_events,
        )

    # --- logs ----------------------------------------------------------------------------------
    def _open_logs(self) -> None:
        d = self.config.log_dir
        if d is None:
            return
        d = Path(d)
        d.mkdir(parents=True, exist_ok=True)
        self._tlog = TlogWriter(d / f"vehicle{self.vid}.tlog", sysids={self.vid})
        self._remove_hook = self.vehicle.link.add_raw_hook(self._tlog.write)
        self._csv = TickCsv(d / f"vehicle{self.vid}_ticks.csv")

    def _close_logs(self) -> None:
        if self._remove_hook is not None:
            self._remove_hook()
        if self._tlog is not None:
            self._tlog.close()
        if self._csv is not None:
            self._csv.close()
