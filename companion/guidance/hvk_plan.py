"""Task-management layer and path controller of hierarchical-voronoi-kshortest.txt.

Task management: each vehicle's K candidate lengths give its feasible arrival times
S_i = U_j [L_ij/V_max, L_ij/V_min]; the formation's window is S = S_1 n ... n S_N; a common
arrival time T_a in S and one path per vehicle are chosen to minimise
sum_i lambda*W_i + (1-lambda)*T_a (W_i the path's graph cost), preferring combinations whose
timed trajectories keep ``min_separation`` apart. Path controller: every corner is replaced by
an arc of radius R >= R_min tangent to both legs, and the speed is L_smoothed / T_a.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from .base import GuidanceError
from .hvk_graph import (
    CandidatePath,
    CorridorGraph,
    ThreatCost,
    Threats,
    build_corridor_graph,
    k_shortest_paths,
    min_turn_radius,
    polyline_length,
)

Interval = tuple[float, float]
CONFLICT_CHECK_BUDGET = 256  # path combinations checked for separation before settling


def merge_intervals(intervals: list[Interval], tol: float = 1e-9) -> list[Interval]:
    """Union of closed intervals as a sorted list of disjoint ones."""
    out: list[list[float]] = []
    for lo, hi in sorted(intervals):
        if out and lo <= out[-1][1] + tol:
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return [(a, b) for a, b in out]


def intersect_intervals(a: list[Interval], b: list[Interval]) -> list[Interval]:
    out = []
    for lo1, hi1 in a:
        for lo2, hi2 in b:
            lo, hi = max(lo1, lo2), min(hi1, hi2)
            if lo <= hi:
                out.append((lo, hi))
    return merge_intervals(out)


def arrival_sets(lengths: list[list[float]], v_min: float, v_max: float) -> list[list[Interval]]:
    """S_i per vehicle from its candidate lengths."""
    return [merge_intervals([(ln / v_max, ln / v_min) for ln in row]) for row in lengths]


def cooperative_window(sets: list[list[Interval]]) -> list[Interval]:
    """S = S_1 n S_2 n ... n S_N."""
    if not sets:
        return []
    s = sets[0]
    for nxt in sets[1:]:
        s = intersect_intervals(s, nxt)
    return s


def in_window(t: float, window: list[Interval], tol: float = 1e-6) -> bool:
    return any(lo - tol <= t <= hi + tol for lo, hi in window)


# --- arc smoothing --------------------------------------------------------------------------


@dataclass(frozen=True)
class SmoothedPath:
    points: np.ndarray  # (P, 2) densified: straight legs and sampled arcs
    length: float  # exact (legs + arc lengths)
    radius_used: float  # smallest corner radius actually used (inf: no corner)
    radius_ok: bool  # every corner got R >= the requested radius


def _corner_arc(
    b: np.ndarray, u1: np.ndarray, u2: np.ndarray, theta: float, r: float, arc_step_deg: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Arc of radius r tangent to the legs B+u1*t and B+u2*t: (points, P1, P2, sweep)."""
    t = r / math.tan(theta / 2.0)
    p1 = b + u1 * t
    p2 = b + u2 * t
    bis = (u1 + u2) / np.linalg.norm(u1 + u2)
    centre = b + bis * (r / math.sin(theta / 2.0))
    a1 = math.atan2(p1[1] - centre[1], p1[0] - centre[0])
    a2 = math.atan2(p2[1] - centre[1], p2[0] - centre[0])
    sweep = (a2 - a1 + math.pi) % (2 * math.pi) - math.pi
    nseg = max(2, int(math.ceil(abs(math.degrees(sweep)) / arc_step_deg)))
    ang = a1 + sweep * np.linspace(0.0, 1.0, nseg + 1)
    return centre + r * np.column_stack([np.cos(ang), np.sin(ang)]), p1, p2, sweep


