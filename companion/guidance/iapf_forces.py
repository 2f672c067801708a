"""The force terms of improved-apf-consistency.txt as plain vectorised functions.

Each has the working form (default) and, where it can run at all, the printed form; the
choices are argued in docs/guidance/iapf.md and paper-errata.md. Vectors are rows (N, 3);
one row (an agent's own) and the whole fleet go through the same code.
"""

from __future__ import annotations

import numpy as np

from companion.core.arrays import every, some


def sal(x: np.ndarray, p: float, a: float, b: float, form: str = "fal") -> np.ndarray:
    """Variable-gain function sal(x, p, a, b), element-wise.

    ``fal`` (working): p*sign(x)*|x|^a where x^2 > b, else the linear piece p*x*b^((a-1)/2)
    that meets it at |x| = sqrt(b) (the usual fal gain: high gain near zero, saturating
    far). ``printed``: x^a / (2 p x) outside, x p x^2 / b^(1-a) inside, with sign-preserving
    powers so it evaluates; it is not restoring and the pieces do not meet.
    """
    x = np.asarray(x, dtype=float)
    outer = x * x > b
    ax = np.abs(x)
    if form == "fal":
        # one piece when every element is on it (the usual tick): the same values, fewer calls
        if not some(outer):
            return p * x * b ** ((a - 1.0) / 2.0)
        far = p * np.sign(x) * ax**a
        if every(outer):
            return far
        return np.where(outer, far, p * x * b ** ((a - 1.0) / 2.0))
    if form == "printed":
        with np.errstate(divide="ignore", invalid="ignore"):
            far = np.sign(x) * ax**a / (2.0 * p * np.where(x == 0, 1.0, x))
        near = x * p * x * x / b ** (1.0 - a)
        return np.where(outer, far, near)
    raise ValueError(f"sal: unknown form {form!r} (use 'fal' or 'printed')")


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.sqrt((v * v).sum(axis=-1))
    return v / np.maximum(d, 1e-12)[..., None], d


def target_force(
    x: np.ndarray, x_t: np.ndarray, alpha1: float, d_tmin: float, form: str = "saturated"
) -> np.ndarray:
    """F_t on the virtual leader toward its target.

    ``printed``: alpha1*d*n for d >= d_tmin, d_tmin*n below (constant near the target, so it
    never settles). ``saturated`` (working): alpha1*d*n below d_tmin, alpha1*d_tmin*n beyond
    (bounded far away, proportional near, zero at the target).
    """
    if form not in ("printed", "saturated"):
        raise ValueError(f"target_force: unknown form {form!r}")
    diff = np.asarray(x_t, dtype=float) - np.asarray(x, dtype=float)
    n, d = _unit(diff)
    if form == "printed":
        mag = np.where(d >= d_tmin, alpha1 * d, d_tmin)
    else:
        mag = alpha1 * np.minimum(d, d_tmin)
    return mag[..., None] * n


def balance_force(x: np.ndarray, x_b: np.ndarray, alpha2: float, d_bmin: float) -> np.ndarray:
    """F_b = alpha2*d*n_bi for d >= d_bmin, else 0 (as printed)."""
    diff = np.asarray(x_b, dtype=float) - np.asarray(x, dtype=float)
    n, d = _unit(diff)
    far = d >= d_bmin
    if every(far):
        return (alpha2 * d)[..., None] * n
    return np.where(far, alpha2 * d, 0.0)[..., None] * n


def repulsion_magnitude(
    d: np.ndarray, alpha3: float, d_safe: float, form: str = "inverse"
) -> np.ndarray:
    """|F_rep| along n_ij (from j toward i) for pair distance d; zero at and beyond d_safe.

    ``inverse`` (working): alpha3*(1/d - 1/d_safe)/d^2, the gradient of
    alpha3/2*(1/d - 1/d_safe)^2: zero at d_safe, unbounded as d -> 0.
    ``printed``: alpha3*e^d/(e^d - e^d_safe), negative (attractive) for d < d_safe.
    """
    d = np.asarray(d, dtype=float)
    inside = d < d_safe
    dd = np.maximum(d, 1e-3)
    if form == "inverse":
        mag = alpha3 * (1.0 / dd - 1.0 / d_safe) / dd**2
    elif form == "printed":
        with np.errstate(divide="ignore"):
            mag = alpha3 * np.exp(dd) / (np.exp(dd) - np.exp(d_safe))
    else:
        raise ValueError(f"repulsion: unknown form {form!r}")
    return np.where(inside, mag, 0.0)


def obstacle_magnitude(
    d: np.ndarray, alpha4: float, d_o: float, form: str = "gradient"
) -> np.ndarray:
    """|F_o| along n_io (from the obstacle toward the drone); zero at and beyond d_o.

    ``gradient`` (working): alpha4*(1/d - 1/d_o)/d^2, the negative gradient of U_o.
    ``printed``: alpha4*(d - d_o)/d^2, negative for d < d_o, i.e. toward the obstacle.
    """
    d = np.asarray(d, dtype=float)
    inside = d < d_o
    dd = np.maximum(d, 1e-3)
    if form == "gradient":
        mag = alpha4 * (1.0 / dd - 1.0 / d_o) / dd**2
    elif form == "printed":
        mag = alpha4 * (dd - d_o) / dd**2
    else:
        raise ValueError(f"obstacle force: unknown form {form!r}")
    return np.where(inside, mag, 0.0)


def damping_force(v: np.ndarray, alpha5: float) -> np.ndarray:
    """F_k = -alpha5*v (the force as printed; U_k = alpha5*||x|| does not give it)."""
    return -alpha5 * np.asarray(v, dtype=float)


def loop_force(f_t: np.ndarray, f_o: np.ndarray, alpha6: float, m: np.ndarray) -> np.ndarray:
    """F_h for one vehicle: the part of A = F_t + 0.01*M*(F_t.F_t) normal to B = F_o, unit-scaled.

    F_h1 = A - B (A.B)/(B.B); F_h = alpha6 * F_h1 / sqrt(F_h1.F_h1 + 1e-6). With B = 0 the
    projection is undefined; A is used as is.
    """
    f_t = np.asarray(f_t, dtype=float)
    f_o = np.asarray(f_o, dtype=float)
    a = f_t + 0.01 * np.asarray(m, dtype=float) * float(f_t @ f_t)
    bb = float(f_o @ f_o)
    h1 = a - f_o * float(a @ f_o) / bb if bb > 0 else a
    return alpha6 * h1 / np.sqrt(float(h1 @ h1) + 1e-6)
