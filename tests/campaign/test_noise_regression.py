"""The one failure of the first 1000-scenario filter-on campaign (campaigns/default.yaml,
scenario 112): apf, a circle of four at 4.3 m spacing, GPS noise of 0.995 m per axis and wind.
Two vehicles came to 2.56 m against keep_out 3 m: the filter's position margin was the
constant ``position_noise`` (0.25 m per vehicle), a quarter of the noise the vehicles had.
Each vehicle's margin is now its reported accuracy (the simulator reports the noise it draws).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from companion.campaign.runner import run_exported
from companion.mission.schema import Mission
from companion.safety.filter import (
    ACCURACY_SIGMAS,
    FilterConfig,
    FilterInputError,
    Neighbours,
    SeparationFilter,
)

PATH = Path(__file__).parent / "data" / "intrusion_00112.yaml"


def test_exported_intrusion_keeps_out():
    doc = yaml.safe_load(PATH.read_text())
    assert doc["outcome"] == "warning_intrusion" and doc["min_separation_m"] < 3.0  # as found
    safety = Mission.model_validate(doc["mission"]).safety
    row = run_exported(PATH)
    assert row["error"] is None, row.get("traceback")
    assert row["collisions"] == 0 and row["geofence_violations"] == 0
    assert row["min_separation_m"] >= safety.warning_radius, row
    assert row["outcome"] == "ok"


def _approach_allowed(f: SeparationFilter, own: float | None, theirs: float | None) -> float:
    """Speed the filter lets a vehicle fly at a neighbour 6 m ahead that hovers."""
    nb = Neighbours(
        np.array([[6.0, 0.0, 0.0]]),
        np.zeros((1, 3)),
        np.zeros(1),
        np.array([True]),
        None if theirs is None else np.array([theirs]),
    )
    r = f.filter(np.zeros(3), np.zeros(3), np.array([5.0, 0.0, 0.0]), nb, accuracy=own)
    return float(r.velocity[0])


def test_reported_accuracy_widens_the_margin_with_a_floor_and_a_cap():
    f = SeparationFilter(FilterConfig(keep_out=3.0, position_noise=0.25, uncertainty_max=5.0))
    base = _approach_allowed(f, None, None)
    assert _approach_allowed(f, 0.0, 0.0) == base  # a report of 0 is not believed: the floor
    assert _approach_allowed(f, float("nan"), None) == base  # unknown: the floor
    poor = _approach_allowed(f, 1.0, 1.0)
    assert poor < base  # 4.2 m of margin (3 std of the pair) instead of 0.5: slower
    assert _approach_allowed(f, 1.0, None) > poor  # the neighbour's own at the floor
    # a vehicle claiming 1 km is capped at uncertainty_max (5 + 5 m inside 6 m: move away)
    assert _approach_allowed(f, 1000.0, 1000.0) == _approach_allowed(f, 5.0, 5.0) < 0.0
    off = SeparationFilter(FilterConfig(keep_out=3.0, reported_accuracy=False))
    assert _approach_allowed(off, 1.0, 1.0) == _approach_allowed(off, None, None)


def test_the_pair_margin_is_three_std_of_the_relative_error_never_below_the_floor():
    f = SeparationFilter(FilterConfig(keep_out=3.0, position_noise=0.25, uncertainty_max=5.0))
    rng = np.random.default_rng(495)
    own = rng.uniform(0.0, 2.0, 200)
    theirs = rng.uniform(0.0, 2.0, 200)
    for a, b in zip(own, theirs, strict=True):
        got = float(f.pair_noise(float(a), np.array([b]), 1)[0])
        assert got == pytest.approx(max(0.5, ACCURACY_SIGMAS * np.hypot(a, b)))
        # never below the margin of one std each (the sum, floored per vehicle)
        assert got >= max(a, 0.25) + max(b, 0.25) - 1e-12
    # scenario 495 of the agent campaign: 0.32 m GPS noise on both, 3 cm inside keep-out with
    # the old 0.64 m; now 1.36 m, and the pair's relative error (std 0.45 m) exceeds it 0.1 %
    assert f.pair_noise(0.32, np.array([0.32]), 1)[0] == pytest.approx(1.3576, abs=1e-4)
    assert f.pair_noise(0.1, np.array([0.1]), 1)[0] == 0.5  # the mock's quiet GPS: the floor
    assert f.pair_noise(None, None, 3) is None  # nothing reported: the rows' floor


def test_a_negative_accuracy_is_refused_by_name():
    f = SeparationFilter(FilterConfig())
    with pytest.raises(FilterInputError, match="accuracies"):
        f.filter(np.zeros(3), np.zeros(3), np.zeros(3), Neighbours.none(), accuracy=-1.0)
