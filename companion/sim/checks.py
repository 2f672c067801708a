"""Pre-flight checks the simulator runs before anything moves.

Schema errors are caught by ``load_mission``; this adds what needs geometry or the law
registry: an unknown law or parameter, unknown dynamics overrides, and a vehicle that starts
(or has its goal) inside an obstacle. Every problem is reported at once as 'field: reason'.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from companion.core.dynamics import make_model
from companion.guidance import GuidanceError, law_class
from companion.mission.loader import MissionError
from companion.mission.problems import LineIndex, Loc, Problem, loc_to_field
from companion.mission.runtime import obstacles_ned
from companion.mission.schema import Cylinder, Mission, PolygonObstacle, Sphere, neu_to_ned

AIRFRAMES = ("multicopter", "fixed_wing")


def _obstacle_order(mission: Mission) -> list[int]:
    """Mission obstacle index for each column of ``Obstacles.nearest`` (spheres, cyls, prisms)."""
    order: list[int] = []
    for kind in (Sphere, Cylinder, PolygonObstacle):
        order += [k for k, o in enumerate(mission.obstacles) if isinstance(o, kind)]
    return order


def mission_problems(
    mission: Mission,
    law: str | None = None,
    params: dict[str, Any] | None = None,
    avoidance: bool | None = None,
) -> list[tuple[Loc, str]]:
    """Every problem as (field path, reason); empty when the run can start."""
    problems: list[tuple[Loc, str]] = []
    name = law or mission.guidance.law
    try:
        cls = law_class(name)
    except GuidanceError as exc:
        problems.append((("guidance", "law"), str(exc)))
        cls = None
    except ImportError as exc:
        problems.append((("guidance", "law"), f"law {name!r} cannot be loaded ({exc})"))
        cls = None
    if cls is not None:
        p = dict(mission.guidance.params) if law is None or law == mission.guidance.law else {}
        p.update(params or {})
        if avoidance is not None:
            p["avoidance"] = avoidance
        try:
            cls.parse_params(p)
        except GuidanceError as exc:
            problems.append((("guidance", "params"), str(exc)))
    for airframe, over in mission.dynamics.items():
        if airframe not in AIRFRAMES:
            problems.append(
                (("dynamics", airframe), f"unknown airframe; use one of {', '.join(AIRFRAMES)}")
            )
            continue
        try:
            model = make_model(airframe)
            known = {f.name for f in dataclasses.fields(model)}
            bad = sorted(set(over) - known)
            if bad:
                problems.append(
                    (
                        ("dynamics", airframe, bad[0]),
                        f"unknown parameter(s) {', '.join(bad)}; known: {', '.join(sorted(known))}",
                    )
                )
            else:
                make_model(airframe, **over)
        except (TypeError, ValueError) as exc:
            problems.append((("dynamics", airframe), str(exc)))
    obstacles = obstacles_ned(mission)
    if obstacles.count:
        order = _obstacle_order(mission)
        for what, pts, rows in (
            ("start", mission.start_ned(), range(len(mission.vehicles))),
            (
                "goal",
                neu_to_ned([v.goal for v in mission.vehicles if v.goal is not None])
                if any(v.goal is not None for v in mission.vehicles)
                else np.zeros((0, 3)),
                [k for k, v in enumerate(mission.vehicles) if v.goal is not None],
            ),
        ):
            if len(pts) == 0:
                continue
            dist, _, _ = obstacles.nearest(pts)
            for r, row in enumerate(rows):
                for col in np.flatnonzero(dist[r] < 0):
                    k = order[col]
                    problems.append(
                        (
                            ("vehicles", row, what),
                            f"vehicle {mission.vehicles[row].id} is inside obstacles[{k}] "
                            f"({mission.obstacles[k].type}) by {-dist[r, col]:.2f} m",
                        )
                    )
    return problems


def check_mission(
    mission: Mission,
    source: str | None = None,
    law: str | None = None,
    params: dict[str, Any] | None = None,
    avoidance: bool | None = None,
) -> None:
    """Raise ``MissionError`` listing every problem; return quietly if the run can start.

    With ``source`` a readable file, each problem carries its line like the loader's do.
    """
    found = mission_problems(mission, law, params, avoidance)
    if not found:
        return
    path = source or f"mission {mission.name!r}"
    lines = LineIndex(None)
    if source is not None:
        try:
            lines = LineIndex.from_text(Path(source).read_text())
        except (OSError, UnicodeDecodeError):
            pass
    details = [Problem(path, lines.line(loc), loc_to_field(loc), msg) for loc, msg in found]
    raise MissionError(path, [str(d) for d in details], details)
