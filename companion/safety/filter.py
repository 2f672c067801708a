"""A minimally invasive separation filter under every guidance law (control-barrier-function QP).

Whatever a law commands, the filter returns the velocity closest to it (least squares) that
keeps every known neighbour outside ``keep_out``, the vehicle inside the geofence, outside
obstacles and within its altitude and speed limits, with margins that grow with what the
agent does not know (``companion.safety.barriers`` builds the rows; the formulas are in
docs/safety-filter.md). Cooperating neighbours share the avoidance; a stale, stalled,
distrusted or non-filtering one is kept at its last trusted state with a growing uncertainty
and this vehicle takes it all.

The QP (3 velocity components plus one slack shared by every barrier row) is solved by DAQP,
a dual active-set solver for small dense QPs (Arnstrom, Bemporad, Axehill, IEEE TAC 2022):
exact in a few iterations, where OSQP's ADMM needs tens of iterations per tick and returns an
approximate answer (measured by ``python -m bench.bench_safety_filter``). When the barriers
cannot all hold (boxed in) the slack takes the smallest violation common to all of them, which
is the velocity with the most clearance; the event is counted and logged. The filter never
returns NaN; non-finite inputs are rejected with a ``FilterInputError`` naming them, a solver
failure brakes (zero velocity) and is counted.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from functools import cached_property

import daqp
import numpy as np

from companion.core.arrays import all_finite, every, some
from companion.guidance.base import Obstacles
from companion.mission.schema import Mission
from companion.safety.barriers import (
    BarrierShape,
    fence_rows,
    neighbour_rows,
    obstacle_rows,
)
from companion.safety.fence import FenceZones
from companion.safety.orca import orca_rows

log = logging.getLogger(__name__)

_OCTAGON = np.array([[math.cos(a), math.sin(a)] for a in np.arange(8) * (math.pi / 4)])
_SLACK_WEIGHT = 1e8  # per (m/s)^2: a violated barrier costs far more than any law deviation
_INFEASIBLE_SLACK = 1e-3  # m/s of violation above which the tick counts as boxed in
_BIG = 1e6
# standard deviations of a pair's relative position error its margin covers (one-sided 99.9 %)
ACCURACY_SIGMAS = 3.0
_H = np.diag([2.0, 2.0, 2.0, 2.0 * _SLACK_WEIGHT])  # |u - u_law|^2 + w s^2
FORMULATIONS = ("cbf", "orca")
ORCA_DT = 0.1  # s: ORCA's horizon for a pair already inside the keep-out (push apart now)
_EXIT = {-1: "infeasible", -2: "cycling", -3: "unbounded", -4: "iteration limit", -5: "nonconvex"}


class FilterInputError(ValueError):
    """A non-finite input reached the filter (named in the message)."""


@dataclass(frozen=True)
class FilterConfig:
    """The filter's parameters (mission YAML ``safety.filter``; docs/safety-filter.md)."""

    keep_out: float = 3.0  # m, centre to centre (default: the mission's warning radius)
    alpha: float = 1.0  # 1/s: barrier decay rate
    accel_max: float = 3.0  # m/s^2 this vehicle brakes with (below the airframe's limit)
    lag_s: float = 1.0  # s: velocity-loop lag plus link round trip (command to effect)
    neighbour_accel_max: float = 5.0  # m/s^2 a neighbour may accelerate while unobserved
    neighbour_speed_max: float = 12.0  # m/s bound on a neighbour's speed while its data ages
    dead_reckon_s: float = 1.0  # s: a neighbour's last velocity is extrapolated this long at most
    uncertainty_max: float = 5.0  # m: its reach uncertainty stops growing here
    position_noise: float = 0.25  # m, position uncertainty of each state (GNSS): the floor
    reported_accuracy: bool = True  # a vehicle's reported accuracy widens its own margin
    formulation: str = "cbf"  # neighbour rows: "cbf" (barriers) or "orca" (safety/orca.py)
    orca_horizon_s: float = 3.0  # s: ORCA's time horizon (formulation "orca" only)
    fence_margin: float = 1.0  # m kept inside the fence and outside obstacles
    max_speed_xy: float = 12.0
    max_speed_up: float = 3.0
    max_speed_down: float = 1.5

    def __post_init__(self) -> None:
        if self.formulation not in FORMULATIONS:
            raise ValueError(
                f"safety.filter.formulation must be one of {FORMULATIONS}, got {self.formulation!r}"
            )
        positive = (
            "keep_out",
            "alpha",
            "accel_max",
            "neighbour_accel_max",
            "max_speed_xy",
            "orca_horizon_s",
        )
        for name in positive + ("max_speed_up", "max_speed_down"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"safety.filter.{name} must be a positive number, got {value!r}")
        for name in (
            "lag_s",
            "neighbour_speed_max",
            "dead_reckon_s",
            "uncertainty_max",
            "position_noise",
            "fence_margin",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"safety.filter.{name} must be a number >= 0, got {value!r}")

    def shape(self) -> BarrierShape:
        return BarrierShape(
            self.keep_out,
            self.alpha,
            self.accel_max,
            self.lag_s,
            self.neighbour_accel_max,
            self.neighbour_speed_max,
            self.dead_reckon_s,
            self.uncertainty_max,
            self.position_noise,
            self.fence_margin,
            math.hypot(self.max_speed_xy, max(self.max_speed_up, self.max_speed_down)),
        )


