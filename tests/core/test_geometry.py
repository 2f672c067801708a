"""companion.core.geometry: the one polygon implementation (fences, obstacles, the mock)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.core.geometry import Polygon, distance_to_prism, wrap_pi

SQUARE = np.array([[0.0, 0.0], [0.0, 10.0], [10.0, 10.0], [10.0, 0.0]])
# A concave "U": a notch from north (x=10) down to x=4 between y=3..7.
U_SHAPE = np.array(
    [[0, 0], [0, 10], [10, 10], [10, 7], [4, 7], [4, 3], [10, 3], [10, 0]], dtype=float
)


def test_contains_convex_and_concave():
    pts = np.array([[5, 5, -3], [11, 5, 0], [-1, -1, 0], [9.9, 0.1, 0]])
    assert Polygon.of(SQUARE).contains(pts).tolist() == [True, False, False, True]
    u = np.array([[2, 5], [7, 5], [7, 1.5], [7, 8.5], [11, 5]])
    assert Polygon.of(U_SHAPE).contains(u).tolist() == [True, False, True, True, False]
    assert Polygon.of(SQUARE).contains_point(5.0, 5.0) is True
    assert Polygon.of(U_SHAPE).contains_point(7.0, 5.0) is False


def test_signed_distance_and_outward_direction():
    pts = np.array([[5, 5], [5, 12], [13, 14], [1, 5]])
    d, away = Polygon.of(SQUARE).signed_distance(pts)
    np.testing.assert_allclose(d, [-5.0, 2.0, 5.0, -1.0])
    # outward: from inside (1, 5) the nearest wall is north=0, out of the polygon is -north
    np.testing.assert_allclose(away[3], [-1.0, 0.0])
    np.testing.assert_allclose(away[1], [0.0, 1.0])
    # inside the U's notch the nearest boundary is the notch wall, and the point is outside
    d, _ = Polygon.of(U_SHAPE).signed_distance(np.array([[7.0, 5.0]]))
    assert d[0] == pytest.approx(2.0)


def test_edges_agree_with_signed_distance():
    poly = Polygon.of(U_SHAPE)
    for xy in ([2.0, 5.0], [7.0, 5.0], [12.0, -3.0]):
        to_wall, dist, inside = poly.edges(np.array(xy))
        d, _ = poly.signed_distance(np.array([xy]))
        assert dist.min() == pytest.approx(abs(d[0]))
        assert inside == (d[0] < 0)
        k = int(np.argmin(dist))
        np.testing.assert_allclose(np.hypot(*to_wall[k]), dist[k])


def test_prism_cap_counts_above_the_top():
    poly = Polygon.of(SQUARE)
    pos = np.array([[5.0, 5.0, -30.0], [5.0, 5.0, -5.0]])  # 30 m up over a 20 m prism; 5 m up
    d, away = distance_to_prism(pos, poly, -20.0)
    assert d[0] == pytest.approx(10.0)
    np.testing.assert_allclose(away[0], [0.0, 0.0, -1.0])
    assert d[1] == pytest.approx(-5.0)


def test_bad_polygons_and_points_are_refused():
    with pytest.raises(ValueError, match=">= 3 vertices"):
        Polygon.of([[0, 0], [1, 1]])
    with pytest.raises(ValueError, match="finite"):
        Polygon.of([[0, 0], [1, np.nan], [2, 0]])
    with pytest.raises(ValueError, match="at least 2"):
        Polygon.of(SQUARE).contains(np.array([[1.0]]))


def test_wrap_pi():
    assert wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    np.testing.assert_allclose(wrap_pi(np.array([0.0, 2 * math.pi, -math.pi])), [0, 0, -math.pi])


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50)), min_size=1, max_size=20),
    st.floats(1.0, 40.0),
    st.integers(3, 12),
)
def test_regular_polygon_matches_analytic_inradius_test(points, radius, n):
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    poly = Polygon.of(np.stack([radius * np.cos(ang), radius * np.sin(ang)], axis=1))
    p = np.array(points)
    r = np.hypot(p[:, 0], p[:, 1])
    inr = radius * np.cos(np.pi / n)
    inside = poly.contains(p)
    # inside the inscribed circle => inside; outside the circumscribed circle => outside
    assert np.all(inside[r < inr - 1e-6])
    assert not np.any(inside[r > radius + 1e-6])
    d, _ = poly.signed_distance(p)
    assert np.all((d < 0) == inside)
    assert np.all([poly.contains_point(x, y) for x, y in p] == inside)
    assert np.all(np.abs(d) <= np.abs(r - radius) + radius)  # bounded by distance to vertices


def test_wrap_pi_keeps_a_python_float_a_float_with_the_same_value():
    for a in (-7.5, -math.pi, 0.0, 3.2, 1e3):
        fast = wrap_pi(a)
        assert isinstance(fast, float)
        assert fast == float(wrap_pi(np.array([a]))[0])
