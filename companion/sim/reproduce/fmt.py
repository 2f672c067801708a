"""Number formatting and mission look-ups shared by the report's modules."""

from __future__ import annotations

import math
from typing import Any


def num(x: Any) -> float | None:
    """A finite float, or None (booleans are not numbers here)."""
    if isinstance(x, bool) or x is None:
        return None
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def fmt(x: Any, digits: int = 3) -> str:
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
        return " / ".join(fmt(v, digits) for v in x)
    return str(x)


def span(x: Any) -> str:
    """A value or a list shown as its range ("1,210–1,340")."""
    if isinstance(x, (list, tuple)) and x and all(num(v) is not None for v in x):
        lo, hi = min(x), max(x)
        return fmt(float(lo)) if math.isclose(lo, hi) else f"{fmt(float(lo))}–{fmt(float(hi))}"
    return fmt(x)


def mission_value(mission, path: str) -> Any:
    """``formation.changes.0.at_time`` -> that value of the mission (None if absent)."""
    cur: Any = mission.model_dump()
    for part in path.split("."):
        if isinstance(cur, dict):
            cur = cur.get(part, cur.get(int(part)) if part.isdigit() else None)
        elif isinstance(cur, list) and part.isdigit() and int(part) < len(cur):
            cur = cur[int(part)]
        else:
            return None
    return cur
