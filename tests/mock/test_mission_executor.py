"""MissionExecutor flown in closed loop with the shared dynamics (companion.core.dynamics)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from companion.core.dynamics import KinematicState, make_model, position_hold_velocity
from companion.core.geodesy import GeoOrigin
from companion.core.mission_item import MissionItem
from sitl_mock import mission_executor as mx
from sitl_mock.mission_executor import MissionExecutor, MissionTarget

HOME = GeoOrigin(47.397742, 8.545594, 488.0)
PARAMS = {"NAV_ACC_RAD": 2.0, "MIS_TAKEOFF_ALT": 2.5, "RTL_RETURN_ALT": 20.0, "MPC_XY_CRUISE": 5.0}
NAN = float("nan")


def ll(n: float, e: float) -> tuple[int, int]:
    lat, lon, _ = HOME.to_int7([n, e, 0.0])
    return lat, lon


def wp(seq, n, e, alt, hold=0.0, acc=0.0, yaw=NAN, frame=6, cmd=16, **kw) -> MissionItem:
    x, y = ll(n, e)
    return MissionItem(seq, frame, cmd, param1=hold, param2=acc, param4=yaw, x=x, y=y, z=alt, **kw)


def takeoff(seq, alt) -> MissionItem:
    return MissionItem(seq, 6, 22, current=1 if seq == 0 else 0, param4=NAN, z=alt)


def land(seq, n, e) -> MissionItem:
    x, y = ll(n, e)
    return MissionItem(seq, 6, 21, param4=NAN, x=x, y=y, z=0.0)


@dataclass
class Flight:
    events: list = field(default_factory=list)  # (t, event, pos)
    targets: list = field(default_factory=list)  # (t, MissionTarget, pos)
    t: float = 0.0
    pos: np.ndarray | None = None
    max_alt: float = 0.0

    def reached(self) -> list[int]:
        return [e.seq for _, e, _ in self.events if e.kind == "reached"]

    def time_of(self, kind: str, seq: int, nth: int = 0) -> float:
        ts = [t for t, e, _ in self.events if e.kind == kind and e.seq == seq]
        return ts[nth]

    def pos_at(self, kind: str, seq: int) -> np.ndarray:
        return next(p for _, e, p in self.events if e.kind == kind and e.seq == seq)


def fly(
    ex: MissionExecutor,
    airframe: str = "multicopter",
    t_max: float = 200.0,
    start=(0.0, 0.0, 0.0),
    dt: float = 0.05,
    stop_when_complete: bool = True,
) -> Flight:
    """Fly the executor's targets with a simple position loop over the shared dynamics."""
    model = make_model(airframe)
    st = KinematicState.create(np.array([start], dtype=float))
    if airframe != "multicopter":
        st.airspeed[:] = 15.0
        st.vel[:] = [[15.0, 0.0, 0.0]]
    f = Flight()
    ex.start(0.0, st.pos[0])
    while f.t < t_max:
        pos, vel = st.pos[0].copy(), st.vel[0].copy()
        tgt = ex.step(f.t, pos, vel)
        assert isinstance(tgt, MissionTarget) and tgt.action in mx.ACTIONS
        f.targets.append((f.t, tgt, pos))
        for e in ex.pop_events():
            f.events.append((f.t, e, pos))
        if stop_when_complete and ex.state == mx.STATE_COMPLETE:
            break
        cruise = tgt.speed or 5.0
        if airframe == "multicopter":
            cmd = position_hold_velocity(pos, tgt.position_ned, gain=1.0, max_speed=cruise)
            if tgt.action == "land":
                cmd[2] = 0.7
        else:
            d = tgt.position_ned - pos
            n = np.linalg.norm(d)
            cmd = d / n * 15.0 if n > 1e-6 else vel
        model.step(st, cmd[None, :], dt)
        f.t += dt
        f.max_alt = max(f.max_alt, -st.pos[0, 2])
    f.pos = st.pos[0].copy()
    return f


