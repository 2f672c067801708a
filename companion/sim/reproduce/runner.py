"""Fly an experiment's runs (judged, beside, sweep) and collect their metrics and figures.

Never raises: a run that errors is listed in the entry's ``errors`` and makes ``main`` exit
non-zero; a claim the run does not reproduce is a verdict, not an error. Identical runs
(same mission, law, effective parameters, dynamics and rate) are flown once.
"""

from __future__ import annotations

import json
import time
import traceback
import typing
from pathlib import Path
from typing import Any

from .experiments import OTHER, Experiment, Run
from .measures import measure


def law_params_class(name: str):
    from companion.guidance import law_class

    return law_class(name).Params


def effective_param(mission, law: str, key: str) -> Any:
    """The value a run of ``law`` on ``mission`` gets for ``key`` without overrides."""
    if law == mission.guidance.law and key in mission.guidance.params:
        return mission.guidance.params[key]
    f = law_params_class(law).model_fields.get(key)
    return None if f is None else f.default


def resolve_params(mission, law: str, params: dict[str, Any]) -> dict[str, Any]:
    """Overrides with ``OTHER`` replaced by the other option of that Literal field, and those
    equal to what the run would get anyway dropped (so equal runs share one flight)."""
    out = {}
    for key, value in params.items():
        current = effective_param(mission, law, key)
        if value == OTHER:
            f = law_params_class(law).model_fields.get(key)
            options = [o for o in typing.get_args(f.annotation) if o != current] if f else []
            if not options:
                raise ValueError(f"{law}.{key}: no other form than {current!r}")
            value = options[0]
        if value != current or key not in law_params_class(law).model_fields:
            out[key] = value
    return out


class Flights:
    """Loads missions once, flies runs once, records what it read (for the inputs hash)."""

    def __init__(
        self,
        missions_dir: Path,
        img_dir: Path,
        duration: float | None,
        plots: bool,
        progress: bool = False,
    ):
        self.missions_dir, self.img_dir = missions_dir, img_dir
        self.duration, self.plots, self.progress = duration, plots, progress
        self.missions: dict[str, Any] = {}
        self.cache: dict[str, tuple[dict, Any]] = {}
        self.files: set[Path] = set()

    def mission(self, stem: str):
        """The loaded mission (raises MissionError / FileNotFoundError)."""
        from companion.mission.loader import load_mission

        if stem not in self.missions:
            path = self.missions_dir / f"{stem}.yaml"
            if not path.exists():
                raise FileNotFoundError(f"missions/{stem}.yaml is not in the tree")
            self.files.add(path)
            self.missions[stem] = load_mission(path)
        return self.missions[stem]

    def fly(self, run: Run, stem: str, filtered: bool = False) -> tuple[dict, Any]:
        """(summary, SimResult or None when cached) for one run; raises on failure.
        ``filtered``: the same run with the safety filter under the law (shown beside it)."""
        from .. import cli
        from ..engine import simulate

        base = self.mission(run.mission or stem)
        law = run.law or base.guidance.law
        params = resolve_params(base, law, run.params)
        key = json.dumps(
            [run.mission or stem, law, run.avoidance, params, run.dynamics, run.rate_hz, filtered],
            sort_keys=True,
            default=str,
        )
        if key in self.cache:
            return self.cache[key][0], None
        m = base
        if run.dynamics:
            dyn = {k: {**base.dynamics.get(k, {}), **v} for k, v in run.dynamics.items()}
            m = m.model_copy(update={"dynamics": {**base.dynamics, **dyn}})
        if run.rate_hz:
            m = m.model_copy(
                update={"guidance": m.guidance.model_copy(update={"rate_hz": run.rate_hz})}
            )
        t0 = time.perf_counter()
        res = simulate(  # judged: the paper's law as it flies, no safety filter under it
            m,
            law=run.law,
            params=params or None,
            avoidance=run.avoidance,
            duration=self.duration,
            safety_filter=filtered,
        )
        res.source = f"missions/{run.mission or stem}.yaml"
        summary = cli.json_ready(res.summary())
        summary.update(measure(res))
        summary["run_label"] = run.label
        summary["overrides"] = {"params": params, "dynamics": run.dynamics, "rate_hz": run.rate_hz}
        plan = getattr(res.law_object, "plan_result", None)
        if plan is not None and hasattr(plan, "summary"):
            summary["plan"] = plan.summary()
        summary["report_wall_s"] = round(time.perf_counter() - t0, 2)
        if self.progress:
            print(f"  {run.label}: {summary['report_wall_s']:.1f} s", flush=True)
        self.cache[key] = (summary, res)
        return summary, res


