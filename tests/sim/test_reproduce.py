"""The reproduction report generator: verdict words, exit status, and the committed report.

The last test regenerates the fast experiments (``Experiment.fast``) and compares them with
``docs/reproduction.json`` / ``.md``, and checks the report's inputs hash against the tree:
a report left stale by a change to a mission or to the code that produced it fails here.
"""

from __future__ import annotations

import json
import math
import re

import pytest

from companion.mission.loader import load_mission
from companion.sim import reproduce
from companion.sim.reproduce import inputs
from companion.sim.reproduce.experiments import Ablation
from companion.sim.reproduce.notes import ablation

from .conftest import MISSIONS, ROOT, SWAP

DOCS = ROOT / "docs"
TIMING = {"wall_time_s", "realtime_factor", "realtime_factor_cpu", "report_wall_s"}


def _swap_mission(tmp_path, stem: str, extra: str = "") -> object:
    missions = tmp_path / "missions"
    missions.mkdir(exist_ok=True)
    text = (
        "# Our setup: two drones swap places.\n# Assumed: 20 m apart.\n"
        + SWAP
        + extra
        + (
            "reference:\n  paper: x.txt\n  experiment: swap\n  claims:\n"
            "    adapted_formation_shape: line_astern\n    reformation_success: true\n"
        )
    )
    (missions / f"{stem}.yaml").write_text(text)
    return missions


def test_report_lists_missing_and_runs_present_and_exits_1_for_the_missing(tmp_path) -> None:
    missions = _swap_mission(tmp_path, "vgr_canyon")
    out = tmp_path / "docs" / "reproduction.md"
    rc = reproduce.main(
        ["--missions-dir", str(missions), "--out", str(out), "--only", "vgr_canyon", "vvf_line"]
    )
    assert rc == 1  # vvf_line has no mission file here: no result is a failure
    md = out.read_text()
    assert "not yet available" in md
    assert "> Our setup: two drones swap places." in md  # assumptions from the file header
    assert "| `adapted_formation_shape` | line_astern |" in md
    assert "![" in md and (tmp_path / "docs" / "img" / "vgr_canyon_with.png").exists()
    doc = json.loads(out.with_suffix(".json").read_text())
    runs = doc["experiments"]["vgr_canyon"]["runs"]
    assert set(runs) == {"with"} and runs["with"]["avoidance"] is True
    assert {"min_separation_m", "collisions", "per_pair", "turn"} <= set(runs["with"])
    assert doc["experiments"]["vvf_line"]["status"] == "not yet available"
    assert any(p.endswith("missions/vgr_canyon.yaml") for p in doc["inputs"]["files"])
    assert doc["inputs"]["hash"] in md


def test_all_runs_flown_exits_0_and_a_failing_run_exits_1(tmp_path) -> None:
    missions = _swap_mission(tmp_path, "vgr_canyon")
    out = tmp_path / "ok" / "r.md"
    args = ["--missions-dir", str(missions), "--only", "vgr_canyon", "--no-plots"]
    assert reproduce.main([*args, "--out", str(out)]) == 0
    bad = tmp_path / "bad"
    bad.mkdir()
    text = (missions / "vgr_canyon.yaml").read_text()
    text = text.replace("guidance: {law: sim_slot, rate_hz: 20}", "guidance:\n  law: no_such_law")
    (bad / "vgr_canyon.yaml").write_text(text)
    out = tmp_path / "bad" / "r.md"
    assert (
        reproduce.main(["--missions-dir", str(bad), "--only", "vgr_canyon", "--out", str(out)]) == 1
    )
    assert "⚠" in out.read_text()  # the failure is in the report too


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


def _planner_run(arrival: float, radii: list[float]) -> dict:
    plan = [{"id": i, "length_km": 1300.0, "speed_mps": 180.0, "length_rank": 1} for i in (1, 2)]
    return {
        "with": {
            "arrival_time_s": {"1": arrival, "2": arrival},
            "arrival_time_spread_s": 0.0,
            "plan": plan,
            "turn_radii_m": radii,
            "collisions": 0,
        }
    }


def test_a_mission_imposed_claim_is_labelled_imposed_never_close() -> None:
    m = load_mission(MISSIONS / "hvk_same_start.yaml")
    exp = next(e for e in reproduce.EXPERIMENTS if e.mission == "hvk_same_start")
    runs = _planner_run(7200.0, [1200.0, 1340.0])
    ours, verdict = reproduce.compare_claim("arrival_time_s", 7200, runs, m, exp.chosen)
    assert verdict.startswith("imposed") and "close" not in verdict and "7,200" in verdict
    _, verdict = reproduce.compare_claim("lead_path_length_km", 1320, runs, m, exp.chosen)
    assert verdict.startswith("chosen") and "close" not in verdict
    # without the labels the same numbers would get the band: the label is what changes it
    assert reproduce.compare_claim("arrival_time_s", 7200, runs, m)[1].startswith("close")


