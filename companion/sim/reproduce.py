"""``make reproduce``: fly every paper experiment in the simulator and write the report.

Writes ``docs/reproduction.md`` (each paper's reported numbers beside ours, the setup we
assumed, where we differ and why), ``docs/reproduction.json`` (every run's metrics) and the
figures in ``docs/img/``. Missions not in the tree yet are listed as not yet available.
The text is generated; change this file (``EXPERIMENTS``, ``NOTES``), not the output.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import subprocess
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Run:
    label: str
    slug: str
    law: str | None = None
    avoidance: bool | None = None


WITH = Run("with avoidance", "with", avoidance=True)
WITHOUT = Run("without avoidance", "without", avoidance=False)


@dataclass(frozen=True)
class Experiment:
    mission: str  # file stem in missions/
    law: str  # docs/guidance/<law>.md
    paper: str
    title: str
    runs: tuple[Run, ...]


EXPERIMENTS: list[Experiment] = [
    Experiment(
        "vvf_overlap",
        "vvf",
        "velocity-vector-field-anti-collision.txt",
        "VVF case 1: two followers commanded to the same slot",
        (WITH, WITHOUT),
    ),
    Experiment(
        "vvf_line",
        "vvf",
        "velocity-vector-field-anti-collision.txt",
        "VVF case 2: triangle to line (one follower ahead, one behind)",
        (WITH, WITHOUT),
    ),
    Experiment(
        "vgr_line_abreast",
        "vgr",
        "virtual-guidance-route.txt",
        "VGR scenario 1: line abreast at 300 m through a coordinated turn",
        (WITH,),
    ),
    Experiment(
        "vgr_canyon",
        "vgr",
        "virtual-guidance-route.txt",
        "VGR scenario 2: canyon, morph to line astern and re-form",
        (WITH,),
    ),
    Experiment(
        "vgr_collision",
        "vgr",
        "virtual-guidance-route.txt",
        "VGR scenario 3: aggressive manoeuvre with the 150 m safety threshold",
        (WITH, WITHOUT),
    ),
    Experiment(
        "show_sphere_ring",
        "show_apf",
        "drone-show-consensus-apf.txt",
        "Drone-show APF: sphere to ring with a stalled drone",
        (WITH, WITHOUT),
    ),
    Experiment(
        "iapf_target",
        "iapf",
        "improved-apf-consistency.txt",
        "Improved APF + consistency vs the traditional APF",
        (Run("improved APF (iapf)", "iapf", law="iapf"), Run("traditional APF", "apf", law="apf")),
    ),
    Experiment(
        "hvk_same_start",
        "hvk",
        "hierarchical-voronoi-kshortest.txt",
        "Hierarchical planner, case 1: same start",
        (WITH,),
    ),
    Experiment(
        "hvk_different_start",
        "hvk",
        "hierarchical-voronoi-kshortest.txt",
        "Hierarchical planner, case 2: different starts",
        (WITH,),
    ),
]

# Our reading of the differences, per mission stem, written after looking at the numbers.
# Templates: ``{with[...]}``/``{without[...]}``/``{iapf[...]}``/``{apf[...]}`` are that run's
# metrics and ``{x[...]}`` phrases derived from them (``_derived``), filled at generation time
# so that no sentence can contradict the tables after a law changes.
NOTES: dict[str, str] = {
    "vvf_overlap": (
        "Qualitatively as the paper: without avoidance the two followers meet (first below the "
        "{without[collision_radius_m]:g} m collision radius at "
        "{without[first_collision_time_s]:.0f} s, distance {without[final_min_separation_m]:.2g} m "
        "at the end; paper: 0 by ~130 s); with it the minimum is {with[min_separation_m]:.0f} m at "
        "{with[min_separation_time_s]:.0f} s and the pair ends {with[final_min_separation_m]:.0f} m "
        "apart (paper: 61 m at 138 s, settling near 66 m). Our collision comes {x[when]} than the "
        "paper's: the followers close on the common slot under the law's proportional traction and "
        "a first-order velocity loop, where the paper integrates the commanded velocity directly "
        "(p += V dt); the printed constant-speed traction cannot be used as is (paper-errata.md). "
        "The start is the right-angled V, not the printed collinear start, which contradicts the "
        "paper's own distances. With avoidance the followers cannot both hold the shared slot, so "
        "the formation error stays at {with[formation_error_steady_m]:.0f} m by construction."
    ),
    "vvf_line": (
        "Without avoidance follower 2 runs through the leader ({without[min_separation_m]:.2g} m at "
        "{without[min_separation_time_s]:.0f} s; paper: 0 at 210 s). The paper gives no command "
        "time, and a direct V-to-line switch would never bring the follower through the leader, so "
        "the mission commands a column at 60 s and the line at 160 s: the collision time is ours, "
        "not the paper's. With avoidance the closest approach is {with[min_separation_m]:.0f} m at "
        "{with[min_separation_time_s]:.0f} s (paper: 43 m at 186 s); the law notes "
        "(docs/guidance/vvf.md) explain why the follower keeps further from the leader than the "
        "paper's figure."
    ),
    "vgr_line_abreast": (
        "The steady-state error ({with[formation_error_steady_m]:.2g} m RMS over the last 20 %) is "
        "{x[vs5]} the paper's 5 m, and every wingman is within the 15 m tolerance for good after "
        "{with[convergence_time_s]:.0f} s from the dispersed starts. A small error is expected and "
        "is no evidence of a better controller: we fly a point-mass model with first-order loops "
        "and no wind or turbulence, where the paper flies a nonlinear F-15 model. The closest two "
        "aircraft came was {with[min_separation_m]:.0f} m, at {with[min_separation_time_s]:.0f} s."
    ),
    "vgr_canyon": (
        "The shape change is measured from positions alone: at its narrowest the formation is "
        "{with[narrowest_shape][shape]} ({with[narrowest_shape][lateral_m]:.0f} m across, "
        "{with[narrowest_shape][longitudinal_m]:.0f} m long, at "
        "{with[narrowest_shape][time_s]:.0f} s), and it ends {with[formation_error_final_m]:.2g} m "
        "RMS from the original slots; the closest any aircraft came to a wall is "
        "{with[min_obstacle_clearance_m]:.0f} m. The paper gives no canyon geometry; ours (two "
        "5 km walls 400 m apart) is in the mission header. The steady-state error here "
        "({with[formation_error_steady_m]:.2g} m) includes the last part of re-forming."
    ),
    "vgr_collision": (
        "Threshold outcome: {x[threshold]}. With the module the minimum is "
        "{with[min_separation_m]:.0f} m (paper: ~165 m). Our unavoided minimum "
        "({without[min_separation_m]:.0f} m) is {x[vs110]} the paper's ~110 m; the paper does not "
        "describe its 'aggressive manoeuvre', ours is a cross-over of two wingmen whose nominal "
        "paths really cross, so that number is set by our geometry rather than by the law."
    ),
    "show_sphere_ring": (
        "{x[collisions]} The article is conceptual and gives no numbers for this case, so the setup "
        "is entirely ours (mission header). {x[d_min]} Formation accuracy at the end: "
        "{with[formation_error_final_m]:.1g} m RMS from the ring slots."
    ),
    "iapf_target": (
        "Average (RMS) formation error: improved APF {iapf[formation_error_rms_m]:.2f} m vs our "
        "traditional APF {apf[formation_error_rms_m]:.2f} m, {x[reduction]} (paper: ~30 % lower). "
        "{x[recovery]} The paper defines neither the traditional APF nor the obstacles, offsets or "
        "eta; ours are in the mission header and the law notes (the baseline is law `apf` with "
        "its own defaults: the mission's Table 2 block parameterises `iapf`). The baseline's fleet "
        "ends {apf[final_target_distance_m]:.1f} m from the target{x[apf_stuck]}. {x[target]}"
    ),
    "hvk_same_start": (
        "Arrival is {x[sync]} at the planned T_a. {x[paths]} Our threat field and Voronoi graph "
        "are our own (the paper's map is not given), so chosen paths can only match in character; "
        "lengths and speeds are compared in the table. Formation metrics do not apply to this "
        "planner mission (no formation slots are flown)."
    ),
    "hvk_different_start": (
        "Arrival is {x[sync]} at the planned T_a. {x[paths]} The map is ours "
        "(docs/guidance/hvk.md). Formation metrics do not apply to this planner mission."
    ),
}

_ORDINAL = {1: "shortest", 2: "second shortest", 3: "third shortest"}


def _compare_word(ours: float, paper: float) -> str:
    r = ours / paper
    if r < 0.7:
        return "well below"
    if r < 0.9:
        return "below"
    if r <= 1.1:
        return "close to"
    return "above" if r <= 1.5 else "well above"


def _plan_phrase(run: dict) -> str:
    parts = []
    for p in run.get("plan") or []:
        lengths = list(p.get("candidate_lengths_km") or [])
        k = int(p.get("path_index", -1))
        if 0 <= k < len(lengths):
            rank = sorted(lengths).index(lengths[k]) + 1
            parts.append(f"vehicle {p['id']} flies its {_ORDINAL.get(rank, f'#{rank}')} candidate")
    return ("By length, " + " and ".join(parts) + ".") if parts else ""


def _derived(stem: str, runs: dict[str, dict]) -> dict[str, str]:
    """Phrases whose wording depends on the numbers (so they cannot go stale)."""
    w, wo = runs.get("with", {}), runs.get("without", {})
    x: dict[str, str] = {}
    if stem == "vvf_overlap" and wo.get("first_collision_time_s") is not None:
        x["when"] = "later" if wo["first_collision_time_s"] > 130 else "earlier"
    if stem == "vgr_line_abreast" and w.get("formation_error_steady_m") is not None:
        x["vs5"] = "below" if w["formation_error_steady_m"] < 5.0 else "above"
    if stem == "vgr_collision" and w and wo:
        thr = 150.0
        a = (wo.get("min_separation_m") or math.inf) < thr
        b = (w.get("min_separation_m") or 0.0) >= thr
        x["threshold"] = (
            "agrees, violated without avoidance and kept with it"
            if a and b
            else f"differs, without avoidance {'violated' if a else 'kept'} and with it "
            f"{'kept' if b else 'violated'}"
        )
        if wo.get("min_separation_m") is not None:
            x["vs110"] = _compare_word(wo["min_separation_m"], 110.0)
    if stem == "show_sphere_ring" and w:
        c0, c1 = wo.get("collisions"), w.get("collisions")
        if c0:
            tail = (
                f"; without it the expansion hits the stalled drone ({c0} collision(s), "
                f"{wo['min_separation_m']:.2f} m at {wo['min_separation_time_s']:.1f} s)."
            )
        else:
            tail = "; without it there is none either."
        x["collisions"] = f"{c1} collision(s) with avoidance" + tail
        ms = w.get("min_separation_m")
        if ms is not None and ms < 1.0:
            x["d_min"] = (
                f"Our closest approach with avoidance, {ms:.3f} m, is a hair inside d_min = 1 m "
                "although the barrier is 'virtually impassable' in continuous time. It is the "
                "vehicles' lag, not the control step: the PX4-like velocity loop (tau 0.35 s, "
                "4 m/s² acceleration limit) cannot follow the barrier's command at once (checked by "
                "hand once: at 100 Hz control the minimum stayed 0.98 m; with near-ideal tracking, "
                "tau 0.01 s, it was 1.20 m)."
            )
        elif ms is not None:
            x["d_min"] = f"The closest approach with avoidance, {ms:.3f} m, respects d_min = 1 m."
    if stem == "iapf_target":
        a, b = runs.get("iapf", {}), runs.get("apf", {})
        if a.get("formation_error_rms_m") and b.get("formation_error_rms_m"):
            red = 1.0 - a["formation_error_rms_m"] / b["formation_error_rms_m"]
            x["reduction"] = f"{abs(red):.0%} {'lower' if red > 0 else 'higher'}"
        ra, rb = a.get("mean_excursion_recovery_s"), b.get("mean_excursion_recovery_s")
        tol = a.get("formation_tolerance_m") or 0.0
        if ra is not None and rb is None and b.get("excursions"):
            x["recovery"] = (
                f"Recovery: the improved APF comes back within the {tol:g} m tolerance after its "
                f"detours (mean {ra:.0f} s); the traditional APF does not come back at all "
                f"({b.get('formation_error_steady_m') or 0:.2f} m steady error), so the 'halved' "
                "claim holds in direction but cannot be a ratio here."
            )
        elif ra is not None and rb is not None:
            x["recovery"] = (
                f"Mean recovery after a detour: {ra:.0f} s vs {rb:.0f} s (ratio {ra / rb:.2f}; "
                "paper: 0.5)."
            )
        else:
            x["recovery"] = "Recovery times could not be measured for both runs (see the table)."
        dist = b.get("final_target_distance_m")
        x["apf_stuck"] = (
            " (without the loop force its leader stops in the local minimum before the sphere on "
            "its path, so its formation error is that of a formation holding still)"
            if dist is not None and dist > 5.0
            else ""
        )
        d = a.get("final_target_distance_m")
        if d is not None and d <= 1.0:
            x["target"] = f"The improved APF's fleet ends {d:.1f} m from (19, 19, 19)."
        elif d is not None:
            x["target"] = (
                "Not reproduced: 'ultimately stabilizing at the target': after "
                f"{a.get('duration_s') or 0:.0f} s the improved APF's fleet centre is still "
                f"{d:.1f} m from (19, 19, 19)."
            )
    if stem.startswith("hvk") and w:
        spread = w.get("arrival_time_spread_s")
        x["sync"] = (
            f"synchronised ({spread:.0f} s spread)"
            if spread is not None and spread <= 30
            else f"not synchronised (spread {_fmt(spread)} s)"
        )
        x["paths"] = _plan_phrase(w)
    return x


def render_note(stem: str, runs: dict[str, dict]) -> str | None:
    """The commentary for one experiment with its numbers filled in (None: none written)."""
    template = NOTES.get(stem)
    if template is None:
        return None
    try:
        return template.format(**runs, x=_derived(stem, runs))
    except (KeyError, TypeError, ValueError, IndexError, ZeroDivisionError):
        return (
            "_The commentary for this experiment refers to numbers this run did not produce "
            "(a run failed or a metric is missing); see the tables above._"
        )


# Claims that describe the setup rather than an outcome: shown, not compared.
SETUP_KEYS = {
    "command_time_s",
    "formation_shape",
    "spacing_m",
    "speed_m_s",
    "vehicles",
    "k_paths",
    "speed_range_m_s",
    "safety_threshold_m",
    "safety_distance_threshold_m",
    "turn_radius_m",
    "adapted_shape",
    "obstacle_type",
}


# --------------------------------------------------------------------------- claims


def _num(x: Any) -> float | None:
    if isinstance(x, bool) or x is None:
        return None
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        if x == 0:
            return "0"
        if abs(x) >= 1000:
            return f"{x:,.0f}"
        return f"{x:.{digits}g}"
    if isinstance(x, (list, tuple)):
        return " / ".join(_fmt(v, digits) for v in x)
    return str(x)


def _run_for(runs: dict[str, dict], avoidance: bool | None) -> dict | None:
    for m in runs.values():
        if avoidance is None or m.get("avoidance") is avoidance:
            return m
    return None


# suffix of a claim key -> (our metric, how to compare)
SUFFIX_METRICS = {
    "min_distance_m": "min_separation_m",
    "min_separation_m": "min_separation_m",
    "min_distance_time_s": "min_separation_time_s",
    "min_separation_time_s": "min_separation_time_s",
    "collision_time_s": "first_collision_time_s",
    "steady_distance_m": "final_min_separation_m",
    "collisions": "collisions",
}


def _lead_and_follower(mission) -> tuple[int | None, int | None]:
    if mission is None:
        return None, None
    ids = mission.ids
    lead = mission.leader_id()
    if lead is None:
        roles = [v.id for v in mission.vehicles if v.role == "leader"]
        lead = roles[0] if roles else ids[0]
    others = [i for i in ids if i != lead]
    return lead, (others[0] if others else None)


def _planner_claim(key: str, claim: Any, run: dict, mission) -> tuple[str, str] | None:
    """lead_/follower_ path length, rank and speed, and the arrival time, for the planner."""
    if key == "arrival_time_s":
        arr = {k: v for k, v in (run.get("arrival_time_s") or {}).items()}
        got = [v for v in arr.values() if v is not None]
        if not arr:
            return None
        if len(got) < len(arr):
            return "not every vehicle arrived", "differs"
        last = max(got)
        ours = f"{last:.0f} s (spread {run.get('arrival_time_spread_s') or 0:.2g} s)"
        return ours, _rel_verdict(last, _num(claim))
    for role, vid in zip(("lead_", "follower_"), _lead_and_follower(mission), strict=True):
        if not key.startswith(role) or vid is None:
            continue
        rest = key[len(role) :]
        plan = next((p for p in run.get("plan") or [] if p.get("id") == vid), None)
        if rest == "path_length_km":
            flown = (run.get("path_length_to_arrival_m") or {}).get(str(vid)) or (
                run.get("path_length_m") or {}
            ).get(str(vid))
            planned = plan.get("length_km") if plan else None
            val = planned if planned is not None else (flown / 1000 if flown else None)
            if val is None:
                return "—", "—"
            txt = f"{val:.4g} km planned" + (f", {flown / 1000:.4g} km flown" if flown else "")
            return txt, _rel_verdict(val, _num(claim))
        if rest == "path_rank":
            if plan is None:
                return "—", "no plan"
            # the paper ranks by length ("the second-shortest path"), not by cost
            lengths = list(plan.get("candidate_lengths_km") or [])
            k = int(plan.get("path_index", -1))
            if not 0 <= k < len(lengths):
                return "—", "no candidates"
            rank = sorted(lengths).index(lengths[k]) + 1
            txt = f"{rank} by length ({k + 1} by cost)"
            return txt, "agrees" if rank == _num(claim) else "differs"
        if rest == "speed_mps":
            val = plan.get("speed_mps") if plan else (run.get("mean_speed_mps") or {}).get(str(vid))
            if val is None:
                return "—", "—"
            return f"{val:.4g} m/s", _rel_verdict(val, _num(claim), 0.05)
    return None


def _rel_verdict(ours: float | None, claim: float | None, tol: float = 0.15) -> str:
    if ours is None or claim is None or claim == 0:
        return "—"
    rel = (ours - claim) / abs(claim)
    return f"close (±{tol:.0%})" if abs(rel) <= tol else f"differs ({rel:+.0%})"


def compare_claim(key: str, claim: Any, runs: dict[str, dict], mission=None) -> tuple[str, str]:
    """(ours, verdict) for one paper claim, given every run's metrics by run slug."""
    first = next(iter(runs.values()), None)
    if first is None:
        return "—", "not run"
    if key in SETUP_KEYS:
        return "(input)", "setup"
    planner = _planner_claim(key, claim, first, mission)
    if planner is not None:
        return planner
    if isinstance(claim, str) and claim.strip().startswith((">", "<")) and key in first:
        # e.g. min_separation_m: "> d_min": compare with the law parameter of that name
        op, name = claim.strip()[0], claim.strip()[1:].strip()
        params = mission.guidance.params if mission is not None else {}
        bound = _num(params.get(name)) if name in params else _num(name)
        ours = first.get(key)
        if bound is None or not isinstance(ours, (int, float)):
            return _fmt(ours), "see text"
        ok = ours > bound if op == ">" else ours < bound
        return (
            f"{ours:.4g} ({name} = {bound:g})",
            "agrees" if ok else f"differs ({ours:.4g} {'≤' if op == '>' else '≥'} {bound:g})",
        )
    for prefix, av in (("without_avoidance_", False), ("with_avoidance_", True)):
        if key.startswith(prefix):
            rest = key[len(prefix) :]
            run = _run_for(runs, av)
            metric = SUFFIX_METRICS.get(rest)
            if run is None or metric is None:
                return "—", "no matching run/metric"
            return _judge(metric, claim, run)
    if key == "collision_with_avoidance":
        run = _run_for(runs, True) or first
        ours = run["collisions"] > 0
        return _fmt(ours), "agrees" if ours == bool(claim) else "differs"
    if key == "collision_without_avoidance":
        run = _run_for(runs, False)
        if run is None:
            return "—", "no run without avoidance"
        ours = run["collisions"] > 0
        return _fmt(ours), "agrees" if ours == bool(claim) else "differs"
    if key in ("collisions", "min_separation_m"):
        run = _run_for(runs, True) or first
        return _judge(key, claim, run)
    if key in ("steady_state_error_max_m", "steady_state_error_m"):
        ours = first.get("formation_error_steady_m")
        if ours is None or _num(claim) is None:
            return _fmt(ours), "—"
        return f"{ours:.3g} m", "agrees (below)" if ours < float(claim) else "differs (above)"
    if key == "avg_position_error_reduction_vs_traditional_apf":
        a, b = runs.get("iapf"), runs.get("apf")
        if (
            not a
            or not b
            or not a.get("formation_error_rms_m")
            or not b.get("formation_error_rms_m")
        ):
            return "—", "needs both iapf and apf runs"
        red = 1.0 - a["formation_error_rms_m"] / b["formation_error_rms_m"]
        verdict = "same direction" if red > 0 else "opposite direction"
        if red > 0 and abs(red - float(claim)) <= 0.1:
            verdict = "agrees (±10 points)"
        return (
            f"{red:.0%} (RMS {a['formation_error_rms_m']:.3g} vs {b['formation_error_rms_m']:.3g} m)",
            verdict,
        )
    if key == "recovery_time_ratio_vs_traditional_apf":
        a, b = runs.get("iapf"), runs.get("apf")
        if not a or not b:
            return "—", "needs both iapf and apf runs"
        ra, rb = _recovery(a), _recovery(b)
        if ra is not None and rb is None and b.get("excursions"):
            return (
                f"iapf {ra:.3g} s; apf never back within {b.get('formation_tolerance_m')} m",
                "same direction (apf does not recover)",
            )
        if ra is None or rb is None or rb <= 0:
            return f"iapf {_fmt(ra)} s, apf {_fmt(rb)} s", "not measurable"
        ratio = ra / rb
        verdict = "same direction" if ratio < 1 else "opposite direction"
        if ratio < 1 and abs(ratio - float(claim)) <= 0.15:
            verdict = "agrees"
        return f"{ratio:.2f} (iapf {ra:.3g} s vs apf {rb:.3g} s)", verdict
    for prefix, av in (("threshold_violated_without", False), ("threshold_violated_with", True)):
        if key.startswith(prefix):
            run = _run_for(runs, av)
            claims = mission.reference.claims if mission is not None and mission.reference else {}
            thr = _num(claims.get("safety_distance_threshold_m")) or (
                run.get("warning_radius_m") if run else None
            )
            if run is None or thr is None or run.get("min_separation_m") is None:
                return "—", "no matching run"
            ours = run["min_separation_m"] < thr
            txt = f"{_fmt(ours)} (min {run['min_separation_m']:.3g} m vs {thr:g} m)"
            return txt, "agrees" if ours == bool(claim) else "differs"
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
        txt = f"{_fmt(ours)} (final error {fin:.3g} m, tolerance {tol:g} m)"
        return txt, "agrees" if ours == bool(claim) else "differs"
    if key == "formation_accuracy":
        st, fin = first.get("formation_error_steady_m"), first.get("formation_error_final_m")
        return f"steady {_fmt(st)} m, final {_fmt(fin)} m (RMS)", "reported"
    if key == "reaches_target":
        ours = first.get("reaches_target")
        return _fmt(ours), "—" if ours is None else ("agrees" if ours == bool(claim) else "differs")
    if key in first:
        return _judge(key, claim, first)
    return "—", "not measured"


