"""Each paper claim against our runs: (ours, verdict).

Verdict words: *agrees* / *differs* for outcomes; *close (±15%)* / *differs (+x%)* for numbers
the run measures; *imposed* / *chosen* for claims the mission sets itself (``Chosen``, no band
applied); *input, used* / *input, NOT used by the run* for setup values, checked against what
the run actually flew. A claim is read from the runs' metrics only, never from a file name.
"""

from __future__ import annotations

import math
from typing import Any

from .experiments import Chosen
from .fmt import fmt, mission_value, num, span

CLOSE = 0.15  # relative band of "close" for measured numbers

# suffix of a with_/without_avoidance_ claim -> our metric
SUFFIX_METRICS = {
    "min_distance_m": "min_separation_m",
    "min_separation_m": "min_separation_m",
    "min_distance_time_s": "min_separation_time_s",
    "min_separation_time_s": "min_separation_time_s",
    "collision_time_s": "first_collision_time_s",
    "steady_distance_m": "final_min_separation_m",
    "collisions": "collisions",
}


def _first_change(m) -> Any:
    ch = [c.at_time for c in m.formation.changes if c.at_time is not None]
    return ch[0] if ch else None


def _speed_range(m) -> Any:
    p = m.guidance.params
    return [p["v_min"], p["v_max"]] if "v_min" in p and "v_max" in p else None


# setup claim -> (what the run used, where it comes from); run-dependent ones read the run
SETUP: dict[str, Any] = {
    "formation_shape": (lambda m, r: m.formation.shape, "formation.shape"),
    "spacing_m": (lambda m, r: m.formation.spacing, "formation.spacing"),
    "speed_m_s": (lambda m, r: m.route.speed, "route.speed"),
    "vehicles": (lambda m, r: len(m.vehicles), "vehicles"),
    "command_time_s": (lambda m, r: _first_change(m), "formation.changes[0].at_time"),
    "k_paths": (lambda m, r: m.guidance.params.get("k_paths"), "guidance.params.k_paths"),
    "speed_range_m_s": (lambda m, r: _speed_range(m), "guidance.params.v_min/v_max"),
    "safety_distance_threshold_m": (lambda m, r: m.safety.warning_radius, "safety.warning_radius"),
    "safety_threshold_m": (lambda m, r: m.safety.warning_radius, "safety.warning_radius"),
    "turn_radius_m": (lambda m, r: r.get("turn_radii_m"), "the planner's arcs (turn_radii_m)"),
}
UNCHECKED_SETUP = {"adapted_shape", "obstacle_type"}


def rel_verdict(ours: float | None, claim: float | None, tol: float = CLOSE) -> str:
    if ours is None or claim is None or claim == 0:
        return "—"
    rel = (ours - claim) / abs(claim)
    return f"close (±{tol:.0%})" if abs(rel) <= tol else f"differs ({rel:+.0%})"


def _matches(used: Any, claim: Any) -> bool:
    vals = used if isinstance(used, (list, tuple)) else [used]
    cl = claim if isinstance(claim, (list, tuple)) else [claim]
    if any(num(v) is None for v in [*vals, *cl]):
        return [str(v) for v in vals] == [str(v) for v in cl]
    if len(cl) == 1:
        return all(math.isclose(float(v), float(cl[0]), rel_tol=1e-6) for v in vals)
    return len(vals) == len(cl) and all(
        math.isclose(float(a), float(b), rel_tol=1e-6) for a, b in zip(vals, cl, strict=True)
    )


def setup_claim(key: str, claim: Any, run: dict, mission) -> tuple[str, str]:
    """A setup value: did the run fly it? (Flagged where it did not.)"""
    if key not in SETUP or mission is None:
        return "(input)", "setup (not checked)"
    fn, where = SETUP[key]
    used = fn(mission, run)
    if used is None:
        return "—", f"input, not found in the run ({where})"
    txt = f"{span(used)} ({where})"
    if _matches(used, claim):
        return txt, "input, used"
    return txt, "input, **NOT used by the run**"


