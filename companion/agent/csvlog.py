"""Compact per-tick CSV of an agent: state, slot, neighbours and commanded velocity (for plots)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

COLUMNS = [
    "t", "phase", "mode", "x", "y", "z", "vx", "vy", "vz", "cmd_vx", "cmd_vy", "cmd_vz",
    "slot_x", "slot_y", "slot_z", "neighbours", "max_neighbour_age_s", "clipped",
]  # fmt: skip


class TickCsv:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._f = open(self.path, "w", newline="")  # noqa: SIM115 (closed in close())
        self._w = csv.writer(self._f)
        self._w.writerow(COLUMNS)
        self.rows = 0

    def row(
        self,
        t: float,
        phase: int,
        pos: np.ndarray,
        vel: np.ndarray,
        cmd: np.ndarray,
        slot: np.ndarray,
        ages: dict[int, float],
        clipped: bool,
        mode: str,
    ) -> None:
        r = [f"{t:.3f}", int(phase), mode]
        r += [f"{x:.3f}" for x in (*pos, *vel, *cmd, *slot)]
        r += [len(ages), f"{max(ages.values()):.3f}" if ages else "", int(clipped)]
        self._w.writerow(r)
        self.rows += 1
        if self.rows % 100 == 0:
            self._f.flush()

    def close(self) -> None:
        self._f.close()
