"""Flight metrics over recorded arrays, identical for a simulated run and a telemetry log.

Everything here is a function of ``times`` (T,), ``positions``/``velocities`` (T, N, 3) NED and
the vehicle ``ids``, plus the mission for the thresholds, obstacles and fence, so
``companion fly`` can compute exactly the numbers ``companion simulate`` prints. Returned dicts
are JSON-ready: plain floats/ints/lists, ``None`` where a number does not exist.

Definitions (chosen where the papers leave them open):
- separation is the 3-D distance between vehicle centres, minimised over each sample interval
  assuming straight motion between samples (up to ``DENSE_MAX`` vehicles; above, at samples);
  a *collision* / *warning intrusion* is one pair-event: the pair going from >= the radius to
  < it (a pair already inside at the first sample counts once);
- formation error is |position - slot| for every vehicle except the leader (its slot is
  itself) and except a stalled vehicle after it stalls;
- convergence / recovery use the worst vehicle's error against ``tolerance_m``
  (default max(0.5 m, 5 % of the closest slot spacing)): a segment (start, or a formation change,
  to the next change) has settled at the first sample after which every later sample in the
  segment is within tolerance (``reached_time_s``: the first sample within it); an *excursion* is a run above tolerance after the segment was
  first within tolerance (e.g. an obstacle detour) and its length is a recovery time;
- steady-state error is the mean RMS formation error over the last 20 % of the run;
- energy proxy is the integral of |a|^2 dt with a from finite differences of velocity.
"""

from __future__ import annotations

import math
from typing import Any, TypedDict

import numpy as np
from scipy.spatial import cKDTree

from companion.guidance.base import Obstacles
from companion.mission.schema import Mission
from companion.safety.fence import FenceZones

DENSE_MAX = 100  # above this many vehicles separation uses a k-d tree, never all pairs
CHUNK = 256  # time samples per vectorised chunk (bounds memory for long runs)
STEADY_FRACTION = 0.2


def pair_key(a: int, b: int) -> str:
    """'1-2' with the smaller id first (the JSON key of ``per_pair``)."""
    lo, hi = (a, b) if a <= b else (b, a)
    return f"{lo}-{hi}"


class Manoeuvre(TypedDict):
    """One formation change: when it began and how long the formation took to settle."""

    time_s: float | None
    shape: str
    reached_time_s: float | None
    recovery_time_s: float | None


class Excursion(TypedDict):
    """One stretch outside the formation tolerance."""

    start_s: float | None
    recovery_s: float | None
    peak_error_m: float | None


