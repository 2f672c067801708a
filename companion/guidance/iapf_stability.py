"""Numerical small-gain stability check of the IAPF consistency protocol.

improved-apf-consistency.txt writes the error dynamics y = (E_x, E_v) as

    y' = M0 y + [[0, 0], [-k1 C, -k2 C]] y + F,
    M0 = [[0, I], [-b1_lo C - L, -b2_lo C - gamma L]],

where sal(E, p, a, b) = b(E) C E splits into a constant lower gain b_lo plus a varying part
k(E) in [0, b_hi - b_lo]. Stability needs M0 Hurwitz and the loop gain below one. The
printed test multiplies the *matrix* infinity-norm of M0 (not of its transfer function) by
the perturbation's norm; we report that number but decide with the small-gain theorem
proper: ||(sI - M0)^-1 B||_Hinf * ||[k1_max C, k2_max C]||_2 < 1, B = [0; I].

The gains of sal vary over the operating range, so the check needs the largest position
and velocity errors expected (``x_max``, ``v_max``); outside them the bounds do not hold.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .base import GuidanceError
from .iapf_forces import sal

Verdict = Literal["stable", "unstable", "inconclusive"]


@dataclass
class StabilityResult:
    """Verdict and the numbers behind it."""

    stable: bool
    verdict: Verdict
    reason: str
    eigenvalues: np.ndarray  # of M0
    worst_eigenvalue: complex  # the one with the largest real part
    margin: float  # -max Re(eig): > 0 means M0 is Hurwitz
    hinf_gain: float  # ||(sI - M0)^-1 B||_Hinf (inf if not Hurwitz)
    perturbation_gain: float  # ||[k1_max C, k2_max C]||_2
    small_gain_product: float
    printed_product: float  # ||M0||_inf * ||(-k1_max C  -k2_max C)||_inf, as printed
    b1_bounds: tuple[float, float]  # (b1_lo, b1_hi) over |E_x| <= x_max
    b2_bounds: tuple[float, float]

    def __str__(self) -> str:
        return f"{self.verdict}: {self.reason}"


def sal_gain_bounds(
    p: float, a: float, b: float, e_max: float, c: float = 1.0, form: str = "fal"
) -> tuple[float, float]:
    """min and max of sal(e)/(c e) over 0 < |e| <= e_max (sampled densely, incl. sqrt(b))."""
    if e_max <= 0:
        raise GuidanceError(f"stability: the error bound must be > 0, got {e_max}")
    e = np.unique(
        np.concatenate(
            [np.geomspace(min(1e-9, e_max), e_max, 2000), [min(np.sqrt(b), e_max), e_max]]
        )
    )
    g = sal(e, p, a, b, form) / (c * e)
    return float(g.min()), float(g.max())


def _slope_at_zero(p: float, a: float, b: float, form: str) -> float:
    """sal(e)/e as e -> 0: the gain small errors see (the linearisation's)."""
    e = 1e-12
    return float(sal(np.array([e]), p, a, b, form)[0] / e)


def closed_loop_matrix(h: np.ndarray, b1: float, b2: float, gamma: float, c: np.ndarray):
    """M0 = [[0, I], [-b1 C - H, -b2 C - gamma H]]."""
    n = len(h)
    cm = np.diag(c)
    top = np.hstack([np.zeros((n, n)), np.eye(n)])
    bottom = np.hstack([-b1 * cm - h, -b2 * cm - gamma * h])
    return np.vstack([top, bottom])


def hinf_norm(m0: np.ndarray, b_in: np.ndarray, n_freq: int = 600) -> float:
    """sup_w sigma_max((jwI - M0)^-1 B) on a log grid refined around the peak."""
    n = len(m0)
    eye = np.eye(n)

    def gain(w: float) -> float:
        g = np.linalg.solve(1j * w * eye - m0, b_in)
        return float(np.linalg.svd(g, compute_uv=False)[0])

    scale = max(1.0, float(np.max(np.abs(np.linalg.eigvals(m0)))))
    ws = np.concatenate([[0.0], np.geomspace(1e-4, 1e3 * scale, n_freq)])
    gs = np.array([gain(w) for w in ws])
    k = int(np.argmax(gs))
    lo, hi = ws[max(k - 1, 0)], ws[min(k + 1, len(ws) - 1)]
    fine = np.linspace(lo, hi, 200)
    return float(max(gs.max(), max(gain(w) for w in fine)))


def check_stability(
    laplacian: np.ndarray,
    alpha: float = 10.0,
    gamma: float = 3.0,
    a: float = 0.1,
    b: float = 0.01,
    x_max: float = 1.0,
    v_max: float = 1.0,
    leader_weights: np.ndarray | float | None = 1.0,
    c: np.ndarray | float = 1.0,
    sal_form: str = "fal",
) -> StabilityResult:
    """Small-gain check of the consistency protocol for a follower graph and gains.

    ``laplacian`` is the followers' Laplacian L (n x n; any real matrix is accepted, so
    antagonistic or directed graphs can be checked). ``leader_weights`` a_i0 adds the
    followers' links to the virtual leader: the matrix used is H = L + diag(a_i0), which
    is what multiplies E_x in the protocol (the paper's L with the leader's row folded in).
    Gains: alpha (position), alpha*gamma (velocity) for sal; x_max, v_max bound |E_x|, |E_v|.
    """
    lap = np.asarray(laplacian, dtype=float)
    if lap.ndim != 2 or lap.shape[0] != lap.shape[1] or lap.shape[0] == 0:
        raise GuidanceError(f"stability: laplacian must be a square n x n matrix, got {lap.shape}")
    if not np.all(np.isfinite(lap)):
        raise GuidanceError("stability: laplacian has non-finite entries")
    n = len(lap)
    lw = np.zeros(n) if leader_weights is None else np.broadcast_to(leader_weights, (n,))
    cv = np.broadcast_to(np.asarray(c, dtype=float), (n,)).astype(float)
    if np.any(cv <= 0):
        raise GuidanceError("stability: c (the diagonal of C) must be > 0")
    if b <= 0 or a <= 0:
        raise GuidanceError(f"stability: sal needs a > 0 and b > 0, got a={a}, b={b}")
    h = lap + np.diag(np.asarray(lw, dtype=float))
    b1 = sal_gain_bounds(alpha, a, b, x_max, 1.0, sal_form)
    b2 = sal_gain_bounds(alpha * gamma, a, b, v_max, 1.0, sal_form)
    m0 = closed_loop_matrix(h, b1[0], b2[0], gamma, cv)
    eig = np.linalg.eigvals(m0)
    worst = complex(eig[int(np.argmax(eig.real))])
    margin = -worst.real
    k1, k2 = b1[1] - b1[0], b2[1] - b2[0]
    pert = float(np.hypot(k1, k2) * cv.max())
    printed = float(np.abs(m0).sum(axis=1).max() * (k1 + k2) * cv.max())
    b_in = np.vstack([np.zeros((n, n)), np.eye(n)])
    verdict: Verdict
    if margin <= 1e-12:
        # M0 (the lowest sal gains) is not Hurwitz. That proves instability only where the
        # closed loop really is that linear system: sal linear (no gain range), or the
        # linearisation at the equilibrium (sal's slope at 0) has an eigenvalue with Re > 0
        # (Lyapunov's indirect method). Otherwise higher gains near 0 may still converge.
        g1, g2 = (
            _slope_at_zero(alpha, a, b, sal_form),
            _slope_at_zero(alpha * gamma, a, b, sal_form),
        )
        lin = np.linalg.eigvals(closed_loop_matrix(h, g1, g2, gamma, cv))
        lin_worst = complex(lin[int(np.argmax(lin.real))])
        linear_sal = b1[0] == b1[1] and b2[0] == b2[1]
        if linear_sal or lin_worst.real > 1e-12:
            verdict = "unstable"
            reason = (
                f"M0 is not Hurwitz: eigenvalue {worst:.4g} has real part {worst.real:.3g} >= 0 "
                f"(with the lower sal gains b1={b1[0]:.3g}, b2={b2[0]:.3g})"
            )
            if not linear_sal:
                reason += (
                    f"; linearised at the equilibrium (sal slopes {g1:.3g}, {g2:.3g}) the "
                    f"eigenvalue {lin_worst:.4g} has real part > 0: small errors grow"
                )
        else:
            verdict = "inconclusive"
            reason = (
                f"M0 is not Hurwitz with the lower sal gains (eigenvalue {worst:.4g}), but the "
                f"linearisation at the equilibrium is (sal slopes {g1:.3g}, {g2:.3g}; slowest "
                f"eigenvalue {lin_worst:.4g}): sal's higher gains near 0 may still converge"
            )
        return StabilityResult(
            False,
            verdict,
            reason,
            eig,
            worst,
            margin,
            float("inf"),
            pert,
            float("inf"),
            printed,
            b1,
            b2,
        )
    hinf = hinf_norm(m0, b_in)
    prod = hinf * pert
    if prod < 1.0:
        verdict, ok = "stable", True
        reason = (
            f"M0 is Hurwitz (margin {margin:.3g}, slowest eigenvalue {worst:.4g}) and the "
            f"small-gain product {prod:.3g} < 1"
        )
    else:
        verdict, ok = "inconclusive", False
        reason = (
            f"M0 is Hurwitz (margin {margin:.3g}) but the small-gain product {prod:.3g} >= 1: "
            f"sal's gain varies over [{b1[0]:.3g}, {b1[1]:.3g}] (position) and "
            f"[{b2[0]:.3g}, {b2[1]:.3g}] (velocity), too wide to guarantee stability"
        )
    return StabilityResult(
        ok, verdict, reason, eig, worst, margin, hinf, pert, prod, printed, b1, b2
    )


def simulate_errors(
    laplacian: np.ndarray,
    e_x0: np.ndarray,
    e_v0: np.ndarray,
    alpha: float = 10.0,
    gamma: float = 3.0,
    a: float = 0.1,
    b: float = 0.01,
    leader_weights: np.ndarray | float | None = 1.0,
    duration: float = 10.0,
    dt: float = 1e-3,
    sal_form: str = "fal",
) -> np.ndarray:
    """Integrate the protocol's error dynamics (F = 0, one axis) and return |y| over time.

    E_x' = E_v, E_v' = -sal(E_x) - sal(E_v) - H (E_x + gamma E_v), semi-implicit Euler.
    """
    h = np.asarray(laplacian, dtype=float)
    n = len(h)
    lw = np.zeros(n) if leader_weights is None else np.broadcast_to(leader_weights, (n,))
    h = h + np.diag(np.asarray(lw, dtype=float))
    ex = np.array(e_x0, dtype=float).reshape(n)
    ev = np.array(e_v0, dtype=float).reshape(n)
    steps = int(round(duration / dt))
    out = np.empty(steps + 1)
    out[0] = np.sqrt(ex @ ex + ev @ ev)
    for k in range(steps):
        acc = -sal(ex, alpha, a, b, sal_form) - sal(ev, alpha * gamma, a, b, sal_form)
        acc -= h @ (ex + gamma * ev)
        ev = ev + acc * dt
        ex = ex + ev * dt
        out[k + 1] = np.sqrt(ex @ ex + ev @ ev)
        if not np.isfinite(out[k + 1]) or out[k + 1] > 1e12:
            out[k + 1 :] = np.inf
            break
    return out
