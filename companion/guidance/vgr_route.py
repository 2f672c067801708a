"""Virtual guidance route geometry, speed law and steering (virtual-guidance-route.txt).

All functions are vectorised over rows (one per wingman) and work in the horizontal plane
of NED (x north, y east); headings psi are 0 = north, clockwise positive, so the unit
heading is h = (cos psi, sin psi) and the unit to its right is r = (-sin psi, cos psi).
"""

from __future__ import annotations

import numpy as np

from companion.core.geometry import wrap_pi


def heading_unit(psi: np.ndarray | float) -> np.ndarray:
    p = np.asarray(psi, dtype=float)
    return np.stack([np.cos(p), np.sin(p)], axis=-1)


def right_unit(psi: np.ndarray | float) -> np.ndarray:
    p = np.asarray(psi, dtype=float)
    return np.stack([-np.sin(p), np.cos(p)], axis=-1)


def desired_position(
    leader_xy: np.ndarray,
    leader_psi: float,
    d_f: np.ndarray,
    d_w: np.ndarray,
    form: str = "rotation",
) -> np.ndarray:
    """Wingman slot (N, 2) from the leader: d_F behind (longitudinal), d_W right (lateral).

    ``form="rotation"``: p_L - d_F h + d_W r (what the text describes; the same rotation as
    ``formation.body_to_world``). ``form="printed"``: the printed
    x = x_L - d_F cos + d_W sin, y = y_L + d_F sin + d_W cos, which is a rotation by -psi and
    agrees with the rotation only for psi = 0 or pi.
    """
    d_f = np.asarray(d_f, dtype=float)[..., None]
    d_w = np.asarray(d_w, dtype=float)[..., None]
    lead = np.asarray(leader_xy, dtype=float)
    c, s = np.cos(leader_psi), np.sin(leader_psi)
    if form == "rotation":
        return lead - d_f * np.array([c, s]) + d_w * np.array([-s, c])
    if form == "printed":
        return lead + d_f * np.array([-c, s]) + d_w * np.array([s, c])
    raise ValueError(f"desired_position: form must be 'rotation' or 'printed', got {form!r}")


def ellipse_radius(e_long: np.ndarray, e_lat: np.ndarray, a: float, b: float) -> np.ndarray:
    """Normalised elliptic error (e_long/a)^2 + (e_lat/b)^2, square-rooted: 1 on the ellipse."""
    return np.sqrt((np.asarray(e_long) / a) ** 2 + (np.asarray(e_lat) / b) ** 2)


def blend_dk(
    e_long: np.ndarray,
    e_lat: np.ndarray,
    inner: tuple[float, float],
    outer: tuple[float, float],
) -> np.ndarray:
    """Blending parameter d_k: 1 inside the inner ellipse, 0 outside the outer one.

    The ellipses live in the leader's frame (semi-axes along-track, cross-track). In between,
    d_k falls linearly with the distance along the ray from the slot through the error:
    d_k = (r_out - |e|) / (r_out - r_in), r_in / r_out where that ray meets each ellipse.
    """
    el = np.asarray(e_long, dtype=float)
    ew = np.asarray(e_lat, dtype=float)
    e = np.hypot(el, ew)
    rho_in = ellipse_radius(el, ew, *inner)
    rho_out = ellipse_radius(el, ew, *outer)
    safe = e > 1e-12
    r_in = np.where(safe, e / np.where(safe, rho_in, 1.0), 0.0)
    r_out = np.where(safe, e / np.where(safe, rho_out, 1.0), 1.0)
    dk = (r_out - e) / np.maximum(r_out - r_in, 1e-12)
    return np.where(safe, np.clip(dk, 0.0, 1.0), 1.0)


def switch_dk(
    e_long: np.ndarray,
    e_lat: np.ndarray,
    inner: tuple[float, float],
    outer: tuple[float, float],
    previous: np.ndarray,
) -> np.ndarray:
    """The prose's switching reading (hysteresis): d_k in {0, 1}.

    Directing (0) until the error enters the inner ellipse, then parallel (1) until it
    leaves the outer one. ``previous`` is each row's last d_k (NaN: none yet).
    """
    inside_in = ellipse_radius(e_long, e_lat, *inner) <= 1.0
    outside_out = ellipse_radius(e_long, e_lat, *outer) > 1.0
    prev = np.asarray(previous, dtype=float)
    start = np.where(inside_in, 1.0, 0.0)
    keep = np.where(np.isnan(prev), start, prev)
    out = np.where(inside_in, 1.0, np.where(outside_out, 0.0, keep))
    return out


