"""ORCA neighbour rows: the optimal reciprocal collision avoidance half-spaces (van den Berg,
Guy, Lin, Manocha, "Reciprocal n-body collision avoidance", ISRR 2011) as rows ``a . u <= b``
of the same QP the barrier rows feed, so the two formulations share the solver, the fence and
obstacle rows, the speed box and the boxed-in fallback, and differ only in how a neighbour
constrains the velocity. ``safety.filter.formulation: orca`` selects them; the campaign and
``bench/bench_safety_filter.py`` measure both (docs/safety-filter.md, "CBF or ORCA").

For neighbour j the velocity obstacle over the horizon tau is the set of relative velocities
x = v_i - v_j that bring the pair within R before tau: a cone from the origin around the
relative position r = p_j - p_i, half-angle asin(R / |r|), cut off by the sphere of centre
r / tau and radius R / tau. With w the vector from the current relative velocity to the
closest point of its boundary and n the boundary's outward normal there, ORCA keeps
(u - (v_i + f w)) . n >= 0, with f = 1/2 for a cooperative neighbour (each takes half) and
f = 1 otherwise. R is the keep-out plus both position margins plus the neighbour's reach
uncertainty, as in the barrier rows, so the comparison is of the formulations, not the
margins. A pair already inside R uses the control period as its horizon (push apart now).
The authors' library (RVO2-3D, PyPI jt-pyrvo23d) solves its own small LP and exposes no
half-spaces, so it cannot share the QP; tests/safety/test_orca.py checks these rows against
it (the same velocity for two agents, to its single precision). Pure numpy: no I/O, no clock.
"""

from __future__ import annotations

import numpy as np

from companion.safety.barriers import (
    BarrierShape,
    dead_reckoned,
    neighbour_uncertainty,
    trusted_velocity,
)


def orca_rows(
    s: BarrierShape,
    p: np.ndarray,
    v: np.ndarray,
    pos: np.ndarray,
    vel: np.ndarray,
    age: np.ndarray,
    cooperative: np.ndarray,
    noise: np.ndarray | float | None,
    horizon_s: float,
    dt: float,
) -> tuple[np.ndarray, np.ndarray]:
    """ORCA rows for K neighbours (last trusted states ``pos``, ``vel`` of age ``age``)."""
    coop = cooperative.astype(bool)
    pair_noise = 2.0 * s.position_noise if noise is None else noise
    radius = s.keep_out + pair_noise + neighbour_uncertainty(s, vel, age, coop)
    rel = dead_reckoned(s, pos, vel, age, p) - p[None, :]
    x = v[None, :] - trusted_velocity(s, vel, age)  # relative velocity, self minus neighbour
    d = np.linalg.norm(rel, axis=1)
    inside = d <= radius
    tau = np.where(inside, max(dt, 1e-3), horizon_s)
    normal, push = _closest_boundary(rel, x, d, radius, tau, inside)
    point = v[None, :] + np.where(coop, 0.5, 1.0)[:, None] * push
    a = -normal
    b = (a * point).sum(axis=1)
    keep = b < s.speed_bound  # a row no velocity in the speed box can violate is idle
    return a[keep], b[keep]


def _closest_boundary(
    rel: np.ndarray, x: np.ndarray, d: np.ndarray, radius, tau, inside
) -> tuple[np.ndarray, np.ndarray]:
    """Outward normal n of the velocity obstacle's boundary at the point closest to ``x``,
    and the vector w from ``x`` to that point (K rows)."""
    k = len(d)
    radius = np.broadcast_to(np.asarray(radius, dtype=float), (k,))
    centre = rel / tau[:, None]  # the cut-off sphere, radius R / tau
    w = x - centre
    wl = np.linalg.norm(w, axis=1)
    wr = (w * rel).sum(axis=1)
    # on the cap when the sphere's normal at the closest point faces the apex more steeply
    # than the cone's legs do: w . r < -R |w| (and always when the pair is already inside)
    cap = inside | (wr < -radius * wl)
    n_cap = w / np.maximum(wl, 1e-9)[:, None]
    n_cap[wl < 1e-9] = _any_perpendicular(rel[wl < 1e-9])
    w_cap = (radius / tau - wl)[:, None] * n_cap
    # the cone's lateral surface, in the plane of its axis and x
    axis = rel / np.maximum(d, 1e-9)[:, None]
    sin_t = np.clip(radius / np.maximum(d, 1e-9), 0.0, 1.0)
    cos_t = np.sqrt(1.0 - sin_t * sin_t)
    x_par = (x * axis).sum(axis=1)
    perp = x - x_par[:, None] * axis
    pl = np.linalg.norm(perp, axis=1)
    e_perp = perp / np.maximum(pl, 1e-9)[:, None]
    on_axis = pl < 1e-9
    e_perp[on_axis] = _any_perpendicular(axis[on_axis])
    n_leg = -sin_t[:, None] * axis + cos_t[:, None] * e_perp
    signed = pl * cos_t - x_par * sin_t  # > 0 outside the cone
    w_leg = -signed[:, None] * n_leg
    normal = np.where(cap[:, None], n_cap, n_leg)
    push = np.where(cap[:, None], w_cap, w_leg)
    return normal, push


def _any_perpendicular(v: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to each row (to the right of it, seen from above, when the
    row is not vertical): a fixed, deterministic choice for degenerate geometry."""
    out = np.zeros_like(v)
    if len(v) == 0:
        return out
    right = np.stack([-v[:, 1], v[:, 0], np.zeros(len(v))], axis=1)
    n = np.linalg.norm(right, axis=1)
    out[:] = (1.0, 0.0, 0.0)
    ok = n > 1e-9
    out[ok] = right[ok] / n[ok, None]
    return out
