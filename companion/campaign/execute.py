"""Run a campaign's scenarios on an executor and stream the rows to disk.

Executors are a handler table with one shape: ``(scenarios, workers, scheduler) -> iterator of
rows as they finish``. ``dask`` (the default) runs on a ``distributed.LocalCluster`` of
``workers`` single-threaded processes bound to 127.0.0.1, or, with ``scheduler``, on an
existing cluster (``tcp://host:8786``) whose workers have this package installed. ``pool`` is
a local process pool; ``serial`` runs in this process (tests, debugging). Every path calls
the same ``run_scenario``, so the rows agree whichever runs them.

Rows are appended to ``results.jsonl`` as they arrive (flushed per row: an interrupted run
leaves every finished row readable), then rewritten in id order with a CSV and a Parquet file
(the ``campaign`` extra's pyarrow; without it a warning says the Parquet file is missing).
``run.json`` records the run's own elapsed time (also when it was interrupted).
"""

from __future__ import annotations

import csv
import importlib.util
import json
import logging
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .run_record import RunRecord, write_run
from .runner import run_scenario
from .scenarios import Scenario

RESULTS = "results.jsonl"
log = logging.getLogger(__name__)


def _serial(scenarios: list[Scenario], workers: int, scheduler: str | None) -> Iterator[dict]:
    for sc in scenarios:
        yield run_scenario(sc)


def _pool(scenarios: list[Scenario], workers: int, scheduler: str | None) -> Iterator[dict]:
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(max_workers=workers) as ex:
        futures = [ex.submit(run_scenario, sc) for sc in scenarios]
        for f in as_completed(futures):
            yield f.result()


@contextmanager
def dask_client(workers: int, scheduler: str | None):
    """A client on ``scheduler``, or on a LocalCluster of ``workers`` processes (127.0.0.1)."""
    from distributed import Client, LocalCluster

    if scheduler:
        with Client(scheduler) as client:
            yield client
        return
    with (
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            # no dashboard; the scheduler's HTTP routes still get a server: an ephemeral
            # localhost port, not 8787, which a second campaign (or a test) would collide on
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
            silence_logs=40,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def _dask(scenarios: list[Scenario], workers: int, scheduler: str | None) -> Iterator[dict]:
    from distributed import as_completed

    with dask_client(workers, scheduler) as client:
        futures = client.map(run_scenario, scenarios, pure=False)
        try:
            for f in as_completed(futures):
                yield f.result()
        finally:
            client.cancel(futures)


EXECUTORS: dict[str, Callable[[list[Scenario], int, str | None], Iterator[dict]]] = {
    "dask": _dask,
    "pool": _pool,
    "serial": _serial,
}


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1)


def _progress(enabled: bool, total: int):
    if not enabled:
        return None
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    bar = Progress(
        TextColumn("[bold]campaign"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[failed]} not ok"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    bar.start()
    bar.add_task("campaign", total=total, failed=0)
    return bar


def run_campaign(
    scenarios: list[Scenario],
    out_dir: str | Path,
    *,
    executor: str = "dask",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
) -> list[dict[str, Any]]:
    """Run every scenario, write ``results.jsonl`` and ``results.csv`` under ``out_dir``."""
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}; use one of {', '.join(EXECUTORS)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / RESULTS
    rows: list[dict[str, Any]] = []
    bar = _progress(progress, len(scenarios))
    n_workers = workers or default_workers()
    started, t0 = time.time(), time.perf_counter()
    complete = False
    try:
        with path.open("w") as fh:
            for row in EXECUTORS[executor](scenarios, n_workers, scheduler):
                rows.append(row)
                fh.write(json.dumps(row, sort_keys=True) + "\n")
                fh.flush()
                if bar is not None:
                    bad = sum(r["outcome"] != "ok" for r in rows)
                    bar.update(bar.task_ids[0], advance=1, failed=bad)
        complete = True
    finally:
        if bar is not None:
            bar.stop()
        write_run(out, RunRecord(started, time.perf_counter() - t0, len(scenarios), len(rows),
                                 executor, n_workers, complete))  # fmt: skip
    rows.sort(key=lambda r: r["id"])
    write_rows(rows, out)
    return rows


def write_rows(rows: list[dict[str, Any]], out: Path) -> None:
    """``results.jsonl`` in id order, ``results.csv`` with the union of the columns and
    ``results.parquet`` (the same columns, tracebacks included) when pyarrow is installed."""
    with (out / RESULTS).open("w") as fh:
        for r in rows:
            fh.write(json.dumps(r, sort_keys=True) + "\n")
    cols: list[str] = sorted({k for r in rows for k in r if k != "traceback"})
    with (out / "results.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    if parquet_available():
        write_parquet(rows, out / "results.parquet")
    else:
        log.warning(
            "results.parquet not written: pyarrow is not installed "
            "(pip install 'formation-companion[campaign]'); results.jsonl and .csv are complete"
        )


def parquet_available() -> bool:
    return importlib.util.find_spec("pyarrow") is not None


def write_parquet(rows: list[dict[str, Any]], path: Path) -> None:
    """One Parquet column per key of any row (missing: null). A column whose values mix
    kinds pyarrow cannot unify (text and numbers) is written as text."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = sorted({k for r in rows for k in r})
    arrays = {}
    for c in cols:
        values = [r.get(c) for r in rows]
        try:
            arrays[c] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            arrays[c] = pa.array([None if v is None else str(v) for v in values])
    pq.write_table(pa.table(arrays), path)


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a results file (or of the ``results.jsonl`` in a directory); a torn last line
    (a run killed mid-write) is skipped, every whole row is kept."""
    p = Path(path)
    if p.is_dir():
        p = p / RESULTS
    rows = []
    for line in p.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows
