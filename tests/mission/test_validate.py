"""Flight checks beyond the corpus: warnings, robustness on arbitrary missions, geometry."""

from __future__ import annotations

import textwrap

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from companion.mission.items import mission_items
from companion.mission.loader import load_mission_text
from companion.mission.problems import LineIndex
from companion.mission.schema import Mission
from companion.mission.slots import slot_plan
from companion.mission.validate import check, validate_mission

LEG = textwrap.dedent(
    """\
    name: leg
    vehicles:
      - {id: 1, role: leader, start: [0, 0, 0]}
    formation: {leader: 1}
    route:
      waypoints:
        - pos: [20, 0, 10]
        - pos: [40, 40, 10]
    geofence:
      inclusion:
        - polygon: [[-10, -10], [50, -10], [50, 50], [30, 50], [30, 10], [-10, 10]]
    """
)


def problems_of(text: str):
    m = load_mission_text(text, "m.yaml")
    return check(m, "m.yaml", LineIndex.from_text(text))


def test_leg_leaving_a_concave_fence_is_a_warning() -> None:
    probs = problems_of(LEG)
    assert [p.severity for p in probs] == ["warning"]
    assert probs[0].field == "route.waypoints[1].pos" and probs[0].line == 8
    assert "leg from waypoint 0 to waypoint 1 leaves the geofence" in probs[0].message
    # the same route inside a convex fence is fine
    convex = LEG.replace(
        "[[-10, -10], [50, -10], [50, 50], [30, 50], [30, 10], [-10, 10]]",
        "[[-10, -10], [50, -10], [50, 50], [-10, 50]]",
    )
    assert problems_of(convex) == []


def test_overlap_allowed_on_purpose_is_a_warning() -> None:
    text = textwrap.dedent(
        """\
        name: o
        vehicles:
          - {id: 1, role: leader, start: [0, 0, 0]}
          - {id: 2, start: [-5, 3, 0]}
          - {id: 3, start: [-5, -3, 0]}
        formation:
          leader: 1
          shape: wedge
          changes:
            - {at_waypoint: 0, shape: custom, allow_overlap: true,
               offsets: {2: [-5, 0, 0], 3: [-5, 0, 0]}}
        route:
          waypoints: [{pos: [20, 0, 5]}, {pos: [40, 0, 5]}]
        """
    )
    probs = problems_of(text)
    assert [p.severity for p in probs] == ["warning"]
    assert "accepted as allow_overlap" in probs[0].message
    assert probs[0].field == "formation.changes[0].offsets"
    probs = problems_of(text.replace("allow_overlap: true,", ""))
    assert [p.severity for p in probs] == ["error"]


def test_route_speed_near_the_top_warns() -> None:
    text = textwrap.dedent(
        """\
        name: fast
        vehicles:
          - {id: 1, role: leader, start: [0, 0, 0]}
          - {id: 2, start: [-5, 0, 0]}
        formation: {leader: 1, shape: column}
        route:
          speed: 11.0
          waypoints: [{pos: [200, 0, 10]}]
        """
    )
    probs = problems_of(text)
    assert [(p.field, p.severity) for p in probs] == [("route.speed", "warning")]
    assert "little spare speed" in probs[0].message and probs[0].line == 7
    assert problems_of(text.replace("speed: 11.0", "speed: 8.0")) == []


def test_validate_mission_without_a_file_has_no_lines() -> None:
    m = load_mission_text(LEG, "m.yaml")
    probs = validate_mission(m)
    assert probs and all(p.line is None and p.path == "<mission>" for p in probs)


# --- properties ---------------------------------------------------------------------------

coord = st.floats(-200, 200, allow_nan=False, allow_infinity=False)
height = st.floats(1, 60, allow_nan=False)
shapes = st.sampled_from(["wedge", "line_abreast", "line_astern", "column", "circle", "grid"])


@st.composite
def missions(draw) -> Mission:
    n = draw(st.integers(1, 6))
    wps = draw(st.lists(st.tuples(coord, coord, height), min_size=0, max_size=6))
    leader = draw(st.sampled_from(["virtual", 1]))
    data = {
        "name": "h",
        "vehicles": [{"id": i + 1, "start": [0.0, 3.0 * i, 0.0]} for i in range(n)],
        "formation": {
            "leader": leader,
            "shape": draw(shapes),
            "spacing": draw(st.floats(0.5, 20)),
            "changes": [
                {"at_waypoint": draw(st.integers(0, 8)), "shape": draw(shapes)}
                for _ in range(draw(st.integers(0, 2)))
            ],
        },
        "route": {
            "speed": draw(st.floats(0.5, 40)),
            "waypoints": [{"pos": list(w)} for w in wps],
            "loop": draw(st.booleans()),
        },
        "obstacles": [
            {"type": "cylinder", "center": [draw(coord), draw(coord)], "radius": 5.0},
            {"type": "sphere", "center": [draw(coord), draw(coord), 10.0], "radius": 3.0},
        ],
        "geofence": {
            "inclusion": [{"circle": {"center": [0.0, 0.0], "radius": draw(st.floats(10, 400))}}],
            "exclusion": [{"polygon": [[50, 50], [60, 50], [60, 60]]}],
            "max_alt": draw(st.floats(5, 100)),
        },
        "end_action": draw(st.sampled_from(["land", "rtl", "hold"])),
    }
    return Mission.model_validate(data)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(missions())
def test_validation_never_crashes(m: Mission) -> None:
    probs = validate_mission(m)
    for p in probs:
        assert p.severity in ("error", "warning") and p.message


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(missions())
def test_items_land_on_the_slots(m: Mission) -> None:
    """Every vehicle's waypoint items decode back to its slot positions within 2 cm."""
    if not any(p.is_error and "shape" in p.field for p in validate_mission(m)):
        plan = slot_plan(m)
        geo = m.origin.geo()
        for vid in m.ids:
            items = mission_items(m, vid)
            assert [i.current for i in items].count(1) == 1
            wps = [i for i in items if i.command == 16]
            assert len(wps) == len(m.route.waypoints)
            for it, want in zip(wps, plan.of(vid), strict=True):
                got = geo.from_int7(it.x, it.y, m.origin.alt + it.z)
                assert np.allclose(got, want, atol=0.02)


def test_a_crashing_check_is_reported_not_raised(monkeypatch) -> None:
    from companion.mission import validate as v

    def boom(self) -> None:
        raise RuntimeError("bug")

    monkeypatch.setattr(v._Checker, "speeds", boom)
    probs = problems_of(LEG)
    assert any(p.is_error and "internal error while checking speeds" in p.message for p in probs)
    assert any("leaves the geofence" in p.message for p in probs)  # the other checks still ran