def test_an_input_the_run_does_not_fly_is_flagged() -> None:
    m = load_mission(MISSIONS / "hvk_same_start.yaml")
    ours, verdict = reproduce.compare_claim(
        "turn_radius_m", 500, _planner_run(7200.0, [1200.0, 1340.0]), m
    )
    assert "NOT used" in verdict and "1,200–1,340" in ours
    _, verdict = reproduce.compare_claim("turn_radius_m", 500, _planner_run(7200.0, [500.0]), m)
    assert verdict == "input, used"


def test_an_error_bound_is_judged_through_the_turn_not_after_it() -> None:
    turn = {"max_m": 22.0, "entry_max_m": 21.0, "mid_max_m": 5.7, "exit_max_m": 22.0}
    runs = {"with": {"formation_error_steady_m": 0.05, "turn": turn}}
    ours, verdict = reproduce.compare_claim("steady_state_error_max_m", 5.0, runs)
    assert verdict.startswith("differs") and "22 m" in ours
    runs["with"]["turn"] = None  # no turn flown: the steady window is all there is
    assert reproduce.compare_claim("steady_state_error_max_m", 5.0, runs)[1].startswith("agrees")


def test_the_ablation_names_the_change_that_moves_toward_the_paper() -> None:
    m = load_mission(MISSIONS / "vvf_overlap.yaml")
    runs = {
        "without": {"first_collision_time_s": 155.6},
        "a": {
            "first_collision_time_s": 155.9,
            "overrides": {"dynamics": {"multicopter": {"tau": 0.01}}},
        },
        "b": {
            "first_collision_time_s": 140.0,
            "overrides": {"params": {"follower_traction": "printed"}},
        },
    }
    ab = Ablation("first_collision_time_s", "without", "claim", ("a", "b"))
    text = ablation(ab, runs, {"claim": 130}, m, "vvf_overlap")
    assert text.endswith("comes from `follower_traction: printed` (default `proportional`).")
    assert "155.9 (+0.3)" in text and "140 (-15.6)" in text
    text = ablation(ab, runs, {"claim": 170}, m, "vvf_overlap")
    assert "comes from multicopter dynamics" in text


def test_unknown_experiment_name_is_an_error(tmp_path, capsys) -> None:
    assert reproduce.main(["--out", str(tmp_path / "r.md"), "--only", "nope"]) == 2
    assert "nope" in capsys.readouterr().err
    assert not (tmp_path / "r.md").exists()


def test_commentary_is_filled_from_the_runs_or_says_it_cannot_be() -> None:
    exp = next(e for e in reproduce.EXPERIMENTS if e.mission == "vgr_collision")
    m = load_mission(MISSIONS / "vgr_collision.yaml")
    runs = {
        "with": {"avoidance": True, "min_separation_m": 161.2},
        "without": {"avoidance": False, "min_separation_m": 44.6},
    }
    note = reproduce.render_note(exp, {"mission": m, "runs": runs})
    assert "161 m" in note and "45 m" in note
    missing = reproduce.render_note(exp, {"mission": m, "runs": {"with": {}}})
    assert "did not produce" in missing