def _recovery(m: dict) -> float | None:
    """Recovery time after a detour (mean excursion), else after the last formation change."""
    if m.get("mean_excursion_recovery_s") is not None:
        return m["mean_excursion_recovery_s"]
    return m.get("recovery_time_s")


def _judge(metric: str, claim: Any, run: dict) -> tuple[str, str]:
    ours = run.get(metric)
    if ours is None:
        return "—", "not reached" if metric == "first_collision_time_s" else "—"
    c = _num(claim)
    if metric in ("min_separation_m",) and c == 0.0:
        rc = run.get("collision_radius_m", 0.0)
        return f"{ours:.3g} m", (
            f"agrees (collision: < {rc:g} m)" if ours < rc else "differs (no collision)"
        )
    if metric == "collisions" and c is not None:
        return str(ours), "agrees" if (ours > 0) == (c > 0) else "differs"
    if isinstance(ours, dict):
        return ", ".join(f"{k}: {_fmt(v)}" for k, v in ours.items()), "see text"
    if c is None or not isinstance(ours, (int, float)):
        return _fmt(ours), "see text"
    return _fmt(ours), _rel_verdict(float(ours), c)


# --------------------------------------------------------------------------- running


def _header_comment(path: Path) -> str:
    """The mission file's leading comment block: the law engineer's setup and assumptions."""
    lines = []
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            lines.append(line[1:].strip() if line.startswith("# ") or line == "#" else line[1:])
        elif lines:
            break
        elif line.strip():
            break
    return "\n".join(lines).strip()


