"""TTCA collision risk U_ij of virtual-guidance-route.txt and the avoidance it drives.

U_ij = 1 / (K_t * t_i^2 + K_tij * (t_i - t_j)^2 + K_d * d_z^2)

t_i, t_j are the times each UAV needs to reach the predicted conflict point: where the two
horizontal tracks cross (solve p_i + v_i t_i = p_j + v_j t_j). For (near) parallel tracks
there is no crossing; then both times are the time to closest approach of the relative
motion, provided the predicted horizontal miss there is below ``parallel_miss``. d_z is the
vertical separation at the conflict point. Vehicles that are not closing (range rate >= 0),
or whose conflict point lies behind either of them, carry zero risk, unless they are already
inside the protected zone (``protect_radius``, our addition): then the conflict is now,
t_i = t_j = 0 and U = 1 / (K_d d_z^2), so a pair flying side by side too close stays in
conflict instead of flickering between "closing" and "not closing".

The paper's first term uses t_i, which makes U_ij != U_ji; with ``risk_time="min"`` (our
default) it uses min(t_i, t_j) so both vehicles see the same number and agree who avoids.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

U_CAP = 1e9  # risk of an imminent co-located conflict (denominator ~ 0)
T_MAX = 1e6  # s, times beyond this are "never"


@dataclass(frozen=True)
class ConflictTimes:
    """Per-pair conflict prediction (arrays of the same length)."""

    t_i: np.ndarray  # s, UAV i to the conflict point
    t_j: np.ndarray  # s, UAV j to the conflict point
    d_z: np.ndarray  # m, vertical separation there
    valid: np.ndarray  # bool: a future conflict point exists and the pair is closing
    miss: np.ndarray  # (P, 3) j relative to i at the closest approach of the relative motion


def _sum_rows(a: np.ndarray) -> np.ndarray:
    """``a.sum(axis=1)`` without the method's Python wrapper (the same reduction)."""
    return np.add.reduce(a, axis=1)


def _rows(a) -> np.ndarray:
    """``np.atleast_2d(np.asarray(a, float))``, skipped for arrays that already are (cheaper)."""
    if type(a) is np.ndarray and a.ndim == 2 and a.dtype == np.float64:
        return a
    return np.atleast_2d(np.asarray(a, dtype=float))


def conflict_times(
    p_i: np.ndarray,
    v_i: np.ndarray,
    p_j: np.ndarray,
    v_j: np.ndarray,
    sin_parallel: float = 0.02,
    parallel_miss: float = 150.0,
    protect_radius: float = 0.0,
    miss_radius: float = 0.0,
) -> ConflictTimes:
    """Times to the predicted conflict point for pairs (rows of (P, 3) arrays, NED).

    ``p_i`` / ``v_i`` may also be one row (1, 3) for one vehicle against P others."""
    # core ufuncs only (hypot/sqrt instead of linalg.norm, minimum/maximum instead of clip and
    # nan_to_num): with one agent's ~10 pairs numpy's per-call overhead is the whole cost
    p_i, v_i, p_j, v_j = (_rows(a) for a in (p_i, v_i, p_j, v_j))
    r = p_j - p_i
    w = v_j - v_i
    rw = _sum_rows(r * w)
    closing = rw < 0.0
    w2 = _sum_rows(w * w)
    tau = np.where(w2 > 1e-12, -rw / np.maximum(w2, 1e-12), 0.0)
    tau = np.maximum(tau, 0.0)
    miss = r + w * tau[:, None]

    rx, ry = r[:, 0], r[:, 1]
    vix, viy, vjx, vjy = v_i[:, 0], v_i[:, 1], v_j[:, 0], v_j[:, 1]
    cr = vix * vjy - viy * vjx
    crossing = np.abs(cr) > sin_parallel * np.hypot(vix, viy) * np.hypot(vjx, vjy)
    safe_cr = np.where(crossing, cr, 1.0)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        t_i = np.where(crossing, (rx * vjy - ry * vjx) / safe_cr, tau)
        t_j = np.where(crossing, (rx * viy - ry * vix) / safe_cr, tau)
    # NaN -> T_MAX (fmin ignores it), +-inf and nearly parallel crossings -> +-T_MAX
    t_i = np.fmin(np.maximum(t_i, -T_MAX), T_MAX)
    t_j = np.fmin(np.maximum(t_j, -T_MAX), T_MAX)
    # parallel tracks: a conflict only if the closest approach is actually close
    par_ok = np.hypot(miss[:, 0], miss[:, 1]) <= parallel_miss
    valid = closing & (t_i >= 0.0) & (t_j >= 0.0) & (crossing | par_ok)
    if miss_radius > 0:
        # straight-line closest approach must come within miss_radius for a conflict
        valid &= np.sqrt(_sum_rows(miss * miss)) < miss_radius
    if protect_radius > 0:
        # inside the protected zone the conflict is now: t_i = t_j = 0 unless one is coming
        inside = (np.sqrt(_sum_rows(r * r)) < protect_radius) & ~valid
        t_i = np.where(inside, 0.0, t_i)
        t_j = np.where(inside, 0.0, t_j)
        valid = valid | inside
    z_i = p_i[:, 2] + v_i[:, 2] * t_i
    z_j = p_j[:, 2] + v_j[:, 2] * t_j
    d_z = np.abs(z_i - z_j)
    return ConflictTimes(t_i=t_i, t_j=t_j, d_z=d_z, valid=valid, miss=miss)


