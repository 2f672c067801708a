"""Formation geometry shared by every law: slots, shapes and communication topologies.

A slot is an offset in the leader's (or virtual leader's) body frame: forward (longitudinal),
right (lateral) and down (vertical), as in virtual-guidance-route.txt, where a wingman's
desired position is the leader's position moved back by d_F and sideways by d_W.

The printed lateral term there, (+d_W sin psi, +d_W cos psi), is not perpendicular to the
heading (cos psi, sin psi) for most psi; we use the rotation it evidently means:
world = leader + R(psi) @ (forward, right), R = [[cos, -sin], [sin, cos]] in NED.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .base import GuidanceError

SHAPES = ("line_abreast", "line_astern", "wedge", "column", "circle", "grid", "custom")


def body_to_world(ref_pos: np.ndarray, ref_yaw: float, offsets: np.ndarray) -> np.ndarray:
    """Slot world positions (N, 3) from body-frame offsets (N, 3) (forward, right, down)."""
    off = np.asarray(offsets, dtype=float).reshape(-1, 3)
    c, s = math.cos(ref_yaw), math.sin(ref_yaw)
    out = np.empty_like(off)
    out[:, 0] = ref_pos[0] + c * off[:, 0] - s * off[:, 1]
    out[:, 1] = ref_pos[1] + s * off[:, 0] + c * off[:, 1]
    out[:, 2] = ref_pos[2] + off[:, 2]
    return out


def world_to_body(ref_pos: np.ndarray, ref_yaw: float, points: np.ndarray) -> np.ndarray:
    """Inverse of ``body_to_world``."""
    p = np.asarray(points, dtype=float).reshape(-1, 3) - np.asarray(ref_pos, dtype=float)
    c, s = math.cos(ref_yaw), math.sin(ref_yaw)
    out = np.empty_like(p)
    out[:, 0] = c * p[:, 0] + s * p[:, 1]
    out[:, 1] = -s * p[:, 0] + c * p[:, 1]
    out[:, 2] = p[:, 2]
    return out


def shape_offsets(
    shape: str,
    n: int,
    spacing: float,
    *,
    leader_in_formation: bool = True,
    offsets: Sequence[Sequence[float]] | None = None,
    columns: int | None = None,
    radius: float | None = None,
) -> np.ndarray:
    """Body-frame offsets (n, 3) for a named shape.

    With ``leader_in_formation`` the first slot is the leader's own (0, 0, 0); the others are
    placed around it. For a virtual leader every vehicle gets a slot and the shape is centred.
    """
    if n < 1:
        raise GuidanceError("formation: n (number of vehicles) must be >= 1")
    if spacing <= 0 and shape not in ("custom",):
        raise GuidanceError(f"formation: spacing must be > 0 m, got {spacing}")
    if shape == "custom":
        if offsets is None:
            raise GuidanceError("formation: shape 'custom' needs 'offsets'")
        arr = np.asarray(offsets, dtype=float)
        if arr.shape != (n, 3):
            raise GuidanceError(
                f"formation: custom offsets must be {n} rows of (forward, right, down), got shape {arr.shape}"
            )
        return arr
    k = np.arange(n, dtype=float)
    out = np.zeros((n, 3))
    if shape == "line_abreast":
        # alternate right/left of the leader: 0, +s, -s, +2s, -2s, ...
        side = np.where(k % 2 == 1, 1.0, -1.0)
        rank = np.ceil(k / 2.0)
        out[:, 1] = side * rank * spacing
        if not leader_in_formation:
            out[:, 1] = (k - (n - 1) / 2.0) * spacing
    elif shape in ("line_astern", "column"):
        out[:, 0] = -k * spacing
        if not leader_in_formation:
            out[:, 0] = -(k - (n - 1) / 2.0) * spacing
    elif shape == "wedge":
        side = np.where(k % 2 == 1, 1.0, -1.0)
        rank = np.ceil(k / 2.0)
        out[:, 0] = -rank * spacing
        out[:, 1] = side * rank * spacing
        if not leader_in_formation:
            out[:, 0] -= out[:, 0].mean()
    elif shape == "circle":
        # neighbours on the circle are `spacing` apart: chord 2 r sin(pi / n)
        r = radius if radius is not None else spacing / (2 * math.sin(math.pi / max(n, 2)))
        ang = 2 * math.pi * k / n
        out[:, 0] = r * np.cos(ang)
        out[:, 1] = r * np.sin(ang)
        if leader_in_formation:
            out[:, 0] -= r  # the leader is the circle's front point
    elif shape == "grid":
        cols = columns or int(math.ceil(math.sqrt(n)))
        row, col = np.divmod(np.arange(n), cols)
        out[:, 0] = -row * spacing
        out[:, 1] = (col - (cols - 1) / 2.0) * spacing
        if leader_in_formation:
            out -= out[0]
        else:
            out[:, 0] -= out[:, 0].mean()
    else:
        raise GuidanceError(f"formation: unknown shape {shape!r}; known: {', '.join(SHAPES)}")
    return out


def min_slot_separation(offsets: np.ndarray) -> tuple[float, int, int]:
    """Smallest distance between two slots and which pair (for mission validation)."""
    off = np.asarray(offsets, dtype=float)
    if len(off) < 2:
        return math.inf, -1, -1
    d = np.linalg.norm(off[:, None, :] - off[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    i, j = np.unravel_index(np.argmin(d), d.shape)
    return float(d[i, j]), int(min(i, j)), int(max(i, j))


# --- communication topologies (adjacency a_ij: row i listens to j) -----------------------


def topology(kind: str, n: int, leader: int = 0, weight: float = 1.0, edges=None) -> np.ndarray:
    """Adjacency matrix (n, n) with weights a_ij.

    - ``bidirectional_leader_follower``: leader <-> every follower, a star (the VVF paper's
      Table: Leader <-> Follower1, Leader <-> Follower2). Avoidance does not need the graph:
      the laws treat every vehicle within range as a threat whatever the links.
    - ``leader_follower``: followers listen to the leader only.
    - ``ring``: each vehicle with its two neighbours in id order.
    - ``all_to_all``: complete graph.
    - ``graph``: explicit ``edges`` [(i, j, w), ...], undirected.
    """
    a = np.zeros((n, n))
    if kind == "all_to_all":
        a[:] = weight
    elif kind == "bidirectional_leader_follower":
        a[leader, :] = weight
        a[:, leader] = weight
    elif kind == "leader_follower":
        a[:, leader] = weight
    elif kind == "ring":
        for i in range(n):
            a[i, (i + 1) % n] = weight
            a[i, (i - 1) % n] = weight
    elif kind == "graph":
        if edges is None:
            raise GuidanceError("topology 'graph' needs 'edges'")
        for e in edges:
            i, j = int(e[0]), int(e[1])
            w = float(e[2]) if len(e) > 2 else weight
            if not (0 <= i < n and 0 <= j < n):
                raise GuidanceError(f"topology edge ({i}, {j}) names a vehicle outside 0..{n - 1}")
            a[i, j] = a[j, i] = w
    else:
        raise GuidanceError(
            f"unknown topology {kind!r}; known: all_to_all, bidirectional_leader_follower, "
            "leader_follower, ring, graph"
        )
    np.fill_diagonal(a, 0.0)
    return a


def laplacian(adjacency: np.ndarray) -> np.ndarray:
    """Graph Laplacian L = D - A."""
    a = np.asarray(adjacency, dtype=float)
    return np.diag(a.sum(axis=1)) - a
