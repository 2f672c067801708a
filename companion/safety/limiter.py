"""The simulator's command limiter: speed caps and a soft geofence / altitude clip.

A stand-in for what PX4 and the agent's safety layer do to a velocity setpoint before the
vehicle flies it (``companion/safety/`` is written separately for the live agent): horizontal
speed scaled to ``max_speed_xy``, vertical clipped to the up/down limits, and the velocity
component that would carry a vehicle across the fence or an altitude limit reduced so it would
reach the boundary no sooner than ``lookahead_s`` from now (outside: pushed back in).
Vectorised over vehicles; no per-vehicle Python.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from companion.core.arrays import every, some
from companion.mission.schema import Mission

from .fence import FenceZones


@dataclass
class CommandLimiter:
    max_speed_xy: float | None = None
    max_speed_up: float | None = None
    max_speed_down: float | None = None
    fence: FenceZones | None = None
    lookahead_s: float = 2.0

    @classmethod
    def from_mission(cls, mission: Mission) -> CommandLimiter:
        s = mission.safety
        fence = FenceZones.from_mission(mission)
        if fence is not None and mission.geofence is not None and mission.geofence.action == "warn":
            fence = None  # 'warn' fences are reported by the metrics, not enforced
        return cls(s.max_speed_xy, s.max_speed_up, s.max_speed_down, fence)

    def apply(self, pos: np.ndarray, vel_cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Limited commands (N, 3) and which rows (N,) were changed by the fence clip."""
        v = np.array(vel_cmd, dtype=float, copy=True).reshape(-1, 3)
        finite = np.isfinite(v)
        if not every(finite):
            v[~finite] = 0.0  # a NaN from a law must never reach the dynamics
        if self.max_speed_xy is not None:
            h = np.hypot(v[:, 0], v[:, 1])
            fast = h > self.max_speed_xy
            if some(fast):
                v[fast, :2] *= (self.max_speed_xy / h[fast])[:, None]
        vz = v[:, 2]  # a view: clipped in place
        if self.max_speed_up is not None:
            np.maximum(vz, -self.max_speed_up, out=vz)
        if self.max_speed_down is not None:
            np.minimum(vz, self.max_speed_down, out=vz)
        clipped = np.zeros(len(v), dtype=bool)
        f = self.fence
        if f is None:
            return v, clipped
        if f.has_horizontal:
            margin, normal = f.horizontal_margin(pos)
            allowed = margin / self.lookahead_s
            v_out = (v[:, :2] * normal).sum(axis=1)
            over = v_out > allowed
            if some(over):
                v[over, :2] -= ((v_out - allowed)[over])[:, None] * normal[over]
                clipped |= over
        if f.max_alt is not None or f.min_alt is not None:
            alt = -np.asarray(pos, dtype=float).reshape(-1, 3)[:, 2]
            if f.max_alt is not None:
                max_climb = (f.max_alt - alt) / self.lookahead_s
                over = -vz > max_climb
                if some(over):
                    vz[over] = -max_climb[over]
                    clipped |= over
            if f.min_alt is not None:
                max_sink = (alt - f.min_alt) / self.lookahead_s
                over = vz > max_sink
                if some(over):
                    vz[over] = max_sink[over]
                    clipped |= over
        return v, clipped
