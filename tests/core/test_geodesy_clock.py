"""NED <-> geodetic round trips and the manual clock's ordering."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from companion.clock import ManualClock
from companion.core.geodesy import DEFAULT_HOME, GeoOrigin


@settings(max_examples=60, deadline=None)
@given(st.floats(-5000, 5000), st.floats(-5000, 5000), st.floats(-500, 100))
@example(0.0, 4.04e-6, 0.0)  # drawn once: a 1e-12 rad snap in to_geodetic moved it to 0
@example(-3e-9, 2e-9, 0.0)
@example(0.0, 0.0, 0.0)
def test_ned_geodetic_round_trip(n, e, d):
    """Within 5 km of home the round trip is exact to 1 µm, micrometres from home too."""
    p = np.array([n, e, d])
    back = DEFAULT_HOME.to_ned(*DEFAULT_HOME.to_geodetic(p))
    assert np.allclose(back, p, rtol=0.0, atol=1e-6)


def test_points_micrometres_from_home_keep_their_offset():
    lat, lon, _ = DEFAULT_HOME.to_geodetic(np.array([0.0, 4.04e-6, 0.0]))
    assert lon > DEFAULT_HOME.lon_deg and lat == pytest.approx(DEFAULT_HOME.lat_deg, abs=1e-15)


def test_one_degree_of_latitude_is_about_111_km():
    o = GeoOrigin(0.0, 0.0, 0.0)
    ned = o.to_ned(1.0, 0.0, 0.0)
    assert abs(ned[0] - 111_195) < 50 and abs(ned[1]) < 1e-6


def test_int7_round_trip_is_centimetric():
    p = np.array([1234.5, -987.6, -55.0])
    back = DEFAULT_HOME.from_int7(*DEFAULT_HOME.to_int7(p))
    assert np.allclose(back, p, atol=0.02)


async def test_manual_clock_wakes_in_deadline_order():
    clock = ManualClock()
    order: list[tuple[str, float]] = []

    async def sleeper(name: str, dt: float) -> None:
        await clock.sleep(dt)
        order.append((name, clock.now()))

    tasks = [asyncio.create_task(sleeper(n, d)) for n, d in (("b", 2.0), ("a", 1.0), ("c", 3.0))]
    await asyncio.sleep(0)
    await clock.advance(2.5)
    assert order == [("a", 1.0), ("b", 2.0)]
    await clock.advance(1.0)
    assert order[-1] == ("c", 3.0)
    await asyncio.gather(*tasks)
