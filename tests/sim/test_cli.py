"""``companion simulate``: JSON keys, plot, --compare, and rejection before anything runs."""

from __future__ import annotations

import json

import pytest

from companion.cli import main as companion_main

from .conftest import write

REQUIRED = {
    "min_separation_m",
    "min_separation_time_s",
    "collisions",
    "per_pair",
    "formation_error_rms_m",
    "duration_s",
    "warning_intrusions",
    "geofence_violations",
    "obstacle_violations",
    "convergence_time_s",
    "total_path_length_m",
    "flight_time_s",
    "arrival_time_spread_s",
    "total_energy_proxy",
}


def test_json_and_plot(swap_yaml, tmp_path, capsys) -> None:
    out_json, out_png = tmp_path / "r.json", tmp_path / "r.png"
    rc = companion_main(
        ["simulate", str(swap_yaml), "--no-filter", "--json", str(out_json), "--plot", str(out_png)]
    )
    assert rc == 0
    doc = json.loads(out_json.read_text())
    assert REQUIRED <= set(doc)
    assert doc["per_pair"]["1-2"].keys() == {"min_m", "time_s"}
    # the head-on swap is a collision course the simple test law does not resolve (the safety
    # filter, off here, would; tests/safety covers it): exactly
    # the pair 1-2 comes within the 1 m collision radius, vehicle 3 stays clear of both
    assert doc["collisions"] == 1 and doc["duration_s"] == pytest.approx(20.0)
    assert doc["per_pair"]["1-2"]["min_m"] < 1.0
    assert doc["per_pair"]["1-3"]["min_m"] > 3.0 and doc["per_pair"]["2-3"]["min_m"] > 3.0
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out
    assert "min separation" in printed and "sim_slot" in printed


def test_no_avoidance_duration_seed(swap_yaml, tmp_path) -> None:
    out = tmp_path / "r.json"
    args = ["simulate", str(swap_yaml), "--no-avoidance", "--duration", "4", "--seed", "9"]
    assert companion_main([*args, "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["avoidance"] is False and doc["seed"] == 9
    assert doc["duration_s"] == pytest.approx(4.0)


def test_compare_runs_each_law(swap_yaml, tmp_path, monkeypatch, capsys) -> None:
    """Two different laws: each compared run is what a run under that law alone gives."""
    from companion.guidance import LAW_REGISTRY

    monkeypatch.setitem(LAW_REGISTRY, "sim_null", "companion.sim.testing:NullLaw")
    single = tmp_path / "s.json"
    assert companion_main(["simulate", str(swap_yaml), "--no-filter", "--json", str(single)]) == 0
    alone = json.loads(single.read_text())
    out = tmp_path / "c.json"
    rc = companion_main(
        [
            "simulate",
            str(swap_yaml),
            "--no-filter",
            "--compare",
            "sim_slot,sim_null",
            "--json",
            str(out),
        ]
    )
    assert rc == 0
    doc = json.loads(out.read_text())
    assert set(doc["runs"]) == {"sim_slot", "sim_null"}
    for run in doc["runs"].values():
        assert REQUIRED <= set(run)
    slot, null = doc["runs"]["sim_slot"], doc["runs"]["sim_null"]
    for key in ("collisions", "min_separation_m", "total_path_length_m", "per_pair"):
        assert slot[key] == alone[key], key
    # zero commands: nobody moves, so the closest pair is 1-3 at their 10 m start spacing
    assert null["collisions"] == 0 and null["total_path_length_m"] == pytest.approx(0.0, abs=1e-9)
    assert null["min_separation_m"] == pytest.approx(10.0, abs=1e-6)
    assert slot["collisions"] == 1 and slot["total_path_length_m"] > 35.0
    printed = capsys.readouterr().out
    assert "sim_null" in printed and "sim_slot" in printed


@pytest.mark.parametrize(
    "edit, extra, field",
    [
        (("duration: 20", "duraton: 20"), [], "duraton"),  # schema: unknown field
        (("", ""), ["--law", "nope"], "guidance.law"),
        (("{law: sim_slot, rate_hz: 20}", "{law: sim_slot, params: {kq: 1}}"), [], "params"),
        (
            (
                "duration: 20",
                "duration: 20\nobstacles: [{type: sphere, center: [0, 10, 10], radius: 2}]",
            ),
            [],
            "vehicles[2].start",
        ),
        (("", ""), ["--compare", "sim_slot,nope"], "guidance.law"),
    ],
)
def test_bad_missions_rejected_with_file_field_reason(
    swap_yaml, tmp_path, capsys, edit, extra, field
) -> None:
    path = write(tmp_path, swap_yaml.read_text().replace(*edit), "bad.yaml")
    out = tmp_path / "never.json"
    rc = companion_main(["simulate", str(path), *extra, "--json", str(out)])
    assert rc == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and field in err
    assert not out.exists()  # nothing ran, nothing written


def test_missing_file_rejected(tmp_path, capsys) -> None:
    assert companion_main(["simulate", str(tmp_path / "nope.yaml")]) == 2
    assert "nope.yaml" in capsys.readouterr().err


def test_a_failing_law_exits_1_with_the_reason(swap_yaml, tmp_path, monkeypatch, capsys) -> None:
    from companion.guidance import LAW_REGISTRY

    monkeypatch.setitem(LAW_REGISTRY, "broken", "tests.sim.test_engine:BrokenLaw")
    out = tmp_path / "r.json"
    assert companion_main(["simulate", str(swap_yaml), "--law", "broken", "--json", str(out)]) == 1
    assert "boom" in capsys.readouterr().err
    assert not out.exists()
