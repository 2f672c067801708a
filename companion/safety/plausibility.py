"""Plausibility gates: a report that no real vehicle of this mission could have made is refused.

Pure decisions (no I/O, time passed in), used twice:
- for neighbours on the swarm bus (``PlausibilityGate.neighbour``): the sysid must be in the
  roster and not our own; position, velocity and the jump since the last *trusted* report must
  be finite and possible for the vehicle's limits plus a margin. A refused report leaves the
  neighbour's last trusted state and its age untouched, so the agent keeps avoiding it the way
  it avoids a stale neighbour (``uncertainty_m`` grows with the age);
- for the agent's own telemetry (``OwnTelemetryGate``, called by ``vehicle.telemetry``'s
  updaters before a sample is stored): a refused sample is never flown on; the agent hovers
  (``refused_since``; the agent's ``failsafe.FaultHold``) until samples have been good again
  for the failsafe's ``rejoin_after_s``.
``PhaseFilter``: a phase that ends the formation needs consistent reports over a second.
Every refusal is counted by reason and claimed source in ``rejections``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from companion.dialect import mavlink
from companion.link.rejections import Rejections
from companion.mission.schema import Mission
from companion.safety.fence import FenceZones

ENDING_PHASES = frozenset({6, 7})  # agent.Phase.ENDING, DONE
PHASES = range(0, 10)  # agent.Phase values


@dataclass(frozen=True)
class GateConfig:
    max_speed_xy: float = 12.0  # the vehicles' limits (PX4 MPC_XY_VEL_MAX) ...
    max_speed_up: float = 3.0
    max_speed_down: float = 1.5
    speed_factor: float = 1.5  # ... times this plus speed_margin (wind, overshoot)
    speed_margin: float = 3.0  # m/s
    pos_margin_m: float = 30.0  # outside the fence's inclusion zones by more: refused
    jump_margin_m: float = 5.0  # position noise allowed on top of speed x time
    max_range_m: float = 20_000.0  # no inclusion fence: this far from the origin at most
    max_height_m: float = 5_000.0  # no max_alt: this high at most (and this deep)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"plausibility {f.name} must be finite and >= 0, got {v!r}")

    @classmethod
    def from_mission(cls, mission: Mission, **overrides: float) -> GateConfig:
        s = mission.safety
        fixed_wing = any(v.airframe == "fixed_wing" for v in mission.vehicles)
        xy = max(s.max_speed_xy or 12.0, 30.0 if fixed_wing else 0.0)  # mock FW v_max 30
        up = max(s.max_speed_up or 3.0, 10.0 if fixed_wing else 0.0)
        down = max(s.max_speed_down or 1.5, 10.0 if fixed_wing else 0.0)
        return cls(max_speed_xy=xy, max_speed_up=up, max_speed_down=down, **overrides)

    @functools.cached_property  # read per telemetry sample; the config is frozen
    def xy_limit(self) -> float:
        return self.max_speed_xy * self.speed_factor + self.speed_margin

    @functools.cached_property
    def z_limit(self) -> float:
        return max(self.max_speed_up, self.max_speed_down) * self.speed_factor + self.speed_margin


def uncertainty_m(age_s: float, cfg: GateConfig) -> float:
    """How far a vehicle last trusted ``age_s`` ago may be from that state now."""
    return max(0.0, age_s) * math.hypot(cfg.xy_limit, cfg.z_limit)


@dataclass
class Track:
    pos: tuple[float, float, float]
    t: float


class PlausibilityGate:
    """Checks state reports (mission-frame NED) against the fence, the limits and the last
    trusted state of the same source."""

    def __init__(
        self,
        cfg: GateConfig,
        fence: FenceZones | None = None,
        roster: Iterable[int] | None = None,
        own_sysid: int | None = None,
    ) -> None:
        self.cfg = cfg
        self.fence = (
            dataclasses.replace(fence, exclusion_polys=[], exclusion_circles=[])
            if fence is not None
            else None
        )
        self.roster = frozenset(roster) if roster is not None else None
        self.own_sysid = own_sysid
        self.tracks: dict[Any, Track] = {}
        self.rejections = Rejections()
        # per source: (north, east, signed slack to the fence verdict) of its last exact check
        self._fence_memo: dict[Any, tuple[float, float, float]] = {}

    @classmethod
    def for_mission(cls, mission: Mission, own_sysid: int | None, **kw: float) -> PlausibilityGate:
        return cls(
            GateConfig.from_mission(mission, **kw),
            FenceZones.from_mission(mission),
            mission.ids,
            own_sysid,
        )

    # --- checks ----------------------------------------------------------------------------
    def source(self, sysid: int) -> str | None:
        """Refusal reason for a sysid that may not speak on the swarm bus, else None."""
        if self.own_sysid is not None and sysid == self.own_sysid:
            return "own_sysid"
        if self.roster is not None and sysid not in self.roster:
            return "not_in_roster"
        return None

    def _outside(self, p: tuple[float, float, float], key: Any = None) -> bool:
        c, f = self.cfg, self.fence
        if f is not None and (f.inclusion_polys or f.inclusion_circles):
            if self._outside_fence(f, p, key):
                return True
        elif math.hypot(p[0], p[1]) > c.max_range_m:
            return True
        up = -p[2]
        top = f.max_alt if f is not None and f.max_alt is not None else c.max_height_m
        bottom = f.min_alt if f is not None and f.min_alt is not None else -c.max_height_m
        return not (bottom - c.pos_margin_m <= up <= top + c.pos_margin_m)

    def _outside_fence(self, f: FenceZones, p: tuple[float, float, float], key: Any) -> bool:
        """Beyond the fence by more than pos_margin_m. The fence margin is a signed distance
        (1-Lipschitz in position), so a report closer to the source's last exactly checked
        one than that check's slack has the same verdict: the polygon distance (the costly
        part, at the telemetry's 50 Hz) runs only when a report may have crossed."""
        memo = self._fence_memo.get(key)
        if memo is not None and math.hypot(p[0] - memo[0], p[1] - memo[1]) < abs(memo[2]):
            return memo[2] < 0.0
        margin, _ = f.horizontal_margin(np.array(p))
        slack = float(margin[0]) + self.cfg.pos_margin_m  # < 0: outside
        if len(self._fence_memo) > 4096:
            self._fence_memo.clear()
        self._fence_memo[key] = (p[0], p[1], slack)
        return slack < 0.0

    def state(
        self, key: Any, pos: Any, vel: Any, now: float, *, in_frame: bool = True
    ) -> str | None:
        """Refusal reason for one state report (3 numbers each), else None (and the report
        becomes trusted). Scalar math: it runs per telemetry sample, where numpy's per-call
        overhead cost several times the arithmetic."""
        c = self.cfg
        px, py, pz = (float(x) for x in np.ravel(pos)) if isinstance(pos, np.ndarray) else pos
        vx, vy, vz = (float(x) for x in np.ravel(vel)) if isinstance(vel, np.ndarray) else vel
        isfinite = math.isfinite
        if not (
            isfinite(px) and isfinite(py) and isfinite(pz)
            and isfinite(vx) and isfinite(vy) and isfinite(vz) and isfinite(now)
        ):  # fmt: skip
            return "non_finite"
        if math.hypot(vx, vy) > c.xy_limit or abs(vz) > c.z_limit:
            return "too_fast"
        p = (px, py, pz)
        if in_frame and self._outside(p, key):
            return "outside_fence"
        tr = self.tracks.get(key)
        if tr is not None:
            dt = max(0.0, now - tr.t)
            tx, ty, tz = tr.pos
            if (
                math.hypot(px - tx, py - ty) > c.jump_margin_m + c.xy_limit * dt
                or abs(pz - tz) > c.jump_margin_m + c.z_limit * dt
            ):
                return "impossible_jump"
            tr.pos, tr.t = p, now
        else:
            self.tracks[key] = Track(p, now)
        return None

    def neighbour(self, sysid: int, pos: np.ndarray, vel: np.ndarray, now: float) -> bool:
        """A neighbour's position report: True when it may be trusted (refusals counted)."""
        why = self.source(sysid) or self.state(sysid, pos, vel, now)
        if why is not None:
            self.rejections.add(why, sysid)
            return False
        return True

    def value(self, sysid: int, name: str, value: float) -> bool:
        """A neighbour's named value (SW_PRIO/SW_HLTH/SW_PACC/SW_ROLE/SW_PHASE) within its
        range (an accuracy above 1 km is no figure: the filter caps margins far below that)."""
        ok = math.isfinite(value) and {
            "SW_PRIO": lambda x: abs(x) <= 1e6,
            "SW_HLTH": lambda x: 0.0 <= x <= 1.0,
            "SW_PACC": lambda x: 0.0 <= x <= 1000.0,
            "SW_ROLE": lambda x: x in (0, 1),
            "SW_PHASE": lambda x: x in PHASES,
        }.get(name, lambda x: False)(value)
        if not ok:
            self.rejections.add("bad_value", sysid)
        return ok


