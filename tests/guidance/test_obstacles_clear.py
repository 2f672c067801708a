"""Obstacles.clear_of (the lane check of formation morphing) equals the exact distance test."""

from __future__ import annotations

import numpy as np
import pytest

from companion.guidance import Obstacles


def _polygon(rng: np.random.Generator, centre: np.ndarray, size: float) -> np.ndarray:
    """A star-shaped (often concave) polygon around ``centre``."""
    k = int(rng.integers(3, 9))
    ang = np.sort(rng.uniform(0.0, 2 * np.pi, k))
    rad = size * rng.uniform(0.3, 1.0, k)
    return centre + np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])


def _obstacles(rng: np.random.Generator, kinds: str) -> Obstacles:
    kw: dict = {}
    if "s" in kinds:
        m = 3
        kw |= {
            "sphere_centers": rng.uniform(-800, 800, (m, 3)),
            "sphere_radii": rng.uniform(20, 200, m),
        }
        kw["sphere_vel"] = np.zeros((m, 3))
    if "c" in kinds:
        m = 3
        kw |= {"cyl_centers": rng.uniform(-800, 800, (m, 2)), "cyl_radii": rng.uniform(20, 200, m)}
        kw["cyl_top_down"] = np.where(rng.random(m) < 0.5, -np.inf, rng.uniform(-150, -20, m))
    if "p" in kinds:
        polys = [_polygon(rng, rng.uniform(-800, 800, 2), rng.uniform(50, 400)) for _ in range(3)]
        kw |= {"prisms": polys, "prism_top_down": [float(x) for x in rng.uniform(-150, -20, 3)]}
        kw["prism_top_down"][0] = -np.inf
    return Obstacles(**kw)


@pytest.mark.parametrize("kinds", ["s", "c", "p", "scp", ""])
@pytest.mark.parametrize("seed", range(8))
def test_clear_of_equals_the_nearest_distance_test(kinds, seed):
    rng = np.random.default_rng(seed)
    obs = _obstacles(rng, kinds)
    pts = rng.uniform(-1200, 1200, (4000, 3))
    pts[:, 2] = rng.uniform(-250, 0, len(pts))
    dist = obs.nearest(pts)[0]
    for clearance in (0.0, 60.0, 120.0, 400.0):
        want = dist.min(axis=1) >= clearance if dist.shape[1] else np.ones(len(pts), bool)
        got = obs.clear_of(pts, clearance)
        assert np.array_equal(got, want)
        if kinds and clearance == 400.0:
            assert 0 < want.sum() < len(pts)  # both outcomes occur


def test_points_at_the_clearance_from_a_box_corner_are_decided_exactly():
    square = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]])
    obs = Obstacles(prisms=[square], prism_top_down=[-np.inf])
    c = 120.0 / np.sqrt(2.0)
    pts = np.array([[100 + c, 100 + c, -10.0], [-c, -c, -10.0], [50.0, 220.0, -10.0]])
    dist = obs.nearest(pts)[0][:, 0]
    assert np.array_equal(obs.clear_of(pts, 120.0), dist >= 120.0)
