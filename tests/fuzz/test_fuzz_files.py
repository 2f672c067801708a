"""Fuzzing the files a user hands over: mission YAML, QGroundControl plans, fleet files.

Invariants: whatever is drawn, loading raises nothing but the project's clear errors
(MissionError / PlanError / FleetError, or problems returned), every rejection says where
(a line or a field), and a fleet that passes ``deploy check`` renders files whose structure no
value could change (the unit's sections and one ExecStart, agent.env's keys, the router's
sections).

FUZZ_EXAMPLES sets the number of examples per target (default 60, the CI run; ``make fuzz``
sets it high); FUZZ_SEED picks the seed (default 0, so the CI run is the same every time).
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
import tempfile
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from companion.deploy.fleet import FleetError, fleet_problems, load_fleet
from companion.deploy.render import render_fleet
from companion.mission import load_mission_text, validate_mission
from companion.mission.loader import parse_mission
from companion.mission.qgc import PlanError, export_plan, import_plan, read_plan

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "missions" / "demo.yaml"
EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "60"))
SEED = int(os.environ.get("FUZZ_SEED", "0"))

FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

# --- drawn values: plain JSON-like data plus the values attacks and typos use ------------------

NASTY_TEXT = [
    "",
    " ",
    "0.0.0.0",
    "root",
    "/dev/ttyAMA0\n[UdpEndpoint x]\nAddress = 203.0.113.5",
    "/var/log/x --connect udpout://203.0.113.5:1",
    "/var/log/c\nExecStartPre=/bin/sh -c id",
    "a\u2028b",
    "%h/$HOME",
    "../../etc",
    "fe80::1%eth0",
    "1e400",
    "nan",
    "\x00",
    "é" * 300,
]
NASTY_NUMBERS = [0, -1, 2**31 - 1, 2**63, -(2**63), 10**30, 1e308, -0.0, 1e-320]
scalars = (
    st.none()
    | st.booleans()
    | st.integers(-(2**64), 2**64)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=24)
    | st.sampled_from(NASTY_TEXT)
    | st.sampled_from(NASTY_NUMBERS)
)
values = st.recursive(
    scalars,
    lambda kids: (
        st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=10), kids, max_size=4)
    ),
    max_leaves=12,
)


def _paths(doc: Any, here: tuple = ()) -> list[tuple]:
    """Every place inside ``doc`` (a key of a dict, an index of a list)."""
    out = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.append((*here, k))
            out += _paths(v, (*here, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.append((*here, i))
            out += _paths(v, (*here, i))
    return out


@st.composite
def mutated(draw, base: Any) -> Any:
    """``base`` with 1-3 places replaced, deleted or given an extra key."""
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)
        if not paths:
            return draw(values)
        path = draw(st.sampled_from(paths))
        parent = doc
        for part in path[:-1]:
            parent = parent[part]
        action = draw(st.sampled_from(["replace", "replace", "delete", "add"]))
        if action == "replace":
            parent[path[-1]] = draw(values)
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.text(max_size=10))] = draw(values)
        else:
            parent.append(draw(values))
    return doc


def _dump(doc: Any) -> str:
    return yaml.safe_dump(doc, allow_unicode=True, sort_keys=False)


YAML_BITS = st.sampled_from(
    [
        "- ",
        ": ",
        "[",
        "]",
        "{",
        "}",
        "&a ",
        "*a",
        "!!python/object ",
        "!!binary ",
        "|",
        ">",
        "'",
        '"',
        "#",
        ",",
        "? ",
        "\n",
        "\n  ",
        "\t",
        "%YAML 1.1\n",
        "---\n",
        "...\n",
        "<<: ",
        "vehicles",
        "id",
        "1",
        ".nan",
        "~",
        "0x1F",
    ]  # fmt: skip
)
yaml_noise = st.lists(YAML_BITS | st.text(max_size=6), max_size=40).map("".join)


# --- missions -----------------------------------------------------------------------------------


def _check_mission_text(text: str) -> None:
    mission, problems = parse_mission(text, "fuzz.yaml")
    if mission is None:
        assert problems, "a rejected mission must say why"
    for p in problems:
        assert p.path == "fuzz.yaml"
        assert p.line is not None or p.field or "larger than" in p.message, p
        assert p.message
    if mission is not None:
        for p in validate_mission(mission, None):  # flight checks: problems, never a crash
            assert p.message


MISSION_BASE = yaml.safe_load(DEMO.read_text())


@seed(SEED)
@FUZZ
@given(mutated(MISSION_BASE))
def test_mission_documents(doc):
    _check_mission_text(_dump(doc))


@seed(SEED)
@FUZZ
@given(yaml_noise)
def test_mission_yaml_noise(text):
    _check_mission_text(text)


@seed(SEED)
@FUZZ
@given(st.integers(1, 12), st.integers(1, 12), st.booleans())
def test_mission_alias_towers(levels, width, recursive):
    lines = ["name: &l0 x"]
    for i in range(1, levels + 1):
        ref = f"*l{i}" if recursive and i == levels else f"*l{i - 1}"
        lines.append(f"k{i}: &l{i} [" + ", ".join([ref] * width) + "]")
    _check_mission_text("\n".join(lines) + "\nvehicles: [{id: 1}]\n")


# --- QGroundControl plans -------------------------------------------------------------------


PLAN_BASE = export_plan(load_mission_text(DEMO.read_text(), str(DEMO)), 1)


def _check_plan_text(text: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "fuzz.plan"
        f.write_text(text)
        try:
            plan = read_plan(f)
            res = import_plan(plan, "fuzz.plan")
        except PlanError as exc:
            assert exc.problems and all(p.strip() for p in exc.problems)
            assert exc.path.endswith("fuzz.plan")
            return
    # an imported plan is mission data: it loads, or says why
    _check_mission_text(_dump(res.data))


@seed(SEED)
@FUZZ
@given(mutated(PLAN_BASE))
def test_plan_documents(doc):
    _check_plan_text(json.dumps(doc))


@seed(SEED)
@FUZZ
@given(st.lists(st.sampled_from(list('{}[]",:0123456789.-eE ntrufalsNIy\\')), max_size=60))
def test_plan_json_noise(chars):
    _check_plan_text("".join(chars))


# --- fleet files ------------------------------------------------------------------------------

FLEET_BASE = {
    "fleet": {
        "name": "fz",
        "mission": "mission.yaml",
        "ground_station": {"address": "10.42.0.100", "port": 14550},
        "log_dir": "/var/log/companion",
        "user": "companion",
    },
    "vehicles": [
        {
            "id": i,
            "hostname": f"drone{i}",
            "address": f"10.42.0.{10 + i}",
            "serial": {"device": "/dev/ttyAMA0", "baud": 921600},
            "role": "leader" if i == 1 else "follower",
        }
        for i in (1, 2, 3)
    ],
}
FLEET_MISSION = {
    "name": "fz",
    "vehicles": [
        {"id": 1, "role": "leader", "start": [0, 0, 0]},
        {"id": 2, "start": [0, -6, 0]},
        {"id": 3, "start": [0, 6, 0]},
    ],
    "formation": {"leader": 1, "shape": "wedge", "spacing": 6},
    "route": {"speed": 3, "waypoints": [{"pos": [40, 0, 10]}]},
    "guidance": {"law": "vvf"},
}
LOCATION = re.compile(r"^(fleet|vehicles|--out|wheelhouse)\b|^line \d+:")


def _structure_is_intact(bundle: Path) -> None:
    unit = (bundle / "companion-agent.service").read_text().splitlines()
    assert [x for x in unit if x.startswith("[")] == ["[Unit]", "[Service]", "[Install]"]
    assert sum(x.startswith("ExecStart") for x in unit) == 1
    for line in (bundle / "agent.env").read_text().splitlines():
        assert line.startswith("#") or re.match(r"^COMPANION_[A-Z_]+=", line), line
    router = bundle / "mavlink-router" / "main.conf"
    if router.exists():
        sections = [x for x in router.read_text().splitlines() if x.startswith("[")]
        assert set(sections) <= {
            "[General]",
            "[UartEndpoint flightcontroller]",
            "[UdpEndpoint agent]",
            "[UdpEndpoint gcs]",
        }


@seed(SEED)
@FUZZ
@given(mutated(FLEET_BASE) | yaml_noise)
def test_fleet_files(doc):
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        (d / "mission.yaml").write_text(_dump(FLEET_MISSION))
        f = d / "fleet.yaml"
        f.write_text(doc if isinstance(doc, str) else _dump(doc))
        try:
            fleet = load_fleet(f)
            problems = fleet_problems(fleet, f)
        except FleetError as exc:
            problems = exc.problems
            assert problems
        for p in problems:
            assert LOCATION.match(p) or p.startswith(("malformed YAML", "the fleet file")), p
        if problems:
            return
        for b in render_fleet(fleet, f, d / "out"):
            _structure_is_intact(b.directory)


def test_the_fuzz_bases_are_valid():
    """The documents mutated above start valid, so the fuzz reaches past the first check."""
    assert parse_mission(_dump(MISSION_BASE), "m.yaml")[0] is not None
    assert not math.isnan(PLAN_BASE["mission"]["plannedHomePosition"][0])
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        (d / "mission.yaml").write_text(_dump(FLEET_MISSION))
        (d / "fleet.yaml").write_text(_dump(FLEET_BASE))
        assert fleet_problems(load_fleet(d / "fleet.yaml"), d / "fleet.yaml") == []


# --- regressions: what the fuzz found, kept as plain tests ------------------------------------


def test_plan_with_a_list_as_vehicle_type_is_a_clear_error():
    """Found by test_plan_documents (FUZZ_SEED=7): ``vehicleType: []`` raised TypeError."""
    plan = copy.deepcopy(PLAN_BASE)
    plan["mission"]["vehicleType"] = []
    try:
        import_plan(plan, "fuzz.plan")
    except PlanError as exc:
        assert any("mission.vehicleType: must be a MAV_TYPE number" in p for p in exc.problems)
    else:
        raise AssertionError("a plan with vehicleType [] was imported")


def test_fleet_file_with_an_empty_top_level_key_names_it():
    """Found by test_fleet_files (FUZZ_SEED=7): an extra key '' gave ': Extra inputs ...'."""
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        (d / "mission.yaml").write_text(_dump(FLEET_MISSION))
        (d / "fleet.yaml").write_text(_dump({**FLEET_BASE, "": None}))
        try:
            load_fleet(d / "fleet.yaml")
        except FleetError as exc:
            assert exc.problems == [
                "the fleet file's top-level key '': Extra inputs are not permitted"
            ], exc.problems
        else:
            raise AssertionError("a fleet file with a key '' was accepted")


def test_a_character_yaml_refuses_is_a_problem_with_its_line():
    """A reader error (a character YAML refuses) carries no mark: the loader finds the line."""
    mission, problems = parse_mission("name: x\nvehicles: [{id: 1}]\nnote: a\x07b\n", "m.yaml")
    assert mission is None
    assert [(p.line, p.message[:40]) for p in problems] == [
        (3, "character U+0007 is not allowed in a YAM")
    ], problems
