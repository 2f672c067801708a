"""VGR route geometry, speed law and steering against values worked by hand from the paper."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.guidance.vgr_route import (
    blend_dk,
    desired_position,
    guidance_route,
    heading_rate_command,
    route_errors,
    speed_command,
    switch_dk,
    velocity_from_commands,
)

INNER = (400.0, 150.0)
OUTER = (2000.0, 600.0)


def test_desired_position_rotation_and_printed_form():
    # leader heading east (psi = 90 deg), wingman 100 m behind and 50 m right
    rot = desired_position(np.zeros(2), math.pi / 2, 100.0, 50.0, "rotation")
    assert rot == pytest.approx([-50.0, -100.0])  # behind = west, right of east = south
    # printed: x = xL - dF cos + dW sin = 50 ; y = yL + dF sin + dW cos = 100
    printed = desired_position(np.zeros(2), math.pi / 2, 100.0, 50.0, "printed")
    assert printed == pytest.approx([50.0, 100.0])
    # both agree at psi = 0 (north): 100 m south, 50 m east
    for form in ("rotation", "printed"):
        assert desired_position(np.zeros(2), 0.0, 100.0, 50.0, form) == pytest.approx([-100, 50])
    with pytest.raises(ValueError, match="form"):
        desired_position(np.zeros(2), 0.0, 1.0, 1.0, "bogus")


def test_blend_dk_piecewise_values_and_boundaries():
    # purely lateral error 300 m: rays meet inner at 150, outer at 600 -> (600-300)/450
    assert blend_dk(0.0, 300.0, INNER, OUTER) == pytest.approx(2.0 / 3.0)
    # purely along-track 1200 m: inner 400, outer 2000 -> (2000-1200)/1600
    assert blend_dk(1200.0, 0.0, INNER, OUTER) == pytest.approx(0.5)
    assert blend_dk(0.0, 0.0, INNER, OUTER) == 1.0
    assert blend_dk(100.0, 50.0, INNER, OUTER) == 1.0  # inside the inner ellipse
    assert blend_dk(0.0, 150.0, INNER, OUTER) == pytest.approx(1.0)  # on the inner one
    assert blend_dk(0.0, 600.0, INNER, OUTER) == pytest.approx(0.0)  # on the outer one
    assert blend_dk(-3000.0, 900.0, INNER, OUTER) == 0.0  # outside


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-5000, 5000),
    st.floats(-3000, 3000),
    st.floats(0.01, 5.0),
)
def test_blend_dk_in_unit_interval_and_falls_along_a_ray(el, ew, scale):
    d1 = float(blend_dk(el, ew, INNER, OUTER))
    d2 = float(blend_dk(el * (1 + scale), ew * (1 + scale), INNER, OUTER))
    assert 0.0 <= d1 <= 1.0
    assert d2 <= d1 + 1e-12  # larger error along the same ray: never more "parallel"


def test_switch_dk_has_hysteresis():
    prev = np.array([np.nan])
    far = switch_dk(0.0, 400.0, INNER, OUTER, prev)  # between the ellipses, no history
    assert far[0] == 0.0  # starts directing
    inside = switch_dk(0.0, 100.0, INNER, OUTER, far)
    assert inside[0] == 1.0
    between = switch_dk(0.0, 400.0, INNER, OUTER, inside)
    assert between[0] == 1.0  # keeps parallel until it leaves the outer ellipse
    out = switch_dk(0.0, 700.0, INNER, OUTER, between)
    assert out[0] == 0.0


def test_guidance_route_forms_by_hand():
    p = np.array([[0.0, 0.0]])
    pd = np.array([[0.0, 300.0]])
    g1, g2 = guidance_route(p, pd, 0.0, np.array([0.5]), 500.0, "blended", "heading")
    assert g1[0] == pytest.approx([0.0, 150.0])
    assert g2[0] == pytest.approx([500.0, 300.0])
    g1, g2 = guidance_route(p, pd, 0.0, np.array([0.5]), 500.0, "printed", "heading")
    assert g1[0] == pytest.approx([500.0, 150.0])
    assert g2[0] == pytest.approx([1000.0, 150.0])
    # the printed direction (-sin, cos) is perpendicular to the leader heading
    g1, g2 = guidance_route(p, pd, 0.0, np.array([0.5]), 500.0, "printed", "printed")
    assert g1[0] == pytest.approx([0.0, 650.0])
    assert g2[0] == pytest.approx([0.0, 1150.0])
    # a wingman 200 m ahead of its slot: g2 stays delta ahead of the wingman
    g1, g2 = guidance_route(np.array([[200.0, 0.0]]), np.zeros((1, 2)), 0.0, np.array([1.0]), 500.0)
    assert g2[0] == pytest.approx([700.0, 0.0])
    with pytest.raises(ValueError, match="form"):
        guidance_route(p, pd, 0.0, np.array([0.5]), 500.0, "nope")
    with pytest.raises(ValueError, match="direction"):
        guidance_route(p, pd, 0.0, np.array([0.5]), 500.0, "blended", "nope")


def test_route_errors_signs():
    psi_r, e_ct, e_head = route_errors(
        np.zeros((1, 2)), np.array([0.2]), np.array([[0.0, 100.0]]), np.array([[100.0, 100.0]]), 0
    )
    assert psi_r[0] == pytest.approx(0.0)
    assert e_ct[0] == pytest.approx(100.0)  # the route is 100 m to the right
    assert e_head[0] == pytest.approx(-0.2)  # we point 0.2 rad right of it


def test_speed_law_by_hand():
    v = speed_command(170.0, 50.0, 160.0, 0.1, 0.0, 0.2, 0.5)
    assert v == pytest.approx(170.0 + 10.0 + 0.5 * (170.0 - 160.0 * math.cos(0.1)))
    assert v == pytest.approx(185.3996668, abs=1e-6)
    # on the slot, aligned, at the leader's speed: exactly the leader's speed
    assert speed_command(170.0, 0.0, 170.0, 0.3, 0.3, 0.2, 0.5) == pytest.approx(170.0)


def test_heading_rate_linear_and_saturated():
    assert heading_rate_command(100.0, 0.1, 0.0015, 1.0) == pytest.approx(0.25)
    sat = heading_rate_command(100.0, 0.1, 0.0015, 1.0, ct_sat=100.0)
    assert sat == pytest.approx(0.0015 * 100.0 * math.tanh(1.0) + 0.1)
    # far from the route the saturated term is bounded by K_path * ct_sat
    assert heading_rate_command(1e6, 0.0, 0.0015, 1.0, 100.0) == pytest.approx(0.15)


def test_velocity_from_commands_realises_turn_rate():
    v = velocity_from_commands(
        np.array([170.0]), np.array([0.0]), np.array([0.12]), np.array([0.0]), 1.2
    )
    assert v[0] == pytest.approx([170 * math.cos(0.1), 170 * math.sin(0.1), 0.0])
    climb = velocity_from_commands(
        np.array([100.0]), np.array([0.0]), np.array([0.0]), np.array([0.1]), 1.2
    )
    assert climb[0, 2] == pytest.approx(-100 * math.sin(0.1))  # NED: climbing is -z
