"""Randomized fault campaigns: seeded scenarios flown in lockstep, locally or on Dask.

``generate(spec)`` draws the scenarios, ``run_scenario`` flies one into a result row,
``run_campaign`` runs them on an executor and ``write_report`` summarises (docs/campaign.md).
"""

from .execute import run_campaign
from .runner import run_scenario
from .scenarios import Scenario, build_mission, draw, generate
from .spec import CampaignError, CampaignSpec, load_spec, parse_spec

__all__ = [
    "CampaignError",
    "CampaignSpec",
    "Scenario",
    "build_mission",
    "draw",
    "generate",
    "load_spec",
    "parse_spec",
    "run_campaign",
    "run_scenario",
]
