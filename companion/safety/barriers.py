"""Barrier rows of the safety filter: one linear constraint ``a . u <= b`` on the velocity
command ``u`` per neighbour, fence boundary, altitude limit and obstacle within reach.

Every row bounds the speed ``a . u`` at which the command approaches one boundary, at
(margin-reduced) distance ``h``, by ``beta(h)`` (``docs/safety-filter.md`` has the formulas):

    beta(h) = min(alpha * h, sqrt(2 * accel_max * h))   for h > 0
    beta(h) = alpha * h                                  for h <= 0 (inside: move out)

The first term is the classic exponential control-barrier condition ``dh/dt >= -alpha h``;
the second is the braking curve (the vehicle can still stop before ``h = 0``). ``h`` is reduced
by what the agent does not know (data age, noise, the velocity loop's lag), so the barrier is
kept on the worst case. Pure numpy: no I/O, no clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from companion.core.arrays import every
from companion.guidance.base import Obstacles
from companion.safety.fence import FenceZones


@dataclass(frozen=True)
class BarrierShape:
    """The constants the rows need (a view of FilterConfig, kept here to avoid a cycle)."""

    keep_out: float
    alpha: float
    accel_max: float
    lag_s: float
    neighbour_accel_max: float
    neighbour_speed_max: float
    dead_reckon_s: float
    uncertainty_max: float
    position_noise: float
    fence_margin: float
    speed_bound: float  # |u| can never exceed this (the speed box): rows with b >= it are idle

    @cached_property
    def reach(self) -> float:
        """Beyond this distance a boundary row can never bind (beta >= the speed bound)."""
        return (
            self.fence_margin
            + self.lag_s * self.speed_bound
            + max(self.speed_bound / self.alpha, self.speed_bound**2 / (2.0 * self.accel_max))
        )


def approach_bound(h: np.ndarray, alpha: float, accel_max: float) -> np.ndarray:
    """Largest allowed approach speed at barrier value ``h`` (negative inside: must recede).
    For ``h <= 0`` the braking term is 0, so the minimum is ``alpha * h`` there too."""
    h = np.asarray(h, dtype=float)
    return np.minimum(alpha * h, np.sqrt(2.0 * accel_max * np.maximum(h, 0.0)))


def reach_uncertainty(t: np.ndarray, speed: np.ndarray, accel: float, vmax: float) -> np.ndarray:
    """How far a vehicle last seen ``t`` s ago with speed ``speed`` can be from its dead-reckoned
    position: ``0.5 a t^2`` (acceleration bound), never more than ``(|v| + v_max) t``."""
    t = np.maximum(t, 0.0)
    return np.minimum(0.5 * accel * t * t, (speed + vmax) * t)


def neighbour_uncertainty(
    s: BarrierShape, vel: np.ndarray, age: np.ndarray, coop: np.ndarray
) -> np.ndarray:
    """Each neighbour's reach uncertainty (K,), capped at ``uncertainty_max``; a
    non-cooperative one's also covers this vehicle's lag (it will not react meanwhile)."""
    t_unc = age if every(coop) else np.where(coop, age, age + s.lag_s)
    speed = np.sqrt(np.add.reduce(vel * vel, axis=1))
    unc = reach_uncertainty(t_unc, speed, s.neighbour_accel_max, s.neighbour_speed_max)
    return np.minimum(unc, s.uncertainty_max)


def dead_reckoned(
    s: BarrierShape, pos: np.ndarray, vel: np.ndarray, age: np.ndarray, p: np.ndarray
) -> np.ndarray:
    """Where each neighbour is taken to be now, as seen from ``p``: its last position
    extrapolated along its last velocity while ``age <= dead_reckon_s``. Older, it may have
    stopped anywhere along that track (PX4 holds when offboard stops): the track's point
    nearest ``p``, so a neighbour last heard receding is not assumed to have gone on."""
    fresh = age <= s.dead_reckon_s
    ahead = pos + vel * np.minimum(age, s.dead_reckon_s)[:, None]
    if every(fresh):
        return ahead
    w = vel * s.dead_reckon_s
    ww = np.add.reduce(w * w, axis=1)
    t = np.clip(np.add.reduce((p[None, :] - pos) * w, axis=1) / np.maximum(ww, 1e-12), 0.0, 1.0)
    return np.where(fresh[:, None], ahead, pos + t[:, None] * w)


def trusted_velocity(s: BarrierShape, vel: np.ndarray, age: np.ndarray) -> np.ndarray:
    """Each neighbour's velocity as the rows use it: its last one while ``age <= dead_reckon_s``,
    then zero (its bubble stands still, ``dead_reckoned``)."""
    fresh = age <= s.dead_reckon_s
    return vel if every(fresh) else np.where(fresh[:, None], vel, 0.0)


def neighbour_rows(
    s: BarrierShape,
    p: np.ndarray,
    v: np.ndarray,
    pos: np.ndarray,
    vel: np.ndarray,
    age: np.ndarray,
    cooperative: np.ndarray,
    noise: np.ndarray | float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Keep-out rows for K neighbours (last trusted states ``pos``, ``vel`` of age ``age``).

    ``noise`` (K,) or scalar, m: the position uncertainty of this vehicle plus each
    neighbour's (their reported 1-std accuracies); None is both at ``position_noise``.

    Each neighbour is dead-reckoned to now (``pos + vel * age`` up to ``dead_reckon_s``; older,
    the nearest point of that track and no velocity: ``dead_reckoned``) and surrounded by its
    reach uncertainty (at most ``uncertainty_max``: a neighbour silent for long is taken to
    hold near its last state, as PX4 does when offboard stops); a
    non-cooperative one's uncertainty also covers this vehicle's lag (it will not react
    meanwhile). The current closing speed flown for ``lag_s`` is taken off ``h``.
    A cooperative neighbour takes half of the approach budget; otherwise this vehicle takes it
    all and also absorbs the neighbour's own approach velocity.
    """
    coop = cooperative.astype(bool)
    unc = neighbour_uncertainty(s, vel, age, coop)
    diff = p[None, :] - dead_reckoned(s, pos, vel, age, p)
    d = np.sqrt(np.add.reduce(diff * diff, axis=1))
    n = diff / np.maximum(d, 1e-9)[:, None]  # from the neighbour toward us
    if min(d.tolist(), default=1.0) < 1e-9:
        n[d < 1e-9] = (1.0, 0.0, 0.0)  # coincident: any fixed direction (never NaN)
    # past dead_reckon_s the bubble stands still: a neighbour last heard receding must not
    # keep opening the way (b = beta - n.v_j) after it may have stopped
    nv_j = np.add.reduce(n * trusted_velocity(s, vel, age), axis=1)
    closing = np.maximum(0.0, nv_j - n @ v)  # -n.(v_i - v_j)
    pair_noise = 2.0 * s.position_noise if noise is None else noise
    h = d - s.keep_out - pair_noise - unc - s.lag_s * closing
    beta = approach_bound(h, s.alpha, s.accel_max)
    b = 0.5 * beta if every(coop) else np.where(coop, 0.5 * beta, beta - nv_j)
    keep = b < s.speed_bound
    if every(keep):
        return -n, b
    return -n[keep], b[keep]