# ---------------------------------------------------------------- multicopter flights


def test_full_mission_takeoff_waypoints_hold_speed_loiter_land():
    items = [
        takeoff(0, 8.0),
        wp(1, 30.0, 0.0, 8.0, hold=2.0),
        MissionItem(2, 2, 178, param1=1.0, param2=8.0, param3=-1.0),
        wp(3, 30.0, 40.0, 10.0),
        wp(4, 0.0, 40.0, 10.0, hold=3.0, cmd=19),  # LOITER_TIME 3 s
        land(5, 0.0, 40.0),
    ]
    ex = MissionExecutor(items, HOME, PARAMS, "multicopter")
    assert ex.state == mx.STATE_NOT_STARTED
    f = fly(ex)
    assert ex.state == mx.STATE_COMPLETE
    assert f.reached() == [0, 1, 2, 3, 4, 5]
    currents = [e.seq for _, e, _ in f.events if e.kind == "current"]
    assert currents == [0, 1, 2, 3, 4, 5]
    assert f.events[-1][1].kind == "complete"
    # hold 2 s at item 1: reached no earlier than 2 s after arriving within 2 m
    arrive = next(t for t, tg, p in f.targets if tg.seq == 1 and np.hypot(p[0] - 30, p[1]) < 2.0)
    assert f.time_of("reached", 1) - arrive >= 2.0 - 0.06
    # the leg after DO_CHANGE_SPEED asks for 8 m/s, the earlier one for the default (None)
    assert all(tg.speed == 8.0 for _, tg, _ in f.targets if tg.seq == 3)
    assert all(tg.speed is None for _, tg, _ in f.targets if tg.seq == 1 and tg.action == "fly")
    # loiter time: at least 3 s between arrival at item 4 and its reached event
    arrive4 = next(t for t, tg, p in f.targets if tg.seq == 4 and np.hypot(p[0], p[1] - 40) < 2.0)
    assert f.time_of("reached", 4) - arrive4 >= 3.0 - 0.06
    assert np.hypot(f.pos[0], f.pos[1] - 40.0) < 1.0 and -f.pos[2] < 0.35
    assert any(tg.action == "land" for _, tg, _ in f.targets)
    assert f.max_alt < 10.0 + 1.5


def test_acceptance_radius_from_param2_and_default_nav_acc_rad():
    items = [takeoff(0, 5.0), wp(1, 60.0, 0.0, 5.0, acc=12.0), wp(2, 60.0, 60.0, 5.0)]
    f = fly(MissionExecutor(items, HOME, PARAMS, "multicopter"))
    p1 = f.pos_at("reached", 1)
    d1 = math.hypot(p1[0] - 60.0, p1[1])
    assert 8.0 < d1 <= 12.0  # reached as soon as within 12 m, not only at 2 m
    p2 = f.pos_at("reached", 2)
    assert math.hypot(p2[0] - 60.0, p2[1] - 60.0) <= 2.0


def test_do_jump_repeats_then_continues():
    items = [
        takeoff(0, 4.0),
        wp(1, 10.0, 0.0, 4.0),
        wp(2, 10.0, 10.0, 4.0),
        MissionItem(3, 2, 177, param1=1.0, param2=2.0),
        wp(4, 0.0, 0.0, 4.0),
    ]
    f = fly(MissionExecutor(items, HOME, PARAMS, "multicopter"))
    assert f.reached() == [0, 1, 2, 3, 1, 2, 3, 1, 2, 3, 4]


def test_rtl_item_climbs_returns_and_lands_at_home():
    items = [takeoff(0, 5.0), wp(1, 40.0, 30.0, 5.0), MissionItem(2, 2, 20)]
    f = fly(MissionExecutor(items, HOME, PARAMS, "multicopter"))
    assert f.reached() == [0, 1, 2]
    assert f.max_alt >= 20.0 - 0.8  # climbed to RTL_RETURN_ALT first
    assert np.hypot(f.pos[0], f.pos[1]) < 2.5 and -f.pos[2] < 0.35
    actions = [tg.action for _, tg, _ in f.targets if tg.seq == 2]
    assert actions[0] == "rtl" and "land" in actions and actions[-1] == "done"


