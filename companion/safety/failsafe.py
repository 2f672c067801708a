"""The agent's failsafe policy: what to do when telemetry, the law or a neighbour fails.

Pure decisions, no I/O: the agent asks once per tick and carries out the verdict (stop
streaming and command hold / land). PX4's own offboard-loss failsafe (COM_OF_LOSS_T) stays
the last line of defence if the agent itself dies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum


class Action(StrEnum):
    CONTINUE = "continue"
    HOLD = "hold"
    LAND = "land"
    RTL = "rtl"
    YIELD = "yield"  # the operator took over: stop streaming, command nothing


@dataclass(frozen=True)
class FailsafeConfig:
    telemetry_stale_s: float = 0.5  # own position older than this: hover until fresh again
    neighbour_stale_s: float = 1.0  # older: still avoided at its last known state
    neighbour_keep_s: float = 5.0  # after this a stale neighbour counts as lost
    neighbour_forget_s: float = 60.0  # then dropped from the table entirely
    neighbour_lost_action: str = "widen"  # "widen" margins around it, or "hold"
    widen_factor: float = 2.0  # lost neighbour's guard radius = factor x min_separation
    on_signal: str = "hold"  # SIGINT/SIGTERM: "hold" or "land"
    law_error_action: str = "hold"
    # A brief data fault (own telemetry stale or refused, the leader or a neighbour lost with
    # neighbour_lost_action "hold") hovers in place and rejoins once the data has been good
    # for rejoin_after_s; a fault longer than fault_hold_max_s ends in the failsafe (Hold).
    # fault_hold_max_s 0: fail safe at once, as before there was a rejoin.
    rejoin_after_s: float = 2.0
    fault_hold_max_s: float = 10.0

    def __post_init__(self) -> None:
        for name in ("telemetry_stale_s", "neighbour_stale_s", "neighbour_keep_s", "widen_factor"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"failsafe {name} must be a positive number, got {v!r}")
        if not self.neighbour_stale_s <= self.neighbour_keep_s <= self.neighbour_forget_s:
            raise ValueError(
                "failsafe: need neighbour_stale_s <= neighbour_keep_s <= neighbour_forget_s"
            )
        for name in ("rejoin_after_s", "fault_hold_max_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and 0 <= v <= 3600):
                raise ValueError(f"failsafe {name} must be in [0, 3600] s, got {v!r}")
        if self.neighbour_lost_action not in ("widen", "hold"):
            raise ValueError(
                f"failsafe neighbour_lost_action must be 'widen' or 'hold', "
                f"got {self.neighbour_lost_action!r}"
            )
        if self.on_signal not in ("hold", "land"):
            raise ValueError(f"failsafe on_signal must be 'hold' or 'land', got {self.on_signal!r}")
        if self.law_error_action not in ("hold", "land"):
            raise ValueError(
                f"failsafe law_error_action must be 'hold' or 'land', got {self.law_error_action!r}"
            )


@dataclass(frozen=True)
class Verdict:
    action: Action
    reason: str = ""

    @property
    def stop(self) -> bool:
        return self.action is not Action.CONTINUE


OK = Verdict(Action.CONTINUE)


@dataclass
class FaultHold:
    """Hover through a brief data fault, then rejoin; fail safe when it lasts.

    ``update(now, fault)`` once per tick with the tick's fault (a reason) or None. Answers
    ``"fly"``, ``"hold"`` (hover in place, offboard kept alive) or ``"failsafe"`` (the fault
    outlasted ``hold_max_s``). After a fault, the data must be good for ``rejoin_s`` in a row
    before the vehicle flies its law again: one good sample in a flapping link is not enough.
    """

    rejoin_s: float
    hold_max_s: float
    since: float | None = None  # when the current hold began
    good_since: float | None = None  # when the data was last seen good again, in a hold
    reason: str = ""
    holds: int = 0
    rejoins: int = 0

    @classmethod
    def of(cls, cfg: FailsafeConfig) -> FaultHold:
        return cls(cfg.rejoin_after_s, cfg.fault_hold_max_s)

    def update(self, now: float, fault: str | None) -> str:
        if fault is not None:
            if self.since is None:
                self.since, self.reason = now, fault
                self.holds += 1
            self.good_since = None
            return "failsafe" if now - self.since >= self.hold_max_s else "hold"
        if self.since is None:
            return "fly"
        if self.good_since is None:
            self.good_since = now
        if now - self.good_since >= self.rejoin_s:
            self.since = self.good_since = None
            self.rejoins += 1
            return "fly"
        return "hold"


def check_own_telemetry(cfg: FailsafeConfig, age_s: float) -> Verdict:
    if age_s > cfg.telemetry_stale_s:
        return Verdict(
            Action.HOLD, f"own telemetry stale ({age_s:.2f} s > {cfg.telemetry_stale_s} s)"
        )
    return OK


def check_neighbours(cfg: FailsafeConfig, ages: dict[int, float]) -> Verdict:
    """Hold when configured so and some neighbour has been silent past ``neighbour_keep_s``."""
    if cfg.neighbour_lost_action != "hold":
        return OK
    lost = sorted(i for i, a in ages.items() if cfg.neighbour_keep_s < a <= cfg.neighbour_forget_s)
    if lost:
        return Verdict(Action.HOLD, f"neighbour(s) {lost} lost > {cfg.neighbour_keep_s} s")
    return OK