def guidance_route(
    pos_xy: np.ndarray,
    slot_xy: np.ndarray,
    leader_psi: float | np.ndarray,
    d_k: np.ndarray,
    delta: float,
    form: str = "blended",
    direction: str = "heading",
) -> tuple[np.ndarray, np.ndarray]:
    """The two route waypoints g1, g2 (each (N, 2)).

    ``form="printed"``: g1 = p + d_k (p_d - p) + delta u, g2 = g1 + delta u, with u the route
    direction. With d_k = 0 that line runs through the wingman parallel to u and never
    brings it toward its slot, so the text's "directing" route cannot arise from it.
    ``form="blended"`` (default): g1 = p + d_k (p_d - p), g2 = p_d + (delta + max(0, a)) u
    with a = (p - p_d).u the wingman's lead over its slot: for d_k = 0 the line from the
    wingman to just ahead of its slot (directing), for d_k = 1 the line from the slot along
    the leader's heading (parallel), blended in between. g2 is kept at least delta ahead of
    the wingman: a fixed-wing cannot fly backwards, dropping back is the speed law's job.

    ``direction="heading"``: u = (cos psi_L, sin psi_L), "parallel to psi_L" as the text
    says. ``direction="printed"``: u = (-sin psi_L, cos psi_L) as printed, which is
    perpendicular to the leader's heading.
    """
    p = np.asarray(pos_xy, dtype=float)
    pd = np.asarray(slot_xy, dtype=float)
    dk = np.asarray(d_k, dtype=float)[..., None]
    if direction == "heading":
        u = heading_unit(leader_psi)
    elif direction == "printed":
        u = right_unit(leader_psi)
    else:
        raise ValueError(f"guidance_route: direction must be 'heading' or 'printed': {direction!r}")
    base = p + dk * (pd - p)
    if form == "printed":
        g1 = base + delta * u
        return g1, g1 + delta * u
    if form == "blended":
        lead = np.maximum(((p - pd) * u).sum(axis=-1), 0.0)[..., None]
        return base, pd + (delta + lead) * u
    raise ValueError(f"guidance_route: form must be 'blended' or 'printed', got {form!r}")


def route_errors(
    pos_xy: np.ndarray, track: np.ndarray, g1: np.ndarray, g2: np.ndarray, fallback_psi
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Route heading psi_route, cross-track error and heading error per row.

    Cross-track error is positive when the route line lies to the vehicle's right (a right
    turn closes it); heading error psi_route - psi_i wrapped to [-pi, pi).
    """
    d = np.asarray(g2, dtype=float) - np.asarray(g1, dtype=float)
    n = np.linalg.norm(d, axis=-1)
    fb = np.broadcast_to(np.asarray(fallback_psi, dtype=float), n.shape)
    psi_r = np.where(n > 1e-9, np.arctan2(d[..., 1], d[..., 0]), fb)
    e_ct = ((np.asarray(g1) - np.asarray(pos_xy)) * right_unit(psi_r)).sum(axis=-1)
    e_head = wrap_pi(psi_r - np.asarray(track, dtype=float))
    return psi_r, e_ct, e_head


def speed_command(
    v_ref: np.ndarray | float,
    d_proj: np.ndarray,
    v_i: np.ndarray,
    psi_i: np.ndarray,
    psi_route: np.ndarray,
    k1: float,
    k2: float,
) -> np.ndarray:
    """v_d = v_L + K1 d_proj + K2 (v_L - v_i cos(psi_i - psi_route)) (the paper's speed law).

    ``v_ref`` is v_L (or the slot's own speed when the law feeds that forward).
    """
    vr = np.asarray(v_ref, dtype=float)
    return vr + k1 * np.asarray(d_proj) + k2 * (vr - np.asarray(v_i) * np.cos(psi_i - psi_route))


def heading_rate_command(
    e_ct: np.ndarray, e_head: np.ndarray, k_path: float, k_head: float, ct_sat: float = 0.0
) -> np.ndarray:
    """u_psi = K_path e_cross-track + K_head e_heading (rad/s), before Delta u_psi.

    ``ct_sat`` > 0 replaces e_ct by ct_sat * tanh(e_ct / ct_sat): the same slope near the
    route, but a bounded intercept angle far from it (the printed linear term is ct_sat = 0).
    """
    e = np.asarray(e_ct, dtype=float)
    if ct_sat > 0:
        e = ct_sat * np.tanh(e / ct_sat)
    return k_path * e + k_head * np.asarray(e_head)


def velocity_from_commands(
    speed: np.ndarray, track: np.ndarray, u_psi: np.ndarray, gamma: np.ndarray, k_ap: float
) -> np.ndarray:
    """NED velocity command realising a track-rate command through a P heading autopilot.

    The autopilot turns at k_ap * (psi_cmd - psi); commanding psi_cmd = psi + u_psi / k_ap
    makes it turn at exactly u_psi (within its own rate limit).
    """
    psi_c = np.asarray(track, dtype=float) + np.asarray(u_psi, dtype=float) / k_ap
    g = np.asarray(gamma, dtype=float)
    s = np.asarray(speed, dtype=float)
    sc = s * np.cos(g)
    out = np.empty(np.broadcast_shapes(psi_c.shape, g.shape, s.shape) + (3,))
    out[..., 0] = sc * np.cos(psi_c)  # filled in place: np.stack costs more on few rows
    out[..., 1] = sc * np.sin(psi_c)
    out[..., 2] = -s * np.sin(g)
    return out
