"""Fixtures for the conformance review: free UDP port blocks in this suite's range."""

from __future__ import annotations

import pytest

from sitl_mock.testing import PortAllocator

# tests/conformance owns UDP ports 25000-25999 (team port plan)
_ALLOC = PortAllocator(25000, 26000)


@pytest.fixture
def port_block():
    """Returns a function n -> base port of a free block for an n-vehicle fleet."""
    return _ALLOC.block
