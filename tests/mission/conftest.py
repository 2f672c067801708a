"""Shared helpers for the mission tests (UDP ports 23000-23999 only)."""

from __future__ import annotations

from pathlib import Path

import pytest

from sitl_mock.testing import PortAllocator

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ROOT / "missions"
BROKEN = Path(__file__).resolve().parent / "broken"

PORTS = PortAllocator(23100, 23999)


@pytest.fixture
def port_block():
    """A free block of mock-fleet ports: call with the vehicle count."""
    return PORTS.block