def test_nav_delay_holds_in_place():
    items = [takeoff(0, 4.0), MissionItem(1, 2, 93, param1=4.0), wp(2, 10.0, 0.0, 4.0)]
    f = fly(MissionExecutor(items, HOME, PARAMS, "multicopter"))
    assert f.time_of("reached", 1) - f.time_of("current", 1) >= 4.0 - 0.06
    held = [p for t, tg, p in f.targets if tg.seq == 1]
    assert max(np.hypot(p[0], p[1]) for p in held) < 0.5


def test_do_set_home_moves_relative_altitudes_and_rtl_target():
    x, y = ll(20.0, 0.0)
    items = [
        takeoff(0, 4.0),
        MissionItem(1, 2, 179, param1=0.0, x=x, y=y, z=HOME.alt_m + 3.0),
        wp(2, 20.0, 20.0, 5.0),  # 5 m above the new home = 8 m above the origin
        MissionItem(3, 2, 20),
    ]
    ex = MissionExecutor(items, HOME, PARAMS, "multicopter")
    f = fly(ex)
    homes = [e for _, e, _ in f.events if e.kind == "home"]
    assert len(homes) == 1 and homes[0].position_ned == pytest.approx((20.0, 0.0, -3.0), abs=0.05)
    leg = [tg.position_ned for _, tg, _ in f.targets if tg.seq == 2]
    assert leg[0] == pytest.approx([20.0, 20.0, -8.0], abs=0.05)
    assert np.hypot(f.pos[0] - 20.0, f.pos[1]) < 2.5  # returned to the new home


def test_absolute_altitude_frames():
    items = [takeoff(0, 4.0), wp(1, 10.0, 0.0, HOME.alt_m + 12.0, frame=5)]
    ex = MissionExecutor(items, HOME, PARAMS, "multicopter")
    f = fly(ex)
    assert f.pos_at("reached", 1)[2] == pytest.approx(-12.0, abs=0.8)


def test_loiter_unlimited_never_completes():
    items = [takeoff(0, 4.0), wp(1, 10.0, 0.0, 4.0, cmd=17), wp(2, 0.0, 0.0, 4.0)]
    ex = MissionExecutor(items, HOME, PARAMS, "multicopter")
    f = fly(ex, t_max=60.0)
    assert ex.state == mx.STATE_ACTIVE and ex.current_seq == 1
    assert f.targets[-1][1].action == "loiter"
    assert np.hypot(f.pos[0] - 10.0, f.pos[1]) < 1.0
    assert f.reached() == [0]


def test_autocontinue_zero_stops_at_waypoint_until_set_current():
    items = [takeoff(0, 4.0), wp(1, 10.0, 0.0, 4.0, autocontinue=0), wp(2, 0.0, 10.0, 4.0)]
    ex = MissionExecutor(items, HOME, PARAMS, "multicopter")
    f = fly(ex, t_max=40.0)
    assert ex.state == mx.STATE_ACTIVE and ex.current_seq == 1 and f.reached() == [0, 1]
    ex.set_current(2, f.t, f.pos)
    assert [e.kind for e in ex.pop_events()] == ["current"]
    tgt = ex.step(f.t, f.pos, np.zeros(3))
    assert tgt.seq == 2 and tgt.position_ned[:2] == pytest.approx([0.0, 10.0], abs=0.05)


