"""The VVF paper's two experiments through the project's simulator (companion.sim).

Qualitative claims only, with our own numbers inside generous bands: collision without
avoidance, none with it, and a with-avoidance minimum of the paper's order (61 m / 43 m).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.sim import simulate

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


@pytest.mark.parametrize(
    "mission, pair, band",
    [
        ("vvf_overlap.yaml", "2-3", (40.0, 90.0)),  # the two followers
        ("vvf_line.yaml", "1-3", (25.0, 90.0)),  # the leader and follower 2
    ],
)
def test_vvf_experiment_claims(mission: str, pair: str, band: tuple[float, float]) -> None:
    without = simulate(MISSIONS / mission, avoidance=False, safety_filter=False).metrics
    assert without["collisions"] >= 1
    assert without["per_pair"][pair]["min_m"] < 5.0

    with_ = simulate(MISSIONS / mission, avoidance=True, safety_filter=False).metrics
    assert with_["collisions"] == 0
    assert with_["min_separation_m"] > 20.0  # outside the warning radius b1
    lo, hi = band
    assert lo < with_["per_pair"][pair]["min_m"] < hi
