"""``campaign compare``: the row-equality count tells a speed change from a behaviour change."""

from companion.campaign.compare import compare_markdown


def _row(i, sep, cpu):
    return {"id": i, "outcome": "ok", "min_separation_m": sep, "cpu_time_s": cpu,
            "wall_time_s": cpu + 0.1, "collisions": 0}  # fmt: skip


def test_rows_equal_but_for_timings_are_counted_per_run():
    before = [_row(0, 3.5, 4.0), _row(1, 4.0, 5.0), _row(2, 5.0, 6.0)]
    faster = [_row(0, 3.5, 3.0), _row(1, 4.0, 4.1), _row(2, 5.0, 4.4)]  # same flights
    changed = [_row(0, 3.5, 3.0), _row(1, 4.25, 4.1), _row(2, 5.0, 4.4)]  # one flew otherwise
    text = compare_markdown([("before", before), ("faster", faster), ("changed", changed)])
    line = next(x for x in text.splitlines() if x.startswith("| rows equal to before's"))
    assert line.endswith("| - | 3 | 2 |")
    assert "| CPU s per scenario, mean | 5.00 | 3.83 | 3.83 |" in text


def test_only_shared_scenarios_are_compared():
    text = compare_markdown(
        [("a", [_row(0, 3.0, 1.0), _row(1, 3.0, 1.0)]), ("b", [_row(1, 3.0, 2.0)])]
    )
    assert text.startswith("1 scenarios flown by every run")
    assert text.splitlines()[-1].endswith("| - | 1 |")


def test_run_records_add_each_runs_elapsed_time():
    from companion.campaign.run_record import RunRecord

    rows = [_row(0, 3.0, 1.0)]
    rec = RunRecord(0.0, 1710.0, 1000, 1000, "pool", 2, True)
    cut = RunRecord(0.0, 60.0, 1000, 37, "pool", 2, False)
    text = compare_markdown([("a", rows), ("b", rows), ("c", rows)], [rec, None, cut])
    assert (
        "| campaign elapsed, whole run (min) | 28.5 for 1000 | - | 1.0 for 37 (interrupted) |"
        in text
    )
    assert "campaign elapsed" not in compare_markdown([("a", rows), ("b", rows)], [None, None])
