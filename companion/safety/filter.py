"""A minimally invasive separation filter under every guidance law (control-barrier-function QP).

Whatever a law commands, the filter returns the velocity closest to it (least squares) that
keeps, for the next instants:

- every known neighbour outside ``keep_out`` plus a margin that grows with what the agent does
  not know (the neighbour's data age times a closing-speed bound, position noise, the
  vehicle's velocity-loop lag);
- the vehicle inside the geofence and outside obstacles and no-fly zones;
- altitude and speed within limits.

Each keep-out is a barrier on the distance ``h = d - r``: the approach speed along the line
of centres may not exceed ``min(alpha * h, sqrt(2 * accel_max * h))`` (the second term is the
braking curve: the vehicle can still stop before ``r``; inside, ``h < 0`` demands separating).
Responsibility is reciprocal: a cooperating neighbour that runs this filter is asked for half
the approach budget each; a stale, stalled, distrusted or non-cooperating one gets none, and
this vehicle also absorbs its (estimated) velocity. Such a neighbour is never dropped.

The QP (3 velocity components and one slack on the keep-out rows) is solved by DAQP, an
established dual active-set solver for small dense QPs (Arnstrom, Bemporad, Axehill, IEEE
TAC 2022): exact, and a few microseconds per tick where OSQP's ADMM took ~0.2-0.3 ms and
stalled on boxed-in cases (measured; docs/safety-filter.md). When no velocity satisfies every keep-out (boxed in), the slack finds the one
that violates them least (most clearance), the event is counted and logged, and the command
is that braking velocity. The filter never returns NaN and never raises into the loop.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import daqp
import numpy as np

from companion.guidance.base import Obstacles
from companion.sim.fence import FenceZones

log = logging.getLogger(__name__)

_OCTAGON = np.array(
    [[math.cos(a), math.sin(a)] for a in np.arange(8) * (math.pi / 4)]
)  # horizontal speed ring: 8 half-planes inscribing the circle of radius max_speed_xy
_SLACK_WEIGHT = 1e4  # per (m/s)^2: a violated keep-out costs far more than any law deviation
_INFEASIBLE_SLACK = 1e-3  # m/s of violation above which the tick counts as boxed in
_BIG = 1e6
_H = np.diag([2.0, 2.0, 2.0, 2.0 * _SLACK_WEIGHT])  # |v - v_des|^2 + w s^2
_EXIT = {-1: "infeasible", -2: "cycling", -3: "unbounded", -4: "iteration limit", -5: "nonconvex"}


@dataclass(frozen=True)
class FilterConfig:
    """The filter's few parameters (mission YAML ``safety.filter``)."""

    keep_out: float = 3.0  # m, centre to centre: the mission's warning radius by default
    alpha: float = 1.0  # 1/s: how fast a keep-out may be approached far from it
    accel_max: float = 3.0  # m/s^2 the vehicle can brake with
    lag_s: float = 0.3  # s, velocity-loop lag: the vehicle flies its old velocity this long
    closing_speed_max: float = 12.0  # m/s, bound on a neighbour's speed while its data ages
    position_noise: float = 0.5  # m, position uncertainty of every state (GPS)
    fence_margin: float = 1.0  # m kept inside the fence and outside obstacles
    max_speed_xy: float = 12.0
    max_speed_up: float = 3.0
    max_speed_down: float = 1.5
    min_alt: float | None = None  # m above the origin
    max_alt: float | None = None

    def __post_init__(self) -> None:
        for name in ("keep_out", "alpha", "accel_max", "closing_speed_max", "max_speed_xy"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"safety.filter.{name} must be a positive number, got {value}")
        for name in ("lag_s", "position_noise", "fence_margin"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"safety.filter.{name} must be >= 0, got {value}")


@dataclass
class Neighbours:
    """What the agent knows of its neighbours: last trusted states and how old they are."""

    pos: np.ndarray  # (K, 3) NED m
    vel: np.ndarray  # (K, 3) NED m/s
    age: np.ndarray  # (K,) s since that state was measured
    cooperative: np.ndarray  # (K,) bool: runs this filter and its data is fresh and trusted

    @classmethod
    def none(cls) -> Neighbours:
        return cls(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=bool))


@dataclass
class FilterResult:
    velocity: np.ndarray  # (3,) the command to fly
    intervened: bool  # changed the law's command by more than 1 cm/s
    infeasible: bool  # no velocity kept every keep-out: braking toward the most clearance
    slack: float  # m/s by which the worst keep-out is violated (0 when feasible)
    active: int  # keep-out rows built this tick (neighbours, fence, obstacles)


@dataclass
class SeparationFilter:
    """One vehicle's filter; ``filter(...)`` once per control tick."""

    config: FilterConfig
    fence: FenceZones | None = None
    obstacles: Obstacles | None = None
    interventions: int = 0
    infeasible_events: int = 0
    failures: int = 0  # solver errors (the command was a brake to zero)
    _last_log: float = field(default=-math.inf, repr=False)

    def filter(
        self,
        pos: np.ndarray,
        vel: np.ndarray,
        v_des: np.ndarray,
        neighbours: Neighbours | None = None,
        now: float = 0.0,
    ) -> FilterResult:
        """The safe velocity closest to ``v_des`` for a vehicle at ``pos`` flying ``vel``."""
        p = np.asarray(pos, dtype=float).reshape(3)
        v = np.asarray(vel, dtype=float).reshape(3)
        want = np.asarray(v_des, dtype=float).reshape(3)
        if not np.all(np.isfinite(want)):
            want = np.zeros(3)
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(v))):
            self.failures += 1
            return FilterResult(np.zeros(3), True, True, 0.0, 0)
        try:
            a_rows, b_rows = self._keep_out_rows(p, v, neighbours or Neighbours.none())
            x, status = self._solve(p, want, a_rows, b_rows)
        except Exception:  # never into the loop: brake
            log.exception("safety filter failed; braking")
            self.failures += 1
            return FilterResult(np.zeros(3), True, True, 0.0, 0)
        if x is None or not np.all(np.isfinite(x)):
            self.failures += 1
            self._log(now, f"safety filter: solver {status}; braking")
            return FilterResult(np.zeros(3), True, True, 0.0, len(b_rows))
        out, slack = x[:3], max(0.0, float(x[3]))
        infeasible = slack > _INFEASIBLE_SLACK
        intervened = bool(np.linalg.norm(out - want) > 0.01)
        self.interventions += intervened
        if infeasible:
            self.infeasible_events += 1
            self._log(now, f"safety filter: boxed in (keep-outs violated by {slack:.2f} m/s)")
        return FilterResult(out, intervened, infeasible, slack, len(b_rows))

    # ------------------------------------------------------------------ constraints
    def _approach_bound(self, h: np.ndarray) -> np.ndarray:
        """Largest allowed closing speed at distance ``h`` outside a keep-out (< 0 inside)."""
        c = self.config
        brake = np.sqrt(2.0 * c.accel_max * np.maximum(h, 0.0))
        return np.where(h > 0, np.minimum(c.alpha * h, brake), c.alpha * h)

    def _keep_out_rows(
        self, p: np.ndarray, v: np.ndarray, nb: Neighbours
    ) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``a . v_cmd <= b`` (a unit, b m/s) for neighbours, fence and obstacles."""
        c = self.config
        rows_a: list[np.ndarray] = []
        rows_b: list[np.ndarray] = []
        speed = float(np.linalg.norm(v))
        if len(nb.age):
            diff = p[None, :] - nb.pos
            d = np.linalg.norm(diff, axis=1)
            n = diff / np.maximum(d, 1e-9)[:, None]  # from the neighbour toward us
            other = np.linalg.norm(nb.vel, axis=1)
            age = np.maximum(np.nan_to_num(nb.age, nan=_BIG, posinf=_BIG), 0.0)
            margin = (
                c.keep_out
                + 2.0 * c.position_noise
                + np.minimum(age * c.closing_speed_max, _BIG)
                + c.lag_s * (speed + other)
            )
            reach = margin + (c.max_speed_xy + c.closing_speed_max) ** 2 / (2 * c.accel_max)
            near = d < reach + c.alpha * 0.0
            if np.any(near):
                h = d[near] - margin[near]
                bound = self._approach_bound(h)
                coop = nb.cooperative[near].astype(bool)
                # approach speed -n.(v_i - v_j) <= bound; cooperating: each side half of it
                nv = (n[near] * nb.vel[near]).sum(axis=1)
                b = np.where(coop, 0.5 * bound, bound - nv)
                rows_a.append(-n[near])
                rows_b.append(b)
        if self.fence is not None and self.fence.has_horizontal:
            margin_f, normal = self.fence.horizontal_margin(p.reshape(1, 3))
            h = float(margin_f[0]) - c.fence_margin - c.lag_s * speed
            a = np.array([normal[0, 0], normal[0, 1], 0.0])
            rows_a.append(a.reshape(1, 3))
            rows_b.append(self._approach_bound(np.array([h])))
        if self.obstacles is not None:
            dist, away, ovel = self.obstacles.nearest(p.reshape(1, 3))
            if dist.size:
                h = dist[0] - c.fence_margin - c.lag_s * speed
                reach = c.max_speed_xy**2 / (2 * c.accel_max) + c.fence_margin
                near = h < reach
                if np.any(near):
                    nrm = away[0][near]
                    nv = (nrm * ovel[near]).sum(axis=1)
                    rows_a.append(-nrm)
                    rows_b.append(self._approach_bound(h[near]) - nv)
        if not rows_a:
            return np.zeros((0, 3)), np.zeros(0)
        return np.vstack(rows_a), np.concatenate(rows_b)

    def _box(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hard rows: horizontal speed octagon, vertical speed and altitude limits."""
        c = self.config
        alt = -float(p[2])
        down_max, up_max = c.max_speed_down, c.max_speed_up
        lo_alt = c.min_alt
        hi_alt = c.max_alt
        if self.fence is not None:
            lo_alt = self.fence.min_alt if lo_alt is None else lo_alt
            hi_alt = self.fence.max_alt if hi_alt is None else hi_alt
        if hi_alt is not None:  # climbing (v_z < 0) toward the ceiling
            up_max = min(up_max, max(float(self._approach_bound(np.array([hi_alt - alt]))[0]), 0.0))
        if lo_alt is not None:
            down_max = min(
                down_max, max(float(self._approach_bound(np.array([alt - lo_alt]))[0]), 0.0)
            )
        a = np.zeros((10, 4))
        a[:8, :2] = _OCTAGON
        a[8, 2] = 1.0
        a[9, 2] = 1.0
        lo = np.full(10, -np.inf)
        hi = np.full(10, c.max_speed_xy * math.cos(math.pi / 8))
        lo[8:] = -up_max
        hi[8:] = down_max
        return a, lo, hi

    # ------------------------------------------------------------------ the QP
    def _solve(
        self, p: np.ndarray, want: np.ndarray, a_rows: np.ndarray, b_rows: np.ndarray
    ) -> tuple[np.ndarray | None, str]:
        k = len(b_rows)
        box_a, box_lo, box_hi = self._box(p)
        # rows: keep-outs [a, -1] (with the slack), the box, then slack >= 0
        a = np.zeros((k + 11, 4))
        a[:k, :3] = a_rows
        a[:k, 3] = -1.0
        a[k : k + 10] = box_a
        a[-1, 3] = 1.0
        hi = np.concatenate([np.clip(b_rows, -_BIG, _BIG), box_hi, [_BIG]])
        lo = np.concatenate([np.full(k, -_BIG), np.maximum(box_lo, -_BIG), [0.0]])
        f = np.concatenate([-2.0 * want, [0.0]])
        x, _, exitflag, _ = daqp.solve(_H, f, a, hi, lo, np.zeros(k + 11, dtype=np.intc))
        if exitflag != 1:
            return None, _EXIT.get(exitflag, f"exit flag {exitflag}")
        return np.asarray(x, dtype=float), "solved"

    def _log(self, now: float, msg: str) -> None:
        if now - self._last_log >= 1.0:
            self._last_log = now
            log.warning(msg)
