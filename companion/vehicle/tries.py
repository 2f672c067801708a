"""How many tries a request has had: a window in which the vehicle said nothing at all is not one.

A request times out for two different reasons: the request or its answer was lost (a try), or
the vehicle was not talking at all (its link down for a while: a telemetry freeze, a radio
fade). Counting the second kind used up every retry of a PARAM_SET in a few seconds of silence
(campaign scenario 00851: 27 % loss, then 3.4 s without a byte from the vehicle). The protocol's
rule, resend after each timeout, stays; a timeout counts as a try only while the vehicle is
talking (heard within ``quiet_s``, more than a HEARTBEAT period), and a silence longer than
``silent_max_s`` ends the request with its own reason.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from companion.clock import Clock

SILENT_MAX_S = 10.0  # PX4's COM_DL_LOSS_T: a link silent this long is lost, not slow
QUIET_S = 1.5  # no byte for longer than a 1 Hz HEARTBEAT period and a half: silent, not lossy
# Retries of a request only this side repeats (a PARAM_SET's echo, a mission transfer's COUNT).
# Over the worst links the campaign draws (30 % loss each way, 300 ms latency, 100 ms jitter) a
# round trip succeeds about half the time: 11 attempts fail together about once in 1600 (the
# agent campaign met it: a PARAM_SET in scenario 00851, an empty rally upload in 00423), 6
# (MAVSDK's count) once in 60; 21 once in 1.4 million.
REQUEST_RETRIES = 20


@dataclass
class Tries:
    """Counts tries of one request; ``heard()`` is when the vehicle last sent anything."""

    limit: int  # tries that may be counted (retries + 1)
    heard: Callable[[], float]
    clock: Clock
    window_s: float  # the wait after each send
    silent_max_s: float = SILENT_MAX_S
    quiet_s: float = QUIET_S
    counted: int = 0
    sends: int = 0  # every send, counted or not
    _start: float = field(default=0.0, init=False)

    def __post_init__(self) -> None:
        self._start = self.clock.now()

    def more(self) -> bool:
        """True while another try may be sent (called before each send, which it counts).

        The first send always goes; the whole request is bounded too (its tries' windows
        plus one longest silence), so a vehicle that talks only every few seconds cannot
        keep it alive."""
        budget = self.limit * self.window_s + self.silent_max_s
        if self.sends and not (
            self.counted < self.limit
            and self.clock.now() - self._start < budget
            and self.silent_for() <= self.silent_max_s
        ):
            return False
        self.sends += 1
        return True

    def timed_out(self) -> None:
        """The window after the last send passed without the answer: a try, unless silent."""
        if self.silent_for() <= self.quiet_s:
            self.counted += 1

    def silent_for(self) -> float:
        """Seconds since the vehicle last sent anything (from this request's start if it never
        did)."""
        heard = self.heard()
        return self.clock.now() - (heard if heard > -math.inf else self._start)

    def silence(self) -> str:
        """Empty when the tries ran out; else what ended the request: the vehicle's silence."""
        if self.counted >= self.limit:
            return ""
        if self.silent_for() > self.silent_max_s:
            return f"the vehicle sent nothing for {self.silent_for():.1f} s ({self.sends} sends)"
        took = self.clock.now() - self._start
        return f"the vehicle was mostly silent: {self.sends} sends in {took:.1f} s"

    def why(self) -> str:
        """The end of an error message: how many tries, and the silence if that ended it."""
        s = self.silence()
        return f"after {self.counted} tries" + (f": {s}" if s else "")