@dataclass
class PhaseFilter:
    """A neighbour's phase: ENDING/DONE only after ``confirm_n`` reports in a row spanning at
    least ``confirm_s`` (a real agent repeats it every 0.5 s); others at once."""

    confirm_n: int = 3
    confirm_s: float = 1.0
    _since: float | None = None
    _n: int = 0
    unconfirmed: int = 0

    def report(self, current: int, value: int, now: float) -> int:
        if value not in ENDING_PHASES:
            self._since, self._n = None, 0
            return value
        if current in ENDING_PHASES:
            return value
        if self._since is None:
            self._since, self._n = now, 0
        self._n += 1
        if self._n >= self.confirm_n and now - self._since >= self.confirm_s:
            return value
        self.unconfirmed += 1
        return current


@dataclass
class OwnTelemetryGate:
    """The agent's own telemetry, checked before ``Telemetry`` stores it (``telemetry.gate``)."""

    gate: PlausibilityGate
    to_ned: Callable[[float, float, float], tuple[float, float, float]]
    sysid: int
    last_refused: float = -math.inf
    _handlers: dict[int, Callable[[Any, float], str | None]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._handlers = {
            mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global,
            mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local,
        }

    @classmethod
    def for_mission(
        cls,
        mission: Mission,
        sysid: int,
        to_ned: Callable[[float, float, float], tuple[float, float, float]] | None = None,
        **kw: float,
    ) -> OwnTelemetryGate:
        """``to_ned``: geodetic -> mission NED (default: the mission origin's projection)."""
        if to_ned is None:
            origin = mission.origin.geo()

            def to_ned(lat: float, lon: float, alt: float) -> tuple[float, float, float]:
                n, e, d = origin.to_ned(lat, lon, alt).reshape(-1)[:3]
                return float(n), float(e), float(d)

        return cls(PlausibilityGate.for_mission(mission, None, **kw), to_ned, sysid)

    @property
    def rejections(self) -> Rejections:
        return self.gate.rejections

    def __call__(self, msg: Any, now: float) -> bool:
        """True: store the sample. False: refused (counted; the agent hovers for a while)."""
        h = self._handlers.get(msg.get_msgId())
        if h is None:
            return True
        why = h(msg, now)
        if why is None:
            return True
        self.gate.rejections.add(why, msg.get_srcSystem())
        self.last_refused = now
        return False

    def refused_since(self, t: float) -> bool:
        """Whether a sample was refused after ``t`` (the agent's last tick): a data fault the
        agent hovers through and rejoins after (``failsafe.FaultHold``)."""
        return self.last_refused > t

    def _global(self, m: Any, now: float) -> str | None:
        lat, lon = m.lat * 1e-7, m.lon * 1e-7
        if not (abs(lat) <= 90.0 and abs(lon) <= 180.0):
            return "outside_fence"
        pos = self.to_ned(lat, lon, m.alt * 1e-3)
        vel = (m.vx * 0.01, m.vy * 0.01, m.vz * 0.01)
        return self.gate.state("global", pos, vel, now)

    def _local(self, m: Any, now: float) -> str | None:
        pos = (float(m.x), float(m.y), float(m.z))
        vel = (float(m.vx), float(m.vy), float(m.vz))
        return self.gate.state("local", pos, vel, now, in_frame=False)
