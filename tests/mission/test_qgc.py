"""QGroundControl .plan import/export and round trips."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from companion.core.geodesy import GeoOrigin
from companion.mission import load_mission
from companion.mission.items import mission_items
from companion.mission.loader import load_mission_text
from companion.mission.plan_cli import main as plan_main
from companion.mission.qgc import ImportOptions, PlanError, export_plan, import_plan
from companion.mission.validate import validate_mission

from .conftest import MISSIONS

HOME = GeoOrigin(47.397742, 8.545594, 488.0)


def ll(n: float, e: float) -> tuple[float, float]:
    lat, lon, _ = HOME.to_geodetic(np.array([n, e, 0.0]))
    return round(float(lat), 7), round(float(lon), 7)


def simple(cmd: int, frame: int, params: list, jump: int) -> dict:
    return {
        "type": "SimpleItem",
        "command": cmd,
        "frame": frame,
        "params": params,
        "autoContinue": True,
        "doJumpId": jump,
        "AMSLAltAboveTerrain": None,
        "Altitude": params[6],
        "AltitudeMode": 1,
    }


def qgc_plan(end: str = "land") -> dict:
    """A plan as QGC writes one: takeoff, speed changes, waypoints, loiter, land/RTL, fence."""
    a, b, c = ll(40, 0), ll(40, 40), ll(0, 40)
    items = [
        simple(22, 3, [0, 0, 0, None, *ll(0, 0), 12], 1),
        simple(178, 2, [1, 6, -1, 0, 0, 0, 0], 2),
        simple(16, 3, [3, 1.5, 0, None, *a, 12], 3),
        simple(178, 2, [1, 8, -1, 0, 0, 0, 0], 4),
        simple(16, 3, [0, 2, 0, None, *b, 15], 5),
        simple(19, 3, [10, 0, 20, 0, *c, 15], 6),
    ]
    if end == "land":
        items.append(simple(21, 3, [0, 0, 0, None, *c, 0], 7))
    else:
        items.append(simple(20, 2, [0, 0, 0, 0, 0, 0, 0], 7))
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": 12,
            "vehicleType": 2,
            "cruiseSpeed": 15,
            "hoverSpeed": 5,
            "globalPlanAltitudeMode": 1,
            "plannedHomePosition": [HOME.lat_deg, HOME.lon_deg, HOME.alt_m],
            "items": items,
        },
        "geoFence": {
            "version": 2,
            "polygons": [
                {
                    "inclusion": True,
                    "polygon": [
                        list(ll(-30, -30)),
                        list(ll(80, -30)),
                        list(ll(80, 80)),
                        list(ll(-30, 80)),
                    ],
                    "version": 1,
                }
            ],
            "circles": [
                {
                    "circle": {"center": list(ll(60, -10)), "radius": 8.0},
                    "inclusion": False,
                    "version": 1,
                }
            ],
        },
        "rallyPoints": {"version": 2, "points": [[*ll(-10, 10), 20.0]]},
    }


def to_mission(plan: dict, **opts):
    res = import_plan(plan, "route.plan", ImportOptions(**opts))
    return load_mission_text(yaml.safe_dump(res.data, sort_keys=False), "route.yaml"), res


@pytest.mark.parametrize("end", ["land", "rtl"])
def test_plan_round_trip(end: str) -> None:
    plan = qgc_plan(end)
    m, res = to_mission(plan, vehicles=1)
    assert not res.warnings
    assert m.takeoff_altitude == 12 and m.end_action == end
    assert m.route.speed == 6 and [w.speed for w in m.route.waypoints] == [None, 8.0, None]
    assert m.route.waypoints[0].hold == 3 and m.route.waypoints[0].acceptance_radius == 1.5
    assert m.route.waypoints[2].loiter_radius == 20 and m.route.waypoints[2].hold == 10
    assert np.allclose(m.route.waypoints[1].pos, [40, 40, 15], atol=0.02)
    assert m.geofence is not None
    assert len(m.geofence.inclusion) == 1 and m.geofence.exclusion[0].circle.radius == 8.0
    assert np.allclose(m.rally_points[0], [-10, 10, 20], atol=0.02)
    assert not [p for p in validate_mission(m) if p.is_error]

    back = export_plan(m, 1)
    got, want = back["mission"]["items"], plan["mission"]["items"]
    assert [i["command"] for i in got] == [i["command"] for i in want]
    for g, w in zip(got, want, strict=True):
        assert g["frame"] == w["frame"]
        for a, b in zip(g["params"][:4], w["params"][:4], strict=True):
            if b is None:  # NaN: QGC writes null
                assert a is None
            elif w["command"] not in (22,):  # takeoff pitch/yaw are ours to choose
                assert a == pytest.approx(b)
        if w["frame"] == 3:
            assert g["params"][4] == pytest.approx(w["params"][4], abs=2e-7)
            assert g["params"][5] == pytest.approx(w["params"][5], abs=2e-7)
            assert g["params"][6] == pytest.approx(w["params"][6], abs=0.01)
    assert back["geoFence"]["circles"][0]["inclusion"] is False
    assert back["geoFence"]["circles"][0]["circle"]["radius"] == 8.0
    poly = back["geoFence"]["polygons"][0]["polygon"]
    assert np.allclose(poly, plan["geoFence"]["polygons"][0]["polygon"], atol=2e-7)
    assert np.allclose(back["rallyPoints"]["points"], plan["rallyPoints"]["points"], atol=2e-7)
    for key in ("fileType", "version", "groundStation"):
        assert key in back
    assert back["mission"]["firmwareType"] == 12 and back["mission"]["version"] == 2


def test_mission_to_plans_and_back(tmp_path: Path) -> None:
    """A formation's per-vehicle plans; the leader's plan imports back to the same route."""
    m = load_mission(MISSIONS / "demo.yaml")
    assert plan_main(["export", str(MISSIONS / "demo.yaml"), "--out", str(tmp_path)]) == 0
    files = sorted(tmp_path.glob("*.plan"))
    assert [f.name for f in files] == [f"demo-vehicle{i}.plan" for i in (1, 2, 3)]
    v2 = json.loads(files[1].read_text())
    items = mission_items(m, 2)
    assert len(v2["mission"]["items"]) == len(items)
    for it, si in zip(items, v2["mission"]["items"], strict=True):
        assert si["command"] == it.command
        if si["frame"] == 3:
            assert round(si["params"][4] * 1e7) == it.x and round(si["params"][5] * 1e7) == it.y
    out = tmp_path / "back.yaml"
    assert plan_main(["import", str(files[0]), "--out", str(out), "--vehicles", "3"]) == 0
    back = load_mission(out)
    assert len(back.vehicles) == 3 and back.end_action == m.end_action
    assert len(back.route.waypoints) == len(m.route.waypoints)
    for a, b in zip(back.route.waypoints, m.route.waypoints, strict=True):
        assert np.allclose(a.pos, b.pos, atol=0.02)
        assert a.hold == b.hold
    assert back.geofence is not None
    assert np.allclose(
        back.geofence.inclusion[0].polygon, m.geofence.inclusion[0].polygon, atol=0.02
    )


def test_complex_items_and_unflyable_commands_are_reported() -> None:
    plan = qgc_plan()
    items = plan["mission"]["items"]
    items.insert(3, {"type": "ComplexItem", "complexItemType": "survey", "version": 5})
    items.insert(4, simple(206, 2, [5, 0, 1, 0, 0, 0, 0], 9))  # DO_SET_CAM_TRIGG_DIST
    items[2]["frame"] = 10  # terrain-relative altitude
    with pytest.raises(PlanError) as ei:
        import_plan(plan, "x.plan")
    text = "\n".join(ei.value.problems)
    assert "mission.items[3]: a QGroundControl survey pattern cannot be flown" in text
    assert "mission.items[4]: MAV_CMD_DO_SET_CAM_TRIGG_DIST cannot be flown" in text
    assert "mission.items[2]: altitude above terrain (frame 10)" in text
    items.pop(3)
    items[2]["frame"] = 3
    res = import_plan(plan, "x.plan", ImportOptions(skip_unsupported=True))
    assert any("MAV_CMD_DO_SET_CAM_TRIGG_DIST" in w and "skipped" in w for w in res.warnings)


def test_amsl_frame_and_bad_files(tmp_path: Path) -> None:
    plan = qgc_plan()
    wp = plan["mission"]["items"][2]
    wp["frame"] = 0
    wp["params"][6] = HOME.alt_m + 25.0  # AMSL
    m, _ = to_mission(plan)
    assert m.route.waypoints[0].pos[2] == pytest.approx(25.0)
    assert [v.id for v in m.vehicles] == [1, 2, 3] and m.formation.leader == 1
    bad = tmp_path / "bad.plan"
    bad.write_text("{not json")
    assert plan_main(["import", str(bad), "--out", str(tmp_path / "o.yaml")]) == 1
    assert not (tmp_path / "o.yaml").exists()
    with pytest.raises(PlanError, match="plannedHomePosition"):
        import_plan({"fileType": "Plan", "version": 1, "mission": {"items": []}}, "p.plan")
    p = qgc_plan()
    p["mission"]["items"] = p["mission"]["items"][:1]
    with pytest.raises(PlanError, match="no waypoints"):
        import_plan(p, "p.plan")


def test_fixed_wing_plan_uses_cruise_speed_and_vgr() -> None:
    plan = qgc_plan()
    plan["mission"]["vehicleType"] = 1
    plan["mission"]["items"].pop(1)  # no speed item: the plan's cruise speed applies
    m, _ = to_mission(plan)
    assert all(v.airframe == "fixed_wing" for v in m.vehicles)
    assert m.guidance.law == "vgr" and m.route.speed == 15
    assert math.isclose(m.vehicles[0].start_heading, 0.0, abs_tol=0.1)


def mavsdk_loiter_plan() -> dict:
    """The issue's plan: LOITER_TIME (hold 5 s, radius 0), DO_CHANGE_SPEED and RTL, as QGC
    writes them (waypoint acceptance radius 0 = PX4's NAV_ACC_RAD)."""
    plan = qgc_plan("rtl")
    a, b, c = ll(30, 0), ll(30, 30), ll(0, 30)
    plan["mission"]["items"] = [
        simple(22, 3, [0, 0, 0, None, *ll(0, 0), 10], 1),
        simple(178, 2, [1, 4, -1, 0, 0, 0, 0], 2),
        simple(16, 3, [0, 0, 0, None, *a, 10], 3),
        simple(178, 2, [1, 6, -1, 0, 0, 0, 0], 4),
        simple(16, 3, [2, 3, 0, None, *b, 12], 5),
        simple(19, 3, [5, 0, 0, 0, *c, 12], 6),
        simple(20, 2, [0, 0, 0, 0, 0, 0, 0], 7),
    ]
    return plan


def _raw(items) -> list[tuple]:
    """MAVSDK MissionRaw items as comparable tuples (NaN as None, float32 z rounded)."""
    out = []
    for i in items:
        ps = tuple(
            None if math.isnan(p) else round(p, 4) for p in (i.param1, i.param2, i.param3, i.param4)
        )
        out.append(
            (i.seq, i.frame, i.command, i.current, i.autocontinue, *ps, i.x, i.y, round(i.z, 3))
        )
    return out


async def test_loiter_speed_rtl_plan_round_trips_item_for_item_as_mavsdk_reads_it(tmp_path) -> None:
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    from sitl_mock.testing import running_fleet
    from tests.mock.mavsdk_helpers import mavsdk_systems

    from .conftest import PORTS

    src = tmp_path / "loiter.plan"
    src.write_text(json.dumps(mavsdk_loiter_plan(), indent=4))
    yml = tmp_path / "loiter.yaml"
    assert plan_main(["import", str(src), "--out", str(yml), "--vehicles", "1"]) == 0
    m = load_mission(yml)
    loiter = m.route.waypoints[2]
    assert (loiter.hold, loiter.loiter_radius) == (5.0, 0.0)
    assert plan_main(["export", str(yml), "--out", str(tmp_path / "out")]) == 0
    out = tmp_path / "out" / "loiter-vehicle1.plan"
    want = mavsdk_loiter_plan()["mission"]["items"]
    got = json.loads(out.read_text())["mission"]["items"]
    assert [(i["command"], i["frame"]) for i in got] == [(i["command"], i["frame"]) for i in want]
    assert got[5]["params"][:4] == [5, 0, 0, 0]  # LOITER_TIME, radius 0: not a WAYPOINT
    assert got[2]["params"][1] == 0  # no acceptance radius nobody wrote
    base = PORTS.block(1)
    async with running_fleet(1, base) as fleet:
        async with mavsdk_systems(fleet.config.offboard_peer_base) as (_, systems):
            mr = MissionRawAsync(systems[0])
            theirs = await mr.import_qgroundcontrol_mission(str(src))
            ours = await mr.import_qgroundcontrol_mission(str(out))
    a, b = _raw(theirs.mission_items), _raw(ours.mission_items)
    assert [t[2] for t in a] == [22, 178, 16, 178, 16, 19, 20]
    assert a == b
