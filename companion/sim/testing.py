"""A deliberately simple guidance law for testing and benchmarking the simulator itself.

Not one of the papers' laws: slot feed-forward plus a proportional pull to the slot, and (with
avoidance) a linear push away from neighbours inside ``avoid_radius``. It is registered only
on request (``register()``), so it never shows up among the real laws.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field

from companion.guidance import LAW_REGISTRY, FormationState, GuidanceLaw, GuidanceOutput, LawParams
from companion.guidance.base import rows, saturate
from companion.guidance.neighbours import pairs_within

NAME = "sim_slot"


class SlotTrackerParams(LawParams):
    kp: float = Field(0.6, gt=0, description="1/s, pull toward the slot")
    avoid_radius: float = Field(3.0, gt=0, description="m, neighbours closer push away")
    k_rep: float = Field(3.0, ge=0, description="m/s per m of intrusion")


class SlotTracker(GuidanceLaw[SlotTrackerParams]):
    name: ClassVar[str] = NAME
    title: ClassVar[str] = "slot tracker (simulator test law)"
    Params: ClassVar[type[LawParams]] = SlotTrackerParams

    def compute(self, state: FormationState, who: np.ndarray | None = None) -> GuidanceOutput:
        p = self.params
        r = rows(state, who)
        v = state.ref_vel[None, :] + p.kp * (state.slot_pos[r] - state.pos[r])
        avoiding = np.zeros(len(r), dtype=bool)
        if p.avoidance and state.n > 1:
            pairs = pairs_within(state.pos, p.avoid_radius, who=None if who is None else r)
            if len(pairs.i):
                push = (
                    p.k_rep
                    * ((p.avoid_radius - pairs.dist) / np.maximum(pairs.dist, 1e-6))[:, None]
                    * pairs.diff
                )
                index = np.full(state.n, -1)
                index[r] = np.arange(len(r))
                v = v + pairs.sum_into(push, len(r), index)
                avoiding[index[pairs.i]] = True
        v = saturate(v, state.max_speed)
        return GuidanceOutput(velocity=v, info={"avoiding": avoiding})


def register() -> str:
    """Make ``sim_slot`` available to ``make_law`` (tests, the benchmark fallback)."""
    LAW_REGISTRY[NAME] = f"{__name__}:SlotTracker"
    return NAME


class NullLaw(GuidanceLaw):
    """Zero commands: measures the simulator's own cost per tick (benchmark baseline)."""

    name: ClassVar[str] = "sim_null"
    title: ClassVar[str] = "zero velocity (simulator overhead baseline)"

    def compute(self, state: FormationState, who: np.ndarray | None = None) -> GuidanceOutput:
        return GuidanceOutput(velocity=np.zeros((len(rows(state, who)), 3)))


def register_null() -> str:
    LAW_REGISTRY[NullLaw.name] = f"{__name__}:NullLaw"
    return NullLaw.name
