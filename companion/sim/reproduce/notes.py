"""The commentary under each experiment, filled from the runs so no sentence can go stale.

A template (``Experiment.note``) may use ``{slug[metric]}`` for any run (judged or beside),
``{c[claim]}`` the paper's value, ``{v[claim]}`` our verdict and ``{x[name]}`` the phrases
below. Each phrase is built from what the runs contain (a collision, a plan, a second law, an
ablation), never from the mission's file name; causes are stated only as measured shifts.
"""

from __future__ import annotations

from typing import Any

from ..metrics import STEADY_FRACTION
from .claims import compare_claim, recovery, reduction
from .describe import describe
from .fmt import fmt, num


def outcome(r: dict) -> str:
    """ "a collision at 156 s (closest 3.4e-05 m)" or "no collision (closest 69.3 m at 147 s)"."""
    ms, t = r.get("min_separation_m"), r.get("min_separation_time_s")
    if ms is None:
        return "no separation measured"
    if r.get("collisions"):
        return f"a collision at {r['first_collision_time_s']:.1f} s, closest {fmt(ms)} m"
    return f"no collision, closest {fmt(ms, 4)} m at {fmt(t, 4)} s"


def _target(claim: Any, mission) -> tuple[float | None, str, str]:
    """The paper's value for an ablation: (value, words, op); op "<"/">" for a bound from the
    law params (e.g. "> d_min"), "=" for a number."""
    if isinstance(claim, str) and claim.strip()[:1] in "<>":
        op, name = claim.strip()[0], claim.strip()[1:].strip()
        val = num(mission.guidance.params.get(name))
        return val, f"the paper's bound {op} {name} = {fmt(val)}", op
    return num(claim), f"paper: {fmt(num(claim))}", "="


def _miss(v: float, target: float, op: str) -> float:
    """How far ``v`` is from meeting the paper (0: it does, for a bound)."""
    if op == ">":
        return max(0.0, target - v)
    if op == "<":
        return max(0.0, v - target)
    return abs(v - target)


def ablation(ab, runs: dict[str, dict], claims: dict, mission, stem: str) -> str:
    base = runs.get(ab.base) or {}
    b = num(base.get(ab.metric))
    target, tdesc, op = _target(claims.get(ab.claim), mission)
    if b is None or target is None:
        return ""
    parts, best, meets = [f"default {fmt(b, 4)}"], None, []
    for slug in ab.variants:
        r = runs.get(slug) or {}
        what = describe(r, mission, stem) or slug
        val = num(r.get(ab.metric))
        if val is None:
            parts.append(f"{what}: not reached")
            continue
        parts.append(f"{what}: {fmt(val, 4)} ({val - b:+.3g})")
        gain = _miss(b, target, op) - _miss(val, target, op)
        if gain > 0 and (best is None or gain > best[0]):
            best = (gain, what)
        if op != "=" and _miss(val, target, op) == 0:
            meets.append(what)
    verdict = (
        f"The largest move toward it comes from {best[1]}."
        if best
        else "None of these changes moves it toward the paper's value."
    )
    if op != "=":
        verdict += f" Meets the bound: {', '.join(meets)}." if meets else " None meets the bound."
    return f"Ablation of `{ab.metric}`: {'; '.join(parts)}; {tdesc}. {verdict}"


def _shared_slot(mission, runs: dict[str, dict]) -> str:
    """Two followers commanded to one slot cannot both be in it while kept apart."""
    w = runs.get("with") or {}
    d = num(w.get("final_min_separation_m"))
    shared = any(
        c.offsets and len({tuple(o) for o in c.offsets.values()}) < len(c.offsets)
        for c in mission.formation.changes
    )
    if not shared or d is None:
        return ""
    return (
        f"With avoidance the two followers sharing one slot end {d:.0f} m apart, so at least one "
        f"stays ≥ {d / 2:.0f} m from it: the steady error "
        f"({fmt(w.get('formation_error_steady_m'))} m RMS) cannot go to zero."
    )


def _schedule(mission) -> str:
    times = [fmt(c.at_time) for c in mission.formation.changes if c.at_time is not None]
    return "formation changes at " + " s and ".join(times) + " s" if times else "no change"