def chosen_claim(ch: Chosen, ours: str, mission) -> tuple[str, str]:
    """A claim the mission sets: labelled with where, never judged with the band."""
    val = mission_value(mission, ch.source) if mission is not None else None
    where = f"`{ch.source}`" + (f" = {fmt(val)}" if num(val) is not None else "")
    why = f"; {ch.why}" if ch.why else ""
    return ours, f"{ch.kind} ({where}{why})"


def _run_for(runs: dict[str, dict], avoidance: bool | None) -> dict | None:
    for m in runs.values():
        if avoidance is None or m.get("avoidance") is avoidance:
            return m
    return None


def _pair(runs: dict[str, dict], mission) -> tuple[dict | None, dict | None]:
    """(the mission's own law's run, the first run of another law): a ``_vs_`` comparison."""
    if mission is None:  # no mission to name the law: the runs' order (ours first)
        rs = list(runs.values())
        return (rs[0] if rs else None), (rs[1] if len(rs) > 1 else None)
    own = mission.guidance.law
    ours = next((r for r in runs.values() if r.get("law") == own), None)
    base = next((r for r in runs.values() if r.get("law") != own), None)
    return ours, base


def recovery(m: dict) -> float | None:
    """Recovery time after a detour (mean excursion), else after the last formation change."""
    if m.get("mean_excursion_recovery_s") is not None:
        return m["mean_excursion_recovery_s"]
    return m.get("recovery_time_s")


def reduction(a: dict | None, b: dict | None) -> float | None:
    """1 - RMS(a)/RMS(b): how much lower a's average formation error is than b's."""
    if not a or not b or not a.get("formation_error_rms_m") or not b.get("formation_error_rms_m"):
        return None
    return 1.0 - a["formation_error_rms_m"] / b["formation_error_rms_m"]


def _vs_claim(key: str, claim: Any, runs: dict, mission) -> tuple[str, str]:
    a, b = _pair(runs, mission)
    if key.startswith("avg_position_error_reduction"):
        red = reduction(a, b)
        if red is None or a is None or b is None:  # a reduction needs both runs
            return "—", "needs a run of the law and of the baseline"
        verdict = "same direction" if red > 0 else "opposite direction"
        if red > 0 and abs(red - float(claim)) <= 0.1:
            verdict = "agrees (±10 points)"
        txt = f"{red:.0%} (RMS {a['formation_error_rms_m']:.3g} vs {b['formation_error_rms_m']:.3g} m)"
        return txt, verdict
    if not a or not b:
        return "—", "needs a run of the law and of the baseline"
    ra, rb = recovery(a), recovery(b)
    if ra is not None and rb is None and b.get("excursions"):
        tol = b.get("formation_tolerance_m")
        return f"{a.get('law')} {ra:.3g} s; {b.get('law')} never back within {tol:g} m", (
            "same direction (the baseline does not recover)"
        )
    if ra is None or rb is None or rb <= 0:
        return f"{a.get('law')} {fmt(ra)} s, {b.get('law')} {fmt(rb)} s", "not measurable"
    ratio = ra / rb
    verdict = "same direction" if ratio < 1 else "opposite direction"
    if ratio < 1 and abs(ratio - float(claim)) <= CLOSE:
        verdict = "agrees"
    return f"{ratio:.2f} ({a.get('law')} {ra:.3g} s vs {b.get('law')} {rb:.3g} s)", verdict


