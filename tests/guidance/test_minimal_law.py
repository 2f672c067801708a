"""Adding a law is its module plus one registry entry (docs/architecture.md, "Adding a law").

This file is the proof: it defines a seventh law here, registers it with one
``LAW_REGISTRY`` entry and nothing else, then runs on it what every law gets: the mission
validator, the lockstep simulator, and the registry-wide generic tests (bad input, own row =
fleet row). No other file of the project knows this law.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from pydantic import Field

from companion.cli import main as companion_main
from companion.guidance import (
    LAW_REGISTRY,
    FormationState,
    GuidanceLaw,
    GuidanceOutput,
    LawParams,
    make_law,
)
from companion.guidance.base import check_finite, rows, saturate
from companion.guidance.neighbours import pairs_within

from . import test_bad_input, test_one_row

NAME = "minimal_pull"
MISSIONS = Path(__file__).resolve().parents[2] / "missions"


class PullParams(LawParams):
    kp: float = Field(0.8, gt=0, description="1/s: pull toward the slot")
    radius: float = Field(3.0, gt=0, description="m: neighbours closer than this push away")
    k_rep: float = Field(2.0, ge=0, description="m/s per m of intrusion")

    @property
    def neighbour_range(self) -> float:
        return self.radius

    @property
    def conflict_range(self) -> float:
        return self.radius


class MinimalPull(GuidanceLaw[PullParams]):
    """Slot feed-forward, a pull to the slot and a linear push from close neighbours."""

    name: ClassVar[str] = NAME
    title: ClassVar[str] = "minimal pull (test of the law interface)"
    Params: ClassVar[type[LawParams]] = PullParams

    def compute(self, state: FormationState, who: np.ndarray | None = None) -> GuidanceOutput:
        p = self.params
        r = rows(state, who)
        check_finite(NAME, state, np.asarray(state.pos), np.asarray(state.vel))
        v = state.ref_vel[None, :] + p.kp * (state.slot_pos[r] - state.pos[r])
        if p.avoidance and state.n > 1:
            pairs = pairs_within(state.pos, p.radius, who=None if who is None else r)
            index = np.full(state.n, -1)
            index[r] = np.arange(len(r))
            push = (p.k_rep * (p.radius - pairs.dist) / np.maximum(pairs.dist, 1e-6))[:, None]
            v = v + pairs.sum_into(push * pairs.diff, len(r), index)
        return GuidanceOutput(velocity=saturate(v, state.max_speed))


@pytest.fixture
def registered(monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setitem(LAW_REGISTRY, NAME, f"{__name__}:MinimalPull")
    return NAME


def _mission(tmp_path: Path) -> Path:
    text = (MISSIONS / "demo_small.yaml").read_text()
    law = "guidance:\n  law: vvf\n"
    assert law in text
    start = text.index(law)
    end = text.index("\n", start + len(law))  # the params line of vvf goes too
    path = tmp_path / "minimal.yaml"
    path.write_text(text[:start] + f"guidance:\n  law: {NAME}\n  params: {{kp: 0.9}}" + text[end:])
    return path


def test_validate_and_simulate_know_the_new_law(registered: str, tmp_path: Path, capsys) -> None:
    path = _mission(tmp_path)
    assert companion_main(["validate", str(path)]) == 0
    out = tmp_path / "sim.json"
    assert companion_main(["simulate", str(path), "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["collisions"] == 0
    assert doc["min_separation_m"] > 1.0
    assert doc["formation_error_rms_m"] < 3.0  # it really flew the formation


def test_an_unregistered_law_is_refused_by_name(tmp_path: Path, capsys) -> None:
    path = _mission(tmp_path)
    assert companion_main(["validate", str(path)]) != 0
    assert NAME in capsys.readouterr().err


def test_bad_params_of_the_new_law_are_named(registered: str, tmp_path: Path, capsys) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(_mission(tmp_path).read_text().replace("{kp: 0.9}", "{kp: -1}"))
    assert companion_main(["validate", str(path)]) != 0
    assert "kp" in capsys.readouterr().err


def test_the_generic_tests_run_on_it(registered: str) -> None:
    test_bad_input.test_a_valid_state_computes(NAME)
    for field in ("pos", "vel"):
        test_bad_input.test_non_finite_state_names_the_vehicle(NAME, field)
    for who in ([7], [-1], [0, 5]):
        test_bad_input.test_rows_outside_the_state_are_refused(NAME, who)
    test_bad_input.test_non_finite_and_unknown_parameters_are_named(NAME)
    test_one_row.test_own_row_is_that_row_of_the_fleet(NAME)
    assert make_law(NAME).params.conflict_range == 3.0
