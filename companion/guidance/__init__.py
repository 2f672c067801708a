"""Guidance laws from the five papers behind one interface (see ``base.py``).

``make_law(name, params)`` builds any of them by name, as mission YAML names them.
"""

from __future__ import annotations

import importlib
from typing import Any

from .base import (
    FormationState,
    GuidanceError,
    GuidanceLaw,
    GuidanceOutput,
    LawParams,
    Obstacles,
)

# name -> "module:Class"; modules are imported on first use so one broken law never
# stops the others from loading.
LAW_REGISTRY: dict[str, str] = {
    "vvf": "companion.guidance.vvf:VelocityVectorField",
    "vgr": "companion.guidance.vgr:VirtualGuidanceRoute",
    "show_apf": "companion.guidance.show_apf:ConsensusShowAPF",
    "iapf": "companion.guidance.iapf:ImprovedAPF",
    "apf": "companion.guidance.iapf:TraditionalAPF",
    "hvk": "companion.guidance.hvk:HierarchicalVoronoiPlanner",
}


def law_names() -> list[str]:
    return sorted(LAW_REGISTRY)


def law_class(name: str) -> type[GuidanceLaw]:
    try:
        target = LAW_REGISTRY[name]
    except KeyError:
        raise GuidanceError(
            f"unknown guidance law {name!r}; known laws: {', '.join(law_names())}"
        ) from None
    module, _, cls = target.partition(":")
    return getattr(importlib.import_module(module), cls)


def make_law(name: str, params: dict[str, Any] | None = None) -> GuidanceLaw:
    """Build a law by name with parameters (unknown or invalid ones raise GuidanceError)."""
    return law_class(name)(params)


__all__ = [
    "FormationState",
    "GuidanceError",
    "GuidanceLaw",
    "GuidanceOutput",
    "LawParams",
    "LAW_REGISTRY",
    "Obstacles",
    "law_class",
    "law_names",
    "make_law",
]