def _planner_claim(key: str, claim: Any, run: dict, mission) -> tuple[str, str] | None:
    """Arrival time and lead_/follower_ path length, rank and speed, for a planner run."""
    if key == "arrival_time_s":
        arr = run.get("arrival_time_s") or {}
        got = [v for v in arr.values() if v is not None]
        if not arr:
            return None
        if len(got) < len(arr):
            return "not every vehicle arrived", "differs"
        ours = f"{max(got):.0f} s (spread {run.get('arrival_time_spread_s') or 0:.2g} s)"
        return ours, rel_verdict(max(got), num(claim))
    if mission is None:
        return None
    lead = mission.leader_id() or mission.vehicles[0].id
    follower = next((v.id for v in mission.vehicles if v.id != lead), None)
    for role, vid in (("lead_", lead), ("follower_", follower)):
        if not key.startswith(role) or vid is None:
            continue
        rest = key[len(role) :]
        plan = next((p for p in run.get("plan") or [] if p.get("id") == vid), None)
        if plan is None:
            return "—", "no plan"
        if rest == "path_length_km":
            flown = (run.get("path_length_to_arrival_m") or {}).get(str(vid))
            txt = f"{plan['length_km']:.4g} km planned" + (
                f", {flown / 1000:.4g} km flown" if flown else ""
            )
            return txt, rel_verdict(plan["length_km"], num(claim))
        if rest == "path_rank":
            rank = plan.get("length_rank")
            txt = f"{rank} by length ({plan.get('path_index', -1) + 1} by cost)"
            return txt, "agrees" if rank == num(claim) else "differs"
        if rest == "speed_mps":
            return f"{plan['speed_mps']:.4g} m/s", rel_verdict(plan["speed_mps"], num(claim), 0.05)
    return None


def _turn_claim(claim: Any, run: dict) -> tuple[str, str] | None:
    """An error bound judged through the leader's turn (where the paper states it)."""
    turn = run.get("turn")
    if not turn or turn.get("max_m") is None or num(claim) is None:
        return None
    ours = (
        f"{turn['max_m']:.3g} m worst wingman through the turn (entry {fmt(turn['entry_max_m'])}, "
        f"mid {fmt(turn['mid_max_m'])}, exit {fmt(turn['exit_max_m'])} m); "
        f"{fmt(run.get('formation_error_steady_m'))} m RMS after it"
    )
    ok = turn["max_m"] < float(claim)
    return ours, "agrees (below)" if ok else "differs (above, through the turn)"


def judge(metric: str, claim: Any, run: dict) -> tuple[str, str]:
    ours = run.get(metric)
    if ours is None:
        return "—", "not reached" if metric == "first_collision_time_s" else "—"
    c = num(claim)
    if metric == "min_separation_m" and c == 0.0:
        rc = run.get("collision_radius_m", 0.0)
        return f"{ours:.3g} m", (
            f"agrees (collision: < {rc:g} m)" if ours < rc else "differs (no collision)"
        )
    if metric == "collisions" and c is not None:
        return str(ours), "agrees" if (ours > 0) == (c > 0) else "differs"
    if isinstance(ours, dict):
        return ", ".join(f"{k}: {fmt(v)}" for k, v in ours.items()), "see text"
    if c is None or not isinstance(ours, (int, float)):
        return fmt(ours), "see text"
    return fmt(ours), rel_verdict(float(ours), c)


def _bound_claim(key: str, claim: str, first: dict, mission) -> tuple[str, str]:
    """e.g. ``min_separation_m: "> d_min"``: against the law parameter of that name."""
    op, name = claim.strip()[0], claim.strip()[1:].strip()
    params = mission.guidance.params if mission is not None else {}
    bound = num(params.get(name)) if name in params else num(name)
    ours = first.get(key)
    if bound is None or not isinstance(ours, (int, float)):
        return fmt(ours), "see text"
    ok = ours > bound if op == ">" else ours < bound
    return (
        f"{ours:.4g} ({name} = {bound:g})",
        "agrees" if ok else f"differs ({ours:.4g} {'≤' if op == '>' else '≥'} {bound:g})",
    )