def _beta(h: float, s: BarrierShape) -> float:
    """Scalar ``approach_bound`` (one boundary row: no array round trip)."""
    return min(s.alpha * h, math.sqrt(2.0 * s.accel_max * h)) if h > 0 else s.alpha * h


def _row(normal: np.ndarray, dist: float, s: BarrierShape, v: np.ndarray, vb: float = 0.0):
    """One boundary row: ``normal`` points toward the boundary, ``dist`` its distance, ``vb`` the
    boundary's own speed along ``normal`` (moving obstacles)."""
    closing = max(0.0, float(normal @ v) - vb)
    return normal, _beta(dist - s.fence_margin - s.lag_s * closing, s) + vb


def _h3(xy: np.ndarray) -> np.ndarray:
    return np.array([xy[0], xy[1], 0.0])


def fence_rows(s: BarrierShape, p: np.ndarray, v: np.ndarray, fence: FenceZones) -> list:
    """Rows for the geofence: every edge of the inclusion zone the vehicle is in (a barrier on
    the distance to each edge segment, so corners and non-convex shapes hold), each exclusion
    zone, and the altitude limits."""
    rows: list[tuple[np.ndarray, float]] = []
    xy = p[:2]
    reach = s.reach
    best: tuple[float, list] | None = None  # (margin, rows) of the best inclusion zone
    for poly in fence.inclusion_polys:
        to_wall, dist, inside = poly.edges(xy)
        k = int(np.argmin(dist))
        d = float(dist[k])
        if inside:
            cand = [
                _row(_h3(to_wall[e] / max(dist[e], 1e-9)), float(dist[e]), s, v)
                for e in np.flatnonzero(dist < reach)
            ]
            margin = d
        else:  # outside: straight back in
            cand = [_row(_h3(-to_wall[k] / max(d, 1e-9)), -d, s, v)]
            margin = -d
        if best is None or margin > best[0]:
            best = (margin, cand)
    for c, r in fence.inclusion_circles:
        out = xy - c
        dn = float(np.hypot(out[0], out[1]))
        margin = r - dn
        if best is None or margin > best[0]:
            best = (margin, [_row(_h3(out / max(dn, 1e-9)), margin, s, v)])
    if best is not None:
        rows += best[1]
    for poly in fence.exclusion_polys:
        to_wall, dist, inside = poly.edges(xy)
        k = int(np.argmin(dist))
        d = float(dist[k])
        toward = to_wall[k] / max(d, 1e-9)
        if inside:  # in a no-fly zone: out by the nearest edge
            rows.append(_row(_h3(-toward), -d, s, v))
        elif d < reach:
            rows.append(_row(_h3(toward), d, s, v))
    for c, r in fence.exclusion_circles:
        diff = xy - c
        dn = float(np.hypot(diff[0], diff[1]))
        if dn - r < reach:
            rows.append(_row(_h3(-diff / max(dn, 1e-9)), dn - r, s, v))
    alt = -float(p[2])
    if fence.max_alt is not None:
        rows.append(_row(np.array([0.0, 0.0, -1.0]), fence.max_alt - alt, s, v))
    if fence.min_alt is not None:
        rows.append(_row(np.array([0.0, 0.0, 1.0]), alt - fence.min_alt, s, v))
    return rows


def obstacle_rows(s: BarrierShape, p: np.ndarray, v: np.ndarray, obstacles: Obstacles) -> list:
    """One row per obstacle within reach (distance to its surface, moving with it)."""
    if obstacles.count == 0:
        return []
    dist, away, ovel = obstacles.nearest(p.reshape(1, 3))
    rows = []
    for k in np.flatnonzero(dist[0] < s.reach):
        nrm = -away[0, k]
        rows.append(_row(nrm, float(dist[0, k]), s, v, float(nrm @ ovel[k])))
    return rows