def _numbers(x, path=""):
    """Every numeric leaf of a JSON tree, by path (timings left out)."""
    if isinstance(x, dict):
        for k, v in x.items():
            if k not in TIMING:
                yield from _numbers(v, f"{path}.{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _numbers(v, f"{path}[{i}]")
    elif isinstance(x, (int, float)) and not isinstance(x, bool):
        yield path, x


def _claims_rows(md: str, title: str) -> list[str]:
    section = md.split(f"## {title}\n", 1)[1].split("\n## ", 1)[0]
    table = section.split("**The paper's numbers beside ours**", 1)[1].split("\n\n")[1]
    return table.splitlines()


def test_committed_report_is_current(tmp_path) -> None:
    md = (DOCS / "reproduction.md").read_text()
    committed = json.loads((DOCS / "reproduction.json").read_text())
    table = committed["inputs"]["files"]
    stated = re.search(r"Inputs hash `([0-9a-f]+)`", md).group(1)
    assert stated == committed["inputs"]["hash"] == inputs.combined(table)
    changed = [
        p for p, sha in table.items() if not (ROOT / p).exists() or inputs.file_sha(ROOT / p) != sha
    ]
    assert not changed, f"docs/reproduction.md is stale (run `make reproduce`): {changed}"
    assert set(committed["experiments"]) == {e.mission for e in reproduce.EXPERIMENTS}

    out = tmp_path / "r.md"
    assert reproduce.main(["--fast", "--no-plots", "--out", str(out)]) == 0
    fresh = json.loads(out.with_suffix(".json").read_text())["experiments"]
    fast = [e for e in reproduce.EXPERIMENTS if e.fast]
    assert fast and set(fresh) == {e.mission for e in fast}
    for e in fast:
        new, old = (
            dict(_numbers(fresh[e.mission])),
            dict(_numbers(committed["experiments"][e.mission])),
        )
        assert new.keys() == old.keys(), e.mission
        bad = [k for k in new if not math.isclose(new[k], old[k], rel_tol=1e-6, abs_tol=1e-9)]
        assert not bad, f"{e.mission}: {[(k, old[k], new[k]) for k in bad[:5]]}"
        assert _claims_rows(out.read_text(), e.title) == _claims_rows(md, e.title)


@pytest.mark.parametrize("exp", reproduce.EXPERIMENTS, ids=lambda e: e.mission)
def test_every_experiment_names_runs_missions_and_claims_that_exist(exp) -> None:
    m = load_mission(MISSIONS / f"{exp.mission}.yaml")
    stems = {r.mission for r in exp.beside if r.mission} | {
        s for s, _ in (exp.sweep.missions if exp.sweep else ())
    }
    for stem in stems:
        load_mission(MISSIONS / f"{stem}.yaml")
    assert set(exp.chosen) <= set(m.reference.claims)
    for ab in exp.ablations:
        slugs = {r.slug for r in (*exp.runs, *exp.beside)}
        assert {ab.base, *ab.variants} <= slugs and ab.claim in m.reference.claims


def test_closing_note_lists_each_changed_verdict_before_and_after(tmp_path) -> None:
    from companion.sim.reproduce.history import changed_verdicts, verdicts_from_md, write_closing

    old = (
        "## VGR scenario 1\n\n- Mission: `missions/vgr_line_abreast.yaml` · law `vgr`\n\n"
        "**The paper's numbers beside ours**\n\n| claim | paper | ours | verdict |\n"
        "|---|---|---|---|\n| `steady_state_error_max_m` | 5 | 0.05 m | agrees (below) |\n"
        "| `spacing_m` | 300 | (input) | setup |\n\n**Our runs**\n\n| `x` | 1 | 2 | agrees |\n"
    )
    base = {"source": "old", "verdicts": verdicts_from_md(old)}
    assert set(base["verdicts"]["vgr_line_abreast"]) == {"steady_state_error_max_m", "spacing_m"}
    now = {
        "vgr_line_abreast": {
            "steady_state_error_max_m": {"ours": "22 m", "verdict": "differs (above)"},
            "spacing_m": {"ours": "300", "verdict": "setup (not checked)"},
        }
    }
    rows = changed_verdicts(base, now)
    assert rows == [
        (
            "vgr_line_abreast",
            "steady_state_error_max_m",
            "agrees (below)",
            "differs (above)",
            "22 m",
        )
    ]
    lines: list[str] = []
    write_closing(lines.append, base, now, {"vgr_line_abreast"})
    assert "| `vgr_line_abreast` | `steady_state_error_max_m` | agrees (below) | differs" in (
        "\n".join(lines)
    )


def test_committed_report_has_a_closing_note_against_the_baseline() -> None:
    md = (DOCS / "reproduction.md").read_text()
    assert "## Changed verdicts" in md and "_No baseline" not in md
    committed = json.loads((DOCS / "reproduction.json").read_text())
    for stem, claims in committed["experiments"].items():
        assert claims["verdicts"], stem  # every experiment's claims were judged


def test_a_comparison_claim_is_judged_over_the_whole_sweep() -> None:
    from companion.sim.reproduce.experiments import Sweep
    from companion.sim.reproduce.report import _over_sweep

    sw = Sweep("avg_reduction_vs_apf", "apf", "k_att", (1.0, 10.0), (("m", "with the trap"),))
    row = ("avg_reduction_vs_apf", 0.3, "64%", "same direction")
    cells = [{"reduction": 0.64}, {"reduction": -0.09}]
    verdict = _over_sweep(row, sw, cells)[3]
    assert verdict.startswith("depends on the baseline") and "opposite in 1" in verdict
    assert "-9% to +64%" in verdict
    assert _over_sweep(row, sw, [{"reduction": 0.64}])[3] == "same direction (in all 1 sweep cells)"
    assert _over_sweep(("other", 1, "x", "agrees"), sw, cells)[3] == "agrees"
