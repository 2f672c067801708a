"""Deterministic lockstep simulator: mission + guidance law + the mock's dynamics, no sockets.

Each control tick (``guidance.rate_hz``) the mission runtime builds the law's
``FormationState`` for the whole fleet, the law returns velocity commands for every vehicle
at once, the limiter applies speed caps and the fence, and the shared batch dynamics of
``companion.core.dynamics`` (one model per airframe, with the mission's overrides) advance in
physics substeps small against each model's time constants (``_Group.max_dt``). The only
randomness is a seeded generator (optional position noise) and numpy's global generator
seeded for laws that draw from it, so the same mission and seed give the same numbers.

Modelling choices (documented in docs/reproduction.md):
- vehicles start where the mission puts them, with ``start_speed`` along ``start_heading``;
  there is no take-off phase (the papers' experiments start airborne);
- a vehicle with ``stalled_at`` gets a zero velocity command from then on (a multicopter
  stops and hovers; a fixed-wing holds its course at its current velocity) and is reported
  to the law with ``health`` 0; its formation error no longer counts.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from companion.core.dynamics import KinematicState, make_model
from companion.guidance import GuidanceError, GuidanceOutput
from companion.mission.loader import MissionError, load_mission
from companion.mission.runtime import MissionRuntime
from companion.mission.schema import Mission
from companion.safety.filter import FleetFilter
from companion.safety.limiter import CommandLimiter

from .checks import check_mission
from .metrics import compute_metrics

MAX_PHYSICS_DT = 0.05  # s: multicopter substep ceiling (tau 0.35 s: 7 steps per tau)
MAX_PHYSICS_DT_FW = 0.2  # s: fixed-wing ceiling; also <= 1/5 of its loop time constants
MAX_INFO_KEYS = 8  # law diagnostics recorded per run (memory bound)


class SimulationError(RuntimeError):
    """A run that started but could not finish (a law raised or returned garbage)."""


@dataclass
class SimResult:
    """One run: recorded arrays (one sample per control tick, t = 0 .. duration) and metrics."""

    mission: Mission
    law: str
    avoidance: bool | None
    seed: int
    dt: float
    ids: np.ndarray  # (N,)
    times: np.ndarray  # (T,)
    positions: np.ndarray  # (T, N, 3) NED
    velocities: np.ndarray  # (T, N, 3)
    commands: np.ndarray  # (T, N, 3) velocity commands after the limiter
    slot_positions: np.ndarray  # (T, N, 3) desired positions
    formation_mask: np.ndarray  # (T, N) samples that count for formation error
    changes: list[tuple[float, str]]
    info: dict[str, np.ndarray] = field(default_factory=dict)  # law diagnostics (T, N)
    fence_clipped: np.ndarray | None = None  # (T, N) limiter changed the command
    safety_filter: bool = True  # the separation filter ran between the law and the limiter
    filter_changed: np.ndarray | None = None  # (T, N) the filter changed the law's command
    metrics: dict[str, Any] = field(default_factory=dict)
    wall_time_s: float = 0.0  # the loop only (metrics excluded)
    cpu_time_s: float = 0.0  # process CPU time of the loop: less sensitive to a busy machine
    source: str | None = None
    law_object: Any = None  # the law after the run (e.g. a planner's chosen plan)

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall second of the loop."""
        sim = float(self.times[-1] - self.times[0]) if len(self.times) else 0.0
        return sim / self.wall_time_s if self.wall_time_s > 0 else math.inf

    @property
    def realtime_factor_cpu(self) -> float:
        """Simulated seconds per CPU second of the loop (what an idle core would give)."""
        sim = float(self.times[-1] - self.times[0]) if len(self.times) else 0.0
        return sim / self.cpu_time_s if self.cpu_time_s > 0 else math.inf

    def summary(self) -> dict[str, Any]:
        """Metrics plus what was run (the ``--json`` document)."""
        return {
            "mission": self.mission.name,
            "source": self.source,
            "law": self.law,
            "avoidance": self.avoidance,
            "safety_filter": self.safety_filter,
            "seed": self.seed,
            "control_dt_s": self.dt,
            "wall_time_s": round(self.wall_time_s, 4),
            "realtime_factor": round(self.realtime_factor, 2)
            if math.isfinite(self.realtime_factor)
            else None,
            "realtime_factor_cpu": round(self.realtime_factor_cpu, 2)
            if math.isfinite(self.realtime_factor_cpu)
            else None,
            **self.metrics,
        }


