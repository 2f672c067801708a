"""Measures the report needs beyond the simulator's metrics, computed from one recorded run.

Each takes a ``SimResult`` and returns plain JSON values (or None where it does not apply),
so the report and its tests read them from ``reproduction.json`` like any other metric.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from companion.mission.schema import neu_to_ned

TURN_RATE_DEG_S = 0.5  # leader course rate above which it counts as turning
MIN_TURN_DEG = 30.0  # smaller course changes are not "a turn" a claim can be judged on


def _error(res) -> tuple[np.ndarray, np.ndarray]:
    """(T, N) slot error and the mask of samples that count (leader, stalled excluded)."""
    err = np.linalg.norm(res.positions - res.slot_positions, axis=2)
    return err, np.asarray(res.formation_mask, dtype=bool)


def mean_formation_error(res) -> float | None:
    """Mean |position - slot| over every counted sample (the IAPF paper's average error)."""
    err, m = _error(res)
    return float(err[m].mean()) if m.any() else None


def target_distance(res) -> float | None:
    """Distance of the fleet's centre at the end from the route's last waypoint."""
    wps = res.mission.route.waypoints
    if not wps:
        return None
    return float(np.linalg.norm(res.positions[-1].mean(axis=0) - neu_to_ned(wps[-1].pos)[0]))


def target_reached_time(res) -> float | None:
    """First time the fleet's centre is within the last waypoint's acceptance radius."""
    wps = res.mission.route.waypoints
    if not wps:
        return None
    d = np.linalg.norm(res.positions.mean(axis=1) - neu_to_ned(wps[-1].pos)[0], axis=1)
    k = np.flatnonzero(d <= wps[-1].acceptance_radius)
    return float(res.times[k[0]]) if len(k) else None


def reaches_target(res) -> bool | None:
    """Every vehicle at its goal, or the fleet's centre at the route's end (2 tolerances)."""
    wps = res.mission.route.waypoints
    final = res.positions[-1]
    rows = [k for k, v in enumerate(res.mission.vehicles) if v.goal is not None]
    if rows:
        g = neu_to_ned([res.mission.vehicles[k].goal for k in rows])
        radius = res.metrics.get("arrival_radius_m") or 2.0
        return bool(np.all(np.linalg.norm(final[rows] - g, axis=1) <= radius))
    if wps:
        target = neu_to_ned(wps[-1].pos)[0]
        tol = max(wps[-1].acceptance_radius, res.metrics.get("formation_tolerance_m") or 0.5)
        return bool(np.linalg.norm(final.mean(axis=0) - target) <= 2 * tol)
    return None


def nearest_obstacle_clearance_end(res) -> float | None:
    """Distance from the fleet's centre at the end to the nearest sphere's surface."""
    obs = res.mission.obstacles
    if not obs:
        return None
    c = res.positions[-1].mean(axis=0)
    out = []
    for o in obs:
        if o.type == "sphere":
            out.append(float(np.linalg.norm(c - neu_to_ned(o.center)[0]) - o.radius))
    return min(out) if out else None


def narrowest_shape(res) -> dict[str, Any] | None:
    """The formation at its narrowest (min lateral extent across the mean track), from
    positions only: in line astern there (a canyon passage), or abreast?"""
    pos, vel = res.positions, res.velocities
    if pos.shape[1] < 2:
        return None
    v = vel.mean(axis=1)
    yaw = np.arctan2(v[:, 1], v[:, 0])
    rel = pos[:, :, :2] - pos[:, :, :2].mean(axis=1, keepdims=True)
    c, s_ = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    fwd = c * rel[..., 0] + s_ * rel[..., 1]
    right = -s_ * rel[..., 0] + c * rel[..., 1]
    lat, lon = np.ptp(right, axis=1), np.ptp(fwd, axis=1)
    k = int(np.argmin(lat))
    if lon[k] > 2 * lat[k]:
        shape = "line_astern"
    elif lat[k] > 2 * lon[k]:
        shape = "line_abreast"
    else:
        shape = "mixed"
    return {
        "shape": shape,
        "time_s": float(res.times[k]),
        "lateral_m": float(lat[k]),
        "longitudinal_m": float(lon[k]),
    }


def _peak(x: np.ndarray, t: np.ndarray, lo: float, hi: float) -> float | None:
    sel = (t >= lo) & (t <= hi)
    return float(x[sel].max()) if sel.any() else None


def turn_errors(res) -> dict[str, Any] | None:
    """Formation error through the leader's largest turn (None: no leader or no turn).

    The turn runs from the first to the last sample of the longest stretch with a leader
    course rate above ``TURN_RATE_DEG_S``. Phases of a turn of length T: entry = its first
    quarter, mid = the middle half, exit = from T/4 before the end to T/4 after it (the
    wingmen's transient when the leader rolls out). Peaks are of the worst wingman and of
    the RMS over wingmen; ``max_m`` is the worst wingman over entry to exit.
    """
    lead = res.mission.leader_id()
    ids = [int(i) for i in res.ids]
    if lead is None or lead not in ids or len(res.times) < 3:
        return None
    row = ids.index(lead)
    t = res.times
    v = res.velocities[:, row, :2]
    psi = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
    turning = np.abs(np.degrees(np.gradient(psi, t))) > TURN_RATE_DEG_S
    best: tuple[int, int] | None = None
    k = 0
    while k < len(turning):
        if turning[k]:
            j = k
            while j + 1 < len(turning) and turning[j + 1]:
                j += 1
            if best is None or j - k > best[1] - best[0]:
                best = (k, j)
            k = j + 1
        else:
            k += 1
    if best is None:
        return None
    a, b = best
    change = float(np.degrees(psi[b] - psi[a]))
    if abs(change) < MIN_TURN_DEG:
        return None
    err, m = _error(res)
    if not m.any():
        return None
    worst = np.where(m, err, 0.0).max(axis=1)
    cnt = np.maximum(m.sum(axis=1), 1)
    rms = np.sqrt(np.where(m, err * err, 0.0).sum(axis=1) / cnt)
    t0, t1 = float(t[a]), float(t[b])
    q = (t1 - t0) / 4.0
    phases = {"entry": (t0, t0 + q), "mid": (t0 + q, t1 - q), "exit": (t1 - q, t1 + q)}
    out: dict[str, Any] = {
        "entry_s": t0,
        "exit_s": t1,
        "course_change_deg": change,
        "max_m": _peak(worst, t, t0, t1 + q),
        "max_rms_m": _peak(rms, t, t0, t1 + q),
    }
    for name, (lo, hi) in phases.items():
        out[f"{name}_max_m"] = _peak(worst, t, lo, hi)
        out[f"{name}_rms_m"] = _peak(rms, t, lo, hi)
    return out


def plan_turn_radii(res) -> list[float] | None:
    """The arc radii a planner actually flies, per vehicle (None: the law has no plan)."""
    plan = getattr(res.law_object, "plan_result", None)
    if plan is None or not hasattr(plan, "summary"):
        return None
    radii = [p.get("turn_radius_m") for p in plan.summary()]
    return [float(r) for r in radii if r is not None] or None


MEASURES = {
    "reaches_target": reaches_target,
    "narrowest_shape": narrowest_shape,
    "final_target_distance_m": target_distance,
    "target_reached_time_s": target_reached_time,
    "formation_error_mean_m": mean_formation_error,
    "final_obstacle_clearance_m": nearest_obstacle_clearance_end,
    "turn": turn_errors,
    "turn_radii_m": plan_turn_radii,
}


def measure(res) -> dict[str, Any]:
    """Every measure above for one run."""
    return {name: fn(res) for name, fn in MEASURES.items()}
