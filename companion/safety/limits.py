"""Every setpoint passes here before it is sent: non-finite guard, speed caps, geofence and
altitude clip (the simulator's limiter, so live and simulated flights clip identically), and a
separation guard around neighbours that does not depend on the guidance law.

Clips are counted and logged (rate-limited), never silent.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from companion.core.arrays import all_finite, some
from companion.mission.schema import Mission
from companion.safety.limiter import CommandLimiter

log = logging.getLogger(__name__)


@dataclass
class ClipReport:
    fence: bool = False
    guard: bool = False
    speed: bool = False

    @property
    def any(self) -> bool:
        return self.fence or self.guard or self.speed


@dataclass
class SetpointLimits:
    """Limits applied to one vehicle's velocity command (NED m/s, mission frame)."""

    limiter: CommandLimiter
    max_speed_xy: float = 12.0  # PX4 MPC_XY_VEL_MAX
    max_speed_up: float = 3.0  # MPC_Z_VEL_MAX_UP
    max_speed_down: float = 1.5  # MPC_Z_VEL_MAX_DN
    guard_radius_m: float = 1.5
    clips: int = 0
    fence_clips: int = 0
    guard_clips: int = 0
    _last_log: float = field(default=-math.inf, repr=False)

    @classmethod
    def from_mission(cls, mission: Mission) -> SetpointLimits:
        s = mission.safety
        return cls(
            CommandLimiter.from_mission(mission),
            max_speed_xy=s.max_speed_xy or 12.0,
            max_speed_up=s.max_speed_up or 3.0,
            max_speed_down=s.max_speed_down or 1.5,
            guard_radius_m=1.5 * s.collision_radius,
        )

    def apply(
        self,
        t: float,
        pos: np.ndarray,
        vel_cmd: np.ndarray,
        neighbours: np.ndarray | None = None,
        neighbour_radius: np.ndarray | None = None,
    ) -> tuple[np.ndarray, ClipReport]:
        """Limited command (3,) and what was clipped.

        ``neighbours`` (K, 3) positions to keep clear of; ``neighbour_radius`` (K,) each
        one's guard radius (default ``guard_radius_m``; the agent widens it for lost ones).
        Raises ValueError when the command is not finite (the caller stops and holds).
        """
        v = np.asarray(vel_cmd, dtype=float).reshape(3)
        if not all_finite(v):
            raise ValueError(f"non-finite velocity command {v.tolist()}")
        p = np.asarray(pos, dtype=float).reshape(1, 3)
        rep = ClipReport()
        v, guard = self._guard(p[0], v, neighbours, neighbour_radius)
        rep.guard = guard
        out, clipped = self.limiter.apply(p, v.reshape(1, 3))
        w = out[0]
        rep.fence = bool(clipped[0])
        h = math.hypot(w[0], w[1])
        if h > self.max_speed_xy:
            w[:2] *= self.max_speed_xy / h
            rep.speed = True
        if w[2] < -self.max_speed_up or w[2] > self.max_speed_down:
            w[2] = min(max(w[2], -self.max_speed_up), self.max_speed_down)
            rep.speed = True
        if rep.any:
            self.clips += 1
            self.fence_clips += rep.fence
            self.guard_clips += rep.guard
            if t - self._last_log >= 1.0:
                self._last_log = t
                log.info(
                    "setpoint clipped at t=%.2f (fence=%s guard=%s speed=%s): %s -> %s",
                    t, rep.fence, rep.guard, rep.speed,
                    np.round(vel_cmd, 2).tolist(), np.round(w, 2).tolist(),
                )  # fmt: skip
        return w, rep

    def _guard(
        self,
        p: np.ndarray,
        v: np.ndarray,
        nb: np.ndarray | None,
        radius: np.ndarray | None,
    ) -> tuple[np.ndarray, bool]:
        """Inside a neighbour's guard radius: no velocity toward it (a law-independent backstop)."""
        if nb is None or len(nb) == 0:
            return v, False
        diff = p[None, :] - np.asarray(nb, dtype=float).reshape(-1, 3)
        d = np.sqrt(np.add.reduce(diff * diff, axis=1))
        r = np.full(len(d), self.guard_radius_m) if radius is None else np.asarray(radius)
        close = d < r
        if not some(close):
            return v, False
        v = v.copy()
        for k in np.flatnonzero(close):
            away = diff[k] / max(d[k], 1e-6)
            toward = -float(v @ away)
            if toward > 0:
                v += toward * away
            v += 0.5 * (r[k] - d[k]) * away  # gentle push outwards
        return v, True
