"""Fixtures for the conformance review: free UDP port blocks from the suite's port helper."""

from __future__ import annotations

import pytest

from tests.agent.ports import fleet_block


@pytest.fixture
def port_block():
    """Returns a function n -> base port of a free block for an n-vehicle fleet."""
    return fleet_block
