"""Pre-flight checks the simulator runs before anything moves.

Schema errors are caught by ``load_mission``; this adds what needs geometry or the law
registry: an unknown law or parameter, unknown dynamics overrides, and a vehicle that starts
(or has its goal) inside an obstacle. Every problem is reported at once as 'field: reason'.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from companion.guidance import GuidanceError, law_class
from companion.mission.loader import MissionError
from companion.mission.runtime import obstacles_ned
from companion.mission.schema import Cylinder, Mission, PolygonObstacle, Sphere, neu_to_ned
from sitl_mock.dynamics import make_model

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
) -> list[str]:
    problems: list[str] = []
    name = law or mission.guidance.law
    try:
        cls = law_class(name)
    except GuidanceError as exc:
        problems.append(f"guidance.law: {exc}")
        cls = None
    except ImportError as exc:
        problems.append(f"guidance.law: law {name!r} cannot be loaded ({exc})")
        cls = None
    if cls is not None:
        p = dict(mission.guidance.params) if law is None or law == mission.guidance.law else {}
        p.update(params or {})
        if avoidance is not None:
            p["avoidance"] = avoidance
        try:
            cls.parse_params(p)
        except GuidanceError as exc:
            problems.append(f"guidance.params: {exc}")
    for airframe, over in mission.dynamics.items():
        if airframe not in AIRFRAMES:
            problems.append(
                f"dynamics.{airframe}: unknown airframe; use one of {', '.join(AIRFRAMES)}"
            )
            continue
        try:
            model = make_model(airframe)
            known = {f.name for f in dataclasses.fields(model)}
            bad = sorted(set(over) - known)
            if bad:
                problems.append(
                    f"dynamics.{airframe}: unknown parameter(s) {', '.join(bad)}; "
                    f"known: {', '.join(sorted(known))}"
                )
            else:
                make_model(airframe, **over)
        except (TypeError, ValueError) as exc:
            problems.append(f"dynamics.{airframe}: {exc}")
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
                        f"vehicles.{row}.{what}: vehicle {mission.vehicles[row].id} is inside "
                        f"obstacles.{k} ({mission.obstacles[k].type}, "
                        f"{-dist[r, col]:.2f} m deep)"
                    )
    return problems


def check_mission(
    mission: Mission,
    source: str | None = None,
    law: str | None = None,
    params: dict[str, Any] | None = None,
    avoidance: bool | None = None,
) -> None:
    """Raise ``MissionError`` listing every problem; return quietly if the run can start."""
    problems = mission_problems(mission, law, params, avoidance)
    if problems:
        raise MissionError(source or f"mission {mission.name!r}", problems)
