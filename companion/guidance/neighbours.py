"""Neighbour search shared by every law that sums over neighbours.

Below ``KDTREE_MIN`` vehicles a dense pairwise difference is cheapest (numpy per-call overhead
dominates); above it a scipy cKDTree ``query_pairs`` keeps the cost near O(N log N)
(performance-notes.md: 1000 vehicles 2.15 ms vs 49 ms dense). No O(N^2) path above ~100.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from companion.core.arrays import some

KDTREE_MIN = 96


@dataclass(frozen=True)
class Pairs:
    """Directed neighbour pairs (i -> j) within a radius: i is affected by j.

    ``diff`` = pos[i] - pos[j] (points from the neighbour to the vehicle), ``dist`` its norm.
    Restricted to rows ``i`` in the requested set; every j is considered.
    """

    i: np.ndarray
    j: np.ndarray
    diff: np.ndarray
    dist: np.ndarray

    def sum_into(
        self, values: np.ndarray, n_rows: int, row_index: np.ndarray | None = None
    ) -> np.ndarray:
        """Sum per-pair vectors (P, 3) into per-row totals (n_rows, 3) by ``i``.

        ``row_index`` maps a vehicle row to its output row (for a subset ``who``).
        """
        if n_rows == 1:  # one agent's own row: every pair is its (bincount's sequential sum)
            out = np.zeros((1, values.shape[1]))
            if len(values):
                np.add.reduce(values, axis=0, out=out[0])
            return out
        idx = self.i if row_index is None else row_index[self.i]
        out = np.zeros((n_rows, values.shape[1]))
        for k in range(values.shape[1]):
            out[:, k] = np.bincount(idx, weights=values[:, k], minlength=n_rows)
        return out


def _no_pairs(dim: int) -> Pairs:
    """No pairs: empty int index arrays, ``diff`` of shape (0, dim)."""
    e = np.zeros(0, dtype=np.intp)
    return Pairs(e, e, np.zeros((0, dim)), np.zeros(0))


def pairs_within(
    pos: np.ndarray, radius: float, who: np.ndarray | None = None, tree: cKDTree | None = None
) -> Pairs:
    """All directed pairs (i, j), i in ``who``, j != i, with |pos_i - pos_j| < radius."""
    pos = np.asarray(pos, dtype=float)
    n = len(pos)
    who_arr = np.arange(n) if who is None else np.asarray(who, dtype=int)
    if n < 2 or len(who_arr) == 0 or radius <= 0:
        return _no_pairs(pos.shape[1] if pos.ndim == 2 else 3)
    if len(who_arr) == 1 and tree is None:
        # one agent's own row (the per-tick hot path): the dense row without the 3-D broadcast
        w = int(who_arr[0])
        diff = pos[w] - pos
        dist = np.sqrt((diff * diff).sum(1))
        mask = dist < radius
        mask[w] = False
        if not some(mask):  # nobody in range (the usual tick): no index arrays to build
            return _no_pairs(diff.shape[1])
        jj = np.flatnonzero(mask)
        return Pairs(np.full(len(jj), w), jj, diff[jj], dist[jj])
    if n < KDTREE_MIN or len(who_arr) * 8 < n and tree is None and len(who_arr) <= 4:
        # dense over the requested rows only: O(len(who) * N)
        diff = pos[who_arr, None, :] - pos[None, :, :]
        dist = np.linalg.norm(diff, axis=2)
        mask = dist < radius
        mask[np.arange(len(who_arr)), who_arr] = False
        ii, jj = np.nonzero(mask)
        return Pairs(who_arr[ii], jj, diff[ii, jj], dist[ii, jj])
    if tree is None:
        tree = cKDTree(pos)
    if who is None:
        pairs = tree.query_pairs(radius, output_type="ndarray")
        a, b = pairs[:, 0], pairs[:, 1]
        i = np.concatenate([a, b])
        j = np.concatenate([b, a])
    else:
        lists = tree.query_ball_point(pos[who_arr], radius)
        counts = np.fromiter((len(x) for x in lists), dtype=int, count=len(lists))
        i = np.repeat(who_arr, counts)
        j = np.fromiter((k for x in lists for k in x), dtype=int, count=int(counts.sum()))
        keep = i != j
        i, j = i[keep], j[keep]
    diff = pos[i] - pos[j]
    dist = np.linalg.norm(diff, axis=1)
    keep = dist < radius
    return Pairs(i[keep], j[keep], diff[keep], dist[keep])


def pairs_from(
    points: np.ndarray,
    rows: np.ndarray,
    pos: np.ndarray,
    radius: float,
    tree: cKDTree | None = None,
) -> Pairs:
    """Directed pairs (rows[k], j), j != rows[k], with |points[k] - pos[j]| < radius.

    ``points`` are the rows' own positions when they differ from ``pos`` (a law's prediction of
    its own rows inside a tick, while neighbours stay where they were measured). ``diff`` is
    points[k] - pos[j]. ``tree``: a cKDTree of ``pos`` to reuse across calls.
    """
    points = np.asarray(points, dtype=float)
    rows = np.asarray(rows, dtype=int)
    n = len(pos)
    if n < 2 or len(rows) == 0 or radius <= 0:
        return _no_pairs(3)
    if len(rows) == 1:
        w = int(rows[0])
        diff = points[0] - pos
        dist = np.sqrt((diff * diff).sum(1))
        mask = dist < radius
        mask[w] = False
        if not some(mask):
            return _no_pairs(diff.shape[1])
        jj = np.flatnonzero(mask)
        return Pairs(np.full(len(jj), w), jj, diff[jj], dist[jj])
    if tree is None and n < KDTREE_MIN:
        diff = points[:, None, :] - pos[None, :, :]
        dist = np.sqrt((diff * diff).sum(2))
        mask = dist < radius
        mask[np.arange(len(rows)), rows] = False
        kk, jj = np.nonzero(mask)
        return Pairs(rows[kk], jj, diff[kk, jj], dist[kk, jj])
    if tree is None:
        tree = cKDTree(pos)
    lists = tree.query_ball_point(points, radius)
    counts = np.fromiter((len(x) for x in lists), dtype=int, count=len(lists))
    kk = np.repeat(np.arange(len(rows)), counts)
    jj = np.fromiter((k for x in lists for k in x), dtype=int, count=int(counts.sum()))
    keep = rows[kk] != jj
    kk, jj = kk[keep], jj[keep]
    diff = points[kk] - pos[jj]
    dist = np.sqrt((diff * diff).sum(1))
    keep = dist < radius
    return Pairs(rows[kk[keep]], jj[keep], diff[keep], dist[keep])


def pairs_naive(pos: np.ndarray, radius: float) -> Pairs:
    """Dense O(N^2) reference (tests and the benchmark's naive baseline)."""
    pos = np.asarray(pos, dtype=float)
    diff = pos[:, None, :] - pos[None, :, :]
    dist = np.linalg.norm(diff, axis=2)
    mask = dist < radius
    np.fill_diagonal(mask, False)
    ii, jj = np.nonzero(mask)
    return Pairs(ii, jj, diff[ii, jj], dist[ii, jj])
