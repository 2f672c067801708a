"""Shared helpers for the mission tests (ports from the suite's helper, tests/agent/ports.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.agent.ports import FLEET

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ROOT / "missions"
BROKEN = Path(__file__).resolve().parent / "broken"

PORTS = FLEET


@pytest.fixture
def port_block():
    """A free block of mock-fleet ports: call with the vehicle count."""
    return PORTS.block