@dataclass
class Neighbours:
    """What the agent knows of its neighbours: last trusted states and how old they are."""

    pos: np.ndarray  # (K, 3) NED m
    vel: np.ndarray  # (K, 3) NED m/s
    age: np.ndarray  # (K,) s since that state was measured
    cooperative: np.ndarray  # (K,) bool: runs this filter, fresh and trusted
    accuracy: np.ndarray | None = None  # (K,) m, reported 1-std position accuracy; NaN unknown

    @classmethod
    def none(cls) -> Neighbours:
        return cls(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=bool))


@dataclass
class FilterResult:
    velocity: np.ndarray  # (3,) the command to fly
    intervened: bool  # changed the law's command by more than 1 cm/s
    infeasible: bool  # no velocity kept every barrier: the one with the most clearance
    slack: float  # m/s by which the worst barrier is violated (0 when feasible)
    active: int  # barrier rows built this tick (neighbours, fence, obstacles)


@dataclass
class SeparationFilter:
    """One vehicle's filter; call ``filter(...)`` once per control tick."""

    config: FilterConfig
    fence: FenceZones | None = None
    obstacles: Obstacles | None = None
    interventions: int = 0
    infeasible_events: int = 0
    failures: int = 0  # solver errors (the command was a brake to zero)
    _shape: BarrierShape = field(init=False, repr=False)
    _last_log: float = field(default=-math.inf, repr=False)

    _n_nb: int = field(default=0, init=False, repr=False)  # neighbour rows come first
    _templates: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(
        default_factory=dict, init=False, repr=False
    )

    def __post_init__(self) -> None:
        self._shape = self.config.shape()

    @classmethod
    def from_mission(cls, mission: Mission) -> SeparationFilter:
        """The mission's filter: ``safety.filter`` parameters, speed caps, fence and obstacles."""
        from companion.mission.runtime import obstacles_ned

        s = mission.safety
        f = s.filter
        config = FilterConfig(
            keep_out=f.keep_out if f.keep_out is not None else s.warning_radius,
            alpha=f.alpha,
            accel_max=f.accel_max,
            lag_s=f.lag_s,
            neighbour_accel_max=f.neighbour_accel_max,
            neighbour_speed_max=f.neighbour_speed_max,
            dead_reckon_s=f.dead_reckon_s,
            uncertainty_max=f.uncertainty_max,
            position_noise=f.position_noise,
            reported_accuracy=f.reported_accuracy,
            formulation=f.formulation,
            orca_horizon_s=f.orca_horizon_s,
            fence_margin=f.fence_margin,
            max_speed_xy=s.max_speed_xy or 12.0,
            max_speed_up=s.max_speed_up or 3.0,
            max_speed_down=s.max_speed_down or 1.5,
        )
        fence = FenceZones.from_mission(mission)
        obstacles = obstacles_ned(mission)
        return cls(config, fence, obstacles if obstacles.count else None)

    def filter(
        self,
        pos: np.ndarray,
        vel: np.ndarray,
        u_law: np.ndarray,
        neighbours: Neighbours | None = None,
        now: float = 0.0,
        accuracy: float | None = None,
    ) -> FilterResult:
        """The safe velocity closest to ``u_law`` for a vehicle at ``pos`` flying ``vel``.

        ``accuracy`` (m) is this vehicle's reported 1-std position accuracy (None or NaN:
        unknown). ``now`` (s) only rate-limits the log. Raises FilterInputError on non-finite
        input.
        """
        p = _finite("position", pos, (3,))
        v = _finite("velocity", vel, (3,))
        want = _finite("law command", u_law, (3,))
        nb = neighbours or Neighbours.none()
        k = len(nb.age)
        nb_pos = _finite("neighbour positions", nb.pos, (k, 3))
        nb_vel = _finite("neighbour velocities", nb.vel, (k, 3))
        nb_age = np.asarray(nb.age, dtype=float).reshape(k)
        if not every(nb_age >= 0):  # NaN fails the comparison too
            raise FilterInputError(f"safety filter: neighbour ages must be >= 0, got {nb_age}")
        nb_age = np.minimum(nb_age, _BIG)  # inf: unknown for ever; a huge finite bubble
        coop = np.asarray(nb.cooperative, dtype=bool).reshape(k)
        noise = self.pair_noise(accuracy, nb.accuracy, k)
        try:
            a_rows, b_rows = self.rows(p, v, nb_pos, nb_vel, nb_age, coop, noise)
            target = _keep_right(want, v, a_rows[: self._n_nb], b_rows[: self._n_nb])
            x, status = self._solve(target, a_rows, b_rows)
        except Exception:  # numerics must never reach the control loop: brake
            log.exception("safety filter failed; braking")
            x, status = None, "exception"
        if x is None or not all_finite(x):
            self.failures += 1
            self._log(now, f"safety filter: solver {status}; braking")
            return FilterResult(np.zeros(3), True, True, 0.0, 0)
        out, slack = x[:3].copy(), max(0.0, float(x[3]))
        infeasible = slack > _INFEASIBLE_SLACK
        dx, dy, dz = out - want
        intervened = math.sqrt(dx * dx + dy * dy + dz * dz) > 0.01
        self.interventions += intervened
        if infeasible:
            self.infeasible_events += 1
            self._log(now, f"safety filter: boxed in (barriers violated by {slack:.2f} m/s)")
        return FilterResult(out, intervened, infeasible, slack, len(b_rows))

    def sigma(self, accuracy: np.ndarray | float | None) -> np.ndarray:
        """Each vehicle's reported 1-std position accuracy, m, as the filter believes it:
        unknown (None, NaN) or ``reported_accuracy`` off is 0 (the floor alone covers it),
        never above ``uncertainty_max``."""
        c = self.config
        acc = np.atleast_1d(np.asarray(np.nan if accuracy is None else accuracy, dtype=float))
        if some(acc < 0):
            raise FilterInputError(f"safety filter: accuracies must be >= 0, got {acc.tolist()}")
        if not c.reported_accuracy:
            return np.zeros(acc.shape)
        return np.minimum(np.where(np.isfinite(acc), acc, 0.0), c.uncertainty_max)

    def pair_noise(self, own: float | None, nb: np.ndarray | None, k: int) -> np.ndarray | None:
        """The position margin of this vehicle and each neighbour (K,), m: ``ACCURACY_SIGMAS``
        standard deviations of their relative position error (independent errors: the root
        sum of squares of the two reported accuracies), never below both vehicles'
        ``position_noise``. None when nothing was reported (the rows' own default, the floor).

        One standard deviation is no bound: with 0.32 m GPS noise on two vehicles a 1-std
        margin (the sum, 0.64 m) is 1.4 std of their relative error, exceeded about 8 % of the
        time; a pair of the agent campaign came 3 cm inside keep-out that way (scenario 495).
        """
        if own is None and nb is None:
            return None
        acc = np.full(k + 1, np.nan)  # this vehicle's, then each neighbour's
        if own is not None:
            acc[0] = own
        if nb is not None:
            acc[1:] = np.reshape(nb, k)
        sig = self.sigma(acc)
        rss = np.sqrt(sig[0] * sig[0] + sig[1:] * sig[1:])
        return np.maximum(2.0 * self.config.position_noise, ACCURACY_SIGMAS * rss)

    def rows(
        self, p, v, nb_pos, nb_vel, nb_age, coop, noise: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        s = self._shape
        if self.config.formulation == "orca":
            a_n, b_n = orca_rows(
                s, p, v, nb_pos, nb_vel, nb_age, coop, noise, self.config.orca_horizon_s, ORCA_DT
            )
        else:
            a_n, b_n = neighbour_rows(s, p, v, nb_pos, nb_vel, nb_age, coop, noise)
        self._n_nb = len(b_n)
        extra = []
        if self.fence is not None:
            extra += fence_rows(s, p, v, self.fence)
        if self.obstacles is not None:
            extra += obstacle_rows(s, p, v, self.obstacles)
        extra = [(a, b) for a, b in extra if b < s.speed_bound]
        if not extra:
            return a_n, b_n
        return (
            np.vstack([a_n, np.array([a for a, _ in extra])]),
            np.concatenate([b_n, [b for _, b in extra]]),
        )

    def qp(
        self, want: np.ndarray, a_rows: np.ndarray, b_rows: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The QP in DAQP's form (H, f, A, upper, lower) over x = (u, s):
        min |u - want|^2 + w s^2  s.t.  a_k . u - s <= b_k, s >= 0, u in the speed box."""
        k = len(b_rows)
        a0, hi0, lo0 = self._qp_template(k)
        a, lo = a0.copy(), lo0.copy()  # copies: the solver gets buffers it may write
        a[:k, :3] = a_rows
        hi = hi0.copy()
        hi[:k] = np.minimum(np.maximum(b_rows, -_BIG), _BIG)  # np.clip, without its overhead
        f = np.zeros(4)
        f[:3] = -2.0 * np.minimum(np.maximum(want, -_BIG), _BIG)
        return _H, f, a, hi, lo

    def _qp_template(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rows that do not change between ticks (speed box, slack), built once per row
        count: the QP is rebuilt every tick, only its first ``k`` rows move."""
        t = self._templates.get(k)
        if t is None:
            c = self.config
            a = np.zeros((k + 11, 4))
            a[:k, 3] = -1.0
            a[k : k + 8, :2] = _OCTAGON  # horizontal speed: an octagon inside the circle
            a[k + 8, 2] = 1.0
            a[k + 9, 3] = 1.0
            hi = np.empty(k + 11)
            lo = np.full(k + 11, -_BIG)
            hi[k : k + 8] = c.max_speed_xy * math.cos(math.pi / 8)
            hi[k + 8], lo[k + 8] = c.max_speed_down, -c.max_speed_up
            hi[k + 9], lo[k + 9] = _BIG, 0.0
            hi[k + 10] = _BIG  # spare row (all zero): keeps the shape fixed
            t = self._templates[k] = (a, hi, lo)
        return t

    def _solve(
        self, want: np.ndarray, a_rows: np.ndarray, b_rows: np.ndarray
    ) -> tuple[np.ndarray | None, str]:
        if self._inside(want, a_rows, b_rows):  # the usual tick: the QP's optimum is want
            x = np.zeros(4)
            x[:3] = want
            return x, "solved"
        h, f, a, hi, lo = self.qp(want, a_rows, b_rows)
        x, _, exitflag, _ = daqp.solve(h, f, a, hi, lo, np.zeros(len(hi), dtype=np.intc))
        if exitflag < 1:
            return None, _EXIT.get(exitflag, f"exit flag {exitflag}")
        return np.asarray(x, dtype=float), "solved"

    def _inside(self, want: np.ndarray, a_rows: np.ndarray, b_rows: np.ndarray) -> bool:
        """Whether ``want`` already meets every row and the speed box (then it is the QP's
        unique optimum, with no slack: no solver call). The box is the QP template's own."""
        if len(b_rows) and not every(a_rows @ want <= b_rows):
            return False
        box_a, box_hi, box_lo = self._box
        box = box_a @ want  # the octagon's 8 rows and the vertical one
        return every((box_lo <= box) & (box <= box_hi))

    @cached_property
    def _box(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The speed box's rows (9, 3) and bounds, as the QP template has them."""
        a, hi, lo = self._qp_template(0)
        return a[:9, :3].copy(), hi[:9].copy(), lo[:9].copy()

    def _log(self, now: float, msg: str) -> None:
        if now - self._last_log >= 1.0:
            self._last_log = now
            log.warning(msg)


def _keep_right(want: np.ndarray, v: np.ndarray, a_nb: np.ndarray, b_nb: np.ndarray) -> np.ndarray:
    """Break the symmetric head-on deadlock of barrier filters: when the law flies straight at
    a neighbour whose barrier binds and has already all but stopped the vehicle, aim the QP a
    little to the right of it (both sides do, so they pass right to right). Only the QP's
    target moves: the barriers are unchanged."""
    if len(b_nb) == 0:
        return want
    speed = math.hypot(want[0], want[1])
    if speed < 0.1:
        return want
    toward = a_nb @ want  # approach speed toward each neighbour
    if not some(toward > b_nb):  # no barrier binds: no deadlock (the usual tick)
        return want
    horizontal = np.hypot(a_nb[:, 0], a_nb[:, 1])
    lateral = np.sqrt(np.maximum(0.0, want @ want - toward**2))
    head_on = (toward > b_nb) & (toward > 0.5 * speed) & (lateral < 0.1 * speed)
    head_on &= (horizontal > 0.7) & (a_nb @ v < 0.25 * toward)  # held back: a deadlock
    if not head_on.any():
        return want
    k = int(np.argmax(np.where(head_on, toward - b_nb, -np.inf)))
    right = np.array([-a_nb[k, 1], a_nb[k, 0], 0.0]) / horizontal[k]  # NED: right of heading
    return want + 0.3 * toward[k] * right


def _finite(what: str, value, shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
        if arr.shape != shape:
            arr = arr.reshape(shape)
    except (TypeError, ValueError):
        raise FilterInputError(
            f"safety filter: {what} must be numbers of shape {shape}, got {value!r}"
        ) from None
    if not all_finite(arr):
        raise FilterInputError(f"safety filter: non-finite {what}: {arr.tolist()}")
    return arr


@dataclass
class FleetFilter:
    """Every vehicle's filter in one process (the lockstep simulator): the same
    ``SeparationFilter`` per vehicle as the agent's, fed the others' exact states."""

    filters: list[SeparationFilter | None]  # None: this vehicle is not filtered (fixed-wing)

    @classmethod
    def from_mission(cls, mission: Mission) -> FleetFilter:
        """One filter per multicopter (the braking barriers assume a vehicle that can stop)."""
        return cls(
            [
                SeparationFilter.from_mission(mission) if v.airframe == "multicopter" else None
                for v in mission.vehicles
            ]
        )

    def apply(
        self,
        t: float,
        pos: np.ndarray,
        vel: np.ndarray,
        cmd: np.ndarray,
        active: np.ndarray,
        accuracy: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Filtered commands (N, 3), and which rows were changed / boxed in (N,) each.

        ``active`` (N,) marks vehicles flying their law (a stalled one is not: it is nobody's
        cooperative partner and its command is left alone). ``accuracy`` (N,) m: each
        vehicle's reported 1-std position accuracy (the simulator's drawn GPS noise).
        """
        n = len(pos)
        out = np.array(cmd, dtype=float, copy=True)
        out[~np.isfinite(out)] = 0.0  # as the limiter does: a law's NaN never flies
        changed = np.zeros(n, dtype=bool)
        boxed = np.zeros(n, dtype=bool)
        coop = np.array([f is not None for f in self.filters]) & active
        age = np.zeros(n - 1)
        for i, f in enumerate(self.filters):
            if f is None or not active[i]:
                continue
            others = np.arange(n) != i
            acc = None if accuracy is None else accuracy[others]
            own = None if accuracy is None else float(accuracy[i])
            nb = Neighbours(pos[others], vel[others], age, coop[others], acc)
            r = f.filter(pos[i], vel[i], out[i], nb, t, own)
            out[i] = r.velocity
            changed[i], boxed[i] = r.intervened, r.infeasible
        return out, changed, boxed
