"""NED <-> geodetic round trips and the manual clock's ordering."""

from __future__ import annotations

import asyncio

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.clock import ManualClock
from companion.geodesy import DEFAULT_HOME, GeoOrigin


@settings(max_examples=60, deadline=None)
@given(st.floats(-5000, 5000), st.floats(-5000, 5000), st.floats(-500, 100))
def test_ned_geodetic_round_trip(n, e, d):
    p = np.array([n, e, d])
    back = DEFAULT_HOME.to_ned(*DEFAULT_HOME.to_geodetic(p))
    assert np.allclose(back, p, atol=1e-6)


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