def _turn(r: dict, claims: dict) -> str:
    t = r.get("turn")
    if not t:
        return "the leader makes no turn in this run."
    bound = claims.get("steady_state_error_max_m")
    return (
        f"the leader's course changes by {t['course_change_deg']:.0f}° between "
        f"{t['entry_s']:.0f} s and {t['exit_s']:.0f} s; the worst wingman's error peaks at "
        f"{fmt(t['entry_max_m'])} m at entry (first quarter), {fmt(t['mid_max_m'])} m mid-turn "
        f"and {fmt(t['exit_max_m'])} m at exit (the last quarter and as long again after the "
        f"roll-out); RMS over wingmen {fmt(t['entry_rms_m'])} / {fmt(t['mid_rms_m'])} / "
        f"{fmt(t['exit_rms_m'])} m; paper: < {fmt(num(bound))} m."
    )


def _planner(r: dict, own: dict | None) -> dict[str, str]:
    spread = r.get("arrival_time_spread_s")
    x = {
        "sync": f"synchronised ({spread:.0f} s spread)"
        if spread is not None and spread <= 30
        else f"not synchronised (spread {fmt(spread)} s)"
    }
    ranks = [
        f"vehicle {p['id']} flies its #{p.get('length_rank')} candidate"
        for p in r.get("plan") or []
    ]
    x["paths"] = ("By length, " + " and ".join(ranks) + ".") if ranks else ""
    radii = r.get("turn_radii_m")
    x["radii"] = (
        f"The arcs flown have radii {min(radii):,.0f}–{max(radii):,.0f} m (the mission leaves "
        "`turn_radius` unset, so the arcs follow R_min and each assigned speed), not the "
        "paper's turn radius: that input is flagged."
        if radii
        else ""
    )
    x["own_ta"] = ""
    if own and own.get("plan"):
        p0 = own["plan"][0]
        win = p0.get("window_s") or []
        left = min(a for a, _ in win) if win else None
        speeds = ", ".join(f"{p['speed_mps']:.4g}" for p in own["plan"])
        x["own_ta"] = (
            f"Without the imposed T_a the planner picks its own: T_a = {p0['arrival_s']:.0f} s "
            f"(window S from {fmt(left)} s), speeds {speeds} m/s, arrivals spread "
            f"{fmt(own.get('arrival_time_spread_s'))} s, {outcome(own)}."
        )
    return x


def _comparison(runs: dict[str, dict], mission, sweep: list[dict]) -> dict[str, str]:
    own = mission.guidance.law
    a = next((r for r in runs.values() if r.get("law") == own), {})
    b = next((r for r in runs.values() if r.get("law") != own), {})
    red = reduction(a, b)
    x = {"reduction": "not measurable" if red is None else f"{abs(red):.0%} "
         f"{'lower' if red > 0 else 'higher'}"}  # fmt: skip
    if sweep:
        worse = [s for s in sweep if s["reduction"] is not None and s["reduction"] <= 0]
        reds = [s["reduction"] for s in sweep if s["reduction"] is not None]
        cases = "; ".join(
            f"{s['param']} {s['value']:g} {s['label']} (error {-s['reduction']:.0%} higher)"
            for s in worse
        )
        x["sweep"] = (
            f"Over the sweep below ({len(reds)} baselines) the reduction ranges from "
            f"{min(reds):.0%} to {max(reds):.0%}; "
            + (f"the improved law is **worse** for: {cases}." if worse else "it is never worse.")
            if reds
            else "The sweep produced no comparison."
        )
        ratios = [
            (s, s["ours_recovery_s"] / s["base_recovery_s"])
            for s in sweep
            if s["ours_recovery_s"] is not None and s["base_recovery_s"]
        ]
        if ratios:
            lo, hi = min(r for _, r in ratios), max(r for _, r in ratios)
            x["sweep"] += (
                f" Where both recover ({len(ratios)} of {len(sweep)} cells, "
                f"{', '.join(sorted({s['label'] for s, _ in ratios}))}) the recovery-time ratio "
                f"is {lo:.2f} to {hi:.2f} (paper: halved)."
            )
    else:
        x["sweep"] = ""
    ra, rb = recovery(a), recovery(b)
    if ra is not None and rb is None and b.get("excursions"):
        x["recovery"] = (
            f"Recovery: {own} comes back within the {fmt(a.get('formation_tolerance_m'))} m "
            f"tolerance after its detours (mean {ra:.0f} s); {b.get('law')} does not come back "
            f"({fmt(b.get('formation_error_steady_m'))} m steady error), so a ratio cannot be "
            "formed."
        )
    elif ra is not None and rb is not None:
        x["recovery"] = f"Mean recovery after a detour: {ra:.0f} s vs {rb:.0f} s ({ra / rb:.2f})."
    else:
        x["recovery"] = "Recovery times could not be measured for both runs (see the table)."
    end = []
    for r in (a, b):
        d, clr = r.get("final_target_distance_m"), r.get("final_obstacle_clearance_m")
        if d is not None:
            end.append(
                f"{r.get('law')}'s fleet ends {d:.2g} m from the target"
                + (f", its centre {clr:.2g} m from the nearest sphere's surface" if clr else "")
            )
    x["apf_end"] = ("; ".join(end) + ".") if end else ""
    t = a.get("target_reached_time_s")
    x["target"] = (
        f"The improved law's fleet centre is within the target's acceptance radius at {t:.1f} s."
        if t is not None
        else "Not reproduced: 'ultimately stabilizing at the target': the improved law's fleet "
        "centre never comes within the target's acceptance radius."
    )
    return x


