"""Fly one scenario in lockstep and reduce it to one result row.

``run_scenario(scenario) -> dict`` is what a worker executes: a pure function of the
scenario (no clock, no shared state), so the same scenario gives the same row serially, in
a process pool or on a Dask worker. Engines are a handler table; each takes the scenario and
its mission and returns the recorded ``(times, positions, commands, extras)``. A scenario that
raises becomes an ``error`` row carrying the traceback: one bad scenario never stops a run.
"""

from __future__ import annotations

import math
import time
import traceback
from collections import Counter
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .scenarios import Scenario, build_mission

if TYPE_CHECKING:
    from companion.mission.schema import Mission

# Outcome precedence: the first that applies names the row (a collision beats a breach).
OUTCOMES = ("error", "nan", "collision", "fence_breach", "warning_intrusion", "incomplete", "ok")


def wind_function(params: dict[str, Any]) -> Callable[[float], np.ndarray]:
    """Steady horizontal wind plus a sinusoidal gust along the same direction (NED m/s)."""
    d = math.radians(params["direction_deg"])
    unit = np.array([math.cos(d), math.sin(d), 0.0])
    speed, gust = float(params["speed"]), float(params["gust"])
    w = 2 * math.pi / float(params["gust_period_s"])

    def wind(t: float) -> np.ndarray:
        return unit * (speed + gust * math.sin(w * t))

    return wind


def _run_sim(sc: Scenario, mission) -> dict[str, Any]:
    """companion.sim.simulate: the law, the limiter and the mock's dynamics (no links)."""
    from companion.sim import simulate

    gps = sc.faults.get("gps_noise")
    wind = sc.faults.get("wind")
    res = simulate(
        mission,
        seed=sc.seed % (2**31),
        pos_noise_std=float(gps["std_m"]) if gps else 0.0,
        wind=wind_function(wind) if wind else None,
    )
    m = res.metrics
    return {
        "finite": bool(np.isfinite(res.positions).all() and np.isfinite(res.commands).all()),
        "route_done": m.get("route_done_time_s") is not None,
        "route_done_time_s": m.get("route_done_time_s"),
        "metrics": m,
        "sim_seconds": float(res.times[-1] - res.times[0]),
    }


def _link_faults(sc: Scenario) -> dict:
    """The scenario's link faults per vehicle id (loss and latency on every link)."""
    from companion.launch.lockstep import LinkFaults

    loss = sc.faults.get("packet_loss", {}).get("loss", 0.0)
    lat = sc.faults.get("latency", {})
    dup = sc.faults.get("duplicates", {}).get("rate", 0.0)
    freeze = sc.faults.get("telemetry_freeze")
    kill = sc.faults.get("agent_killed")
    out = {}
    for vid in range(1, sc.vehicles + 1):
        out[vid] = LinkFaults(
            loss=float(loss),
            latency_s=float(lat.get("latency_ms", 0.0)) / 1000.0,
            jitter_s=float(lat.get("jitter_ms", 0.0)) / 1000.0,
            duplicate=float(dup),
            seed=(sc.seed + 7919 * vid) % (2**32),
            freeze=(freeze["at_s"], freeze["at_s"] + freeze["for_s"])
            if freeze and freeze["vehicle"] == vid
            else None,
            kill_at=kill["at_s"] if kill and kill["vehicle"] == vid else None,
        )
    return out


AGENT_SETUP_S = 40.0  # s of lockstep time allowed for connect, upload, arm and take-off


def _run_agent(sc: Scenario, mission) -> dict[str, Any]:
    """companion.launch.lockstep.fly_lockstep: agents, swarm bus, mock vehicles, faulty links."""
    from companion.launch.lockstep import fly_lockstep, run_lockstep
    from companion.sim.metrics import compute_metrics

    gps = sc.faults.get("gps_noise")
    wind = sc.faults.get("wind")
    dead = sc.faults.get("dead_neighbour")
    rep = run_lockstep(
        fly_lockstep(
            mission,
            dt=sc.step_s,
            max_time_s=sc.duration_s + AGENT_SETUP_S,
            seed=sc.seed % (2**31),
            link_faults=_link_faults(sc),
            gps_noise_m=float(gps["std_m"]) if gps else 0.0,
            wind=wind_function(wind) if wind else None,
            # on the fleet clock, as the link faults: the SPEC's at_s range keeps it airborne
            stalls={int(dead["vehicle"]): float(dead["at_s"])} if dead else None,
        )
    )
    t, pos = rep.times, rep.positions
    vel = np.gradient(pos, t, axis=0) if len(t) > 1 else np.zeros_like(pos)
    m = compute_metrics(t, pos, vel, sorted(mission.ids), mission)
    outcomes = Counter(r.outcome for r in rep.results)
    by_vid = {r.vehicle_id: r for r in rep.results}
    killed = sc.faults.get("agent_killed", {}).get("vehicle")
    stalled = dead["vehicle"] if dead else None
    return {
        "finite": bool(np.isfinite(pos).all()),
        # done: every agent the faults did not kill or stall completed (those cannot)
        "route_done": all(
            vid in (killed, stalled) or (vid in by_vid and by_vid[vid].outcome == "completed")
            for vid in mission.ids
        ),
        "route_done_time_s": None,
        "metrics": m,
        "sim_seconds": float(t[-1] - t[0]) if len(t) else 0.0,
        "extra": {
            "agents_completed": outcomes.get("completed", 0),
            "agents_failsafe": outcomes.get("failsafe", 0),
            "agents_error": outcomes.get("error", 0),
            # the agents' separation filters (a killed agent's counts die with it)
            "filter_interventions": sum(r.filter_interventions for r in rep.results),
            "filter_infeasible": sum(r.filter_infeasible for r in rep.results),
            # agents that found their vehicle deaf to its setpoints (a stall; else a false alarm)
            "not_tracking_events": sum(r.not_tracking for r in rep.results),
            # per vehicle: its agent's outcome, 'cancelled' when it had none (killed by the
            # fault, or still running when the lockstep time ran out)
            "agent_outcomes": ",".join(
                f"{vid}:{by_vid[vid].outcome if vid in by_vid else 'cancelled'}"
                for vid in sorted(mission.ids)
            ),
            "agent_reasons": "; ".join(
                f"{r.vehicle_id}: {r.reason}" for r in rep.results if r.outcome != "completed"
            ),
        },
    }


