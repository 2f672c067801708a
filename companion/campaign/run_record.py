"""The run record (``run.json`` beside the results): how the campaign run itself went.

The campaign's elapsed wall time is its own figure: the rows' wall times overlap across
workers, so their sum is not it. ``run_campaign`` writes the record when it stops (also on
Ctrl-C), and the report prints it under the cost line.
"""

from __future__ import annotations

import json
import logging
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path

RUN = "run.json"
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunRecord:
    """One run's record, as ``run.json`` holds it."""

    started: float  # Unix time
    elapsed_s: float  # from the first scenario handed out to the last row written
    scenarios: int
    finished: int  # rows written (fewer after Ctrl-C)
    executor: str
    workers: int
    complete: bool  # every scenario ran (not interrupted)

    def words(self) -> str:
        when = datetime.fromtimestamp(self.started, UTC).strftime("%Y-%m-%d %H:%M")
        done = "" if self.complete else " (interrupted)"
        return (
            f"Elapsed: {self.elapsed_s / 60:.1f} min for {self.finished} of {self.scenarios} "
            f"scenarios{done}, executor `{self.executor}` with {self.workers} workers, "
            f"started {when} UTC."
        )


def write_run(out: Path, record: RunRecord) -> None:
    (out / RUN).write_text(json.dumps(asdict(record), indent=1, sort_keys=True) + "\n")


def read_run(path: str | Path) -> RunRecord | None:
    """The run record in a results directory; None when there is none (runs made before it
    was written) or it does not parse (named in a warning)."""
    p = Path(path) / RUN
    if not p.exists():
        return None
    try:
        return RunRecord(**json.loads(p.read_text()))
    except (json.JSONDecodeError, TypeError) as exc:
        log.warning("%s: not a run record (%s); the report leaves the elapsed time out", p, exc)
        return None
