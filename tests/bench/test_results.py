"""Benchmark figures: targets decide the exit code, README's table is generated and not stale."""

from __future__ import annotations

import json

import pytest

from bench import __main__ as runner
from bench import readme, results


@pytest.mark.parametrize(("path", "everything"), [(readme.README, False), (readme.DOC, True)])
def test_bench_tables_are_generated_from_the_committed_results(path, everything):
    text = path.read_text()
    assert readme.updated(text, readme.render(results.load(), everything)) == text, (
        f"{path.name}'s bench table is stale: run python -m bench.readme"
    )


def test_every_readme_figure_names_its_setup_and_target():
    data = results.load()
    shown = [f for b in data["benches"].values() for f in b["figures"] if f["readme"]]
    assert shown, "README shows no benchmark figure"
    for fig in shown:
        assert fig["setup"], fig["key"]
        assert fig["target"] is not None, f"{fig['key']} is in README without a target"


@pytest.mark.parametrize(
    ("op", "bound", "value", "ok"),
    [("<=", 1.0, 1.0, True), ("<=", 1.0, 1.01, False), (">=", 250, 200, False), ("<", 5, 4, True)],
)
def test_target_verdicts(op, bound, value, ok):
    assert results.Target(op, bound).met(value) is ok


def test_unknown_target_operator_is_refused():
    with pytest.raises(ValueError, match="operator"):
        results.Target("~", 1.0)


def _fake(figures):
    def run(name):
        rec = results.recorder(name)
        for key, value, target in figures:
            rec.record(key, key, value, "ms", "fake setup", target=target)

    return run


def test_runner_exits_non_zero_when_a_target_is_missed(tmp_path, monkeypatch):
    monkeypatch.setattr(results, "_CURRENT", {})
    out = tmp_path / "results.json"
    assert runner.main(["bench_sim"], _fake([("a", 3.0, ("<", 1.0))]), out) == 1
    data = json.loads(out.read_text())
    (fig,) = data["benches"]["bench_sim"]["figures"]
    assert fig["ok"] is False and fig["value"] == 3.0


def test_runner_exits_zero_when_every_target_is_met(tmp_path, monkeypatch):
    monkeypatch.setattr(results, "_CURRENT", {})
    out = tmp_path / "results.json"
    assert runner.main(["bench_sim"], _fake([("a", 0.5, ("<", 1.0)), ("b", 9.0, None)]), out) == 0


def test_runner_exits_non_zero_when_a_benchmark_fails(tmp_path, monkeypatch):
    monkeypatch.setattr(results, "_CURRENT", {})

    def boom(name):
        raise RuntimeError("no fleet")

    assert runner.main(["bench_sim"], boom, tmp_path / "r.json") == 1


def test_a_stale_table_is_detected():
    data = {
        "benches": {
            "bench_x": {
                "run_at": "t",
                "environment": {"machine": "m", "cores": 2, "load_avg_1min": 0.1},
                "figures": [
                    results.Figure(
                        "k", "thing", 2.0, "ms", "setup", results.Target("<", 5), True
                    ).as_json()
                ],
            }
        }
    }
    table = readme.render(data)
    text = f"intro\n{table}\noutro\n"
    assert readme.updated(text, table) == text
    data["benches"]["bench_x"]["figures"][0]["value"] = 3.0
    assert readme.updated(text, readme.render(data)) != text
    assert "| thing (setup) | 2 ms | < 5 ms | yes |" in table
