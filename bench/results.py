"""Figures a benchmark measured, each with its target, written to ``bench/results.json``.

Every benchmark records what it measured through one ``Recorder``: the value, its unit, the
setup it was measured in (so a reader sees the hard case, not a label), and the target the
figure must meet. ``python -m bench`` merges each benchmark's figures into results.json and
exits non-zero when a target is missed; README's "Where things stand" table is generated from
that file (``python -m bench.readme``), and a test fails when the README is stale.
"""

from __future__ import annotations

import json
import operator
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

RESULTS = Path(__file__).with_name("results.json")

_OPS: dict[str, Callable[[float, float], bool]] = {
    "<=": operator.le,
    "<": operator.lt,
    ">=": operator.ge,
    ">": operator.gt,
}


@dataclass(frozen=True)
class Target:
    """A figure's bound: ``value OP bound`` must hold."""

    op: str
    bound: float

    def __post_init__(self) -> None:
        if self.op not in _OPS:
            raise ValueError(f"target operator {self.op!r}: use one of {sorted(_OPS)}")

    def met(self, value: float) -> bool:
        return _OPS[self.op](value, self.bound)

    def text(self, unit: str) -> str:
        return f"{self.op} {_fmt(self.bound)} {unit}".strip()


@dataclass
class Figure:
    """One measured number, where it was measured, and whether it met its target."""

    key: str
    label: str
    value: float
    unit: str
    setup: str
    target: Target | None = None
    readme: bool = False  # shown in README's table

    @property
    def ok(self) -> bool | None:
        return None if self.target is None else self.target.met(self.value)

    def as_json(self) -> dict[str, object]:
        d = asdict(self)
        d["target"] = None if self.target is None else asdict(self.target)
        d["ok"] = self.ok
        return d


@dataclass
class Recorder:
    """Collects one benchmark's figures; ``python -m bench`` writes them out."""

    bench: str
    figures: list[Figure] = field(default_factory=list)

    def record(
        self,
        key: str,
        label: str,
        value: float,
        unit: str,
        setup: str,
        target: tuple[str, float] | None = None,
        readme: bool = False,
    ) -> Figure:
        fig = Figure(
            key,
            label,
            float(value),
            unit,
            setup,
            None if target is None else Target(*target),
            readme,
        )
        self.figures = [f for f in self.figures if f.key != key] + [fig]
        verdict = "" if fig.ok is None else ("  OK" if fig.ok else "  MISSED")
        goal = "" if fig.target is None else f" (target {fig.target.text(unit)})"
        print(f"  [{key}] {label}: {_fmt(fig.value)} {unit}{goal}{verdict}", flush=True)
        return fig

    @property
    def missed(self) -> list[Figure]:
        return [f for f in self.figures if f.ok is False]


_CURRENT: dict[str, Recorder] = {}


def recorder(bench: str) -> Recorder:
    """The recorder of benchmark ``bench`` (one per run of the process)."""
    name = bench.rsplit(".", 1)[-1]
    return _CURRENT.setdefault(name, Recorder(name))


def machine() -> dict[str, object]:
    """What the figures were measured on, including how busy the machine was."""
    return {
        "machine": platform.machine(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "load_avg_1min": round(os.getloadavg()[0], 2),
    }


def load(path: Path = RESULTS) -> dict[str, object]:
    if not path.exists():
        return {"benches": {}}
    return json.loads(path.read_text())


def save(recorders: list[Recorder], path: Path = RESULTS) -> None:
    """Merge these benchmarks' figures into results.json (others' figures are kept)."""
    data = load(path)
    benches = dict(data.get("benches", {}))  # type: ignore[call-overload]
    for rec in recorders:
        benches[rec.bench] = {
            "run_at": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "environment": machine(),
            "figures": [f.as_json() for f in rec.figures],
        }
    data = {"benches": dict(sorted(benches.items()))}
    path.write_text(json.dumps(data, indent=1, sort_keys=False) + "\n")


def _fmt(x: float) -> str:
    if x == 0 or 0.01 <= abs(x) < 1e5:
        return f"{x:.3g}" if abs(x) < 100 else f"{x:.0f}"
    return f"{x:.2e}"


def fmt(x: float) -> str:
    """The way figures are printed in README and reports."""
    return _fmt(x)


if __name__ == "__main__":  # pragma: no cover - a quick look at the stored figures
    json.dump(load(), sys.stdout, indent=1)
