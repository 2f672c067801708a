"""Flies an uploaded mission the way PX4's navigator does, one position target per step.

The executor knows nothing about sockets or vehicle dynamics: each ``step`` gets the
vehicle's position and velocity (local NED about ``home``) and returns a ``MissionTarget``
(where to go, how fast, which yaw, and what kind of motion). The vehicle turns that into a
velocity command for ``companion.core.dynamics``, and turns ``pop_events()`` into
MISSION_CURRENT / MISSION_ITEM_REACHED. The same executor serves the offline simulator.

Altitudes of relative frames (3, 6) are above the current home; absolute frames (0, 5) are
AMSL. An item with lat = lon = 0 means "here" (no position given). The ground is flat at the
origin's altitude (z = 0), where landings end.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from companion.core.geodesy import GeoOrigin
from companion.core.geometry import wrap_pi
from companion.core.mission_item import MISSION_TYPE_MISSION, MissionItem
from sitl_mock.mission_rules import (
    CMD_DELAY,
    CMD_DO_CHANGE_SPEED,
    CMD_DO_JUMP,
    CMD_DO_SET_HOME,
    CMD_LAND,
    CMD_LOITER_TIME,
    CMD_LOITER_UNLIM,
    CMD_RETURN_TO_LAUNCH,
    CMD_TAKEOFF,
    CMD_WAYPOINT,
    FRAME_GLOBAL_RELATIVE_ALT,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    FRAME_MISSION,
)
from sitl_mock.rtl import descend_altitude, return_altitude

GRAVITY = 9.80665

# MISSION_CURRENT.mission_state (MISSION_STATE enum)
STATE_NO_MISSION = 1
STATE_NOT_STARTED = 2
STATE_ACTIVE = 3
STATE_PAUSED = 4
STATE_COMPLETE = 5

ACTIONS = frozenset({"fly", "takeoff", "land", "rtl", "loiter", "done"})
POSITION_COMMANDS = frozenset(
    {CMD_WAYPOINT, CMD_LOITER_UNLIM, CMD_LOITER_TIME, CMD_LAND, CMD_TAKEOFF}
)
MULTICOPTER = ("multicopter", "quadrotor", "mc")
FIXED_WING = ("fixed_wing", "fixedwing", "fw", "plane")
MAX_INSTANT_ITEMS_PER_STEP = 64  # bounds a DO_JUMP loop with no position item in it

DEFAULTS = {
    "NAV_ACC_RAD": 2.0,
    "NAV_MC_ALT_RAD": 0.8,
    "NAV_FW_ALT_RAD": 10.0,
    "NAV_LOITER_RAD": 80.0,
    "MIS_TAKEOFF_ALT": 2.5,
    "RTL_RETURN_ALT": 60.0,  # PX4's parameter defaults; a vehicle passes its own (30 / 10)
    "RTL_DESCEND_ALT": 30.0,
    "RTL_MIN_DIST": 10.0,
    "RTL_CONE_ANG": 45.0,
    "RTL_LOITER_RAD": 80.0,
    "FW_AIRSPD_TRIM": 15.0,
    "FW_R_LIM": 50.0,
}
LANDED_ALT_M = 0.3  # ground heuristic when the vehicle does not say it has landed
LANDED_VZ = 0.3


@dataclass
class MissionTarget:
    """What the vehicle should do now. ``speed`` None = its default cruise speed."""

    position_ned: np.ndarray  # (3,)
    speed: float | None
    yaw: float  # rad, NaN = vehicle's choice (PX4: face the direction of travel)
    action: str  # one of ACTIONS
    loiter_radius: float = 0.0  # for fixed-wing loiters; 0 = hover / none
    seq: int = -1  # the item being flown


@dataclass(frozen=True)
class MissionEvent:
    """``current``: seq became the current item; ``reached``: seq was reached/done;
    ``home``: DO_SET_HOME moved home to ``position_ned``; ``complete``: mission finished."""

    kind: str
    seq: int
    position_ned: tuple[float, float, float] | None = None


def validate_mission(items: Sequence[MissionItem]) -> list[str]:
    """Problems that make PX4 refuse to start a mission (empty list = flyable)."""
    problems = []
    if not items:
        problems.append("mission is empty")
    for i, it in enumerate(items):
        if it.seq != i:
            problems.append(f"item {i} has seq {it.seq}")
        if it.mission_type != MISSION_TYPE_MISSION:
            problems.append(f"item {i} has mission_type {it.mission_type}, expected 0")
        if it.command == CMD_DO_JUMP and not (
            math.isfinite(it.param1) and 0 <= int(it.param1) < len(items)
        ):
            problems.append(f"item {i}: DO_JUMP target {it.param1} not in 0..{len(items) - 1}")
    return problems


def _yaw_rad(deg: float) -> float:
    if not math.isfinite(deg):
        return math.nan
    return float(wrap_pi(math.radians(deg)))


class MissionExecutor:
    """PX4-like mission flight: takeoff, waypoints with acceptance and hold, loiters, land,
    RTL, change speed, jumps, delays, set home."""

    def __init__(
        self,
        items: Sequence[MissionItem],
        home: GeoOrigin,
        params: Mapping[str, float],
        airframe: str = "multicopter",
        frame_origin: GeoOrigin | None = None,
    ) -> None:
        """``home``: where relative altitudes and RTL refer to. Positions passed to ``start``/
        ``step`` (and targets returned) are NED about ``frame_origin`` when given (e.g. a
        fleet frame where home is not at 0,0,0), else about ``home`` itself."""
        problems = validate_mission(items)
        if problems:
            raise ValueError("mission not flyable: " + "; ".join(problems))
        if airframe in MULTICOPTER:
            self.fixed_wing = False
        elif airframe in FIXED_WING:
            self.fixed_wing = True
        else:
            raise ValueError(f"unknown airframe {airframe!r} (use 'multicopter' or 'fixed_wing')")
        self.items = list(items)
        self.origin = frame_origin if frame_origin is not None else home
        self.p = {k: float(params.get(k, v)) for k, v in DEFAULTS.items()}
        self.home_ned = (0.0, 0.0, 0.0)
        if frame_origin is not None:
            h = frame_origin.to_ned(home.lat_deg, home.lon_deg, home.alt_m).reshape(3)
            self.home_ned = (float(h[0]), float(h[1]), float(h[2]))
        self.state = STATE_NOT_STARTED
        self.current_seq = next((it.seq for it in self.items if it.current), 0)
        self.speed: float | None = None
        self._events: list[MissionEvent] = []
        self._jumps: dict[int, int] = {}
        self._phase = ""
        self._target = (0.0, 0.0, 0.0)
        self._hold_until = math.inf
        self._last_pos = (0.0, 0.0, 0.0)
        self._action = "loiter"
        self._radius = 0.0
        self._yaw = math.nan

    # ------------------------------------------------------------------ control

    def start(self, now: float, pos_ned, seq: int | None = None) -> None:
        """Start or resume (Mission mode entered). A finished mission restarts from item 0."""
        pos = self._pos(pos_ned)
        if seq is not None:
            self._check_seq(seq)
        if self.state == STATE_COMPLETE:
            self.current_seq = 0
            self._jumps.clear()  # a new run repeats its DO_JUMPs again
        if seq is not None:
            self.current_seq = seq
        self.state = STATE_ACTIVE
        self._enter(self.current_seq, now, pos)

    def pause(self) -> None:
        """Mission mode left (Hold, RTL, offboard...): keep the current item for a resume."""
        if self.state == STATE_ACTIVE:
            self.state = STATE_PAUSED

    def set_current(self, seq: int, now: float | None = None, pos_ned=None) -> None:
        """MISSION_SET_CURRENT: jump to ``seq`` (flown at once when active)."""
        self._check_seq(seq)
        self.current_seq = seq
        if self.state == STATE_COMPLETE:
            self.state = STATE_NOT_STARTED
        if self.state == STATE_ACTIVE and now is not None and pos_ned is not None:
            self._enter(seq, now, self._pos(pos_ned))
        else:
            self._phase = ""
            self._events.append(MissionEvent("current", seq))

    def pop_events(self) -> list[MissionEvent]:
        out, self._events = self._events, []
        return out

    # ------------------------------------------------------------------ stepping

    def step(self, now: float, pos_ned, vel_ned, landed: bool | None = None) -> MissionTarget:
        """Advance the mission given the vehicle's state; returns where to fly now."""
        pos = self._pos(pos_ned)
        vel = np.asarray(vel_ned, dtype=float).reshape(3)
        self._last_pos = pos
        if self.state != STATE_ACTIVE:
            if self.state == STATE_COMPLETE:
                return self._out("done")
            return MissionTarget(np.array(pos), None, math.nan, "loiter", self._loiter_r(), -1)
        if not self._phase:
            self._enter(self.current_seq, now, pos)
        if landed is None:
            landed = -pos[2] <= LANDED_ALT_M and abs(vel[2]) < LANDED_VZ
        on_ground = landed
        for _ in range(MAX_INSTANT_ITEMS_PER_STEP):
            if self.state != STATE_ACTIVE:
                break
            if not self._update(now, pos, on_ground):
                break
        if self.state == STATE_COMPLETE:
            return self._out("done")
        return self._out(self._action)

    def _out(self, action: str) -> MissionTarget:
        speed = None if action in ("takeoff", "land", "done") else self.speed
        radius = self._radius if action in ("loiter", "done") else 0.0
        return MissionTarget(
            np.array(self._target), speed, self._yaw, action, radius, self.current_seq
        )

    # ------------------------------------------------------------------ item logic

    def _enter(self, seq: int, now: float, pos: tuple[float, float, float]) -> None:
        """Make ``seq`` the current item and set up its first phase."""
        self.current_seq = seq
        self._events.append(MissionEvent("current", seq))
        it = self.items[seq]
        self._hold_until = math.inf
        self._yaw = math.nan
        self._radius = 0.0
        cmd = it.command
        if it.frame == FRAME_MISSION and cmd not in (CMD_RETURN_TO_LAUNCH, CMD_DELAY):
            self._target = pos  # DO_* items run at once; hold position meanwhile
            self._radius = self._loiter_r()
            self._set("instant", "loiter")
            return
        if cmd == CMD_TAKEOFF:
            alt = self._alt_above_home(it)
            alt = max(self.p["MIS_TAKEOFF_ALT"], alt if alt is not None else 0.0)
            n, e = pos[0], pos[1]
            if self.fixed_wing:
                hor = self._horizontal(it)
                n, e = hor if hor is not None else (pos[0] + 1000.0, pos[1])
            self._target = (n, e, self.home_ned[2] - alt)
            self._yaw = _yaw_rad(it.param4)
            self._set("takeoff", "takeoff")
        elif cmd in (CMD_WAYPOINT, CMD_LOITER_UNLIM, CMD_LOITER_TIME):
            self._target = self._item_position(it, pos)
            if cmd != CMD_LOITER_TIME:
                self._yaw = _yaw_rad(it.param4)
            self._set("approach", "fly")
        elif cmd == CMD_LAND:
            tgt = self._item_position(it, pos)
            self._target = (tgt[0], tgt[1], pos[2])
            self._yaw = _yaw_rad(it.param4)
            if math.hypot(tgt[0] - pos[0], tgt[1] - pos[1]) <= self._acc_radius(it):
                self._start_descent(pos)
            else:
                self._set("land_approach", "fly")
        elif cmd == CMD_RETURN_TO_LAUNCH:
            self._start_rtl(pos)
        elif cmd == CMD_DELAY:
            delay = it.param1 if math.isfinite(it.param1) and it.param1 > 0 else 0.0
            self._target = pos
            self._hold_until = now + delay
            self._radius = self._loiter_r()
            self._set("hold", "loiter")
        else:  # e.g. DO_SET_ROI in a global frame: nothing to fly
            self._target = pos
            self._set("instant", "loiter")

    def _set(self, phase: str, action: str) -> None:
        self._phase = phase
        self._action = action

    def _update(self, now: float, pos, on_ground: bool) -> bool:
        """Run the current phase once; True when an instant transition happened (go again)."""
        it = self.items[self.current_seq]
        ph = self._phase
        if ph == "instant":
            return self._do_instant(it, now, pos)
        if ph == "takeoff":
            if -(pos[2] - self.home_ned[2]) >= -(self._target[2] - self.home_ned[2]) - (
                self._takeoff_alt_rad()
            ):
                return self._reached(it, now, pos)
            return False
        if ph in ("approach", "land_approach"):
            if self._at(pos, self._target, self._acc_radius(it), check_alt=ph == "approach"):
                if ph == "land_approach":
                    self._start_descent(pos)
                    return False
                if it.command == CMD_LOITER_UNLIM:
                    self._radius = self._loiter_r(it.param3)
                    self._set("loiter_forever", "loiter")
                    return False
                hold = it.param1 if math.isfinite(it.param1) and it.param1 > 0 else 0.0
                if self.fixed_wing and it.command == CMD_WAYPOINT:
                    hold = 0.0  # PX4 fixed-wing flies through waypoints
                self._radius = self._loiter_r(it.param3 if it.command == CMD_LOITER_TIME else 0.0)
                self._hold_until = now + hold
                self._set("hold", "loiter" if hold > 0 else self._action)
                return self._update(now, pos, on_ground) if hold <= 0 else False
            return False
        if ph == "hold":
            if now >= self._hold_until:
                return self._reached(it, now, pos)
            return False
        if ph == "descend":
            if on_ground:
                return self._reached(it, now, pos)
            return False
        if ph == "rtl_climb":
            if -pos[2] >= -self._target[2] - self._alt_rad():
                h = self.home_ned
                self._target = (h[0], h[1], self._target[2])
                self._set("rtl_return", "rtl")
            return False
        if ph == "rtl_return":
            if self._at(pos, self._target, self._acc_radius(None), check_alt=False):
                if self.fixed_wing:
                    self._radius = self.p["RTL_LOITER_RAD"]
                    return self._reached(it, now, pos)
                # PX4 descends to the loiter altitude first, then lands (rtl.py)
                h = self.home_ned
                down = descend_altitude(h[2] - self._target[2], self.p)
                self._target = (self._target[0], self._target[1], h[2] - down)
                self._set("rtl_descend", "rtl")
            return False
        if ph == "rtl_descend":
            if pos[2] >= self._target[2] - self._alt_rad():
                self._start_descent(pos)
            return False
        if ph == "loiter_forever" or ph == "stopped":
            return False
        raise AssertionError(f"unknown phase {ph!r}")

    def _do_instant(self, it: MissionItem, now: float, pos) -> bool:
        cmd = it.command
        if cmd == CMD_DO_JUMP:
            target = int(it.param1)
            repeat = int(it.param2) if math.isfinite(it.param2) else 0
            done = self._jumps.get(it.seq, 0)
            self._events.append(MissionEvent("reached", it.seq))
            if repeat < 0 or done < repeat:
                self._jumps[it.seq] = done + 1
                self._enter(target, now, pos)
                return True
            return self._advance(now, pos)
        if cmd == CMD_DO_CHANGE_SPEED:
            v = it.param2
            if math.isfinite(v):
                if v > 0:
                    self.speed = float(v)
                elif int(round(v)) == -2:
                    self.speed = None
        elif cmd == CMD_DO_SET_HOME:
            if (math.isfinite(it.param1) and int(it.param1) == 1) or (it.x == 0 and it.y == 0):
                self.home_ned = (pos[0], pos[1], pos[2])
            else:
                ned = self.origin.from_int7(it.x, it.y, it.z)
                self.home_ned = (float(ned[0]), float(ned[1]), float(ned[2]))
            self._events.append(MissionEvent("home", it.seq, self.home_ned))
        return self._reached(it, now, pos)

    def _reached(self, it: MissionItem, now: float, pos) -> bool:
        self._events.append(MissionEvent("reached", it.seq))
        if not it.autocontinue and it.command in POSITION_COMMANDS and it.command != CMD_LAND:
            self._radius = self._loiter_r()
            self._set("stopped", "loiter")  # PX4 waits here until told to go on
            return False
        return self._advance(now, pos)

    def _advance(self, now: float, pos) -> bool:
        nxt = self.current_seq + 1
        if nxt >= len(self.items):
            self.state = STATE_COMPLETE
            self._phase = "done"
            if not self._radius:
                self._radius = self._loiter_r()
            self._target = self._target if self._action not in ("land",) else pos
            self._events.append(MissionEvent("complete", self.current_seq))
            return False
        self._enter(nxt, now, pos)
        return True

    def _start_descent(self, pos) -> None:
        # The mock's ground is flat at the origin's altitude (NED z = 0).
        self._target = (self._target[0], self._target[1], 0.0)
        self._set("descend", "land")

    def _start_rtl(self, pos) -> None:
        h = self.home_ned
        alt = -(pos[2] - h[2])
        dist = math.hypot(pos[0] - h[0], pos[1] - h[1])
        ret_alt = return_altitude(dist, alt, self.p, fixed_wing=self.fixed_wing)
        self._target = (pos[0], pos[1], h[2] - ret_alt)
        self._set("rtl_climb", "rtl")

    # ------------------------------------------------------------------ geometry helpers

    def _horizontal(self, it: MissionItem) -> tuple[float, float] | None:
        if it.x == 0 and it.y == 0:
            return None
        ned = self.origin.from_int7(it.x, it.y, self.origin.alt_m)
        return float(ned[0]), float(ned[1])

    def _alt_above_home(self, it: MissionItem) -> float | None:
        if not math.isfinite(it.z):
            return None
        if it.frame in (FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT):
            return float(it.z)
        return float(it.z) - (self.origin.alt_m - self.home_ned[2])

    def _item_position(self, it: MissionItem, pos) -> tuple[float, float, float]:
        hor = self._horizontal(it)
        alt = self._alt_above_home(it)
        n, e = hor if hor is not None else (pos[0], pos[1])
        d = self.home_ned[2] - alt if alt is not None else pos[2]
        return (n, e, d)

    def _acc_radius(self, it: MissionItem | None) -> float:
        r = self.p["NAV_ACC_RAD"]
        if (
            it is not None
            and math.isfinite(it.param2)
            and it.param2 > 0
            and it.command == CMD_WAYPOINT
        ):
            r = it.param2
        if self.fixed_wing:  # cannot turn tighter than v^2 / (g tan(roll limit))
            v = self.p["FW_AIRSPD_TRIM"]
            r = max(r, v * v / (GRAVITY * math.tan(math.radians(self.p["FW_R_LIM"]))))
        return r

    def _alt_rad(self) -> float:
        return self.p["NAV_FW_ALT_RAD"] if self.fixed_wing else self.p["NAV_MC_ALT_RAD"]

    def _takeoff_alt_rad(self) -> float:
        if not self.fixed_wing:
            return self.p["NAV_MC_ALT_RAD"]
        alt = -(self._target[2] - self.home_ned[2])
        return min(self.p["NAV_FW_ALT_RAD"], max(1.0, 0.2 * alt))

    def _loiter_r(self, item_radius: float = 0.0) -> float:
        if not self.fixed_wing:
            return 0.0
        if math.isfinite(item_radius) and abs(item_radius) > 1.0:
            return abs(item_radius)
        return self.p["NAV_LOITER_RAD"]

    def _at(self, pos, tgt, radius: float, check_alt: bool) -> bool:
        if math.hypot(pos[0] - tgt[0], pos[1] - tgt[1]) > radius:
            return False
        return not check_alt or abs(pos[2] - tgt[2]) <= self._alt_rad()

    def _check_seq(self, seq: int) -> None:
        if not 0 <= seq < len(self.items):
            raise ValueError(f"mission item {seq} not in 0..{len(self.items) - 1}")

    @staticmethod
    def _pos(pos_ned) -> tuple[float, float, float]:
        p = np.asarray(pos_ned, dtype=float).reshape(3)
        if not np.all(np.isfinite(p)):
            raise ValueError(f"position must be finite, got {p.tolist()}")
        return (float(p[0]), float(p[1]), float(p[2]))