def smooth_corners(
    points: np.ndarray,
    radius: float,
    arc_step_deg: float = 5.0,
    threats: Threats | None = None,
) -> SmoothedPath:
    """Replace each corner B of A-B-C by an arc of ``radius`` tangent to AB and BC.

    The tangent points are P1 = (1-l1)*B + l1*A with l1 = |P1B|/|AB| = R/(tan(theta/2)*|AB|)
    (theta the interior angle at B), P2 likewise on BC; the centre lies on the bisector. If a
    leg is too short for both of its corners (tangent length > half the leg), or (with
    ``threats``) the arc would cut into a threat, the radius there is reduced and
    ``radius_ok`` is False.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    keep = [0]
    for i in range(1, len(p)):
        if np.linalg.norm(p[i] - p[keep[-1]]) > 1e-6:
            keep.append(i)
    p = p[keep]
    if len(p) < 3:
        return SmoothedPath(p, polyline_length(p), math.inf, True)
    out = [p[0]]
    length = 0.0
    prev = p[0]
    r_used = math.inf
    ok = True
    for i in range(1, len(p) - 1):
        a, b, c = p[i - 1], p[i], p[i + 1]
        u1 = (a - b) / np.linalg.norm(a - b)
        u2 = (c - b) / np.linalg.norm(c - b)
        theta = math.acos(float(np.clip(u1 @ u2, -1.0, 1.0)))  # interior angle
        if theta > math.pi - 1e-6:  # straight through
            continue
        half = math.tan(theta / 2.0)
        if half < 1e-9:  # the path doubles back on itself: no arc fits, keep the sharp corner
            length += float(np.linalg.norm(b - prev))
            out.append(b)
            prev = b
            r_used = 0.0
            ok = False
            continue
        limit = 0.5 * min(np.linalg.norm(a - b), np.linalg.norm(c - b))
        r = radius
        if r / half > limit:
            r = limit * half
            ok = False
        arc, p1, p2, sweep = _corner_arc(b, u1, u2, theta, r, arc_step_deg)
        if threats is not None and len(threats):
            for _ in range(12):
                if np.min(threats.segment_clearance(arc[:-1], arc[1:])) >= 0.0:
                    break
                r *= 0.5
                ok = False
                arc, p1, p2, sweep = _corner_arc(b, u1, u2, theta, r, arc_step_deg)
        r_used = min(r_used, r)
        length += float(np.linalg.norm(p1 - prev)) + r * abs(sweep)
        out.extend(arc)
        prev = p2
    length += float(np.linalg.norm(p[-1] - prev))
    out.append(p[-1])
    return SmoothedPath(np.array(out), length, r_used, ok)


# --- the plan -------------------------------------------------------------------------------


@dataclass
class VehiclePlan:
    """One vehicle's share of the cooperative plan."""

    id: int
    candidates: list[CandidatePath]
    chosen: int  # index into candidates
    path: np.ndarray  # (P, 3) smoothed polyline NED
    length: float  # smoothed length, m
    raw_length: float  # the chosen candidate's polyline length, m
    speed: float  # assigned ground speed, m/s
    turn_radius: float  # requested arc radius, m
    radius_ok: bool
    load_factor: float  # n needed for the arcs at the assigned speed
    arrival_set: list[Interval]  # S_i
    planned_length: float = 0.0  # the R_min-smoothed length the window S was computed from
    candidate_lengths: list[float] = field(default_factory=list)  # flown (R_min) per candidate
    clearance_m: float = math.inf  # smallest distance of the smoothed path to a threat edge

    @property
    def cumulative(self) -> np.ndarray:
        return np.concatenate(
            [[0.0], np.cumsum(np.linalg.norm(np.diff(self.path, axis=0), axis=1))]
        )


@dataclass
class CooperativePlan:
    """Result of ``plan``: T_a, the window S, each vehicle's path, length and speed."""

    arrival_time: float  # T_a, s after t0
    window: list[Interval]  # S
    vehicles: list[VehiclePlan]
    total_cost: float
    conflicts: list[tuple[int, int, float]] = field(default_factory=list)  # (id, id, min m)
    t0: float = 0.0
    graph: CorridorGraph | None = None

    def by_id(self, vid: int) -> VehiclePlan:
        for v in self.vehicles:
            if v.id == vid:
                return v
        raise GuidanceError(f"hvk: vehicle {vid} has no plan")

    def summary(self) -> list[dict]:
        """JSON-ready per-vehicle table (the simulator's report reads it).

        ``path_index`` is the chosen candidate's place in the K-shortest (cost) order, from 0;
        ``length_rank`` its rank by flown length among the candidates, from 1.
        """
        out = []
        for v in self.vehicles:
            flown = v.candidate_lengths or [c.length for c in v.candidates]
            rank = 1 + sum(1 for ln in flown if ln < flown[v.chosen] - 1e-6)
            out.append(
                {
                    "id": int(v.id),
                    "path_index": int(v.chosen),
                    "length_rank": int(rank),
                    "nodes": [
                        n if isinstance(n, str) else int(n) for n in v.candidates[v.chosen].nodes
                    ],
                    "length_km": float(v.length) / 1000.0,
                    "speed_mps": float(v.speed),
                    "arrival_s": float(self.arrival_time),
                    "window_s": [[float(a), float(b)] for a, b in self.window],
                    "turn_radius_m": float(v.turn_radius),
                    "load_factor": float(v.load_factor),
                    "min_clearance_m": float(v.clearance_m)
                    if math.isfinite(v.clearance_m)
                    else None,
                    "candidate_lengths_km": [float(ln) / 1000.0 for ln in flown],
                    "candidate_costs": [float(c.cost) for c in v.candidates],
                    "conflicts": [[int(a), int(b), float(d)] for a, b, d in self.conflicts],
                }
            )
        return out


