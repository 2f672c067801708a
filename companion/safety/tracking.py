"""Is the vehicle following its setpoints? A check on the agent's own vehicle.

A vehicle whose controller is stuck (a stalled motor mix, a frozen offboard input, a mock's
``stall_at`` fault) keeps reporting while it ignores the agent. Its neighbours would count it
as a cooperating partner and leave it half of every avoidance. This monitor notices the
sustained mismatch between what the agent commands and what the vehicle flies; the agent then
announces health 0 on the swarm bus, so every neighbour's filter takes the whole avoidance on
itself (docs/safety-filter.md), and back to its health once the vehicle follows again.

Pure: it sees the commanded and measured velocities with their time, no clock, no I/O.
Mismatch alone proves nothing: a law whose command swings faster than the velocity loop
(apf under 300 ms of latency reverses within a second) leaves a large error for seconds while
the vehicle responds; a wind the loop is still learning leaves one too. A responsive vehicle
accelerates toward its command: the velocity changes it makes along the error it had add up
(``response``). A deaf vehicle's velocity changes only with the gusts, at random to the
error. So the vehicle counts as not tracking after ``for_s`` in which the error stayed above
``tolerance`` (and above ``share`` of the commanded speed: PX4 capping the speed is not deaf)
while its response stayed under ``response``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class TrackingMonitor:
    """``update`` each control tick; ``tracking`` False after ``for_s`` of a vehicle that
    does not respond to a large mismatch; True again after ``for_s`` of following."""

    tolerance: float = 2.0  # m/s: the least mismatch that counts
    share: float = 0.5  # of the commanded speed: a larger mismatch counts above tolerance
    response: float = 1.5  # m/s of velocity change toward the command: the vehicle responds
    for_s: float = 3.0  # s a state must last before it flips
    tracking: bool = True
    _since: float | None = None  # start of the current run (mismatch, or match)
    _moved: float = 0.0  # the run's velocity change along the error, m/s
    _last: tuple[np.ndarray, np.ndarray] | None = None  # last tick's velocity, error unit

    def update(self, now: float, commanded: np.ndarray, measured: np.ndarray) -> bool:
        """True when the state changed this call (the caller logs and republishes)."""
        c, m = np.asarray(commanded, dtype=float), np.asarray(measured, dtype=float)
        d = c - m
        err = math.sqrt(float(d @ d))
        limit = max(self.tolerance, self.share * math.sqrt(float(c @ c)))
        if not math.isfinite(err):
            self._restart()
            return False
        last, self._last = self._last, (m, d / err if err > 0 else d)
        if self.tracking:
            if last is not None:
                self._moved += float((m - last[0]) @ last[1])
            run = err > limit and self._moved <= self.response
        else:
            run = err <= limit
        if not run:
            self._restart()
            return False
        if self._since is None:
            self._since, self._moved = now, 0.0
        if now - self._since < self.for_s:
            return False
        self.tracking = not self.tracking
        self._restart()
        return True

    def _restart(self) -> None:
        self._since, self._moved = None, 0.0
