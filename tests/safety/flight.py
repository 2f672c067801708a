"""A small lockstep flight for filter tests: the shared MulticopterModel dynamics, a law, one
SeparationFilter per filtered vehicle and a link latency.

Latency is modelled as on the mock's links: each agent sees its own and its neighbours' states
``latency_s`` late (their telemetry came over their links), and its command reaches the vehicle
``latency_s`` later. The agent cannot see that latency (its neighbours' data looks fresh), so
the filter is told age 0, as the live agent would be.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from companion.core.dynamics import KinematicState, MulticopterModel
from companion.guidance.base import Obstacles
from companion.safety.fence import FenceZones
from companion.safety.filter import FilterConfig, Neighbours, SeparationFilter

Law = Callable[[float, np.ndarray, np.ndarray], np.ndarray]  # (t, pos, vel) -> (N, 3)


@dataclass
class Flight:
    min_separation: float
    min_time: float
    filters: list[SeparationFilter | None]
    positions: np.ndarray  # (T, N, 3)


def toward(goals: np.ndarray, speed: float) -> Law:
    """A null law: each vehicle flies straight at its goal, blind to the others."""

    def law(t: float, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        d = goals - pos
        n = np.linalg.norm(d, axis=1, keepdims=True)
        return np.where(n > 0.5, d / np.maximum(n, 1e-9) * speed, 0.0)

    return law


def fly(
    start: np.ndarray,
    law: Law,
    config: FilterConfig,
    *,
    duration_s: float = 20.0,
    latency_s: float = 0.0,
    filtered: list[bool] | None = None,
    rate_hz: float = 20.0,
    physics_dt: float = 0.01,
    fence: FenceZones | None = None,
    obstacles: Obstacles | None = None,
) -> Flight:
    n = len(start)
    filtered = filtered if filtered is not None else [True] * n
    model = MulticopterModel()
    state = KinematicState.create(np.asarray(start, dtype=float))
    filters = [SeparationFilter(config, fence, obstacles) if f else None for f in filtered]
    coop = np.array(filtered)
    ctrl = 1.0 / rate_hz
    sub = max(1, round(ctrl / physics_dt))
    lag_ticks = round(latency_s / ctrl)
    seen: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=lag_ticks + 1)
    sent: deque[np.ndarray] = deque(maxlen=lag_ticks + 1)
    cmd_flying = np.zeros((n, 3))
    best, best_t = np.inf, 0.0
    track = []
    steps = round(duration_s / ctrl)
    for k in range(steps):
        t = k * ctrl
        seen.append((state.pos.copy(), state.vel.copy()))
        pos, vel = seen[0]  # what the agents see: latency_s old
        cmd = np.asarray(law(t, pos, vel), dtype=float).copy()
        for i, f in enumerate(filters):
            if f is None:
                continue
            others = np.arange(n) != i
            nb = Neighbours(pos[others], vel[others], np.zeros(n - 1), coop[others])
            cmd[i] = f.filter(pos[i], vel[i], cmd[i], nb, t).velocity
        sent.append(cmd)
        if len(sent) > lag_ticks:
            cmd_flying = sent[0]
        for _ in range(sub):
            model.step(state, cmd_flying, ctrl / sub)
            diff = state.pos[:, None, :] - state.pos[None, :, :]
            d = np.linalg.norm(diff, axis=2) + np.eye(n) * 1e9
            if n > 1 and d.min() < best:
                best, best_t = float(d.min()), t
        track.append(state.pos.copy())
    return Flight(best, best_t, filters, np.array(track))
