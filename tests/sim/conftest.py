"""Fixtures: the simulator's own test law and small hand-written missions."""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.guidance import LAW_REGISTRY
from companion.sim import testing

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ROOT / "missions"


@pytest.fixture(autouse=True)
def slot_law(monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setitem(LAW_REGISTRY, testing.NAME, f"{testing.__name__}:SlotTracker")
    return testing.NAME


SWAP = """
name: swap
vehicles:
  - {id: 1, start: [0, 0, 10]}
  - {id: 2, start: [20, 0.5, 10]}
  - {id: 3, start: [0, 10, 10]}
formation:
  leader: virtual
  shape: custom
  offsets: {1: [20, 0, 0], 2: [0, 0, 0], 3: [0, 10, 0]}
route:
  start: [0, 0, 10]
guidance: {law: sim_slot, rate_hz: 20}
safety: {collision_radius: 1.0, warning_radius: 3.0, min_separation: 2.0}
duration: 20
"""


@pytest.fixture
def swap_yaml(tmp_path: Path) -> Path:
    """Vehicles 1 and 2 swap places head-on (a collision course); 3 holds."""
    p = tmp_path / "swap.yaml"
    p.write_text(SWAP)
    return p


def write(tmp_path: Path, text: str, name: str = "m.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p