def _target_distance(res) -> float | None:
    """Distance of the fleet's centre at the end from the route's last waypoint."""
    from companion.mission.schema import neu_to_ned

    wps = res.mission.route.waypoints
    if not wps:
        return None
    return float(np.linalg.norm(res.positions[-1].mean(axis=0) - neu_to_ned(wps[-1].pos)[0]))


def _reaches_target(res) -> bool | None:
    wps = res.mission.route.waypoints
    goals = [v.goal for v in res.mission.vehicles if v.goal is not None]
    from companion.mission.schema import neu_to_ned

    final = res.positions[-1]
    if goals:
        g = neu_to_ned([v.goal for v in res.mission.vehicles if v.goal is not None])
        rows = [k for k, v in enumerate(res.mission.vehicles) if v.goal is not None]
        radius = res.metrics.get("arrival_radius_m") or 2.0
        return bool(np.all(np.linalg.norm(final[rows] - g, axis=1) <= radius))
    if wps:
        target = neu_to_ned(wps[-1].pos)[0]
        centre = final.mean(axis=0)
        tol = max(wps[-1].acceptance_radius, res.metrics.get("formation_tolerance_m") or 0.5)
        return bool(np.linalg.norm(centre - target) <= 2 * tol)
    return None


def _narrowest_shape(res) -> dict[str, Any] | None:
    """The formation at its narrowest (min lateral extent across the mean track), measured
    from positions only: is it in line astern there (a canyon passage), or abreast?"""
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


