"""Behaviour-control layer of hierarchical-voronoi-kshortest.txt: safe corridors and K paths.

Threats are circles (mission cylinders). A Voronoi diagram of the threat centres (plus a ring
of boundary points so corridors also run around the outside of the field) gives edges that are
as far as possible from neighbouring threats. Start and target are linked to their nearest
visible vertices; edges through a threat get an infinite weight (they are removed); the others
weigh W_ij = k*L_ij + (1-k)*W_Tij. networkx's ``shortest_simple_paths`` (Yen's algorithm) gives
the K cheapest loop-free paths.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Literal

import networkx as nx
import numpy as np
from scipy.spatial import Voronoi

from .base import GuidanceError, Obstacles

ThreatCost = Literal["proximity", "printed"]


@dataclass(frozen=True)
class Threats:
    """Threat circles in the horizontal plane (north, east), metres; weight 0..inf."""

    centers: np.ndarray  # (M, 2)
    radii: np.ndarray  # (M,)
    weights: np.ndarray  # (M,)

    @classmethod
    def from_obstacles(cls, obs: Obstacles) -> Threats:
        """Cylinders (and spheres, by their horizontal circle) become threats."""
        c = [np.asarray(obs.cyl_centers, dtype=float).reshape(-1, 2)]
        r = [np.asarray(obs.cyl_radii, dtype=float)]
        w0 = np.asarray(obs.cyl_threat, dtype=float)
        w = [w0 if len(w0) == len(r[0]) else np.ones(len(r[0]))]
        if len(obs.sphere_radii):
            c.append(np.asarray(obs.sphere_centers, dtype=float)[:, :2])
            r.append(np.asarray(obs.sphere_radii, dtype=float))
            w.append(np.ones(len(obs.sphere_radii)))
        return cls(np.concatenate(c), np.concatenate(r), np.concatenate(w))

    @classmethod
    def circles(cls, circles) -> Threats:
        """From rows of (north, east, radius[, weight])."""
        a = np.asarray(circles, dtype=float).reshape(
            -1, np.shape(circles)[-1] if len(circles) else 3
        )
        w = a[:, 3] if a.shape[1] > 3 else np.ones(len(a))
        return cls(a[:, :2].copy(), a[:, 2].copy(), w.copy())

    def __len__(self) -> int:
        return len(self.radii)

    def point_clearance(self, pts: np.ndarray) -> np.ndarray:
        """(P, M) distance from each point to each threat's edge (negative inside)."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        d = np.linalg.norm(pts[:, None, :] - self.centers[None, :, :], axis=2)
        return d - self.radii[None, :]

    def segment_clearance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(E, M) minimum distance from each segment a->b to each threat's edge."""
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        ab = b - a
        ac = self.centers[None, :, :] - a[:, None, :]
        den = np.maximum((ab * ab).sum(1), 1e-12)[:, None]
        t = np.clip(np.einsum("emk,ek->em", ac, ab) / den, 0.0, 1.0)
        closest = a[:, None, :] + t[..., None] * ab[:, None, :]
        d = np.linalg.norm(closest - self.centers[None, :, :], axis=2)
        return d - self.radii[None, :]


def threat_cost(
    length: np.ndarray, clearance: np.ndarray, weights: np.ndarray, form: ThreatCost
) -> np.ndarray:
    """W_T per edge from its length (E,) and clearances to each threat (E, M).

    printed: L*exp(min(d_i, d_j, d_ij)/L) - 1 (grows with clearance: it rewards hugging
    threats, the opposite of the prose). proximity (default): L*max_m w_m*exp(-d_m/L), which
    is L*w at a threat's edge and decays with clearance measured in edge lengths.
    """
    length = np.asarray(length, dtype=float)
    safe_l = np.maximum(length, 1e-9)
    if clearance.shape[1] == 0:
        return np.zeros_like(length) if form == "proximity" else length - 1.0
    if form == "printed":
        m = np.min(clearance, axis=1)
        return length * np.exp(np.minimum(m / safe_l, 50.0)) - 1.0
    expo = np.exp(-np.maximum(clearance, 0.0) / safe_l[:, None]) * weights[None, :]
    return length * np.max(expo, axis=1)