def _f(x: Any) -> float | None:
    """Plain float, None for missing/non-finite (JSON has no inf/nan)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _entries(below: np.ndarray, prev: np.ndarray | None) -> np.ndarray:
    """Count of False->True transitions along axis 0 per column (first row counts if True)."""
    start = below[0] if prev is None else below[0] & ~prev
    return start.astype(int) + np.count_nonzero(below[1:] & ~below[:-1], axis=0)


# --------------------------------------------------------------------------- separation


def separation_metrics(
    times: np.ndarray,
    positions: np.ndarray,
    ids,
    collision_radius: float,
    warning_radius: float,
    track_radius: float | None = None,
    interpolate: bool = True,
) -> dict[str, Any]:
    """Minimum separation over time, per pair, collisions and warning intrusions.

    Up to ``DENSE_MAX`` vehicles every pair is tracked exactly, and with ``interpolate``
    between samples too (straight motion between samples, closest point of approach). Above
    it, the global minimum per sample is exact (nearest neighbour from a k-d tree) but
    ``per_pair`` holds only the pairs that ever came within ``track_radius`` (default 2 x the
    warning radius) at a sample, which is all that collision and warning counting need.
    """
    t = np.asarray(times, dtype=float)
    pos = np.asarray(positions, dtype=float)
    ids = [int(i) for i in ids]
    n = pos.shape[1]
    out: dict[str, Any] = {
        "min_separation_m": None,
        "min_separation_time_s": None,
        "min_separation_pair": None,
        "collisions": 0,
        "collision_pairs": [],
        "warning_intrusions": 0,
        "warning_pairs": [],
        "per_pair": {},
        "separation_series_m": None,
        "first_collision_time_s": None,
        "final_min_separation_m": None,
    }
    if n < 2 or len(t) == 0:
        return out
    if n <= DENSE_MAX:
        return _separation_dense(t, pos, ids, collision_radius, warning_radius, out, interpolate)
    radius = track_radius if track_radius is not None else 2.0 * warning_radius
    return _separation_tree(t, pos, ids, collision_radius, warning_radius, radius, out)


def _first_and_final(t: np.ndarray, global_min: np.ndarray, rc: float) -> dict[str, Any]:
    hit = np.flatnonzero(global_min < rc)
    return {
        "first_collision_time_s": _f(t[hit[0]]) if len(hit) else None,
        "final_min_separation_m": _f(global_min[-1]),
    }


def _separation_dense(t, pos, ids, rc, rw, out, interpolate: bool = True) -> dict[str, Any]:
    """Every pair; with ``interpolate`` the minimum over each sample interval assuming straight
    motion between samples (closest point of approach), so two fast vehicles crossing between
    samples are not missed. Collision/warning events are counted on those interval minima."""
    n = pos.shape[1]
    T = len(t)
    iu, ju = np.triu_indices(n, 1)
    p = len(iu)
    cols = np.arange(p)
    best = np.full(p, np.inf)
    best_t = np.zeros(p)
    coll = np.zeros(p, dtype=int)
    warn = np.zeros(p, dtype=int)
    global_min = np.empty(T)
    prev_c = prev_w = None
    first_coll: float | None = None
    use_int = interpolate and T >= 2
    for s in range(0, T, CHUNK):
        e = min(T, s + CHUNK)
        lo = s - 1 if (use_int and s > 0) else s  # the interval across the chunk boundary
        rel = pos[lo:e, iu] - pos[lo:e, ju]  # (Tc, P, 3)
        d = np.linalg.norm(rel, axis=2)
        global_min[s:e] = d[s - lo :].min(axis=1)
        if use_int:
            if e - lo < 2:
                continue
            r0 = rel[:-1]
            dr = rel[1:] - r0
            a = (dr * dr).sum(axis=2)
            b = (r0 * dr).sum(axis=2)
            sstar = np.clip(np.divide(-b, a, out=np.zeros_like(a), where=a > 0), 0.0, 1.0)
            dm = np.linalg.norm(r0 + sstar[..., None] * dr, axis=2)  # (intervals, P)
            t0 = t[lo : e - 1]
            span = t[lo + 1 : e] - t0
            tt = t0[:, None] + sstar * span[:, None]
        else:
            dm = d
            tt = np.broadcast_to(t[lo:e, None], d.shape)
        k = np.argmin(dm, axis=0)
        dk = dm[k, cols]
        better = dk < best
        best[better] = dk[better]
        best_t[better] = tt[k, cols][better]
        bc, bw = dm < rc, dm < rw
        coll += _entries(bc, prev_c)
        warn += _entries(bw, prev_w)
        prev_c, prev_w = bc[-1], bw[-1]
        if first_coll is None and bc.any():
            row = int(np.flatnonzero(bc.any(axis=1))[0])
            hit = np.flatnonzero(bc[row])  # the pairs colliding first (not ``cols``: every pair)
            if use_int:
                # entry into the collision sphere within the interval: |r0 + s dr| = rc
                c0 = (r0[row, hit] ** 2).sum(axis=1) - rc * rc
                aa, bb = a[row, hit], b[row, hit]
                disc = np.sqrt(np.maximum(bb * bb - aa * c0, 0.0))
                s_in = np.where(
                    c0 <= 0, 0.0, np.divide(-bb - disc, aa, out=np.zeros_like(aa), where=aa > 0)
                )
                first_coll = float(t0[row] + np.clip(s_in, 0.0, 1.0).min() * span[row])
            else:
                first_coll = float(t[lo + row])
    per_pair = {
        pair_key(ids[a], ids[b]): {"min_m": _f(best[q]), "time_s": _f(best_t[q])}
        for q, (a, b) in enumerate(zip(iu, ju, strict=True))
    }
    q = int(np.argmin(best))
    out.update(_first_and_final(t, global_min, rc))
    out["first_collision_time_s"] = _f(first_coll)
    out.update(
        min_separation_m=_f(best[q]),
        min_separation_time_s=_f(best_t[q]),
        min_separation_pair=pair_key(ids[iu[q]], ids[ju[q]]),
        collisions=int(coll.sum()),
        collision_pairs=sorted(pair_key(ids[iu[q]], ids[ju[q]]) for q in np.flatnonzero(coll)),
        warning_intrusions=int(warn.sum()),
        warning_pairs=sorted(pair_key(ids[iu[q]], ids[ju[q]]) for q in np.flatnonzero(warn)),
        per_pair=per_pair,
        separation_series_m=global_min,
        separation_interpolated=bool(use_int),
    )
    return out


def _separation_tree(t, pos, ids, rc, rw, radius, out) -> dict[str, Any]:
    n = pos.shape[1]
    global_min = np.empty(len(t))
    best: dict[int, tuple[float, int]] = {}
    codes_all: list[np.ndarray] = []
    d_all: list[np.ndarray] = []
    k_all: list[np.ndarray] = []
    coll_events: dict[int, int] = {}
    warn_events: dict[int, int] = {}
    prev_c = np.zeros(0, dtype=np.int64)
    prev_w = np.zeros(0, dtype=np.int64)

    def flush() -> None:
        if not codes_all:
            return
        c = np.concatenate(codes_all)
        d = np.concatenate(d_all)
        k = np.concatenate(k_all)
        order = np.lexsort((d, c))
        c, d, k = c[order], d[order], k[order]
        first = np.ones(len(c), dtype=bool)
        first[1:] = c[1:] != c[:-1]
        for code, dist, kk in zip(
            c[first].tolist(), d[first].tolist(), k[first].tolist(), strict=True
        ):
            old = best.get(code)
            if old is None or dist < old[0]:
                best[code] = (dist, kk)
        codes_all.clear()
        d_all.clear()
        k_all.clear()

    for k in range(len(t)):
        p = pos[k]
        tree = cKDTree(p)
        dd, _ = tree.query(p, k=2)
        global_min[k] = dd[:, 1].min()
        pairs = tree.query_pairs(radius, output_type="ndarray")
        if len(pairs):
            a, b = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
            dist = np.linalg.norm(p[a] - p[b], axis=1)
            code = np.minimum(a, b) * n + np.maximum(a, b)
            codes_all.append(code)
            d_all.append(dist)
            k_all.append(np.full(len(code), k))
            cur_c, cur_w = np.unique(code[dist < rc]), np.unique(code[dist < rw])
        else:
            cur_c = cur_w = np.zeros(0, dtype=np.int64)
        for cur, prev, events in ((cur_c, prev_c, coll_events), (cur_w, prev_w, warn_events)):
            for code in np.setdiff1d(cur, prev, assume_unique=True).tolist():
                events[code] = events.get(code, 0) + 1
        prev_c, prev_w = cur_c, cur_w
        if len(codes_all) >= CHUNK:
            flush()
    flush()

    def key(code: int) -> str:
        return pair_key(ids[code // n], ids[code % n])

    per_pair = {
        key(code): {"min_m": _f(d), "time_s": _f(t[kk])} for code, (d, kk) in sorted(best.items())
    }
    km = int(np.argmin(global_min))
    out.update(_first_and_final(t, global_min, rc))
    # the closest pair at the global minimum, if it was within the tracking radius
    pair = None
    if best:
        code, (dmin, _) = min(best.items(), key=lambda it: it[1][0])
        if math.isclose(dmin, global_min[km], rel_tol=1e-9, abs_tol=1e-9):
            pair = key(code)
    out.update(
        min_separation_m=_f(global_min[km]),
        min_separation_time_s=_f(t[km]),
        min_separation_pair=pair,
        collisions=int(sum(coll_events.values())),
        collision_pairs=sorted(key(c) for c in coll_events),
        warning_intrusions=int(sum(warn_events.values())),
        warning_pairs=sorted(key(c) for c in warn_events),
        per_pair=per_pair,
        per_pair_radius_m=_f(radius),
        separation_series_m=global_min,
        separation_interpolated=False,
    )
    return out


# --------------------------------------------------------------------------- obstacles, fence


def obstacle_metrics(
    times: np.ndarray, positions: np.ndarray, ids, obstacles: Obstacles | None
) -> dict[str, Any]:
    """Minimum clearance to any obstacle surface and entries into obstacles per vehicle."""
    out: dict[str, Any] = {
        "min_obstacle_clearance_m": None,
        "min_obstacle_clearance_time_s": None,
        "min_obstacle_clearance_vehicle": None,
        "obstacle_violations": 0,
        "obstacle_violation_vehicles": [],
    }
    if obstacles is None or obstacles.count == 0 or len(times) == 0:
        return out
    t = np.asarray(times, dtype=float)
    pos = np.asarray(positions, dtype=float)
    T, n, _ = pos.shape
    clear = np.empty((T, n))
    for s in range(0, T, CHUNK):
        chunk = pos[s : s + CHUNK]
        d, _, _ = obstacles.nearest(chunk.reshape(-1, 3))
        clear[s : s + len(chunk)] = d.min(axis=1).reshape(len(chunk), n)
    k, i = np.unravel_index(np.argmin(clear), clear.shape)
    entries = _entries(clear < 0, None)
    out.update(
        min_obstacle_clearance_m=_f(clear[k, i]),
        min_obstacle_clearance_time_s=_f(t[k]),
        min_obstacle_clearance_vehicle=int(ids[i]),
        obstacle_violations=int(entries.sum()),
        obstacle_violation_vehicles=[int(ids[j]) for j in np.flatnonzero(entries)],
    )
    return out


def geofence_metrics(
    times: np.ndarray, positions: np.ndarray, ids, fence: FenceZones | None
) -> dict[str, Any]:
    """Breach events (a vehicle leaving the allowed region) per vehicle and worst margin."""
    out: dict[str, Any] = {
        "geofence_violations": 0,
        "geofence_violation_vehicles": [],
        "min_geofence_margin_m": None,
    }
    if fence is None or len(times) == 0:
        return out
    pos = np.asarray(positions, dtype=float)
    T, n, _ = pos.shape
    margin = np.empty((T, n))
    for s in range(0, T, CHUNK):
        flat = pos[s : s + CHUNK].reshape(-1, 3)
        h, _ = fence.horizontal_margin(flat)
        m = np.minimum(h, fence.altitude_margin(flat))
        margin[s : s + CHUNK] = m.reshape(-1, n)
    entries = _entries(margin < 0, None)
    out.update(
        geofence_violations=int(entries.sum()),
        geofence_violation_vehicles=[int(ids[j]) for j in np.flatnonzero(entries)],
        min_geofence_margin_m=_f(margin.min()),
    )
    return out


# --------------------------------------------------------------------------- formation


def _settle_index(bad: np.ndarray) -> int | None:
    """First index after which no sample is bad (None if the last sample is bad)."""
    if len(bad) == 0 or bad[-1]:
        return None
    hits = np.flatnonzero(bad)
    return 0 if len(hits) == 0 else int(hits[-1]) + 1


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index runs where ``mask`` is True."""
    m = np.concatenate([[False], mask, [False]]).astype(int)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def formation_metrics(
    times: np.ndarray,
    positions: np.ndarray,
    slot_positions: np.ndarray | None,
    mask: np.ndarray | None = None,
    changes: list[tuple[float, str]] | None = None,
    tolerance_m: float = 1.0,
) -> dict[str, Any]:
    """Formation tracking error, convergence, recovery after changes and detours.

    ``mask`` (T, N) marks which (sample, vehicle) entries count (leader / stalled excluded).
    """
    out: dict[str, Any] = {
        "formation_error_rms_m": None,
        "formation_error_steady_m": None,
        "formation_error_max_m": None,
        "formation_error_final_m": None,
        "formation_error_final_worst_m": None,  # the farthest counted vehicle at the end
        "formation_tolerance_m": _f(tolerance_m),
        "convergence_time_s": None,
        "manoeuvres": [],
        "recovery_time_s": None,
        "excursions": [],
        "mean_excursion_recovery_s": None,
        "formation_error_series_m": None,
    }
    if slot_positions is None or len(times) == 0:
        return out
    t = np.asarray(times, dtype=float)
    err = np.linalg.norm(np.asarray(positions) - np.asarray(slot_positions), axis=2)  # (T, N)
    m = np.ones(err.shape, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if not m.any():
        return out
    e2 = np.where(m, err * err, 0.0)
    cnt = m.sum(axis=1)
    rms_t = np.sqrt(np.divide(e2.sum(axis=1), cnt, out=np.zeros(len(t)), where=cnt > 0))
    worst_t = np.where(m, err, 0.0).max(axis=1)
    steady = t >= t[0] + (1.0 - STEADY_FRACTION) * (t[-1] - t[0])
    out.update(
        formation_error_rms_m=_f(math.sqrt(e2.sum() / m.sum())),
        formation_error_steady_m=_f(rms_t[steady & (cnt > 0)].mean())
        if np.any(steady & (cnt > 0))
        else None,
        formation_error_max_m=_f(worst_t.max()),
        formation_error_final_m=_f(rms_t[-1]),
        formation_error_final_worst_m=_f(worst_t[-1]) if cnt[-1] > 0 else None,
        formation_error_series_m=rms_t,
    )
    # segments: start .. first change .. next change .. end
    bounds = [float(t[0])] + [float(c[0]) for c in (changes or []) if c[0] > t[0]]
    labels = ["start"] + [c[1] for c in (changes or []) if c[0] > t[0]]
    bad = worst_t > tolerance_m
    manoeuvres: list[Manoeuvre] = []
    excursions: list[Excursion] = []
    for s, (b0, label) in enumerate(zip(bounds, labels, strict=True)):
        b1 = bounds[s + 1] if s + 1 < len(bounds) else math.inf
        idx = np.flatnonzero((t >= b0) & (t < b1))
        if len(idx) == 0:
            continue
        seg_bad = bad[idx]
        k = _settle_index(seg_bad)
        settle = None if k is None else float(t[idx[min(k, len(idx) - 1)]] - b0)
        good = np.flatnonzero(~seg_bad)
        reached = float(t[idx[good[0]]] - b0) if len(good) else None
        if s == 0:
            out["convergence_time_s"] = _f(settle)
        else:
            manoeuvres.append(
                {
                    "time_s": _f(b0),
                    "shape": label,
                    "reached_time_s": _f(reached),
                    "recovery_time_s": _f(settle),
                }
            )
        if len(good):
            for r0, r1 in _runs(seg_bad[good[0] :]):
                a, b = idx[good[0] + r0], idx[min(good[0] + r1, len(idx) - 1)]
                ended = good[0] + r1 < len(idx)
                excursions.append(
                    {
                        "start_s": _f(t[a]),
                        "recovery_s": _f(t[b] - t[a]) if ended else None,
                        "peak_error_m": _f(worst_t[a : b + 1].max()),
                    }
                )
    out["manoeuvres"] = manoeuvres
    rec = [x["recovery_time_s"] for x in manoeuvres]
    known = [r for r in rec if r is not None]
    out["recovery_time_s"] = _f(max(known)) if rec and len(known) == len(rec) else None
    out["excursions"] = excursions
    done = [x["recovery_s"] for x in excursions if x["recovery_s"] is not None]
    out["mean_excursion_recovery_s"] = _f(np.mean(done)) if done else None
    return out


# --------------------------------------------------------------------------- motion


def motion_metrics(
    times: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray,
    ids,
    goals: np.ndarray | None = None,
    arrival_radius: float | None = None,
    route_done_time: float | None = None,
) -> dict[str, Any]:
    """Path length, speeds, arrival times and their spread, flight time, energy proxy."""
    t = np.asarray(times, dtype=float)
    pos = np.asarray(positions, dtype=float)
    vel = np.asarray(velocities, dtype=float)
    ids = [int(i) for i in ids]
    out: dict[str, Any] = {}
    if len(t) < 2:
        return {
            "path_length_m": {str(i): 0.0 for i in ids},
            "total_path_length_m": 0.0,
            "energy_proxy": {str(i): 0.0 for i in ids},
            "total_energy_proxy": 0.0,
            "flight_time_s": 0.0,
            "arrival_time_s": {},
            "arrival_time_spread_s": None,
        }
    step = np.linalg.norm(np.diff(pos, axis=0), axis=2)  # (T-1, N)
    length = step.sum(axis=0)
    dt = np.diff(t)
    acc = np.diff(vel, axis=0) / dt[:, None, None]
    energy = ((acc * acc).sum(axis=2) * dt[:, None]).sum(axis=0)
    speed = np.linalg.norm(vel, axis=2)
    out["path_length_m"] = {str(i): _f(x) for i, x in zip(ids, length, strict=True)}
    out["total_path_length_m"] = _f(length.sum())
    out["mean_speed_mps"] = {str(i): _f(x) for i, x in zip(ids, speed.mean(axis=0), strict=True)}
    out["max_speed_mps"] = _f(speed.max())
    out["energy_proxy"] = {str(i): _f(x) for i, x in zip(ids, energy, strict=True)}
    out["total_energy_proxy"] = _f(energy.sum())
    arrivals: dict[str, float | None] = {}
    to_arrival: dict[str, float | None] = {}
    if goals is not None:
        g = np.asarray(goals, dtype=float)
        radius = arrival_radius
        if radius is None:  # a fast vehicle must not step over a small radius
            radius = max(2.0, 2.0 * float(step.max()))
        for col, vid in enumerate(ids):
            if not np.all(np.isfinite(g[col])):
                continue
            d = np.linalg.norm(pos[:, col] - g[col], axis=1)
            hit = np.flatnonzero(d <= radius)
            arrivals[str(vid)] = _f(t[hit[0]] - t[0]) if len(hit) else None
            to_arrival[str(vid)] = _f(step[: hit[0], col].sum()) if len(hit) else None
        out["arrival_radius_m"] = _f(radius)
        out["path_length_to_arrival_m"] = to_arrival
    out["arrival_time_s"] = arrivals
    got = [a for a in arrivals.values() if a is not None]
    out["arrival_time_spread_s"] = _f(max(got) - min(got)) if len(got) >= 2 else None
    if arrivals and len(got) == len(arrivals):
        out["flight_time_s"] = _f(max(got))
    elif route_done_time is not None:
        out["flight_time_s"] = _f(route_done_time - t[0])
    else:
        out["flight_time_s"] = _f(t[-1] - t[0])
    return out


# --------------------------------------------------------------------------- everything


def default_tolerance(mission: Mission | None) -> float:
    """max(0.5 m, 5 % of the closest slot spacing of the initial formation)."""
    if mission is None:
        return 0.5
    spacing = mission.formation.spacing
    try:
        from companion.guidance.formation import min_slot_separation
        from companion.mission.runtime import offsets_for

        f = mission.formation
        d, _, _ = min_slot_separation(offsets_for(mission, f.shape, f.spacing, f.offsets))
        if math.isfinite(d) and d > 0:
            spacing = d
    except ValueError:
        pass
    return max(0.5, 0.05 * spacing)


def compute_metrics(
    times: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray,
    ids,
    mission: Mission | None,
    slot_positions: np.ndarray | None = None,
    *,
    mask: np.ndarray | None = None,
    changes: list[tuple[float, str]] | None = None,
    goals: np.ndarray | None = None,
    route_done_time: float | None = None,
    tolerance_m: float | None = None,
    arrival_radius: float | None = None,
    include_series: bool = False,
) -> dict[str, Any]:
    """Every metric of issue 5 in one JSON-ready dict (see the module docstring).

    ``mask`` (T, N) selects the samples that count for formation error; by default every
    vehicle but the mission's leader. ``goals`` (N, 3) NED default to the mission's vehicle
    goals. ``include_series`` keeps the per-sample min-separation / formation-error arrays
    (numpy, for plotting) under ``separation_series_m`` / ``formation_error_series_m``.
    """
    t = np.asarray(times, dtype=float)
    pos = np.asarray(positions, dtype=float)
    vel = np.asarray(velocities, dtype=float)
    if pos.ndim != 3 or pos.shape[2] != 3 or pos.shape[0] != len(t):
        raise ValueError(f"positions must be (T={len(t)}, N, 3), got shape {pos.shape}")
    if vel.shape != pos.shape:
        raise ValueError(f"velocities must match positions {pos.shape}, got {vel.shape}")
    ids = [int(i) for i in ids]
    if len(ids) != pos.shape[1]:
        raise ValueError(f"{len(ids)} ids for {pos.shape[1]} vehicles")
    if len(t) > 1 and np.any(np.diff(t) <= 0):
        raise ValueError("times must be strictly increasing")
    s = mission.safety if mission is not None else None
    rc = s.collision_radius if s is not None else 1.0
    rw = s.warning_radius if s is not None else 3.0
    m: dict[str, Any] = {
        "duration_s": _f(t[-1] - t[0]) if len(t) else 0.0,
        "samples": len(t),
        "vehicles": len(ids),
        "ids": ids,
        "collision_radius_m": rc,
        "warning_radius_m": rw,
    }
    m.update(separation_metrics(t, pos, ids, rc, rw))
    obstacles = None
    fence = None
    if mission is not None:
        from companion.mission.runtime import obstacles_ned

        obstacles = obstacles_ned(mission)
        fence = FenceZones.from_mission(mission)
    m.update(obstacle_metrics(t, pos, ids, obstacles))
    m.update(geofence_metrics(t, pos, ids, fence))
    if slot_positions is not None and mask is None and mission is not None:
        leader = mission.leader_id()
        mask = np.ones(pos.shape[:2], dtype=bool)
        if leader is not None and leader in ids:
            mask[:, ids.index(leader)] = False
    tol = tolerance_m if tolerance_m is not None else default_tolerance(mission)
    m.update(formation_metrics(t, pos, slot_positions, mask, changes, tol))
    if goals is None and mission is not None and any(v.goal is not None for v in mission.vehicles):
        from companion.mission.schema import neu_to_ned

        by_id = {v.id: v.goal for v in mission.vehicles}
        goals = neu_to_ned([by_id.get(i) or (math.nan,) * 3 for i in ids])
    m.update(motion_metrics(t, pos, vel, ids, goals, arrival_radius, route_done_time))
    if not include_series:
        m.pop("separation_series_m", None)
        m.pop("formation_error_series_m", None)
    return m