def run_experiment(
    exp: Experiment, missions_dir: Path, img_dir: Path, duration: float | None, plots: bool
) -> dict[str, Any]:
    """Every run of one experiment: metrics, figures, errors. Never raises."""
    from companion.mission.loader import MissionError, load_mission

    from .cli import json_ready
    from .engine import simulate

    path = missions_dir / f"{exp.mission}.yaml"
    entry: dict[str, Any] = {"experiment": exp, "path": path, "runs": {}, "errors": []}
    if not path.exists():
        entry["status"] = "not yet available"
        return entry
    try:
        mission = load_mission(path)
    except MissionError as exc:
        entry["status"] = "mission file rejected"
        entry["errors"] = list(exc.problems)
        return entry
    entry["mission"] = mission
    entry["assumptions"] = _header_comment(path)
    results = []
    for run in exp.runs:
        t0 = time.perf_counter()
        try:
            res = simulate(
                mission,
                law=run.law,
                avoidance=run.avoidance,
                duration=duration,
                safety_filter=False,
            )
        except MissionError as exc:
            entry["errors"].append(f"{run.label}: rejected: " + "; ".join(exc.problems))
            continue
        except Exception as exc:  # noqa: BLE001 - the report must list a broken law, not die
            tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
            entry["errors"].append(f"{run.label}: the run failed: {tb}")
            continue
        res.source = (
            str(path.relative_to(missions_dir.parent))
            if path.is_relative_to(missions_dir.parent)
            else str(path)
        )
        summary = json_ready(res.summary())
        summary["reaches_target"] = _reaches_target(res)
        summary["narrowest_shape"] = _narrowest_shape(res)
        summary["final_target_distance_m"] = _target_distance(res)
        summary["run_label"] = run.label
        plan = getattr(res.law_object, "plan_result", None)
        if plan is not None and hasattr(plan, "summary"):
            try:
                summary["plan"] = plan.summary()
            except Exception:  # noqa: BLE001
                pass
        if plots:
            from .plot import plot_result

            img = img_dir / f"{exp.mission}_{run.slug}.png"
            plot_result(res, img, title=f"{exp.title} — {run.label}")
            summary["plot"] = img.name
        summary["report_wall_s"] = round(time.perf_counter() - t0, 2)
        entry["runs"][run.slug] = summary
        results.append((run.label, res))
    if plots and len(results) >= 2:
        from .plot import plot_compare

        img = img_dir / f"{exp.mission}_compare.png"
        plot_compare(results, img, exp.title)
        entry["compare_plot"] = img.name
    entry["status"] = (
        "ran"
        if entry["runs"] and not entry["errors"]
        else ("partly ran" if entry["runs"] else "failed")
    )
    return entry