@dataclass
class CorridorGraph:
    """The Voronoi corridor graph before start/target are linked in."""

    graph: nx.Graph
    vertices: np.ndarray  # (V, 2) Voronoi vertices kept (node id = row)
    threats: Threats
    bounds: tuple[float, float, float, float]  # n_min, n_max, e_min, e_max
    seeds: np.ndarray | None = None  # (S, 2) Voronoi seeds (threat centres + boundary rings)
    cells: list[list[int]] | None = None  # per seed: kept vertex ids of its Voronoi cell

    def cell_vertices(self, p: np.ndarray) -> list[int]:
        """Kept vertices of the Voronoi cell that contains ``p`` (its nearest seed's cell)."""
        if self.seeds is None or self.cells is None or len(self.seeds) == 0:
            return []
        k = int(np.argmin(np.linalg.norm(self.seeds - np.asarray(p)[:2], axis=1)))
        return self.cells[k]


@dataclass(frozen=True)
class CandidatePath:
    """One of the K loop-free paths: graph nodes, polyline (north, east), length, cost."""

    nodes: tuple
    points: np.ndarray  # (P, 2)
    length: float
    cost: float


def _edge_weights(
    a: np.ndarray, b: np.ndarray, threats: Threats, k: float, form: ThreatCost, clearance: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lengths, weights and a 'passes through a threat' mask for segments a->b."""
    length = np.linalg.norm(b - a, axis=1)
    if len(threats):
        seg = threats.segment_clearance(a, b)
        blocked = np.any(seg < clearance, axis=1)
        d_end = np.minimum(threats.point_clearance(a), threats.point_clearance(b))
        clr = np.minimum(seg, d_end)
    else:
        blocked = np.zeros(len(a), dtype=bool)
        clr = np.zeros((len(a), 0))
    w_t = threat_cost(length, clr, threats.weights, form)
    return length, k * length + (1.0 - k) * w_t, blocked


def build_corridor_graph(
    threats: Threats,
    points: np.ndarray,
    *,
    k: float = 0.5,
    form: ThreatCost = "proximity",
    clearance: float = 0.0,
    margin: float | None = None,
    boundary_per_side: int = 8,
) -> CorridorGraph:
    """Voronoi corridors over threat centres plus a boundary ring enclosing ``points``."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    allp = np.vstack(
        [pts, threats.centers + threats.radii[:, None], threats.centers - threats.radii[:, None]]
    )
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    extent = float(np.max(hi - lo)) or 1.0
    pad = 0.2 * extent if margin is None else margin
    lo, hi = lo - pad, hi + pad
    s = np.linspace(0.0, 1.0, boundary_per_side + 1)[:-1]
    ring = np.vstack(
        [
            np.column_stack([lo[0] + s * (hi[0] - lo[0]), np.full_like(s, lo[1])]),
            np.column_stack([np.full_like(s, hi[0]), lo[1] + s * (hi[1] - lo[1])]),
            np.column_stack([hi[0] - s * (hi[0] - lo[0]), np.full_like(s, hi[1])]),
            np.column_stack([np.full_like(s, lo[0]), hi[1] - s * (hi[1] - lo[1])]),
        ]
    )
    # a second ring further out closes the cells of the first, so the corridors between the
    # first ring and the threats are finite edges
    far = (ring - (lo + hi) / 2) * 1.6 + (lo + hi) / 2
    seeds = np.vstack([threats.centers, ring, far]) if len(threats) else np.vstack([ring, far])
    try:
        vor = Voronoi(seeds)
    except Exception as exc:  # scipy raises QhullError (degenerate seeds)
        raise GuidanceError(f"hvk: Voronoi diagram failed: {exc}") from None
    verts = vor.vertices
    inside = np.all((verts >= lo - 1e-6) & (verts <= hi + 1e-6), axis=1)
    if len(threats):
        inside &= np.all(threats.point_clearance(verts) >= clearance, axis=1)
    keep = np.flatnonzero(inside)
    remap = {int(v): n for n, v in enumerate(keep)}
    edges = set()
    for rv in vor.ridge_vertices:
        if -1 in rv:
            continue
        a, b = int(rv[0]), int(rv[1])
        if a in remap and b in remap and a != b:
            edges.add((min(remap[a], remap[b]), max(remap[a], remap[b])))
    vertices = verts[keep]
    cells = [
        [remap[v] for v in vor.regions[vor.point_region[i]] if v in remap]
        for i in range(len(seeds))
    ]
    g = nx.Graph()
    g.add_nodes_from(range(len(vertices)))
    if edges:
        e = np.array(sorted(edges))
        length, weight, blocked = _edge_weights(
            vertices[e[:, 0]], vertices[e[:, 1]], threats, k, form, clearance
        )
        for (a, b), ln, w, bad in zip(e, length, weight, blocked, strict=True):
            if not bad:
                g.add_edge(int(a), int(b), weight=float(w), length=float(ln))
    return CorridorGraph(g, vertices, threats, (lo[0], hi[0], lo[1], hi[1]), seeds, cells)


