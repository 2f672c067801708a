"""Fault injection for the mock fleet: off by default, per vehicle or fleet-wide.

Network faults (loss, latency + jitter, duplication) act on every datagram in both
directions at the fleet's socket layer, so the vehicle core stays deterministic.
GPS noise perturbs the reported position (a slow random walk on GLOBAL_POSITION_INT /
LOCAL_POSITION_NED plus white noise on GPS_RAW_INT). ``freeze`` makes a vehicle stop
sending while it keeps flying (a hung MAVLink task); ``dropout`` removes it entirely
(no receive, no send, no physics), like a vehicle that lost power. ``stall_at`` makes it hover
where it is from then on, deaf to every command while it keeps talking (a stuck controller:
its neighbours must go round it); ``wind`` is a steady horizontal wind its velocity loop
has to learn (the lockstep launcher can give a gusting wind as a function of time).
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping
from dataclasses import dataclass, field


class FaultConfigError(ValueError):
    pass


@dataclass(frozen=True)
class FaultConfig:
    loss: float = 0.0  # probability a datagram is dropped (each direction)
    latency_ms: float = 0.0  # added one-way delay
    jitter_ms: float = 0.0  # uniform +- jitter on top of latency
    duplicate: float = 0.0  # probability a datagram is delivered twice
    gps_noise_m: float = 0.0  # std-dev of the GPS error, metres
    freeze_at: float | None = None  # s after fleet start: vehicle stops sending
    freeze_for: float | None = None  # s; None = until unfrozen by the API
    dropout_at: float | None = None  # s after fleet start: vehicle gone for good
    stall_at: float | None = None  # s after fleet start: hovers where it is, ignores commands
    wind: tuple[float, float] = (0.0, 0.0)  # steady wind (north, east) m/s

    def __post_init__(self) -> None:
        for name in ("loss", "duplicate"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise FaultConfigError(f"fault {name} must be a probability in [0, 1], got {v}")
        for name in ("latency_ms", "jitter_ms", "gps_noise_m"):
            v = getattr(self, name)
            if v < 0:
                raise FaultConfigError(f"fault {name} must be >= 0, got {v}")
        if self.jitter_ms > self.latency_ms and self.latency_ms > 0:
            pass  # allowed: negative delays are clipped to 0
        if not all(math.isfinite(w) and abs(w) <= 30.0 for w in self.wind):
            raise FaultConfigError(f"fault wind must be finite and at most 30 m/s, got {self.wind}")
        for name in ("freeze_at", "freeze_for", "dropout_at", "stall_at"):
            v = getattr(self, name)
            if v is not None and v < 0:
                raise FaultConfigError(f"fault {name} must be >= 0 seconds, got {v}")

    @property
    def network_active(self) -> bool:
        return self.loss > 0 or self.latency_ms > 0 or self.jitter_ms > 0 or self.duplicate > 0


NO_FAULTS = FaultConfig()


@dataclass
class FaultState:
    """Runtime fault state of one vehicle (the config plus what happened)."""

    config: FaultConfig = NO_FAULTS
    rng: random.Random = field(default_factory=random.Random)
    frozen: bool = False
    dropped_out: bool = False
    dropped: int = 0
    duplicated: int = 0

    def deliveries(self) -> list[float]:
        """Delays (s) at which one datagram is delivered: [] lost, one or two entries."""
        c = self.config
        if not c.network_active:
            return [0.0]
        if c.loss > 0 and self.rng.random() < c.loss:
            self.dropped += 1
            return []
        n = 1
        if c.duplicate > 0 and self.rng.random() < c.duplicate:
            n = 2
            self.duplicated += 1
        out = []
        for _ in range(n):
            d = c.latency_ms
            if c.jitter_ms > 0:
                d += self.rng.uniform(-c.jitter_ms, c.jitter_ms)
            out.append(max(0.0, d) / 1000.0)
        return out


def resolve(faults: FaultConfig | Mapping[int, FaultConfig] | None, n: int) -> list[FaultConfig]:
    """Fleet-wide config, or a mapping vehicle index -> config; one config per vehicle."""
    if faults is None:
        return [NO_FAULTS] * n
    if isinstance(faults, FaultConfig):
        return [faults] * n
    out = [NO_FAULTS] * n
    for idx, cfg in faults.items():
        if not 0 <= idx < n:
            raise FaultConfigError(f"faults given for vehicle index {idx}, fleet has {n}")
        if not isinstance(cfg, FaultConfig):
            raise FaultConfigError(f"faults[{idx}] must be a FaultConfig")
        out[idx] = cfg
    return out