# --------------------------------------------------------------------------- writing

METRIC_ROWS = [
    ("min separation (m)", "min_separation_m"),
    ("  at time (s)", "min_separation_time_s"),
    ("  pair", "min_separation_pair"),
    ("first collision (s)", "first_collision_time_s"),
    ("collisions (pair-events)", "collisions"),
    ("warning-zone intrusions", "warning_intrusions"),
    ("min obstacle clearance (m)", "min_obstacle_clearance_m"),
    ("obstacle / geofence violations", "_violations"),
    ("formation error RMS (m)", "formation_error_rms_m"),
    ("formation error steady (m)", "formation_error_steady_m"),
    ("convergence time (s)", "convergence_time_s"),
    ("recovery after formation change (s)", "recovery_time_s"),
    ("mean detour recovery (s)", "mean_excursion_recovery_s"),
    ("total path length (m)", "total_path_length_m"),
    ("flight time (s)", "flight_time_s"),
    ("arrival-time spread (s)", "arrival_time_spread_s"),
    ("energy proxy ∫\\|a\\|² dt", "total_energy_proxy"),
    ("simulated duration (s)", "duration_s"),
    ("speed (× real time)", "realtime_factor"),
]


FORMATION_KEYS = {
    "formation_error_rms_m",
    "formation_error_steady_m",
    "convergence_time_s",
    "recovery_time_s",
    "mean_excursion_recovery_s",
}


