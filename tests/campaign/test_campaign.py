"""The fault campaign: SPEC validation, seeded scenarios, runner rows, executors, report.

Scenarios here are a few seconds of flight each, so the file runs in well under a minute;
the 1000-scenario campaign is `make campaign`, never part of the suite.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from companion.campaign import CampaignError, draw, generate, load_spec, parse_spec, run_scenario
from companion.campaign.cli import main
from companion.campaign.execute import read_rows, run_campaign
from companion.campaign.runner import OUTCOMES, deterministic_part, wind_function
from companion.campaign.scenarios import (
    Scenario,
    build_mission,
    filter_supported,
    mission_dict,
    require_filter_setting,
)

ROOT = Path(__file__).resolve().parents[2]
SHORT = ROOT / "campaigns" / "short.yaml"

TINY = {
    "name": "tiny",
    "seed": 11,
    "scenarios": 3,
    "engine": "sim",
    "filter": False,
    "laws": ["vvf", "show_apf", "hvk"],
    "vehicles": [3, 3],
    "duration_s": [6.0, 6.0],
    "speed": [3.0, 3.0],
    "faults": {
        "gps_noise": {"probability": 0.5, "std_m": [0.2, 0.4]},
        "wind": {"probability": 0.5},
        "dead_neighbour": {"probability": 0.5, "at_s": [2.0, 4.0]},
    },
}


def _tiny(**over):
    return parse_spec({**TINY, **over})


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"scenarios": 0}, "scenarios"),
        ({"bogus": 1}, "bogus"),
        ({"vehicles": [5, 3]}, "vehicles"),
        ({"duration_s": [90.0, 60.0]}, "duration_s"),
        ({"laws": ["vvf", "warp"]}, "laws"),
        ({"faults": {"gps_noise": {"probability": 1.5}}}, "faults.gps_noise.probability"),
        ({"faults": {"packet_loss": {"probability": 0.2}}}, "packet_loss"),  # sim has no links
        ({"step_s": 0.06}, "step_s"),  # longer than the agents' 0.05 s control period
        ({"step_s": 0.0}, "step_s"),
    ],
)
def test_bad_spec_names_the_field(change, field):
    with pytest.raises(CampaignError) as exc:
        parse_spec({**TINY, **change})
    assert field in str(exc.value)


def test_step_is_the_scenarios_lockstep_step(monkeypatch):
    """step_s reaches the agent engine's fly_lockstep as its dt (a SPEC can trade fidelity for
    speed); a scenario exported before the field existed keeps 0.02 s."""
    import companion.launch.lockstep as lockstep

    seen: list[float] = []

    async def spy(mission, **kw):
        seen.append(kw["dt"])
        raise RuntimeError("stop here")

    monkeypatch.setattr(lockstep, "fly_lockstep", spy)
    sc = draw(parse_spec({**AGENT, "step_s": 0.025}), 0)
    row = run_scenario(sc)
    assert seen == [0.025] and row["outcome"] == "error" and "stop here" in row["traceback"]
    assert draw(parse_spec(AGENT), 0).step_s == 0.02
    legacy = {k: v for k, v in dataclasses.asdict(sc).items() if k != "step_s"}
    assert Scenario(**legacy).step_s == 0.02


def test_shipped_specs_load():
    for path in (ROOT / "campaigns").glob("*.yaml"):
        spec = load_spec(path)
        assert spec.scenarios >= 1


def test_scenario_is_reproducible_by_id_alone():
    few, many = _tiny(scenarios=3), _tiny(scenarios=50)
    assert generate(few) == generate(many)[:3] == generate(few)
    other_seed = generate(_tiny(seed=12))
    assert [s.seed for s in other_seed] != [s.seed for s in generate(few)]
    # over many draws every law, shape and the drawn fault kinds all appear
    drawn = generate(many)
    assert {s.law for s in drawn} == set(TINY["laws"])
    assert {k for s in drawn for k in s.faults} == {"gps_noise", "wind", "dead_neighbour"}


def test_missions_are_valid_and_faults_land_in_them():
    for sc in generate(_tiny(scenarios=8)):
        m = build_mission(sc)
        assert len(m.vehicles) == sc.vehicles
        stalled = [v.id for v in m.vehicles if v.stalled_at is not None]
        dead = sc.faults.get("dead_neighbour")
        assert stalled == ([dead["vehicle"]] if dead else [])
        assert all(v.goal is not None for v in m.vehicles)


def test_filter_key_is_handled_explicitly():
    sc = draw(_tiny(filter=True), 0)
    if filter_supported():
        require_filter_setting(True)
        assert mission_dict(sc)["safety"]["filter"] == "on"
        assert mission_dict(dataclasses.replace(sc, filter=False))["safety"]["filter"] == "off"
    else:
        with pytest.raises(CampaignError, match="no safety.filter"):
            require_filter_setting(True)
        require_filter_setting(False)  # filter off is what such a build flies anyway
        assert "filter" not in mission_dict(sc)["safety"]


def test_rows_are_deterministic_and_real():
    scs = generate(_tiny())
    first = [run_scenario(s) for s in scs]
    again = [run_scenario(s) for s in scs]
    assert [deterministic_part(r) for r in first] == [deterministic_part(r) for r in again]
    for r in first:
        assert r["outcome"] in OUTCOMES and r["outcome"] != "error", r.get("traceback")
        assert r["finite"] is True
        assert 0.0 < r["min_separation_m"] < 100.0
        a, b = (int(x) for x in r["min_separation_pair"].split("-"))  # "1-2", the two ids
        assert 1 <= a < b <= 3
        assert r["sim_seconds"] == pytest.approx(6.0, abs=0.1)


def test_wind_changes_the_flight():
    """Multicopters start airborne with the steady wind learnt (PX4 holds over ground: it
    changes nothing); the gusts push them about."""
    sc = draw(_tiny(), 0)
    calm = dataclasses.replace(sc, faults={})

    def wind(gust: float) -> dict:
        return {"speed": 3.0, "gust": gust, "gust_period_s": 5.0, "direction_deg": 90.0}

    steady = dataclasses.replace(sc, faults={"wind": wind(0.0)})
    gusty = dataclasses.replace(sc, faults={"wind": wind(1.5)})
    a, b, c = run_scenario(calm), run_scenario(steady), run_scenario(gusty)
    assert a["total_path_length_m"] == pytest.approx(b["total_path_length_m"], rel=1e-9)
    assert a["total_path_length_m"] != pytest.approx(c["total_path_length_m"], rel=1e-3)
    w = wind_function({"speed": 2.0, "gust": 1.0, "gust_period_s": 4.0, "direction_deg": 90.0})
    assert np.allclose(w(0.0), [0.0, 2.0, 0.0], atol=1e-9)
    assert np.allclose(w(1.0), [0.0, 3.0, 0.0], atol=1e-9)


def test_a_broken_scenario_is_an_error_row():
    bad = dataclasses.replace(draw(_tiny(), 0), law="no_such_law")
    row = run_scenario(bad)
    assert row["outcome"] == "error"
    assert "no_such_law" in row["error"] and "Traceback" in row["traceback"]


def test_serial_and_dask_give_the_same_rows(tmp_path):
    from companion.campaign.execute import dask_client

    scs = generate(_tiny())
    serial = run_campaign(scs, tmp_path / "serial", executor="serial")
    # the campaign's own LocalCluster (2 worker processes on 127.0.0.1), reached through the
    # --scheduler path as a real cluster would be
    with dask_client(2, None) as client:
        address = client.scheduler.address
        assert address.startswith("tcp://127.0.0.1:")
        assert len(client.scheduler_info()["workers"]) == 2
        dask = run_campaign(scs, tmp_path / "dask", executor="dask", scheduler=address)
    assert [deterministic_part(r) for r in serial] == [deterministic_part(r) for r in dask]
    assert [r["id"] for r in read_rows(tmp_path / "dask")] == [0, 1, 2]
    assert (tmp_path / "dask" / "results.csv").read_text().count("\n") == 4


def test_torn_results_file_keeps_whole_rows(tmp_path):
    p = tmp_path / "results.jsonl"
    p.write_text(json.dumps({"id": 0}) + "\n" + '{"id": 1, "outc')
    assert read_rows(p) == [{"id": 0}]


def test_results_are_also_parquet_with_every_column(tmp_path):
    import pyarrow.parquet as pq

    from companion.campaign.execute import write_rows

    rows = run_campaign(generate(_tiny(scenarios=2)), tmp_path, executor="serial")
    # a row with an extra column and a column mixing text and numbers
    rows.append({**rows[0], "id": 99, "traceback": "Traceback ...", "outcome": "error"})
    rows[0] = {**rows[0], "min_separation_pair": 3}
    write_rows(rows, tmp_path)
    table = pq.read_table(tmp_path / "results.parquet")
    assert table.num_rows == 3
    assert set(table.column_names) == {k for r in rows for k in r}
    got = table.to_pylist()
    assert [r["id"] for r in got] == [0, 1, 99]
    assert got[2]["traceback"] == "Traceback ..." and got[0]["traceback"] is None
    assert got[0]["min_separation_pair"] == "3"  # mixed kinds: written as text
    assert got[1]["min_separation_m"] == pytest.approx(rows[1]["min_separation_m"])


def test_cli_run_report_and_rejection(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(
        [str(SHORT), "--out", str(out), "--executor", "serial", "--filter", "off"]
        + ["--scenarios", "2", "--no-progress", "--export-failures"]
    )
    assert code == 0
    rows = read_rows(out)
    assert [r["id"] for r in rows] == [0, 1]
    exported = (
        sorted(p.name for p in (out / "failures").glob("*.yaml"))
        if any(r["outcome"] != "ok" for r in rows)
        else []
    )
    assert exported == [f"{r['id']:05d}.yaml" for r in rows if r["outcome"] != "ok"]
    assert main(["show", str(SHORT), "1", "--filter", "off"]) == 0
    shown = capsys.readouterr().out
    assert "mission:" in shown and "short_00001" in shown
    summary = (out / "summary.md").read_text()
    assert "Per law" in summary and "2 scenarios" in summary
    for png in ("min_separation.png", "failures_by_fault.png", "min_separation_per_law.png"):
        assert (out / png).stat().st_size > 1000
    doc = tmp_path / "campaign.md"
    doc.write_text(
        "intro\n<!-- campaign-report:begin -->\nold\n<!-- campaign-report:end -->\nend\n"
    )
    assert main(["report", str(out), "--docs", str(doc)]) == 0
    text = doc.read_text()
    assert "old" not in text and "run/min_separation.png" in text and text.endswith("end\n")
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenarios: 0\nlaws: [vvf]\n")
    capsys.readouterr()
    assert main(["run", str(bad), "--out", str(tmp_path / "x"), "--executor", "serial"]) == 2
    assert "scenarios" in capsys.readouterr().err
    # the sim engine cannot model link faults: overriding the agent SPEC's engine is refused
    agent_spec = str(ROOT / "campaigns" / "agent.yaml")
    args = ["run", agent_spec, "--out", str(tmp_path / "y"), "--engine", "sim", "--filter", "off"]
    assert main(args) == 2
    assert "cannot model fault(s)" in capsys.readouterr().err
    args = ["run", agent_spec, "--out", str(tmp_path / "z"), "--step-s", "0.2"]
    assert main(args) == 2
    assert "step_s" in capsys.readouterr().err  # longer than the agents' control period
    assert not (tmp_path / "x").exists() and not (tmp_path / "z").exists()  # nothing ran


AGENT = {
    "name": "agent",
    "seed": 5,
    "scenarios": 1,
    "engine": "agent",
    "filter": False,
    "laws": ["vvf"],
    "vehicles": [2, 2],
    "duration_s": [12.0, 12.0],
    "speed": [3.0, 3.0],
    "faults": {
        "packet_loss": {"probability": 1.0, "loss": [0.1, 0.1]},
        "latency": {"probability": 1.0, "latency_ms": [100.0, 100.0], "jitter_ms": [50.0, 50.0]},
        "duplicates": {"probability": 1.0, "rate": [0.05, 0.05]},
    },
}


def test_link_faults_are_seeded_on_the_lockstep_clock():
    from companion.launch.lockstep import LinkFaults

    a, b = (
        LinkFaults(loss=0.2, latency_s=0.1, jitter_s=0.05, seed=3),
        LinkFaults(loss=0.2, latency_s=0.1, jitter_s=0.05, seed=3),
    )
    da = [a.delay(1.0) for _ in range(2000)]
    assert da == [b.delay(1.0) for _ in range(2000)]
    lost = sum(d is None for d in da)
    assert 300 < lost < 500 and a.dropped == lost
    assert all(1.1 <= d <= 1.15 for d in da if d is not None)
    d = LinkFaults(duplicate=0.5, latency_s=0.2, seed=1)
    copies = [len(d.arrivals(0.0)) for _ in range(1000)]
    assert set(copies) == {1, 2} and 400 < copies.count(2) < 600
    f = LinkFaults(freeze=(2.0, 3.0), kill_at=5.0)
    assert [f.frozen(t) for t in (1.9, 2.0, 2.9, 3.0)] == [False, True, True, False]
    assert not f.killed(4.99) and f.killed(5.0)
    with pytest.raises(ValueError, match="loss"):
        LinkFaults(loss=1.0)


def test_agent_engine_flies_the_real_stack_through_lossy_late_links():
    sc = draw(parse_spec(AGENT), 0)
    first, again = run_scenario(sc), run_scenario(sc)
    assert first["outcome"] != "error", first.get("traceback")
    assert deterministic_part(first) == deterministic_part(again)
    assert first["agents_completed"] == 2, first["agent_reasons"]
    assert first["collisions"] == 0 and first["min_separation_m"] > 1.0


@pytest.mark.logged_errors  # the killed agent's last hold command gets no ACK: logged, on purpose
def test_agent_kill_and_telemetry_freeze_hit_the_named_vehicles(no_logged_errors):
    sc = draw(parse_spec({**AGENT, "faults": {}}), 0)
    faulty = dataclasses.replace(
        sc,
        faults={
            "agent_killed": {"at_s": 6.0, "vehicle": 2},
            "telemetry_freeze": {"at_s": 5.0, "for_s": 30.0, "vehicle": 1},
        },
    )
    row = run_scenario(faulty)
    assert row["outcome"] != "error", row.get("traceback")
    outcomes = dict(x.split(":") for x in row["agent_outcomes"].split(","))
    assert outcomes["2"] == "cancelled"  # vehicle 2's agent died in its set-up
    # vehicle 1 waited out its 30 s without telemetry, then flew (the dead agent no longer
    # holds it at the start gate) and completed: the scenario counts as done without the
    # killed agent
    kill_only = run_scenario(dataclasses.replace(sc, faults={"agent_killed": faulty.faults["agent_killed"]}))  # fmt: skip
    assert outcomes["1"] == "completed" and row["outcome"] == "ok"
    # the 30 s freeze from 5 s held its flight back by most of that (20 s: it had been in
    # its set-up waits, which the freeze overlaps)
    assert row["sim_seconds"] > kill_only["sim_seconds"] + 15.0
    # the only errors are the ones these faults cause (the suite fails on any other)
    for r in no_logged_errors:
        assert r.name == "companion.agent.steps", r.getMessage()  # the failsafe stop
        assert "command failed" in r.getMessage() and "no COMMAND_ACK" in r.getMessage()


@pytest.mark.parametrize("law", ["apf", "iapf"])
def test_apf_laws_fly_the_route_at_the_drawn_speed(law):
    """apf/iapf used to fly the paper's force-driven leader, which closes on a waypoint with a
    50 s time constant whatever the route speed: no drawn route was finished, filter on or off
    (12 of the first 40 default scenarios). They fly the mission's route leader now."""
    spec = _tiny(laws=[law], templates=["crossing"], duration_s=[25.0, 25.0], faults={})
    sc = dataclasses.replace(draw(spec, 0), filter=filter_supported())
    assert mission_dict(sc)["guidance"]["params"]["leader_mode"] == "route"
    row = run_scenario(sc)
    assert row["outcome"] == "ok", row
    assert row["route_done"] and row["route_done_time_s"] < 25.0