def _attempt(
    flights: Flights, run: Run, exp: Experiment, errors: list[str], filtered: bool = False
):
    from companion.mission.loader import MissionError

    try:
        return flights.fly(run, exp.mission, filtered)
    except MissionError as exc:
        errors.append(f"{run.label}: rejected: " + "; ".join(exc.problems))
    except Exception as exc:  # noqa: BLE001 - the report must list a broken run, not die
        tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
        errors.append(f"{run.label}: the run failed: {tb}")
    return None, None


def _sweep(flights: Flights, exp: Experiment, errors: list[str]) -> list[dict]:
    from .claims import recovery, reduction

    sw, rows = exp.sweep, []
    assert sw is not None
    for stem, label in sw.missions:
        ours, _ = _attempt(flights, Run(f"{label}: own law", "own", mission=stem), exp, errors)
        for value in sw.values:
            run = Run(
                f"{label}: {sw.baseline} {sw.param} {value:g}",
                "base",
                sw.baseline,
                params={sw.param: value},
                mission=stem,
            )
            base, _ = _attempt(flights, run, exp, errors)
            if ours is None or base is None:
                continue
            rows.append({
                "mission": stem, "label": label, "param": sw.param, "value": value,
                "ours_rms_m": ours.get("formation_error_rms_m"),
                "base_rms_m": base.get("formation_error_rms_m"),
                "reduction": reduction(ours, base),
                "ours_recovery_s": recovery(ours), "base_recovery_s": recovery(base),
                "ours_reaches_target": ours.get("reaches_target"),
                "base_reaches_target": base.get("reaches_target"),
            })  # fmt: skip
    return rows


def run_experiment(exp: Experiment, flights: Flights) -> dict[str, Any]:
    """Every run of one experiment: metrics, figures, errors."""
    from companion.mission.loader import MissionError

    entry: dict[str, Any] = {"experiment": exp, "runs": {}, "beside": {}, "errors": []}
    try:
        entry["mission"] = flights.mission(exp.mission)
    except FileNotFoundError:
        entry["status"] = "not yet available"
        return entry
    except MissionError as exc:
        entry["status"] = "mission file rejected"
        entry["errors"] = list(exc.problems)
        return entry
    entry["assumptions"] = header_comment(flights.missions_dir / f"{exp.mission}.yaml")
    results = []
    for run in exp.runs:
        summary, res = _attempt(flights, run, exp, entry["errors"])
        if summary is None:
            continue
        if flights.plots and res is not None:
            from ..plot import plot_result

            img = flights.img_dir / f"{exp.mission}_{run.slug}.png"
            plot_result(res, img, title=f"{exp.title} — {run.label}")
            summary = {**summary, "plot": img.name}
        entry["runs"][run.slug] = summary
        results.append((run.label, res))
    for run in exp.beside:
        summary, _ = _attempt(flights, run, exp, entry["errors"])
        if summary is not None:
            entry["beside"][run.slug] = {**summary, "run_label": run.label}
    entry["filtered"] = {}
    if any(v.airframe == "multicopter" for v in entry["mission"].vehicles):
        for run in exp.runs:  # each judged run again with the filter under it, never judged
            summary, _ = _attempt(flights, run, exp, entry["errors"], filtered=True)
            if summary is not None:
                entry["filtered"][run.slug] = {**summary, "run_label": run.label}
    if exp.sweep is not None:
        entry["sweep"] = _sweep(flights, exp, entry["errors"])
    if flights.plots and len(results) >= 2 and all(r is not None for _, r in results):
        from ..plot import plot_compare

        img = flights.img_dir / f"{exp.mission}_compare.png"
        plot_compare(results, img, exp.title)
        entry["compare_plot"] = img.name
    ran = bool(entry["runs"]) and len(entry["runs"]) == len(exp.runs)
    entry["status"] = (
        "ran" if ran and not entry["errors"] else ("partly ran" if entry["runs"] else "failed")
    )
    return entry


def header_comment(path: Path) -> str:
    """The mission file's leading comment block: the law engineer's setup and assumptions."""
    lines = []
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            lines.append(line[1:].strip() if line.startswith("# ") or line == "#" else line[1:])
        else:
            break
    return "\n".join(lines).strip()
