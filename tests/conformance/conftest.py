"""Fixtures for the conformance review: free UDP port blocks in this suite's range."""

from __future__ import annotations

import pytest

from sitl_mock.testing import PortAllocator

# tests/conformance owns UDP ports 25000-25999 (team port plan); 25980-25983 is the
# default of the manual mavproxy_check script, so run that one on its own
_ALLOC = PortAllocator(25000, 25900)  # 25900-25999: module fixtures


@pytest.fixture
def port_block():
    """Returns a function n -> base port of a free block for an n-vehicle fleet."""
    return _ALLOC.block