def test_orca_formulation_reaches_the_mission_and_compare_sets_runs_side_by_side(tmp_path, capsys):
    spec = _tiny(filter=True, formulation="orca", scenarios=2)
    sc = draw(spec, 0)
    assert sc.formulation == "orca"
    assert build_mission(sc).safety.filter.formulation == "orca"
    assert build_mission(draw(_tiny(filter=True), 0)).safety.filter.formulation == "cbf"
    for name, form in (("cbf", "cbf"), ("orca", "orca")):
        rows = run_campaign(generate(_tiny(filter=True, formulation=form, scenarios=2)),
                            tmp_path / name, executor="serial", progress=False)  # fmt: skip
        assert {r["formulation"] for r in rows} == {form}
    # a third run that finished only scenario 0: the comparison counts the shared ids only
    part = tmp_path / "part"
    part.mkdir()
    first = (tmp_path / "cbf" / "results.jsonl").read_text().splitlines()[0]
    (part / "results.jsonl").write_text(first + "\n")
    doc = tmp_path / "doc.md"
    doc.write_text("a\n<!-- campaign-cmp:begin -->\n<!-- campaign-cmp:end -->\nb\n")
    args = ["compare", f"CBF={tmp_path / 'cbf'}", str(tmp_path / "orca"), str(part)]
    assert main([*args, "--docs", str(doc), "--section", "cmp"]) == 0
    out = capsys.readouterr().out
    assert "1 scenarios flown by every run" in out and "| | CBF | orca | part |" in out
    assert "| errors | 0 | 0 | 0 |" in out
    assert "| | CBF | orca | part |" in doc.read_text()
    assert main(["compare", str(tmp_path)]) == 2  # not a campaign directory: named
    assert "no results.jsonl" in capsys.readouterr().err