def _outcome_claim(key: str, claim: Any, runs: dict, first: dict, mission) -> tuple[str, str]:
    for prefix, av in (("without_avoidance_", False), ("with_avoidance_", True)):
        if key.startswith(prefix):
            run, metric = _run_for(runs, av), SUFFIX_METRICS.get(key[len(prefix) :])
            if run is None or metric is None:
                return "—", "no matching run/metric"
            return judge(metric, claim, run)
    for prefix, av in (("collision_without", False), ("collision_with", True)):
        if key.startswith(prefix):
            run = _run_for(runs, av) or (first if av else None)
            if run is None:
                return "—", "no matching run"
            ours = run["collisions"] > 0
            return fmt(ours), "agrees" if ours == bool(claim) else "differs"
    for prefix, av in (("threshold_violated_without", False), ("threshold_violated_with", True)):
        if key.startswith(prefix):
            run = _run_for(runs, av)
            claims = mission.reference.claims if mission is not None and mission.reference else {}
            thr = num(claims.get("safety_distance_threshold_m")) or (
                run.get("warning_radius_m") if run else None
            )
            if run is None or thr is None or run.get("min_separation_m") is None:
                return "—", "no matching run"
            ours = run["min_separation_m"] < thr
            txt = f"{fmt(ours)} (min {run['min_separation_m']:.3g} m vs {thr:g} m)"
            return txt, "agrees" if ours == bool(claim) else "differs"
    if key in ("collisions", "min_separation_m"):
        return judge(key, claim, _run_for(runs, True) or first)
    if key in ("steady_state_error_max_m", "steady_state_error_m"):
        turn = _turn_claim(claim, first)
        if turn is not None:
            return turn
        ours = first.get("formation_error_steady_m")
        if ours is None or num(claim) is None:
            return fmt(ours), "—"
        return f"{ours:.3g} m", "agrees (below)" if ours < float(claim) else "differs (above)"
    if key == "adapted_formation_shape":
        ns = first.get("narrowest_shape")
        if not ns:
            return "—", "not measurable"
        txt = (
            f"{ns['shape']} at {ns['time_s']:.0f} s (lateral {ns['lateral_m']:.0f} m, "
            f"longitudinal {ns['longitudinal_m']:.0f} m)"
        )
        return txt, "agrees" if ns["shape"] == claim else "differs"
    if key == "reformation_success":
        fin, tol = first.get("formation_error_final_m"), first.get("formation_tolerance_m")
        if fin is None or tol is None:
            return "—", "not measurable"
        ours = fin <= tol
        txt = f"{fmt(ours)} (final error {fin:.3g} m, tolerance {tol:g} m)"
        return txt, "agrees" if ours == bool(claim) else "differs"
    if key == "formation_accuracy":
        st, fin = first.get("formation_error_steady_m"), first.get("formation_error_final_m")
        return f"steady {fmt(st)} m, final {fmt(fin)} m (RMS)", "reported"
    if key == "reaches_target":
        ours = first.get("reaches_target")
        return fmt(ours), "—" if ours is None else ("agrees" if ours == bool(claim) else "differs")
    if key in first:
        return judge(key, claim, first)
    return "—", "not measured"


def compare_claim(
    key: str,
    claim: Any,
    runs: dict[str, dict],
    mission=None,
    chosen: dict[str, Chosen] | None = None,
) -> tuple[str, str]:
    """(ours, verdict) for one paper claim, given the judged runs' metrics by run slug."""
    first = next(iter(runs.values()), None)
    if first is None:
        return "—", "not run"
    if key in SETUP or key in UNCHECKED_SETUP:
        if chosen and key in chosen:
            return chosen_claim(chosen[key], setup_claim(key, claim, first, mission)[0], mission)
        return setup_claim(key, claim, first, mission)
    if "_vs_" in key:
        ours, verdict = _vs_claim(key, claim, runs, mission)
    elif isinstance(claim, str) and claim.strip().startswith((">", "<")) and key in first:
        ours, verdict = _bound_claim(key, claim, first, mission)
    else:
        ours, verdict = _planner_claim(key, claim, first, mission) or _outcome_claim(
            key, claim, runs, first, mission
        )
    if chosen and key in chosen:
        return chosen_claim(chosen[key], ours, mission)
    return ours, verdict
