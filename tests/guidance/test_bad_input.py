"""Every law refuses bad input with a GuidanceError that names the problem: non-finite
states (naming the vehicles), rows outside the state, non-finite or unknown parameters."""

from __future__ import annotations

import numpy as np
import pytest

from companion.guidance import LAW_REGISTRY, FormationState, GuidanceError, make_law

LAWS = sorted(LAW_REGISTRY)


def _state(n: int = 3) -> FormationState:
    pos = np.array([[0.0, 0.0, -20.0], [0.0, 30.0, -20.0], [30.0, 0.0, -20.0]])[:n]
    goal = pos + np.array([5000.0, 0.0, 0.0])
    return FormationState(
        t=0.0,
        dt=0.02,
        ids=np.arange(1, n + 1),
        pos=pos,
        vel=np.zeros((n, 3)),
        slot_pos=pos + 1.0,
        slot_offset=pos - pos[0],
        leader=0,
        waypoint=goal[0],
        goal=goal,
    )


@pytest.mark.parametrize("name", LAWS)
def test_a_valid_state_computes(name):
    out = make_law(name).compute(_state(), np.array([1]))
    assert out.velocity.shape == (1, 3) and np.all(np.isfinite(out.velocity))


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("field", ["pos", "vel"])
def test_non_finite_state_names_the_vehicle(name, field):
    s = _state()
    getattr(s, field)[2, 1] = np.nan
    with pytest.raises(
        GuidanceError, match=r"non-finite position or velocity for vehicle ids \[3\]"
    ):
        make_law(name).compute(s, np.array([0]))


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("who", [[7], [-1], [0, 5]])
def test_rows_outside_the_state_are_refused(name, who):
    with pytest.raises(GuidanceError, match=r"who: rows? .*outside the state's rows 0\.\.2"):
        make_law(name).compute(_state(), np.array(who))


@pytest.mark.parametrize("name", LAWS)
def test_non_finite_and_unknown_parameters_are_named(name):
    law = make_law(name)
    numeric = next(
        k
        for k, f in type(law.params).model_fields.items()
        if f.annotation is float and k != "avoidance"
    )
    with pytest.raises(GuidanceError, match=rf"{numeric}: .*finite"):
        make_law(name, {numeric: float("inf")})
    with pytest.raises(GuidanceError, match="no_such_gain"):
        make_law(name, {"no_such_gain": 1.0})