ENGINES: dict[str, Callable[[Scenario, Any], dict[str, Any]]] = {
    "sim": _run_sim,
    "agent": _run_agent,
}


def _outcome(row: dict[str, Any]) -> str:
    checks = {
        "nan": not row["finite"],
        "collision": row["collisions"] > 0,
        "fence_breach": row["geofence_violations"] > 0 or row["obstacle_violations"] > 0,
        "warning_intrusion": row["warning_intrusions"] > 0,
        "incomplete": not row["route_done"],
    }
    return next((k for k in OUTCOMES[1:-1] if checks[k]), "ok")


def _num(x: Any) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def drawn_fields(sc: Scenario) -> dict[str, Any]:
    """The scenario's drawn fields as plain YAML/JSON values (an exported failure keeps them)."""
    d = asdict(sc)
    d["waypoints"] = [list(w) for w in sc.waypoints]
    d["changes"] = [list(c) for c in sc.changes]
    return d


def run_exported(path: str | Path) -> dict[str, Any]:
    """Fly a ``--export-failures`` file again: its drawn scenario with its mission as written
    (so a regression test keeps flying the same mission when the generator or SPEC changes)."""
    import yaml

    from companion.mission.schema import Mission

    from .spec import CampaignError

    doc = yaml.safe_load(Path(path).read_text())
    if not (isinstance(doc, dict) and isinstance(doc.get("drawn"), dict) and "mission" in doc):
        raise CampaignError(
            str(path),
            [f"{path}: not an exported scenario (no 'drawn' and 'mission'); a SPEC needs an ID"],
        )
    drawn = dict(doc["drawn"])
    drawn["waypoints"] = tuple(tuple(w) for w in drawn.get("waypoints", ()))
    drawn["changes"] = tuple(tuple(c) for c in drawn.get("changes", ()))
    try:
        sc = Scenario(**drawn)
        mission = Mission.model_validate(doc["mission"])
    except (TypeError, ValueError) as exc:
        raise CampaignError(str(path), [f"{path}: {exc}"]) from None
    return run_scenario(sc, mission)


def run_scenario(sc: Scenario, mission: Mission | None = None) -> dict[str, Any]:
    """One row: the drawn parameters, the safety figures, the outcome and the cost.
    ``mission`` defaults to the scenario's own (``build_mission``)."""
    row: dict[str, Any] = sc.as_row()
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        mission = build_mission(sc) if mission is None else mission
        rec = ENGINES[sc.engine](sc, mission)
        m = rec["metrics"]
        pair = m.get("min_separation_pair")
        row.update(
            {
                "min_separation_m": _num(m.get("min_separation_m")),
                "min_separation_time_s": _num(m.get("min_separation_time_s")),
                # compute_metrics names it "1-2" already (pair_key)
                "min_separation_pair": pair
                if isinstance(pair, str) or not pair
                else "-".join(map(str, pair)),
                "collisions": int(m.get("collisions") or 0),
                "warning_intrusions": int(m.get("warning_intrusions") or 0),
                "geofence_violations": int(m.get("geofence_violations") or 0),
                "obstacle_violations": int(m.get("obstacle_violations") or 0),
                "min_geofence_margin_m": _num(m.get("min_geofence_margin_m")),
                "fence_clipped_samples": int(m.get("fence_clipped_samples") or 0),
                "formation_error_rms_m": _num(m.get("formation_error_rms_m")),
                "final_slot_error_m": _num(m.get("formation_error_final_worst_m")),
                "total_path_length_m": _num(m.get("total_path_length_m")),
                "finite": rec["finite"],
                "route_done": rec["route_done"],
                "route_done_time_s": _num(rec.get("route_done_time_s")),
                "sim_seconds": rec["sim_seconds"],
                **{k: v for k, v in m.items() if k.startswith("filter_") and np.isscalar(v)},
                **rec.get("extra", {}),
                "error": None,
            }
        )
        row["outcome"] = _outcome(row)
    except Exception as exc:  # noqa: BLE001 - recorded as an error row, the campaign goes on
        row.update(
            {
                "outcome": "error",
                "error": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(limit=20),
            }
        )
    row["wall_time_s"] = round(time.perf_counter() - t0, 4)
    row["cpu_time_s"] = round(time.process_time() - c0, 4)
    return row


# The columns that must agree between two runs of the same scenario (cost columns excluded).
def deterministic_part(row: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in row.items() if k not in ("wall_time_s", "cpu_time_s")}