def test_the_run_records_its_elapsed_time_and_the_report_prints_it(tmp_path):
    from companion.campaign.report import write_report
    from companion.campaign.run_record import read_run

    rows = run_campaign(generate(_tiny(scenarios=2)), tmp_path, executor="serial")
    run = read_run(tmp_path)
    assert run is not None and run.complete
    assert (run.scenarios, run.finished, run.executor) == (2, 2, "serial")
    cpu = sum(r["cpu_time_s"] for r in rows)
    assert 0.5 * cpu < run.elapsed_s < cpu + 30.0  # serial: about the rows' own time
    text = write_report(rows, tmp_path)
    assert f"Elapsed: {run.elapsed_s / 60:.1f} min for 2 of 2 scenarios" in text
    (tmp_path / "run.json").write_text("{not json")
    assert read_run(tmp_path) is None  # a broken record leaves the line out, never crashes
    assert "Elapsed:" not in write_report(rows, tmp_path)


def test_an_interrupted_run_still_writes_its_record(tmp_path, monkeypatch):
    from companion.campaign import execute
    from companion.campaign.run_record import read_run

    def interrupted(scenarios, workers, scheduler):
        yield execute.run_scenario(scenarios[0])
        raise KeyboardInterrupt

    monkeypatch.setitem(execute.EXECUTORS, "serial", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_campaign(generate(_tiny(scenarios=3)), tmp_path, executor="serial")
    run = read_run(tmp_path)
    assert run is not None and not run.complete and (run.finished, run.scenarios) == (1, 3)
    assert "(interrupted)" in run.words()