def _forms(beside: dict[str, dict], runs: dict[str, dict], mission, stem: str) -> str:
    """A run of the law's other form beside the default's: which one reaches the target."""
    own = next((r for r in runs.values() if r.get("law") == mission.guidance.law), None)
    out = []
    for r in beside.values():
        if (
            not (r.get("overrides") or {}).get("params")
            or own is None
            or r.get("law") != own.get("law")
        ):
            continue
        if "target_reached_time_s" not in r or r.get("plan"):
            continue

        def says(m: dict) -> str:
            t = m.get("target_reached_time_s")
            got = (
                f"reaches the target at {t:.1f} s" if t is not None else "never reaches the target"
            )
            return (
                f"{got} (ends {fmt(m.get('final_target_distance_m'))} m from it), mean error "
                f"{fmt(m.get('formation_error_mean_m'))} m"
            )

        line = f"With {describe(r, mission, stem)} the fleet {says(r)}; with the default it {says(own)}."
        if own.get("target_reached_time_s") is None and r.get("target_reached_time_s") is not None:
            line += " ⚠ The other form does better than the default here."
        out.append(line)
    return " ".join(out)


def derived(exp, entry: dict[str, Any], missions: dict[str, Any]) -> dict[str, Any]:
    runs, beside, mission = entry["runs"], entry.get("beside", {}), entry["mission"]
    claims = mission.reference.claims if mission.reference else {}
    allruns = {**beside, **runs}
    first: dict[str, Any] = next(iter(runs.values()), {})
    x: dict[str, Any] = {"outcome": {k: outcome(r) for k, r in allruns.items()}}
    x["steady"] = f"{STEADY_FRACTION:.0%}"
    x["ablation"] = " ".join(
        ablation(a, allruns, claims, mission, exp.mission) for a in exp.ablations
    )
    x["shared_slot"] = _shared_slot(mission, runs)
    x["schedule"] = _schedule(mission)
    direct = next(
        (
            r.get("source")
            for r in beside.values()
            if r.get("source") != f"missions/{exp.mission}.yaml"
        ),
        None,
    )
    stem = direct.split("/")[-1].removesuffix(".yaml") if direct else None
    x["direct_schedule"] = _schedule(missions[stem]) if stem in missions else ""
    x["turn"] = _turn(first, claims)
    if first.get("plan"):
        x.update(_planner(first, beside.get("own_ta")))
    if len({r.get("law") for r in runs.values()}) > 1:
        x.update(_comparison(runs, mission, entry.get("sweep") or []))
    x["forms"] = _forms(beside, runs, mission, exp.mission)
    return x


def render_note(exp, entry: dict[str, Any], missions: dict[str, Any] | None = None) -> str | None:
    """The commentary for one experiment with its numbers filled in (None: none written)."""
    if not exp.note or "mission" not in entry:
        return None
    mission = entry["mission"]
    claims = mission.reference.claims if mission.reference else {}
    verdicts = {
        k: compare_claim(k, c, entry["runs"], mission, exp.chosen)[1] for k, c in claims.items()
    }
    allruns = {**entry.get("beside", {}), **entry["runs"]}
    try:
        x = derived(exp, entry, missions or {})
        return exp.note.format(**allruns, c=claims, v=verdicts, x=x)
    except (KeyError, TypeError, ValueError, IndexError, ZeroDivisionError, AttributeError):
        return (
            "_The commentary for this experiment refers to numbers this run did not produce "
            "(a run failed or a metric is missing); see the tables above._"
        )
