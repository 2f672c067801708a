"""The simulator's command limiter: NaN never reaches the dynamics, caps hold per row."""

import math

import numpy as np

from companion.safety.limiter import CommandLimiter


def test_non_finite_components_become_zero_in_every_row():
    lim = CommandLimiter(max_speed_xy=12.0, max_speed_up=3.0, max_speed_down=1.5)
    cmd = np.array([[1.0, math.nan, 0.5], [2.0, 0.0, 0.0], [math.inf, 1.0, -math.inf]])
    out, clipped = lim.apply(np.zeros((3, 3)), cmd)
    assert np.isfinite(out).all()
    np.testing.assert_array_equal(out[0], [1.0, 0.0, 0.5])
    np.testing.assert_array_equal(out[1], [2.0, 0.0, 0.0])
    np.testing.assert_array_equal(out[2], [0.0, 1.0, 0.0])
    assert not clipped.any()  # no fence: nothing was fence-clipped


def test_speed_caps_apply_only_to_the_rows_over_them():
    lim = CommandLimiter(max_speed_xy=5.0, max_speed_up=2.0, max_speed_down=1.0)
    cmd = np.array([[6.0, 8.0, 0.0], [1.0, 1.0, -4.0], [1.0, 0.0, 3.0]])
    out, _ = lim.apply(np.zeros((3, 3)), cmd)
    np.testing.assert_allclose(out[0], [3.0, 4.0, 0.0])  # 10 m/s scaled to 5
    np.testing.assert_array_equal(out[1], [1.0, 1.0, -2.0])  # climb capped (NED: up < 0)
    np.testing.assert_array_equal(out[2], [1.0, 0.0, 1.0])  # descent capped