def _cell(m: dict, key: str) -> str:
    if m.get("plan") and key in FORMATION_KEYS:
        return "n/a (planner)"  # vehicles fly their own planned paths, not formation slots
    if key == "_violations":
        return f"{m.get('obstacle_violations', 0)} / {m.get('geofence_violations', 0)}"
    return _fmt(m.get(key))


def _node(x: Any) -> str:
    """A planner node: an int, or a tuple like ('start', ' of vehicle 1')."""
    if isinstance(x, (list, tuple)):
        return "".join(str(v) for v in x).split(" of ")[0]
    return str(x)


def _git_rev() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _headline(entry: dict) -> tuple[str, str, str]:
    """(paper's first outcome claim, ours, verdict) for the summary table."""
    m = entry.get("mission")
    if m is None or m.reference is None or not entry["runs"]:
        return "—", "—", entry["status"]
    for key, claim in m.reference.claims.items():
        if key in SETUP_KEYS:
            continue
        ours, verdict = compare_claim(key, claim, entry["runs"], m)
        return f"{key} = {_fmt(claim)}", ours, verdict
    return "—", "—", "no claims in the mission"


def write_report(entries: list[dict], out: Path, img_dir: Path, law_docs: Path) -> None:
    lines: list[str] = []
    w = lines.append
    w("# Reproducing the papers' experiments")
    w("")
    w(
        "Generated by `make reproduce` (`python -m companion.sim.reproduce`) — edit "
        "`companion/sim/reproduce.py`, not this file. "
        f"Commit `{_git_rev()}`, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"Python {platform.python_version()} on a shared 2-core machine (speeds are indicative)."
    )
    w("")
    w(
        "Every experiment is a mission file in `missions/` flown by the deterministic lockstep "
        "simulator (`companion simulate`, the same dynamics code as the live mock) with the "
        "seed in the file. Metric definitions are in `companion/sim/metrics.py`; the same "
        "functions score live flights. We compare *qualitative* claims (collision or not, which "
        "variant is better) and show our numbers beside the paper's; the papers' exact values "
        "depend on setups they do not fully give, so a different number is expected and explained "
        "rather than tuned away."
    )
    w("")
    w(
        "Re-run one experiment: `companion simulate missions/vvf_overlap.yaml [--no-avoidance] "
        "[--plot out.png] [--json out.json]`, or several laws on one mission: "
        "`companion simulate missions/iapf_target.yaml --compare iapf,apf`. Re-generate this page: "
        "`make reproduce` (about 5 minutes here; `--only STEM ...` for a subset)."
    )
    w("")
    w("## Summary")
    w("")
    w("| experiment | mission | status | paper (first claim) | ours | verdict |")
    w("|---|---|---|---|---|---|")
    for e in entries:
        exp = e["experiment"]
        claim, ours, verdict = _headline(e)
        w(
            f"| {exp.title} | `missions/{exp.mission}.yaml` | {e['status']} | {claim} | "
            f"{ours} | {verdict} |"
        )
    w("")
    w("## Simulator conventions that matter for every experiment")
    w("")
    w(
        "- Vehicles start where the mission puts them, airborne, with `start_speed` along "
        "`start_heading`; no take-off phase is simulated (the papers start airborne)."
    )
    w(
        "- Control runs at the mission's `guidance.rate_hz`; the dynamics (`sitl_mock/dynamics.py`: "
        "first-order multicopter velocity loop with PX4-like limits, or the point-mass fixed-wing of "
        "virtual-guidance-route.txt) sub-step at ≤ 0.05 s (multicopter) or ≤ 0.2 s and a fifth of "
        "the loop time constants (fixed-wing). Commands pass a limiter (safety speed "
        "caps, soft geofence/altitude clip) like PX4 would apply."
    )
    w(
        "- Separation is the 3-D distance between vehicle centres, sampled every control tick; a "
        "*collision* is a pair going below `safety.collision_radius` (one event per entry), a "
        "*warning intrusion* the same for `safety.warning_radius`. The papers model point masses: "
        'their "distance reaches 0" is our separation falling below the collision radius.'
    )
    w(
        "- Formation error is |position − slot| for every vehicle except the leader and stalled "
        "drones; laws that fly their own reference (IAPF's virtual leader, VGR's morphing slots) "
        "report their slots and those are used. Steady state = mean RMS error over the last 20 % "
        "of the run. Convergence/recovery = time until every vehicle stays within the tolerance "
        "(max(0.5 m, 5 % of the closest slot spacing)); a detour's recovery = time from leaving "
        "the tolerance to re-entering it."
    )
    w("")
    for e in entries:
        exp = e["experiment"]
        w(f"## {exp.title}")
        w("")
        doc = law_docs / f"{exp.law}.md"
        doc_link = (
            f"[docs/guidance/{exp.law}.md](guidance/{exp.law}.md)"
            if doc.exists()
            else f"`docs/guidance/{exp.law}.md` (not written yet)"
        )
        w(f"- Paper: `shared/papers/{exp.paper}`")
        w(f"- Mission: `missions/{exp.mission}.yaml` · law notes: {doc_link}")
        w(f"- Status: **{e['status']}**")
        w("")
        if e["status"] == "not yet available":
            w(f"`missions/{exp.mission}.yaml` is not in the tree yet; nothing was run.")
            w("")
            continue
        for err in e["errors"]:
            w(f"- ⚠ {err}")
        if e["errors"]:
            w("")
        m = e.get("mission")
        if m is None:
            continue
        if m.reference is not None and m.reference.experiment:
            w(f"Paper's experiment: {m.reference.experiment}")
            w("")
        if e.get("assumptions"):
            w("**Setup and assumptions** (from the mission file):")
            w("")
            for line in e["assumptions"].splitlines():
                w(f"> {line}" if line else ">")
            w("")
        if m.reference is not None and m.reference.claims and e["runs"]:
            w("**The paper's numbers beside ours**")
            w("")
            w("| claim | paper | ours | verdict |")
            w("|---|---|---|---|")
            for key, claim in m.reference.claims.items():
                ours, verdict = compare_claim(key, claim, e["runs"], m)
                w(f"| `{key}` | {_fmt(claim)} | {ours} | {verdict} |")
            w("")
        if e["runs"]:
            w("**Our runs**")
            w("")
            labels = [
                r["run_label"] + ("" if f"({r['law']})" in r["run_label"] else f" ({r['law']})")
                for r in e["runs"].values()
            ]
            w("| metric | " + " | ".join(labels) + " |")
            w("|---|" + "---|" * len(labels))
            for label, key in METRIC_ROWS:
                w(f"| {label} | " + " | ".join(_cell(r, key) for r in e["runs"].values()) + " |")
            w("")
            for r in e["runs"].values():
                if r.get("plan"):
                    w(f"Planner's choice ({r['run_label']}):")
                    w("")
                    w(
                        "| vehicle | path nodes | length (km) | speed (m/s) | T_a (s) | candidates (km) |"
                    )
                    w("|---|---|---|---|---|---|")
                for p in r.get("plan") or []:
                    nodes = " → ".join(_node(x) for x in p.get("nodes", []))
                    w(
                        f"| {p.get('id')} | {nodes} | {_fmt(p.get('length_km'), 4)} | "
                        f"{_fmt(p.get('speed_mps'), 4)} | {_fmt(p.get('arrival_s'), 5)} | "
                        f"{_fmt(p.get('candidate_lengths_km'), 4)} |"
                    )
                if r.get("plan"):
                    w("")
            if e.get("compare_plot"):
                rel = Path(img_dir.name) / e["compare_plot"]
                w(f"![{exp.title} — runs compared]({rel.as_posix()})")
                w("")
            for r in e["runs"].values():
                if r.get("plot"):
                    rel = Path(img_dir.name) / r["plot"]
                    w(f"![{exp.title} — {r['run_label']}]({rel.as_posix()})")
                    w("")
        note = render_note(exp.mission, e["runs"])
        w("**Where we differ and why**")
        w("")
        w(
            note
            if note
            else "_No commentary written yet; see the verdicts above and the law notes._"
        )
        w("")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines).rstrip() + "\n")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m companion.sim.reproduce", description=__doc__)
    p.add_argument("--missions-dir", type=Path, default=ROOT / "missions")
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "reproduction.md")
    p.add_argument("--img-dir", type=Path, default=None, help="default: <out dir>/img")
    p.add_argument("--only", nargs="*", help="mission stems to run (default: all)")
    p.add_argument("--duration", type=float, help="cap every run (quick checks)")
    p.add_argument("--no-plots", action="store_true")
    args = p.parse_args(argv)
    img_dir = args.img_dir or args.out.parent / "img"
    chosen = [e for e in EXPERIMENTS if not args.only or e.mission in args.only]
    if args.only:
        unknown = sorted(set(args.only) - {e.mission for e in EXPERIMENTS})
        if unknown:
            print(f"unknown experiment(s): {', '.join(unknown)}", file=sys.stderr)
            return 2
    entries = []
    for exp in chosen:
        t0 = time.perf_counter()
        print(f"{exp.mission}: ", end="", flush=True)
        e = run_experiment(exp, args.missions_dir, img_dir, args.duration, not args.no_plots)
        print(f"{e['status']} ({time.perf_counter() - t0:.1f} s)", flush=True)
        for err in e["errors"]:
            print(f"  {err}", flush=True)
        entries.append(e)
    write_report(entries, args.out, img_dir, ROOT / "docs" / "guidance")
    doc = {
        e["experiment"].mission: {"status": e["status"], "errors": e["errors"], "runs": e["runs"]}
        for e in entries
    }
    json_path = args.out.with_suffix(".json")
    json_path.write_text(json.dumps(doc, indent=1, default=str) + "\n")
    print(f"wrote {args.out}, {json_path} and figures in {img_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