def _initial_state(mission: Mission) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pos = mission.start_ned()
    heading = np.radians([v.start_heading for v in mission.vehicles])
    speed = np.array([v.start_speed for v in mission.vehicles], dtype=float)
    vel = np.zeros_like(pos)
    vel[:, 0] = speed * np.cos(heading)
    vel[:, 1] = speed * np.sin(heading)
    return pos, vel, heading


@dataclass
class _Group:
    """Vehicles sharing one dynamics model (one airframe)."""

    rows: np.ndarray
    model: Any
    state: KinematicState
    fixed_wing: bool

    def max_dt(self) -> float:
        """Largest physics step that still resolves the model's own loops (explicit Euler)."""
        m = self.model
        if self.fixed_wing:
            taus = [m.tau_v, 1.0 / max(m.k_psi, 1e-9), 1.0 / max(m.k_gamma, 1e-9)]
            return max(0.01, min(MAX_PHYSICS_DT_FW, min(taus) / 5.0))
        return max(0.005, min(MAX_PHYSICS_DT, getattr(m, "tau", 0.35) / 5.0))


def _groups(mission: Mission, pos, vel, heading) -> list[_Group]:
    airframes = np.array([v.airframe for v in mission.vehicles])
    out = []
    for name in sorted(set(airframes.tolist())):
        rows = np.flatnonzero(airframes == name)
        model = make_model(name, **mission.dynamics.get(name, {}))
        st = KinematicState.create(pos[rows], vel[rows], heading[rows])
        out.append(_Group(rows, model, st, name == "fixed_wing"))
    return out


def _progress_bar(enabled: bool, total: int, label: str):
    if not enabled:
        return None
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    bar = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>5.1f}%"),
        TimeRemainingColumn(),
        transient=True,
    )
    bar.start()
    bar.add_task(label, total=total)
    return bar


