"""FenceChecker built from PX4 fence items (polygon geometry: tests/core/test_geometry.py)."""

from __future__ import annotations

import numpy as np
import pytest

from companion.core.geodesy import GeoOrigin
from companion.core.mission_item import MissionItem
from sitl_mock import geofence as gf
from sitl_mock.geofence import FenceChecker, FenceError

HOME = GeoOrigin(47.397742, 8.545594, 488.0)
SQUARE = np.array([[0.0, 0.0], [0.0, 10.0], [10.0, 10.0], [10.0, 0.0]])
# A concave "U": a notch from north (x=10) down to x=4 between y=3..7.
U_SHAPE = np.array(
    [[0, 0], [0, 10], [10, 10], [10, 7], [4, 7], [4, 3], [10, 3], [10, 0]], dtype=float
)


def items_for_polygon(ne: np.ndarray, command: int, start_seq: int = 0) -> list[MissionItem]:
    out = []
    for i, (n, e) in enumerate(ne):
        lat, lon, _ = HOME.to_int7([n, e, 0.0])
        out.append(
            MissionItem(
                start_seq + i, 5, command, param1=float(len(ne)), x=lat, y=lon, mission_type=1
            )
        )
    return out


def circle_item(seq: int, n: float, e: float, r: float, command: int) -> MissionItem:
    lat, lon, _ = HOME.to_int7([n, e, 0.0])
    return MissionItem(seq, 5, command, param1=r, x=lat, y=lon, mission_type=1)


# ------------------------------------------------------------- FenceChecker


def test_inclusion_polygon_breach_and_reason():
    fc = FenceChecker.from_items(items_for_polygon(SQUARE * 10, 5001), HOME)
    assert not fc.breached([50.0, 50.0, -10.0])
    assert fc.breached([150.0, 50.0, -10.0])
    assert "outside every inclusion zone" in fc.reason([150.0, 50.0, -10.0])
    assert fc.reason([50.0, 50.0, -10.0]) == ""


def test_several_inclusion_zones_union_and_exclusion_inside():
    items = items_for_polygon(SQUARE * 10, 5001)
    items.append(circle_item(4, 300.0, 0.0, 50.0, 5003))
    items.append(circle_item(5, 50.0, 50.0, 10.0, 5004))
    items += items_for_polygon(SQUARE + 80.0, 5002, start_seq=6)
    fc = FenceChecker.from_items(items, HOME)
    assert len(fc.zones) == 4
    assert not fc.breached([300.0, 20.0, -5.0])  # inside the inclusion circle only
    assert fc.breached([200.0, 0.0, -5.0])  # in neither inclusion zone
    assert "exclusion circle" in fc.reason([52.0, 50.0, -5.0])
    assert "exclusion polygon (items 6-9)" in fc.reason([85.0, 85.0, -5.0])
    pts = np.array([[300, 20, -5], [200, 0, -5], [52, 50, -5], [85, 85, -5], [20, 20, -5]])
    assert fc.breached_many(pts).tolist() == [False, True, True, True, False]


def test_exclusion_only_fence_allows_everything_else():
    fc = FenceChecker.from_items([circle_item(0, 0.0, 0.0, 20.0, 5004)], HOME)
    assert fc.breached([5.0, 5.0, -2.0])
    assert not fc.breached([500.0, 5.0, -2.0])


def test_max_horizontal_and_vertical_distance():
    fc = FenceChecker.from_items([], HOME, max_hor_dist=100.0, max_ver_dist=50.0)
    assert fc.enabled
    assert not fc.breached([60.0, 60.0, -49.0])
    assert "GF_MAX_HOR_DIST" in fc.reason([80.0, 80.0, -10.0])
    assert "GF_MAX_VER_DIST" in fc.reason([0.0, 0.0, -51.0])
    assert not FenceChecker.from_items([], HOME).enabled
    assert not FenceChecker.from_items([], HOME).breached([1e6, 0.0, -1e4])


def test_concave_fence_from_items_matches_helper():
    fc = FenceChecker.from_items(items_for_polygon(U_SHAPE * 10, 5001), HOME)
    assert fc.breached([70.0, 50.0, -10.0])  # in the notch
    assert not fc.breached([70.0, 15.0, -10.0])


def test_return_point_is_kept_not_a_zone():
    lat, lon, _ = HOME.to_int7([10.0, 20.0, 0.0])
    ret = MissionItem(0, 6, 5000, x=lat, y=lon, z=488.0 + 30.0, mission_type=1)
    fc = FenceChecker.from_items([ret] + items_for_polygon(SQUARE * 10, 5001, 1), HOME)
    assert len(fc.zones) == 1
    np.testing.assert_allclose(fc.return_point_ned, [10.0, 20.0, -30.0], atol=0.05)


@pytest.mark.parametrize(
    ("items", "ack", "seq"),
    [
        (items_for_polygon(SQUARE[:2], 5001), gf.FENCE_VERTEX_COUNT_ACK, 0),
        (items_for_polygon(SQUARE, 5001)[:3], gf.ACK_INVALID_PARAM1, 0),  # cut short
        (
            items_for_polygon(SQUARE, 5001)[:2] + items_for_polygon(SQUARE, 5002)[2:],
            gf.ACK_INVALID_PARAM1,
            2,
        ),
        ([circle_item(0, 0, 0, -5.0, 5003)], gf.ACK_INVALID_PARAM1, 0),
        ([circle_item(0, 0, 0, float("nan"), 5003)], gf.ACK_INVALID_PARAM1, 0),
        ([MissionItem(0, 1, 5003, param1=5.0, mission_type=1)], gf.ACK_UNSUPPORTED_FRAME, 0),
        ([MissionItem(0, 6, 16, mission_type=1)], gf.ACK_UNSUPPORTED, 0),
    ],
)
def test_malformed_fence_lists_raise_with_px4_ack(items, ack, seq):
    with pytest.raises(FenceError) as exc:
        FenceChecker.from_items(items, HOME)
    assert exc.value.ack == ack and exc.value.seq == seq
    assert f"fence item {seq}" in str(exc.value)


def test_reason_rejects_non_finite_position():
    fc = FenceChecker.from_items(items_for_polygon(SQUARE * 10, 5001), HOME)
    with pytest.raises(ValueError, match="finite"):
        fc.reason([np.nan, 0.0, 0.0])


def test_scalar_breached_agrees_with_vectorised_and_reason():
    items = items_for_polygon(U_SHAPE * 10, 5001)
    items.append(circle_item(8, 150.0, 50.0, 40.0, 5003))
    items.append(circle_item(9, 20.0, 50.0, 8.0, 5004))
    items += items_for_polygon(SQUARE + 40.0, 5002, start_seq=10)
    fc = FenceChecker.from_items(items, HOME, max_hor_dist=170.0, max_ver_dist=60.0)
    rng = np.random.default_rng(7)
    pts = np.column_stack(
        [rng.uniform(-30, 200, 3000), rng.uniform(-30, 130, 3000), rng.uniform(-80, 0, 3000)]
    )
    many = fc.breached_many(pts)
    single = np.array([fc.breached(p) for p in pts])
    reasons = np.array([fc.reason(p) != "" for p in pts])
    assert np.array_equal(many, single) and np.array_equal(single, reasons)
    assert 0.2 < single.mean() < 0.9  # the sample really exercises both outcomes