def _sample(points: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Positions at arc lengths ``s`` along a polyline (N, D)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.clip(s, 0.0, cum[-1])
    return np.column_stack([np.interp(s, cum, points[:, k]) for k in range(points.shape[1])])


def min_timed_separation(
    a: np.ndarray, b: np.ndarray, speed_a: float, speed_b: float, t_end: float, samples: int = 600
) -> float:
    """Minimum distance between two constant-speed trajectories along polylines a, b."""
    t = np.linspace(0.0, t_end, samples)
    pa = _sample(a, speed_a * t)
    pb = _sample(b, speed_b * t)
    return float(np.min(np.linalg.norm(pa - pb, axis=1)))


@dataclass(frozen=True)
class PlanSettings:
    k_paths: int = 3
    k: float = 0.5
    threat_cost: ThreatCost = "proximity"
    lam: float = 0.5
    v_min: float = 160.0
    v_max: float = 220.0
    n_max: float = 3.0
    g: float = 9.80665
    turn_radius: float | None = None
    arrival_time: float | None = None
    clearance: float = 0.0
    link_count: int = 3
    boundary_per_side: int = 8
    margin: float | None = None
    min_separation: float = 1000.0
    max_combinations: int = 4096


def plan(
    starts: np.ndarray,
    goals: np.ndarray,
    threats: Threats,
    settings: PlanSettings | None = None,
    ids: np.ndarray | None = None,
    priority: np.ndarray | None = None,
    t0: float = 0.0,
) -> CooperativePlan:
    """The cooperative plan for vehicles starting at ``starts`` (N, 3) NED toward ``goals``."""
    s = settings or PlanSettings()
    starts = np.asarray(starts, dtype=float).reshape(-1, 3)
    goals = np.asarray(goals, dtype=float).reshape(-1, 3)
    n = len(starts)
    if n == 0:
        raise GuidanceError("hvk: no vehicles to plan for")
    if goals.shape != starts.shape or not np.all(np.isfinite(goals)):
        raise GuidanceError("hvk: every vehicle needs a finite goal [north, east, up] to plan")
    if s.k_paths < 1:
        raise GuidanceError(f"hvk: k_paths (K) must be >= 1, got {s.k_paths}")
    ids = np.arange(1, n + 1) if ids is None else np.asarray(ids, dtype=int)
    prio = -ids.astype(float) if priority is None else np.asarray(priority, dtype=float)
    cg = build_corridor_graph(
        threats,
        np.vstack([starts[:, :2], goals[:, :2]]),
        k=s.k,
        form=s.threat_cost,
        clearance=s.clearance,
        margin=s.margin,
        boundary_per_side=s.boundary_per_side,
    )
    cands = [
        k_shortest_paths(
            cg,
            starts[i, :2],
            goals[i, :2],
            s.k_paths,
            k=s.k,
            form=s.threat_cost,
            clearance=s.clearance,
            link_count=s.link_count,
            label=f" of vehicle {int(ids[i])}",
        )
        for i in range(n)
    ]
    r_min = s.turn_radius if s.turn_radius is not None else min_turn_radius(s.v_min, s.n_max, s.g)
    smoothed = [[smooth_corners(c.points, r_min, threats=threats) for c in row] for row in cands]
    # the window uses the lengths actually flown (corners smoothed with R_min)
    lengths = [[sm.length for sm in row] for row in smoothed]
    sets = arrival_sets(lengths, s.v_min, s.v_max)
    window = cooperative_window(sets)
    if not window:
        detail = "; ".join(
            f"vehicle {int(ids[i])}: " + ", ".join(f"[{a:.0f}, {b:.0f}] s" for a, b in sets[i])
            for i in range(n)
        )
        raise GuidanceError(f"hvk: no common arrival time (empty window S): {detail}")
    if s.arrival_time is not None and not in_window(s.arrival_time, window):
        raise GuidanceError(
            f"hvk: arrival_time {s.arrival_time:.0f} s is outside the cooperative window S = "
            + ", ".join(f"[{a:.0f}, {b:.0f}]" for a, b in window)
        )
    # candidate arrival times: T_a must lie in S; the cost grows with T_a, so the optimum sits
    # where a path first becomes feasible (some L/V_max) or at a left end of S
    if s.arrival_time is not None:
        times = [s.arrival_time]
    else:
        times = sorted({lo for lo, _ in window} | {ln / s.v_max for row in lengths for ln in row})
        times = [t for t in times if in_window(t, window)]
    order = np.argsort(-prio, kind="stable")
    # at a common T_a every vehicle flies at L_i/T_a, so vehicle i is at arc fraction t/T_a of
    # its path at time t: the timed trajectories (and their conflicts) do not depend on T_a
    tracks = _Tracks(starts, goals, smoothed, s.min_separation)
    w_floor = s.lam * sum(min(c.cost for c in row) for row in cands)
    best = None
    checks = 0
    for ta in times:
        if checks >= CONFLICT_CHECK_BUDGET:
            break  # bounded search: keep the best found (conflicts are listed in the plan)
        if best is not None and best[3] == 0 and w_floor + (1 - s.lam) * n * ta >= best[0]:
            break  # times ascend: no later T_a can beat the best conflict-free choice
        feas = [
            [
                j
                for j, ln in enumerate(row)
                if ln / s.v_max <= ta * (1 + 1e-9) and ta <= ln / s.v_min * (1 + 1e-9)
            ]
            for row in lengths
        ]
        if any(not f for f in feas):
            continue
        combos = _combinations(feas, cands, s, order)
        for combo in combos:
            cost = sum(s.lam * cands[i][j].cost + (1 - s.lam) * ta for i, j in enumerate(combo))
            if best is not None and cost >= best[0] and best[3] == 0:
                break  # combos are sorted by cost: nothing cheaper and conflict-free follows
            conflicts = tracks.conflicts(combo, ids)
            checks += 1
            key = (len(conflicts) > 0, cost)
            if best is None or key < (best[3] > 0, best[0]):
                best = (cost, ta, combo, len(conflicts), conflicts)
            if not conflicts or checks >= CONFLICT_CHECK_BUDGET:
                break
    if best is None:
        raise GuidanceError("hvk: no path combination fits the cooperative window")
    cost, ta, combo, _, conflicts = best
    vehicles = []
    for i, j in enumerate(combo):
        vp = _vehicle_plan(
            int(ids[i]), cands[i], j, starts[i], goals[i], ta, r_min, s, sets[i], threats
        )
        vp.candidate_lengths = list(lengths[i])
        vehicles.append(vp)
    return CooperativePlan(ta, window, vehicles, float(cost), conflicts, t0, cg)


def _combinations(feas, cands, s: PlanSettings, order) -> list[tuple[int, ...]]:
    """Feasible path combinations sorted by graph cost (greedy by priority when too many)."""
    count = math.prod(len(f) for f in feas)
    if count <= s.max_combinations:
        combos = list(itertools.product(*feas))
        combos.sort(key=lambda c: (sum(cands[i][j].cost for i, j in enumerate(c)), c))
        return combos
    combo = [0] * len(feas)
    for i in order:
        cost_of = {j: cands[i][j].cost for j in feas[i]}
        combo[i] = min(feas[i], key=cost_of.__getitem__)
    return [tuple(combo)]


def _timed_polyline(start: np.ndarray, goal: np.ndarray, pts2: np.ndarray) -> np.ndarray:
    """(P, 3) polyline: the 2-D path with the altitude blended from start to goal."""
    seg = np.linalg.norm(np.diff(pts2, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    frac = cum / cum[-1] if cum[-1] > 0 else np.zeros_like(cum)
    z = start[2] + frac * (goal[2] - start[2])
    out = np.column_stack([pts2, z])
    out[0] = start
    out[-1, :2] = goal[:2]
    return out


class _Tracks:
    """Timed trajectories sampled at fixed fractions of T_a, and pairwise conflicts."""

    SAMPLES = 400

    def __init__(self, starts, goals, smoothed, min_separation: float) -> None:
        self.starts, self.goals, self.smoothed = starts, goals, smoothed
        self.min_sep = min_separation
        self._pos: dict[tuple[int, int], np.ndarray] = {}
        self._cache: dict[tuple[int, ...], list[tuple[int, int, float]]] = {}
        self.frac = np.linspace(0.0, 1.0, self.SAMPLES)

    def positions(self, i: int, j: int) -> np.ndarray:
        key = (i, j)
        if key not in self._pos:
            pts = _timed_polyline(self.starts[i], self.goals[i], self.smoothed[i][j].points)
            self._pos[key] = _sample(pts, self.frac * polyline_length(pts))
        return self._pos[key]

    def conflicts(self, combo: tuple[int, ...], ids) -> list[tuple[int, int, float]]:
        """Pairs (id, id, min distance) whose trajectories come closer than min_separation."""
        if self.min_sep <= 0 or len(combo) < 2:
            return []
        hit = self._cache.get(combo)
        if hit is not None:
            return hit
        pos = np.stack([self.positions(i, j) for i, j in enumerate(combo)], axis=1)  # (T, N, 3)
        n = pos.shape[1]
        best: dict[tuple[int, int], float] = {}
        if n <= 40:
            diff = pos[:, :, None, :] - pos[:, None, :, :]
            d = np.sqrt((diff * diff).sum(-1)).min(axis=0)
            a, b = np.nonzero(np.triu(d < self.min_sep, 1))
            best = {(int(x), int(y)): float(d[x, y]) for x, y in zip(a, b, strict=True)}
        else:
            for frame in pos:
                pairs = cKDTree(frame).query_pairs(self.min_sep, output_type="ndarray")
                if len(pairs) == 0:
                    continue
                dist = np.linalg.norm(frame[pairs[:, 0]] - frame[pairs[:, 1]], axis=1)
                for (x, y), dd in zip(pairs, dist, strict=True):
                    key = (int(min(x, y)), int(max(x, y)))
                    best[key] = min(best.get(key, math.inf), float(dd))
        out = [(int(ids[a]), int(ids[b]), d) for (a, b), d in sorted(best.items())]
        self._cache[combo] = out
        return out


def _vehicle_plan(
    vid, cands, j, start, goal, ta, r_min, s: PlanSettings, arrival_set, threats: Threats
) -> VehiclePlan:
    """Smooth the chosen path with a radius flyable at the assigned speed; set the speed."""
    cand = cands[j]
    planned = smooth_corners(cand.points, r_min, threats=threats).length
    root = math.sqrt(s.n_max**2 - 1.0) if s.n_max > 1 else 1.0
    radius = r_min
    sm = smooth_corners(cand.points, radius, threats=threats)
    speed = sm.length / ta
    if s.turn_radius is None:
        # R_min uses V_min (the paper); at the assigned speed the same n_max needs V^2/(g*root)
        for _ in range(3):
            radius = max(r_min, speed**2 / (s.g * root))
            sm = smooth_corners(cand.points, radius, threats=threats)
            speed = sm.length / ta
    clearance = (
        float(np.min(threats.segment_clearance(sm.points[:-1], sm.points[1:])))
        if len(threats) and len(sm.points) > 1
        else math.inf
    )
    # the speed flown is kept inside [v_min, v_max]; if that bites, the in-flight time keeping
    # (HVKParams.time_keeping) absorbs the difference within the same bounds
    flown = float(np.clip(speed, s.v_min, s.v_max))
    load = math.sqrt(1.0 + (flown**2 / (s.g * max(sm.radius_used, 1e-9))) ** 2)
    if not math.isfinite(sm.radius_used):
        load = 1.0
    return VehiclePlan(
        id=vid,
        candidates=cands,
        chosen=j,
        path=_timed_polyline(start, goal, sm.points),
        length=sm.length,
        raw_length=cand.length,
        speed=flown,
        turn_radius=radius,
        radius_ok=sm.radius_ok,
        load_factor=load,
        arrival_set=arrival_set,
        planned_length=planned,
        clearance_m=clearance,
    )
