"""An agent's phases, as it announces them on the swarm bus (SwarmState.phase)."""

from __future__ import annotations

from enum import IntEnum


class Phase(IntEnum):
    CONNECT = 0
    UPLOAD = 1
    ARM = 2
    TAKEOFF = 3
    WAIT = 4
    FORMATION = 5
    ENDING = 6
    DONE = 7
    FAILSAFE = 8
    OPERATOR = 9