def risk_from_times(
    t_first: np.ndarray,
    t_i: np.ndarray,
    t_j: np.ndarray,
    d_z: np.ndarray,
    k_t: float,
    k_tij: float,
    k_d: float,
) -> np.ndarray:
    """The printed U formula for given times (no validity masking)."""
    den = k_t * t_first**2 + k_tij * (t_i - t_j) ** 2 + k_d * d_z**2
    return np.where(den > 1.0 / U_CAP, 1.0 / np.maximum(den, 1.0 / U_CAP), U_CAP)


def collision_risk(
    p_i: np.ndarray,
    v_i: np.ndarray,
    p_j: np.ndarray,
    v_j: np.ndarray,
    k_t: float = 1.0,
    k_tij: float = 1.0,
    k_d: float = 0.0178,
    risk_time: str = "min",
    sin_parallel: float = 0.02,
    parallel_miss: float = 150.0,
    protect_radius: float = 0.0,
    miss_radius: float = 0.0,
) -> tuple[np.ndarray, ConflictTimes]:
    """U_ij per pair (dimensionless; 0 when there is no future conflict) and the times.

    ``risk_time="own"`` is the printed form (first term K_t * t_i^2, not symmetric);
    ``"min"`` uses min(t_i, t_j) so U_ij == U_ji.
    """
    ct = conflict_times(
        p_i, v_i, p_j, v_j, sin_parallel, parallel_miss, protect_radius, miss_radius
    )
    if risk_time not in ("min", "own"):
        raise ValueError(f"risk_time must be 'min' or 'own', got {risk_time!r}")
    if risk_time == "min":
        t_first = np.minimum(ct.t_i, ct.t_j)
    elif risk_time == "own":
        t_first = ct.t_i
    else:
        raise ValueError(f"risk_time must be 'min' or 'own', got {risk_time!r}")
    u = risk_from_times(t_first, ct.t_i, ct.t_j, ct.d_z, k_t, k_tij, k_d)
    return np.where(ct.valid, u, 0.0), ct


def avoidance_side(vel: np.ndarray, miss_rel: np.ndarray) -> np.ndarray:
    """Turn direction (+1 right, -1 left) that grows the predicted miss distance.

    ``miss_rel`` is the other vehicle relative to this one at closest approach. If it will
    pass on our right we turn left, else right (dead ahead: right, the right-side rule).
    """
    v = np.atleast_2d(vel)
    m = np.atleast_2d(miss_rel)
    lateral = -v[:, 1] * m[:, 0] + v[:, 0] * m[:, 1]  # miss . (-v_y, v_x), right of the track
    return np.where(lateral > 1e-6, -1.0, 1.0)


def vertical_side(z_self: np.ndarray, z_other: np.ndarray) -> np.ndarray:
    """+1 climb when at or above the other at the conflict point (NED z smaller), else -1."""
    return np.where(np.asarray(z_self) <= np.asarray(z_other), 1.0, -1.0)


def alignment_side(
    vel_self: np.ndarray,
    vel_other: np.ndarray,
    miss_rel: np.ndarray,
    min_angle: float = np.radians(10.0),
    max_angle: float = np.radians(150.0),
) -> np.ndarray:
    """Turn toward the other's track (+1 right, -1 left): crossing tracks become parallel.

    Aligning the two velocities removes the closing speed without carrying the avoider
    across the other's path (which turning away from the predicted miss can do when both
    are converging on neighbouring formation slots). For near-parallel or near-head-on
    tracks the direction is ill-defined and ``avoidance_side`` (grow the miss) is used.
    """
    vs = np.atleast_2d(vel_self)
    vo = np.atleast_2d(vel_other)
    d = (np.arctan2(vo[:, 1], vo[:, 0]) - np.arctan2(vs[:, 1], vs[:, 0]) + np.pi) % (
        2 * np.pi
    ) - np.pi
    crossing = (np.abs(d) >= min_angle) & (np.abs(d) <= max_angle)
    return np.where(crossing, np.sign(d), avoidance_side(vs, miss_rel))