def test_takeoff_when_already_above_is_reached_at_once_and_min_takeoff_alt():
    items = [takeoff(0, 1.0), wp(1, 10.0, 0.0, 6.0)]
    ex = MissionExecutor(items, HOME, PARAMS, "multicopter")
    ex.start(0.0, [0.0, 0.0, 0.0])
    tgt = ex.step(0.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert tgt.action == "takeoff" and tgt.position_ned[2] == pytest.approx(-2.5)  # MIS_TAKEOFF_ALT
    ex2 = MissionExecutor(items, HOME, PARAMS, "multicopter")
    ex2.start(0.0, [0.0, 0.0, -6.0])
    tgt = ex2.step(0.0, [0.0, 0.0, -6.0], [0.0, 0.0, 0.0])
    assert tgt.seq == 1 and tgt.action == "fly"
    assert [e.kind for e in ex2.pop_events()] == ["current", "reached", "current"]


def test_pause_resume_and_restart_after_complete():
    items = [takeoff(0, 3.0), wp(1, 5.0, 0.0, 3.0)]
    ex = MissionExecutor(items, HOME, PARAMS, "multicopter")
    ex.start(0.0, [0, 0, 0])
    ex.pause()
    assert ex.state == mx.STATE_PAUSED
    tgt = ex.step(1.0, [0.0, 0.0, -1.0], [0, 0, 0])
    assert tgt.action == "loiter" and tgt.position_ned[2] == pytest.approx(-1.0)
    ex.start(1.0, [0.0, 0.0, -1.0])
    assert ex.state == mx.STATE_ACTIVE and ex.current_seq == 0
    f = fly(ex)
    assert ex.state == mx.STATE_COMPLETE
    assert ex.step(f.t, f.pos, np.zeros(3)).action == "done"
    ex.start(f.t, f.pos)
    assert ex.state == mx.STATE_ACTIVE and ex.current_seq == 0


def test_waypoint_yaw_is_param4_in_radians():
    items = [takeoff(0, 3.0), wp(1, 50.0, 0.0, 3.0, yaw=270.0)]
    ex = MissionExecutor(items, HOME, PARAMS, "multicopter")
    ex.start(0.0, [0.0, 0.0, -3.0])
    tgt = ex.step(0.0, [0.0, 0.0, -3.0], [0.0, 0.0, 0.0])
    assert tgt.seq == 1 and tgt.yaw == pytest.approx(-math.pi / 2)
    ex2 = MissionExecutor([takeoff(0, 3.0), wp(1, 50.0, 0.0, 3.0)], HOME, PARAMS, "mc")
    ex2.start(0.0, [0.0, 0.0, -3.0])
    assert math.isnan(ex2.step(0.0, [0.0, 0.0, -3.0], [0.0, 0.0, 0.0]).yaw)  # vehicle's choice


# ---------------------------------------------------------------- fixed wing


def test_fixed_wing_mission_flies_through_and_rtl_ends_over_home():
    items = [takeoff(0, 30.0), wp(1, 400.0, 0.0, 40.0, hold=5.0), wp(2, 400.0, 400.0, 40.0)]
    items.append(MissionItem(3, 2, 20))
    ex = MissionExecutor(items, HOME, {**PARAMS, "RTL_RETURN_ALT": 50.0}, "fixed_wing")
    f = fly(ex, airframe="fixed_wing", t_max=400.0)
    assert ex.state == mx.STATE_COMPLETE and f.reached() == [0, 1, 2, 3]
    # fixed-wing flies through waypoints (no hover hold) and accepts within its turn radius
    assert f.time_of("reached", 1) - f.time_of("current", 1) < 40.0
    r = ex._acc_radius(items[1])
    assert r > PARAMS["NAV_ACC_RAD"]
    p1 = f.pos_at("reached", 1)
    assert math.hypot(p1[0] - 400.0, p1[1]) <= r
    assert np.hypot(f.pos[0], f.pos[1]) <= r + 1.0
    done = ex.step(f.t, f.pos, np.zeros(3))
    assert done.action == "done" and done.loiter_radius > 0


# ---------------------------------------------------------------- validation


def test_bad_missions_and_inputs_raise_clear_errors():
    with pytest.raises(ValueError, match="DO_JUMP target 9"):
        MissionExecutor([takeoff(0, 3.0), MissionItem(1, 2, 177, param1=9.0)], HOME, PARAMS, "mc")
    with pytest.raises(ValueError, match="empty"):
        MissionExecutor([], HOME, PARAMS, "mc")
    with pytest.raises(ValueError, match="airframe"):
        MissionExecutor([takeoff(0, 3.0)], HOME, PARAMS, "blimp")
    with pytest.raises(ValueError, match="seq"):
        MissionExecutor([takeoff(1, 3.0)], HOME, PARAMS, "mc")
    ex = MissionExecutor([takeoff(0, 3.0)], HOME, PARAMS, "mc")
    with pytest.raises(ValueError, match="finite"):
        ex.start(0.0, [NAN, 0.0, 0.0])
    with pytest.raises(ValueError, match="not in 0..0"):
        ex.set_current(3)
    assert mx.validate_mission([takeoff(0, 3.0)]) == []


def test_jump_loop_without_position_items_stays_bounded():
    items = [
        takeoff(0, 3.0),
        MissionItem(1, 2, 178, param2=3.0),
        MissionItem(2, 2, 177, param1=1.0, param2=-1.0),  # forever
    ]
    ex = MissionExecutor(items, HOME, PARAMS, "mc")
    ex.start(0.0, [0.0, 0.0, -3.0])
    tgt = ex.step(0.0, [0.0, 0.0, -3.0], [0.0, 0.0, 0.0])  # returns despite the endless loop
    assert ex.state == mx.STATE_ACTIVE and tgt.speed == 3.0
    assert len(ex.pop_events()) <= 3 * mx.MAX_INSTANT_ITEMS_PER_STEP


def test_frame_origin_offsets_home_and_all_targets():
    """A vehicle whose home is not the frame origin (a fleet frame) flies the same mission."""
    shift = np.array([100.0, -50.0, 0.0])
    lat, lon, alt = HOME.to_geodetic(shift)
    home_b = GeoOrigin(float(lat), float(lon), float(alt))
    items = [takeoff(0, 6.0), wp(1, 30.0, 10.0, 6.0), MissionItem(2, 2, 20)]
    f_a = fly(MissionExecutor(items, HOME, PARAMS, "multicopter"))
    ex_b = MissionExecutor(items, home_b, PARAMS, "multicopter", frame_origin=HOME)
    assert ex_b.home_ned == pytest.approx(tuple(shift), abs=1e-6)
    f_b = fly(ex_b, start=tuple(shift))
    assert f_a.reached() == f_b.reached() == [0, 1, 2]
    # waypoint 1 is absolute (lat/lon) so both fly to the same spot; RTL returns to each home
    assert f_b.pos_at("reached", 1)[:2] == pytest.approx([30.0, 10.0], abs=2.5)
    assert np.hypot(*(f_b.pos[:2] - shift[:2])) < 2.5
    assert np.hypot(*f_a.pos[:2]) < 2.5


def test_restart_after_complete_repeats_do_jumps():
    items = [
        takeoff(0, 3.0),
        wp(1, 6.0, 0.0, 3.0),
        MissionItem(2, 2, 177, param1=1.0, param2=1.0),
    ]
    ex = MissionExecutor(items, HOME, PARAMS, "multicopter")
    first = fly(ex)
    assert first.reached() == [0, 1, 2, 1, 2]
    ex.start(first.t, first.pos, seq=1)
    again = []
    for _ in range(400):
        ex.step(0.0, [6.0, 0.0, -3.0], [0.0, 0.0, 0.0])
        again += [e.seq for e in ex.pop_events() if e.kind == "reached"]
        if ex.state == mx.STATE_COMPLETE:
            break
    assert again == [1, 2, 1, 2]  # the jump counter was reset for the new run