def simulate(
    mission: Mission | str | Path,
    law: str | None = None,
    params: dict[str, Any] | None = None,
    avoidance: bool | None = None,
    duration: float | None = None,
    seed: int | None = None,
    progress: bool = False,
    dt: float | None = None,
    *,
    pos_noise_std: float = 0.0,
    wind: Callable[[float], np.ndarray] | None = None,
    tolerance_m: float | None = None,
    record_info: bool = False,
    safety_filter: bool | None = None,
) -> SimResult:
    """Run a mission in lockstep and return the recorded run with its metrics.

    ``law``/``params`` override the mission's guidance; ``avoidance`` sets the laws'
    ``avoidance`` flag; ``duration`` defaults to the mission's; ``seed`` to the mission's;
    ``dt`` is the control period (default 1 / guidance.rate_hz); an explicit ``seed`` also
    seeds a law with a ``seed`` parameter unless the mission sets one. ``pos_noise_std`` (m) adds
    seeded Gaussian noise to the positions the law sees (the metrics use the true ones).
    ``wind(t)`` (NED m/s, shape (3,)) is the dynamics' ``wind`` input, held over each control
    period: a multicopter's velocity loop rejects a steady wind over ground (a gust or a change
    leaves a transient drift; the wind at t = 0 is learnt already: the vehicles start airborne),
    a fixed-wing drifts with it. (Campaign faults, docs/campaign.md.)

    ``record_info`` keeps the law's per-vehicle diagnostics as (T, N) series in ``info``.
    ``safety_filter`` turns the separation filter on/off (None: the mission's
    ``safety.filter.enabled``); it runs after the law and before the limiter, as in the agent.
    Raises ``MissionError`` (file, field, reason) before anything runs if the mission cannot fly.
    """
    source = None
    if isinstance(mission, (str, Path)):
        source = str(mission)
        mission = load_mission(mission)
    label = source or f"mission {mission.name!r}"
    check_mission(mission, label, law, params, avoidance)
    run_duration = float(duration if duration is not None else mission.duration)
    if not (run_duration > 0 and math.isfinite(run_duration)):
        raise MissionError(
            label, [f"duration: must be a positive number of seconds, got {duration}"]
        )
    ctrl_dt = float(dt if dt is not None else 1.0 / mission.guidance.rate_hz)
    if not (ctrl_dt > 0 and math.isfinite(ctrl_dt)):
        raise MissionError(label, [f"dt: must be a positive number of seconds, got {dt}"])
    if seed is not None:
        params = _seed_law(mission, law, params, int(seed))
    seed = int(mission.seed if seed is None else seed)
    try:
        runtime = MissionRuntime(mission, law, params, avoidance)
    except (GuidanceError, ValueError) as exc:
        raise MissionError(label, [f"guidance/formation: {exc}"]) from None

    rng = np.random.default_rng(seed)
    np.random.seed(seed % (2**32))  # laws drawing from numpy's global generator
    pos, vel, heading = _initial_state(mission)
    groups = _groups(mission, pos, vel, heading)
    if wind is not None:  # airborne from the start: their velocity loops have learnt the wind
        w0 = np.asarray(wind(0.0), dtype=float).reshape(1, 3)
        for g in groups:
            if not g.fixed_wing:
                g.state.wind_est = np.repeat(w0, len(g.rows), axis=0)
    limiter = CommandLimiter.from_mission(mission)
    use_filter = mission.safety.filter.enabled if safety_filter is None else bool(safety_filter)
    fleet_filter = FleetFilter.from_mission(mission) if use_filter else None
    # what each simulated vehicle reports of its position's accuracy: the noise drawn for it
    n = len(pos)
    accuracy = np.full(n, pos_noise_std) if pos_noise_std > 0 else None
    ids = runtime.ids
    stall_t = np.array(
        [v.stalled_at if v.stalled_at is not None else math.inf for v in mission.vehicles]
    )
    fw_rows = np.array([v.airframe == "fixed_wing" for v in mission.vehicles])
    base_health = np.array([v.health for v in mission.vehicles], dtype=float)
    leader_row = runtime.leader_row

    steps = max(1, int(round(run_duration / ctrl_dt)))
    # per airframe: a slow fixed-wing planner tick (1 Hz) must not pay multicopter substeps
    substeps = [max(1, math.ceil(ctrl_dt / g.max_dt() - 1e-9)) for g in groups]
    T = steps + 1
    times = np.arange(T) * ctrl_dt
    rec_pos = np.empty((T, n, 3))
    rec_vel = np.empty((T, n, 3))
    rec_cmd = np.empty((T, n, 3))
    rec_slot = np.empty((T, n, 3))
    rec_mask = np.ones((T, n), dtype=bool)
    rec_clip = np.zeros((T, n), dtype=bool)
    rec_filt = np.zeros((T, n), dtype=bool)
    boxed_in = 0
    if leader_row >= 0:
        rec_mask[:, leader_row] = False
    info: dict[str, np.ndarray] = {}
    route_done_time: float | None = None
    single = groups[0] if len(groups) == 1 else None
    yaw_cmd_all = np.full(n, np.nan)

    bar = _progress_bar(progress, T, f"{mission.name} [{runtime.law_name}]")
    every = max(1, T // 200)
    t0 = time.perf_counter()
    c0 = time.process_time()
    try:
        for k in range(T):
            t = float(times[k])
            if single is not None:
                pos, vel = single.state.pos, single.state.vel
            else:  # fresh arrays: a law keeping a reference must not see them change
                pos, vel = np.empty((n, 3)), np.empty((n, 3))
                for g in groups:
                    pos[g.rows] = g.state.pos
                    vel[g.rows] = g.state.vel
            rec_pos[k] = pos
            rec_vel[k] = vel
            seen = pos if pos_noise_std <= 0 else pos + rng.normal(0.0, pos_noise_std, pos.shape)
            stalled = stall_t <= t
            state = runtime.formation_state(t, ctrl_dt, seen, vel)
            if stalled.any():
                h = base_health.copy()
                h[stalled] = 0.0
                state.health = h
                rec_mask[k, stalled] = False
            try:
                out = runtime.law.compute(state)
                cmd = np.asarray(out.velocity, dtype=float)
            except Exception as exc:
                raise SimulationError(
                    f"{label}: law {runtime.law_name!r} failed at t = {t:.3f} s: "
                    f"{type(exc).__name__}: {exc}"
                ) from exc
            if cmd.shape != (n, 3):
                raise SimulationError(
                    f"{label}: law {runtime.law_name!r} returned velocities of shape "
                    f"{cmd.shape} at t = {t:.3f} s; expected ({n}, 3)"
                )
            if stalled.any():
                cmd = cmd.copy()
                cmd[stalled & ~fw_rows] = 0.0
                cmd[stalled & fw_rows] = vel[stalled & fw_rows]
            if fleet_filter is not None:
                cmd, rec_filt[k], boxed = fleet_filter.apply(t, seen, vel, cmd, ~stalled, accuracy)
                boxed_in += int(boxed.sum())
            cmd, clipped = limiter.apply(pos, cmd)
            rec_cmd[k] = cmd
            rec_clip[k] = clipped
            rec_slot[k] = _law_slots(out, n, state.slot_pos)
            if record_info and out.info:
                _record_info(info, out.info, k, T, n)
            if route_done_time is None and len(runtime.waypoints):
                if _route_done(out, runtime, mission):
                    route_done_time = t
            if k == T - 1:
                break
            yaw = None
            if out.yaw is not None:
                yaw_cmd_all[:] = np.asarray(out.yaw, dtype=float).reshape(n)
                yaw = yaw_cmd_all
            w = None if wind is None else np.asarray(wind(t), dtype=float).reshape(1, 3)
            for g, sub in zip(groups, substeps, strict=True):
                gcmd = cmd if single is not None else cmd[g.rows]
                gyaw = None if yaw is None else (yaw if single is not None else yaw[g.rows])
                for _ in range(sub):
                    g.model.step(g.state, gcmd, ctrl_dt / sub, yaw_cmd=gyaw, wind=w)
            if bar is not None and k % every == 0:
                bar.update(bar.task_ids[0], completed=k + 1)
    finally:
        if bar is not None:
            bar.stop()
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0

    result = SimResult(
        mission=mission,
        law=runtime.law_name,
        avoidance=getattr(runtime.law.params, "avoidance", None),
        seed=seed,
        dt=ctrl_dt,
        ids=ids.copy(),
        times=times,
        positions=rec_pos,
        velocities=rec_vel,
        commands=rec_cmd,
        slot_positions=rec_slot,
        formation_mask=rec_mask,
        changes=list(runtime.change_log),
        info=info,
        fence_clipped=rec_clip,
        safety_filter=use_filter,
        filter_changed=rec_filt if use_filter else None,
        wall_time_s=wall,
        cpu_time_s=cpu,
        source=source,
        law_object=runtime.law,
    )
    result.metrics = compute_metrics(
        times,
        rec_pos,
        rec_vel,
        ids,
        mission,
        rec_slot,
        mask=rec_mask,
        changes=result.changes,
        goals=runtime.goal,
        route_done_time=route_done_time,
        tolerance_m=tolerance_m,
        include_series=True,
    )
    result.metrics["route_done_time_s"] = route_done_time  # None: the route was not finished

    result.metrics["fence_clipped_samples"] = int(rec_clip.sum())
    result.metrics["filter_interventions"] = int(rec_filt.sum())  # vehicle-ticks changed
    result.metrics["filter_infeasible"] = boxed_in  # vehicle-ticks boxed in
    return result


def _seed_law(
    mission: Mission, law: str | None, params: dict[str, Any] | None, seed: int
) -> dict[str, Any] | None:
    """Hand an explicit run seed to a law that draws random numbers (a ``seed`` parameter,
    e.g. IAPF's loop-force vector) unless the mission or caller already fixed it."""
    from companion.guidance import law_class

    name = law or mission.guidance.law
    fields = getattr(law_class(name).Params, "model_fields", {})
    mission_params = mission.guidance.params if name == mission.guidance.law else {}
    if "seed" not in fields or "seed" in (params or {}) or "seed" in mission_params:
        return params
    return {**(params or {}), "seed": seed}


def _route_done(out: GuidanceOutput, runtime: MissionRuntime, mission: Mission) -> bool:
    """Has the route been flown? A law that flies its own (virtual) leader reports it as
    ``leader_pos``: then its leader must reach the last waypoint, not the runtime's reference."""
    lp = out.leader_pos
    if lp is not None and np.shape(lp) == (3,):
        wp = mission.route.waypoints[-1]
        return float(np.linalg.norm(np.asarray(lp) - runtime.waypoints[-1])) <= wp.acceptance_radius
    return runtime.route_done


def _law_slots(out: GuidanceOutput, n: int, default: np.ndarray) -> np.ndarray:
    """The law's own desired positions when it flies its own reference (``out.slots``:
    IAPF's balance points, VGR's morphed slots), else the mission runtime's slots."""
    if out.slots is not None:
        arr = np.asarray(out.slots, dtype=float)
        if arr.shape == (n, 3):
            return arr
    return default


def _record_info(info: dict[str, np.ndarray], new: dict[str, Any], k: int, T: int, n: int) -> None:
    """Keep per-vehicle diagnostics (arrays of length N) as (T, N) series."""
    for key, value in new.items():
        if key not in info and len(info) >= MAX_INFO_KEYS:
            continue
        arr = np.asarray(value)
        if arr.shape != (n,) or arr.dtype.kind not in "biuf":
            continue
        if key not in info:
            info[key] = np.zeros((T, n), dtype=float)
        info[key][k] = arr
