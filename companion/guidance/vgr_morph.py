"""Obstacle-driven formation morphing (virtual-guidance-route.txt).

Each slot (d_F, d_W) sweeps a straight lane ahead of the formation along its heading. If an
obstacle comes within ``clearance`` of a lane, that wingman takes the smallest lateral offset
d_avoid whose lane is clear; a conflict check against the slots already placed (higher
priority first) rejects offsets closer than ``min_separation`` to another slot, and then a
longitudinal adjustment d_long (steps of ``long_step`` backwards) is added. Among the clear,
conflict-free candidates the least disruptive one wins: cost |d_avoid| + long_weight*|d_long|.
Slots side by side keep their original lateral order (no crossing of lanes to get there).
A corridor narrower than ``min_separation`` therefore turns line-abreast into line-astern;
once every lane is clear again the cost-0 original slots win and the formation re-forms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Obstacles
from .formation import body_to_world


@dataclass(frozen=True)
class MorphSettings:
    clearance: float = 120.0  # m from any obstacle surface to a lane
    min_separation: float = 250.0  # m between two morphed slots
    lookahead: float = 6000.0  # m ahead of the foremost slot the lanes are checked
    behind: float = 600.0  # m behind the rearmost slot still checked (keeps morph until clear)
    lateral_range: float = 3000.0  # m either side searched for a clear lane
    lateral_step: float = 50.0  # m resolution of d_avoid
    long_step: float = 300.0  # m per longitudinal adjustment step
    max_long_steps: int = 6
    long_weight: float = 1.0
    sample_step: float = 100.0  # m between checked points along a lane


@dataclass(frozen=True)
class MorphResult:
    """New body-frame offsets (forward, right, down) and what changed, per row."""

    offsets: np.ndarray  # (N, 3)
    d_avoid: np.ndarray  # (N,) lateral change, m (right +)
    d_long: np.ndarray  # (N,) longitudinal change, m (forward +; negative = drop back)
    blocked: np.ndarray  # (N,) bool: the original lane is obstructed
    feasible: np.ndarray  # (N,) bool: a clear, conflict-free slot was found

    @property
    def morphed(self) -> bool:
        return bool(np.any(self.d_avoid != 0.0) or np.any(self.d_long != 0.0))


def lane_clear(
    ref_pos: np.ndarray,
    ref_yaw: float,
    lateral: np.ndarray,
    down: float,
    x_lo: float,
    x_hi: float,
    obstacles: Obstacles,
    clearance: float,
    sample_step: float,
) -> np.ndarray:
    """For each lateral offset, whether the lane x in [x_lo, x_hi] (body frame) is clear."""
    lat = np.asarray(lateral, dtype=float)
    if obstacles.count == 0 or len(lat) == 0:
        return np.ones(len(lat), dtype=bool)
    xs = np.linspace(x_lo, x_hi, max(2, int(np.ceil((x_hi - x_lo) / sample_step)) + 1))
    body = np.zeros((len(lat), len(xs), 3))
    body[..., 0] = xs[None, :]
    body[..., 1] = lat[:, None]
    body[..., 2] = down
    world = body_to_world(np.asarray(ref_pos, dtype=float), ref_yaw, body.reshape(-1, 3))
    return np.asarray(obstacles.clear_of(world, clearance).reshape(len(lat), len(xs)).all(axis=1))


def morph_formation(
    ref_pos: np.ndarray,
    ref_yaw: float,
    offsets: np.ndarray,
    obstacles: Obstacles,
    order: np.ndarray | None = None,
    fixed: np.ndarray | None = None,
    settings: MorphSettings | None = None,
) -> MorphResult:
    """Morph the formation's body-frame ``offsets`` (N, 3) around ``obstacles``.

    ``order``: rows from highest to lowest priority (placed first keep their slots best);
    ``fixed``: bool rows that cannot move (a real leader flies its own route).
    """
    s = settings or MorphSettings()
    off = np.asarray(offsets, dtype=float).reshape(-1, 3)
    n = len(off)
    order_arr = np.arange(n) if order is None else np.asarray(order, dtype=int)
    fixed_arr = np.zeros(n, dtype=bool) if fixed is None else np.asarray(fixed, dtype=bool)
    zeros = np.zeros(n)
    if obstacles.count == 0 or n == 0:
        return MorphResult(off.copy(), zeros, zeros.copy(), zeros.astype(bool), ~zeros.astype(bool))

    x_lo = float(off[:, 0].min()) - s.behind - s.long_step * s.max_long_steps
    x_hi = float(off[:, 0].max()) + s.lookahead
    lo = np.floor((off[:, 1].min() - s.lateral_range) / s.lateral_step) * s.lateral_step
    hi = np.ceil((off[:, 1].max() + s.lateral_range) / s.lateral_step) * s.lateral_step
    grid = np.arange(lo, hi + 0.5 * s.lateral_step, s.lateral_step)
    # cheap skip: every lane lies within `reach` of the reference point
    reach = float(np.hypot(max(abs(x_lo), abs(x_hi)), max(abs(lo), abs(hi))))
    dist_ref, _, _ = obstacles.nearest(np.asarray(ref_pos, dtype=float).reshape(1, 3))
    if float(dist_ref.min()) - reach > s.clearance + float(np.abs(off[:, 2]).max()):
        return MorphResult(off.copy(), zeros, zeros.copy(), zeros.astype(bool), ~zeros.astype(bool))
    # each unique slot altitude gets its own clear-lane mask over grid + the original laterals
    free: dict[float, tuple[np.ndarray, np.ndarray]] = {}
    for down in np.unique(off[:, 2]):
        cand = np.unique(np.concatenate([grid, off[off[:, 2] == down, 1]]))
        mask = lane_clear(
            ref_pos, ref_yaw, cand, float(down), x_lo, x_hi, obstacles, s.clearance, s.sample_step
        )
        free[float(down)] = (cand, mask)

    new = off.copy()
    blocked = np.zeros(n, dtype=bool)
    feasible = np.ones(n, dtype=bool)
    placed: list[int] = []
    ks = np.arange(s.max_long_steps + 1)
    for row in order_arr:
        cand, mask = free[float(off[row, 2])]
        k_orig = int(np.argmin(np.abs(cand - off[row, 1])))
        blocked[row] = not bool(mask[k_orig])
        if fixed_arr[row]:
            placed.append(int(row))
            continue
        lat = cand[mask]
        if len(lat) == 0:
            feasible[row] = False
            placed.append(int(row))
            continue
        # candidate grid (long steps x clear laterals) in body frame
        fwd = off[row, 0] - ks[:, None] * s.long_step + 0.0 * lat[None, :]
        right = np.broadcast_to(lat[None, :], fwd.shape)
        cost = np.abs(right - off[row, 1]) + s.long_weight * (off[row, 0] - fwd)
        ok = np.ones(fwd.shape, dtype=bool)
        for other in placed:
            d = np.hypot(fwd - new[other, 0], right - new[other, 1])
            dz = abs(off[row, 2] - new[other, 2])
            ok &= np.hypot(d, dz) >= s.min_separation
            # side by side with a placed slot: keep the original lateral order, so no two
            # wingmen have to cross each other's lane to reach their new slots
            order = np.sign(off[row, 1] - off[other, 1])
            abreast = np.abs(fwd - new[other, 0]) < s.min_separation
            if order != 0:
                ok &= ~abreast | (np.sign(right - new[other, 1]) == order)
        if not np.any(ok):
            feasible[row] = False
            placed.append(int(row))
            continue
        cost = np.where(ok, cost, np.inf)
        a, b = np.unravel_index(int(np.argmin(cost)), cost.shape)
        new[row, 0] = fwd[a, b]
        new[row, 1] = right[a, b]
        placed.append(int(row))
    return MorphResult(
        offsets=new,
        d_avoid=new[:, 1] - off[:, 1],
        d_long=new[:, 0] - off[:, 0],
        blocked=blocked,
        feasible=feasible,
    )
