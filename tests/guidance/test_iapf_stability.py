"""The small-gain stability check against simulated convergence of the protocol."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from companion.guidance import GuidanceError
from companion.guidance.formation import laplacian, topology
from companion.guidance.iapf_stability import (
    check_stability,
    closed_loop_matrix,
    sal_gain_bounds,
    simulate_errors,
)

RING4 = laplacian(topology("ring", 4))
EX0 = np.array([0.3, -0.2, 0.1, 0.25])
EV0 = np.array([0.0, 0.1, 0.0, -0.1])


def _converges(trace: np.ndarray) -> bool:
    return bool(np.isfinite(trace[-1]) and trace[-1] < 0.1 * trace[0])


def test_closed_loop_matrix_layout() -> None:
    h = np.array([[2.0, -1.0], [-1.0, 2.0]])
    m = closed_loop_matrix(h, 3.0, 4.0, 0.5, np.ones(2))
    np.testing.assert_allclose(m[:2, :2], 0.0)
    np.testing.assert_allclose(m[:2, 2:], np.eye(2))
    np.testing.assert_allclose(m[2:, :2], -3.0 * np.eye(2) - h)
    np.testing.assert_allclose(m[2:, 2:], -4.0 * np.eye(2) - 0.5 * h)


def test_sal_gain_bounds_by_hand() -> None:
    # fal with p=10, a=0.1, b=0.01: gain p*b^((a-1)/2) inside, p*|x|^(a-1) outside
    lo, hi = sal_gain_bounds(10.0, 0.1, 0.01, 2.0)
    assert hi == pytest.approx(10 * 0.01 ** (-0.45), rel=1e-6)
    assert lo == pytest.approx(10 * 2.0 ** (-0.9), rel=1e-6)
    lo1, hi1 = sal_gain_bounds(10.0, 1.0, 0.01, 5.0)  # a = 1: linear, constant gain
    assert lo1 == pytest.approx(10.0) and hi1 == pytest.approx(10.0)


def test_linear_gains_ring_is_stable_and_converges() -> None:
    r = check_stability(RING4, a=1.0)
    assert r.stable and r.verdict == "stable"
    assert r.margin > 0 and r.small_gain_product < 1
    assert "Hurwitz" in r.reason
    assert _converges(simulate_errors(RING4, EX0, EV0, a=1.0, duration=12.0))


def test_narrow_variable_gain_is_stable_and_converges() -> None:
    r = check_stability(RING4, a=0.9, x_max=0.5, v_max=0.5)
    assert r.verdict == "stable", r.reason
    assert 0 < r.small_gain_product < 1
    assert _converges(simulate_errors(RING4, EX0, EV0, a=0.9, duration=12.0))


def test_table2_gains_are_inconclusive_but_converge() -> None:
    """Table 2's sal (a = 0.1) varies its gain 8x: the small-gain test cannot certify it,
    though the protocol converges; the checker says so rather than claiming either way."""
    r = check_stability(RING4)
    assert r.verdict == "inconclusive" and not r.stable
    assert r.margin > 0 and r.small_gain_product >= 1
    assert "small-gain" in r.reason
    assert r.printed_product > r.small_gain_product  # the printed matrix-norm form
    assert _converges(simulate_errors(RING4, EX0, EV0, duration=12.0))


def test_negative_velocity_gain_is_unstable_and_diverges() -> None:
    r = check_stability(RING4, a=1.0, gamma=-1.0)
    assert r.verdict == "unstable" and not r.stable
    assert r.worst_eigenvalue.real > 0
    assert "not Hurwitz" in r.reason
    trace = simulate_errors(RING4, EX0, EV0, a=1.0, gamma=-1.0, duration=5.0)
    assert not _converges(trace) and trace[-1] > 10 * trace[0]


def test_antagonistic_graph_is_unstable_and_diverges() -> None:
    lap = laplacian(topology("ring", 4, weight=-8.0))  # negative weights: repelling links
    r = check_stability(lap, a=1.0, alpha=1.0)
    assert r.verdict == "unstable"
    trace = simulate_errors(lap, EX0, EV0, a=1.0, alpha=1.0, duration=5.0)
    assert trace[-1] > 10 * trace[0]


@given(
    st.integers(2, 4),
    st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6),
    st.floats(0.2, 5.0),
    st.floats(-1.0, 3.0),
)
@settings(max_examples=25, deadline=None, derandomize=True)
def test_verdict_agrees_with_simulation_for_linear_gains(n, weights, alpha, gamma) -> None:
    """With a = 1 sal is linear (no gain range): stable <=> the simulated errors decay."""
    a = np.zeros((n, n))
    k = 0
    for i in range(n):
        for j in range(i + 1, n):
            a[i, j] = a[j, i] = weights[k]
            k += 1
    lap = laplacian(a)
    r = check_stability(lap, alpha=alpha, gamma=gamma, a=1.0)
    if abs(r.margin) < 0.05:
        return  # too close to marginal to decide in a finite horizon
    # the protocol's error dynamics written out here (linear for a = 1), integrated exactly
    h = lap + np.eye(n)  # every follower also hears the leader (a_i0 = 1)
    dyn = np.block(
        [
            [np.zeros((n, n)), np.eye(n)],
            [-alpha * np.eye(n) - h, -alpha * gamma * np.eye(n) - gamma * h],
        ]
    )
    y0 = np.concatenate([EX0[:n], EV0[:n]])
    with np.errstate(all="ignore"):
        y = expm(dyn * 60.0) @ y0
    grown = not np.all(np.isfinite(y)) or np.linalg.norm(y) > np.linalg.norm(y0)
    if r.stable:
        assert not grown
    else:
        assert r.verdict == "unstable"
        assert grown
    if not r.stable:
        return
    # and the (general, nonlinear) simulator agrees with the exact solution here
    trace = simulate_errors(lap, EX0[:n], EV0[:n], alpha=alpha, gamma=gamma, a=1.0, duration=1.0)
    exact = np.linalg.norm(expm(dyn * 1.0) @ y0)
    assert trace[-1] == pytest.approx(exact, rel=0.05, abs=1e-3)


@pytest.mark.parametrize(
    "kwargs, culprit",
    [
        ({"laplacian": np.zeros((2, 3))}, "square"),
        ({"laplacian": np.full((2, 2), np.nan)}, "non-finite"),
        ({"laplacian": RING4, "c": -1.0}, "c "),
        ({"laplacian": RING4, "x_max": 0.0}, "error bound"),
        ({"laplacian": RING4, "b": 0.0}, "b="),
    ],
)
def test_bad_inputs_are_named(kwargs: dict, culprit: str) -> None:
    with pytest.raises(GuidanceError, match=culprit):
        check_stability(**kwargs)


def test_nonlinear_sal_with_unstable_low_gains_but_stable_linearisation_is_inconclusive() -> None:
    """A repelling ring: M0 (sal's lowest gains) has Re(eig) > 0, yet sal's higher gains near
    zero make the equilibrium attractive; the checker must not claim instability."""
    lap = -3.0 * laplacian(topology("ring", 4))
    r = check_stability(lap, leader_weights=0.0)
    assert r.margin < 0  # M0 itself is not Hurwitz
    assert r.verdict == "inconclusive" and not r.stable
    assert "linearisation" in r.reason
    rng = np.random.default_rng(0)
    for _ in range(3):
        trace = simulate_errors(
            lap, rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4), leader_weights=0.0, duration=60.0
        )
        assert trace[-1] < 1e-2 * trace[0]


def test_nonlinear_sal_unstable_at_the_equilibrium_is_unstable_and_diverges() -> None:
    """Negative velocity gain with Table 2's nonlinear sal: unstable linearisation at 0."""
    r = check_stability(RING4, gamma=-1.0)
    assert r.verdict == "unstable" and "small errors grow" in r.reason
    trace = simulate_errors(RING4, 1e-3 * EX0, 1e-3 * EV0, gamma=-1.0, duration=5.0)
    assert not _converges(trace) and trace[-1] > 10 * trace[0]
