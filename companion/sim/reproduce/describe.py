"""What a run changed, in words built from its overrides and the registry's defaults."""

from __future__ import annotations

from typing import Any

from .fmt import fmt
from .runner import effective_param


def _show(v: Any) -> str:
    return "none" if v is None else (fmt(v) if isinstance(v, (int, float)) else str(v))


def describe(run: dict, mission, stem: str) -> str:
    """e.g. "`follower_traction: printed` (default `proportional`)"; "" for a default run."""
    ov = run.get("overrides") or {}
    law = run.get("law") or mission.guidance.law
    parts = []
    for key, value in (ov.get("params") or {}).items():
        default = effective_param(mission, law, key)
        where = "mission" if key in mission.guidance.params else "default"
        parts.append(f"`{key}: {_show(value)}` ({where} `{_show(default)}`)")
    for airframe, over in (ov.get("dynamics") or {}).items():
        from companion.core.dynamics import make_model

        model = make_model(airframe, **mission.dynamics.get(airframe, {}))
        was = ", ".join(f"{k} {_show(getattr(model, k, None))}" for k in over)
        now = ", ".join(f"`{k}: {_show(v)}`" for k, v in over.items())
        parts.append(f"{airframe} dynamics {now} (mission {was})")
    if ov.get("rate_hz"):
        parts.append(
            f"`guidance.rate_hz: {_show(ov['rate_hz'])}` (mission {mission.guidance.rate_hz:g})"
        )
    src = run.get("source")
    if src and src != f"missions/{stem}.yaml":
        parts.append(f"mission `{src}`")
    return ", ".join(parts)
