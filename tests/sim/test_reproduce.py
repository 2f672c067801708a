"""The reproduction report generator on a tiny missions folder (fast, into tmp_path)."""

from __future__ import annotations

import json

from companion.sim import reproduce

from .conftest import SWAP


def test_report_lists_missing_and_runs_present(tmp_path) -> None:
    missions = tmp_path / "missions"
    missions.mkdir()
    # a stand-in for vvf_overlap: the swap mission with a reference block of claims
    text = (
        "# Our setup: two drones swap places.\n# Assumed: 20 m apart.\n"
        + SWAP
        + (
            "reference:\n  paper: x.txt\n  experiment: swap\n  claims:\n"
            "    without_avoidance_min_distance_m: 0.0\n    collision_with_avoidance: false\n"
        )
    )
    (missions / "vvf_overlap.yaml").write_text(text)
    out = tmp_path / "docs" / "reproduction.md"
    rc = reproduce.main(
        ["--missions-dir", str(missions), "--out", str(out), "--only", "vvf_overlap", "vgr_canyon"]
    )
    assert rc == 0
    md = out.read_text()
    assert "not yet available" in md  # vgr_canyon is not in the tmp folder
    assert "> Our setup: two drones swap places." in md  # assumptions from the file header
    assert "| `without_avoidance_min_distance_m` | 0 |" in md
    assert "![" in md and (tmp_path / "docs" / "img" / "vvf_overlap_with.png").exists()
    assert (tmp_path / "docs" / "img" / "vvf_overlap_compare.png").exists()  # runs overlaid
    doc = json.loads(out.with_suffix(".json").read_text())
    runs = doc["vvf_overlap"]["runs"]
    assert set(runs) == {"with", "without"}
    assert runs["without"]["avoidance"] is False and runs["with"]["avoidance"] is True
    assert {"min_separation_m", "collisions", "per_pair"} <= set(runs["with"])
    assert doc["vgr_canyon"]["status"] == "not yet available"


def test_claims_are_compared_in_the_right_direction() -> None:
    runs = {
        "with": {"avoidance": True, "collisions": 0, "min_separation_m": 60.0},
        "without": {
            "avoidance": False,
            "collisions": 1,
            "min_separation_m": 0.2,
            "collision_radius_m": 5.0,
        },
    }
    ours, verdict = reproduce.compare_claim("without_avoidance_min_distance_m", 0.0, runs)
    assert verdict.startswith("agrees")
    ours, verdict = reproduce.compare_claim("with_avoidance_min_distance_m", 61.0, runs)
    assert ours == "60" and verdict.startswith("close")
    ours, verdict = reproduce.compare_claim("with_avoidance_min_distance_m", 120.0, runs)
    assert verdict.startswith("differs")
    assert reproduce.compare_claim("collision_with_avoidance", False, runs)[1] == "agrees"
    iapf = {"iapf": {"formation_error_rms_m": 0.7}, "apf": {"formation_error_rms_m": 1.0}}
    ours, verdict = reproduce.compare_claim(
        "avg_position_error_reduction_vs_traditional_apf", 0.3, iapf
    )
    assert ours.startswith("30%") and verdict.startswith("agrees")


def test_unknown_experiment_name_is_an_error(tmp_path, capsys) -> None:
    assert reproduce.main(["--out", str(tmp_path / "r.md"), "--only", "nope"]) == 2
    assert "nope" in capsys.readouterr().err
    assert not (tmp_path / "r.md").exists()


def test_every_experiment_has_its_mission_named_as_the_issue_says() -> None:
    names = {e.mission for e in reproduce.EXPERIMENTS}
    assert names == {
        "vvf_overlap",
        "vvf_line",
        "vgr_line_abreast",
        "vgr_canyon",
        "vgr_collision",
        "show_sphere_ring",
        "iapf_target",
        "hvk_same_start",
        "hvk_different_start",
    }


def test_commentary_is_filled_from_the_runs_or_says_it_cannot_be() -> None:
    runs = {
        "with": {"min_separation_m": 161.2},
        "without": {"min_separation_m": 44.6},
    }
    note = reproduce.render_note("vgr_collision", runs)
    assert "161 m" in note and "45 m" in note
    missing = reproduce.render_note("vgr_collision", {"with": {}})
    assert "did not produce" in missing
    assert reproduce.render_note("no_such_mission", runs) is None
