"""What one control tick knows of the other vehicles, from their swarm-bus states.

Three consumers read it differently: the law (rows in mission order, a stale neighbour's
velocity zeroed, forgotten after ``forget_s``), the setpoint limiter (a guard sphere per
neighbour, widened once it is lost) and the separation filter (every mission neighbour ever
heard, forgotten or not, flagged cooperative only while fresh, flying and trusted). Pure: the
caller passes the clock reading.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from companion.agent.phase import Phase
from companion.safety.filter import Neighbours

_ZERO3 = np.zeros(3)
FilterRow = tuple[np.ndarray, np.ndarray, float, bool, float]  # pos, vel, age, coop, accuracy


@dataclass(frozen=True)
class TableRules:
    """The agent's thresholds and the mission facts the table is built with."""

    stale_s: float  # older: no velocity for the law, not cooperative
    keep_s: float  # older: lost (a leader: a data fault; others: a widened guard)
    forget_s: float  # older: out of the law's rows (never out of the filter's)
    guard_r: float  # m, the limiter's guard around a neighbour
    widened_r: float  # m, ... around a lost one
    known: frozenset[int]  # the mission's vehicle ids
    filters_too: frozenset[int]  # vehicles that run the same filter (multicopters)
    leader_id: int | None = None


@dataclass
class NeighbourTable:
    rows: dict[int, tuple[np.ndarray, np.ndarray, float]]  # the law's (own row included)
    guard_pos: list[np.ndarray] = field(default_factory=list)
    guard_r: list[float] = field(default_factory=list)
    ages: dict[int, float] = field(default_factory=dict)  # of the neighbours the law uses
    filter_rows: list[FilterRow] = field(default_factory=list)
    leader_lost: str | None = None  # "leader 1 lost for 6.0 s"
    leader_done: str | None = None  # the leader announced the end of its route

    def filter_neighbours(self) -> Neighbours:
        rows = self.filter_rows
        if not rows:
            return Neighbours.none()
        return Neighbours(
            np.array([r[0] for r in rows], dtype=float),
            np.array([r[1] for r in rows], dtype=float),
            np.array([r[2] for r in rows], dtype=float),
            np.array([r[3] for r in rows], dtype=bool),
            np.array([r[4] for r in rows], dtype=float),
        )


def build_table(
    vid: int,
    own: tuple[np.ndarray, np.ndarray, float],
    neighbours: Mapping[int, Any],  # sysid -> SwarmState-like (pos, vel, t_pos, phase, ...)
    now: float,
    r: TableRules,
) -> NeighbourTable:
    """The table for this tick; stops early (``leader_done``) when the leader has finished."""
    table = NeighbourTable(rows={vid: own})
    for sid, n in neighbours.items():
        if sid not in r.known:
            continue
        a = now - n.t_pos
        if a > r.forget_s:  # gone from the law, never from the filter: it may be there
            table.filter_rows.append((n.pos, n.vel, a, False, n.accuracy))
            continue
        table.ages[sid] = a
        if sid == r.leader_id:
            if a > r.keep_s:
                table.leader_lost = f"leader {sid} lost for {a:.1f} s"
            elif n.phase in (Phase.ENDING, Phase.DONE):
                table.leader_done = f"leader {sid} finished the route"
                return table
        # stale: its last known state, not extrapolated
        table.rows[sid] = (n.pos, _ZERO3 if a > r.stale_s else n.vel, a)
        table.guard_pos.append(n.pos)
        table.guard_r.append(r.widened_r if a > r.keep_s else r.guard_r)
        # cooperative: flying its law with the same filter on fresh data the plausibility
        # gate has not refused lately; any other stays in the filter at its last state with a
        # growing uncertainty, and this vehicle avoids it alone
        coop = (
            a <= r.stale_s
            and n.phase == Phase.FORMATION
            and n.health > 0
            and sid in r.filters_too
            and now - n.t_refused > r.stale_s
        )
        table.filter_rows.append((n.pos, n.vel, a, coop, n.accuracy))
    return table