def link_endpoint(
    cg: CorridorGraph,
    g: nx.Graph,
    node,
    point: np.ndarray,
    *,
    count: int,
    k: float,
    form: ThreatCost,
    clearance: float,
    what: str,
) -> None:
    """Add ``node`` at ``point``; link it to the visible vertices of its own Voronoi cell
    (which surround it, so no path has to double back) plus its ``count`` nearest ones."""
    p = np.asarray(point, dtype=float)[:2]
    if len(cg.threats):
        inside = np.flatnonzero(cg.threats.point_clearance(p)[0] < clearance)
        if len(inside):
            m = int(inside[0])
            raise GuidanceError(
                f"hvk: {what} ({p[0]:.0f}, {p[1]:.0f}) is inside threat {m} "
                f"(centre {cg.threats.centers[m].round(0).tolist()}, radius {cg.threats.radii[m]:.0f} m)"
            )
    g.add_node(node)
    if len(cg.vertices) == 0:
        return
    order = np.argsort(np.linalg.norm(cg.vertices - p, axis=1))
    own = set(cg.cell_vertices(p))
    a = np.repeat(p[None, :], len(order), axis=0)
    length, weight, blocked = _edge_weights(a, cg.vertices[order], cg.threats, k, form, clearance)
    linked = 0
    for v, ln, w, bad in zip(order, length, weight, blocked, strict=True):
        if bad or cg.graph.degree(int(v)) == 0:
            continue
        if linked < count or int(v) in own:
            g.add_edge(node, int(v), weight=float(w), length=float(ln))
            linked += 1


def k_shortest_paths(
    cg: CorridorGraph,
    start: np.ndarray,
    target: np.ndarray,
    n_paths: int,
    *,
    k: float = 0.5,
    form: ThreatCost = "proximity",
    clearance: float = 0.0,
    link_count: int = 3,
    label: str = "",
) -> list[CandidatePath]:
    """Up to ``n_paths`` loop-free start->target paths, cheapest first."""
    if n_paths < 1:
        raise GuidanceError(f"hvk: k_paths (K) must be >= 1, got {n_paths}")
    if cg.graph.number_of_edges() == 0:
        raise GuidanceError("hvk: the corridor graph is empty (no threat-free Voronoi edge)")
    g = cg.graph.copy()
    s_node, t_node = "start", "target"
    for node, point, what in ((s_node, start, "start"), (t_node, target, "target")):
        link_endpoint(
            cg, g, node, point, k=k, form=form, clearance=clearance, count=link_count,
            what=f"{what}{label}",
        )  # fmt: skip
    direct = _edge_weights(
        np.asarray(start, dtype=float)[None, :2],
        np.asarray(target, dtype=float)[None, :2],
        cg.threats,
        k,
        form,
        clearance,
    )
    if not direct[2][0]:
        g.add_edge(s_node, t_node, weight=float(direct[1][0]), length=float(direct[0][0]))
    try:
        gen = nx.shortest_simple_paths(g, s_node, t_node, weight="weight")
        paths = list(itertools.islice(gen, n_paths))
    except nx.NetworkXNoPath:
        raise GuidanceError(
            f"hvk: target{label} is unreachable from start{label} through the threat field"
        ) from None
    pos: dict[int | str, np.ndarray] = {n: cg.vertices[n] for n in range(len(cg.vertices))}
    pos[s_node] = np.asarray(start, dtype=float)[:2]
    pos[t_node] = np.asarray(target, dtype=float)[:2]
    out = []
    for nodes in paths:
        pts = np.array([pos[n] for n in nodes])
        length = sum(g.edges[a, b]["length"] for a, b in itertools.pairwise(nodes))
        cost = sum(g.edges[a, b]["weight"] for a, b in itertools.pairwise(nodes))
        out.append(CandidatePath(tuple(nodes), pts, float(length), float(cost)))
    return out


def path_is_loop_free(path: CandidatePath) -> bool:
    return len(set(path.nodes)) == len(path.nodes)


def polyline_length(points: np.ndarray) -> float:
    p = np.asarray(points, dtype=float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def min_turn_radius(v_min: float, n_max: float, g: float = 9.80665) -> float:
    """R_min = V_min^2 / (g*sqrt(n_max^2 - 1))."""
    if n_max <= 1.0:
        raise GuidanceError(f"hvk: n_max (maximum normal load factor) must be > 1, got {n_max}")
    return v_min**2 / (g * math.sqrt(n_max**2 - 1.0))
