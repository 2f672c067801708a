"""PX4's default message streams per MAVLink instance mode, and a rate scheduler.

Rates are PX4's ``mavlink_main.cpp`` defaults for an *onboard* instance and for a *normal*
(GCS) instance, with PX4 SITL's start-up overrides on the GCS port (the px4-rc.mavlink
script raises ATTITUDE, LOCAL_POSITION_NED and GLOBAL_POSITION_INT to 50 Hz there, which
is what was measured on real SITL). SET_MESSAGE_INTERVAL changes one link's rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from companion.dialect import mavlink as mavlink2

M = mavlink2

# message id -> (onboard Hz, normal Hz); 0 = not streamed by default on that mode.
DEFAULT_RATES: dict[int, tuple[float, float]] = {
    M.MAVLINK_MSG_ID_HEARTBEAT: (1.0, 1.0),
    M.MAVLINK_MSG_ID_ATTITUDE: (100.0, 15.0),
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: (50.0, 10.0),
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: (30.0, 1.0),
    M.MAVLINK_MSG_ID_ODOMETRY: (30.0, 0.0),
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: (50.0, 5.0),
    M.MAVLINK_MSG_ID_HIGHRES_IMU: (50.0, 0.0),
    M.MAVLINK_MSG_ID_ALTITUDE: (10.0, 1.0),
    M.MAVLINK_MSG_ID_VFR_HUD: (10.0, 4.0),
    M.MAVLINK_MSG_ID_SYS_STATUS: (5.0, 1.0),
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: (5.0, 1.0),
    M.MAVLINK_MSG_ID_GPS_RAW_INT: (8.0, 5.0),
    M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: (1.0, 1.0),
    M.MAVLINK_MSG_ID_HOME_POSITION: (0.5, 0.5),
    M.MAVLINK_MSG_ID_BATTERY_STATUS: (0.5, 0.5),
    M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: (1.0, 0.5),
    M.MAVLINK_MSG_ID_TIMESYNC: (10.0, 0.0),
    M.MAVLINK_MSG_ID_PING: (1.0, 0.1),
    M.MAVLINK_MSG_ID_SYSTEM_TIME: (1.0, 1.0),
    M.MAVLINK_MSG_ID_ATTITUDE_TARGET: (10.0, 2.0),
    M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: (10.0, 1.5),
    M.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT: (10.0, 1.0),
    M.MAVLINK_MSG_ID_MISSION_CURRENT: (1.0, 1.0),
    # events protocol: the newest sequence, so a client can REQUEST_EVENT what it missed
    M.MAVLINK_MSG_ID_CURRENT_EVENT_SEQUENCE: (1.0, 1.0),
}

# PX4 SITL raises these on its GCS port (px4-rc.mavlink "mavlink stream -r 50 ...").
SITL_GCS_OVERRIDES: dict[int, float] = {
    M.MAVLINK_MSG_ID_ATTITUDE: 50.0,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 50.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 50.0,
}

ONBOARD = "onboard"
NORMAL = "normal"


def default_rate(msgid: int, kind: str, sitl_gcs: bool = True) -> float:
    rates = DEFAULT_RATES.get(msgid)
    if rates is None:
        return 0.0
    if kind == ONBOARD:
        return rates[0]
    if sitl_gcs and msgid in SITL_GCS_OVERRIDES:
        return SITL_GCS_OVERRIDES[msgid]
    return rates[1]


# PX4's mavlink main loop never runs faster than MAVLINK_MIN_INTERVAL (1500 µs, mavlink_main),
# and a stream sends at most once per loop: no stream outruns ~667 Hz, whatever was asked.
MIN_INTERVAL_S = 0.0015


@dataclass(slots=True)
class Stream:
    msgid: int
    interval: float  # s between messages sent; <= 0 means off
    next_due: float = 0.0
    requested: float | None = None  # s asked by SET_MESSAGE_INTERVAL (reported back), if set


class StreamScheduler:
    """Which streams are due on one link; rates are ceilings kept without drift.

    A stream faster than the physics tick (ATTITUDE at 100 Hz on 50 Hz physics) sends up to
    ``ceil(physics_period / interval)`` messages per tick, each stamped at its slot in that
    tick. A tick that comes later than that (the process was starved) never catches up with a
    burst of copies of the current state under earlier timestamps: it sends one message, the
    current sample at the current time, and counts the messages it could not send in
    ``late``, as a loaded PX4 sends fewer messages rather than old ones.
    """

    physics_period = 0.02  # s; the fleet sets its own (FleetConfig.physics_hz)

    def __init__(self, kind: str, now: float, sitl_gcs: bool = True) -> None:
        self.kind = kind
        self.sitl_gcs = sitl_gcs
        self.restart(now)

    def restart(self, now: float) -> None:
        """Default rates from ``now`` (boot, reboot); the fleet's physics_period is kept."""
        kind, sitl_gcs = self.kind, self.sitl_gcs
        self.streams: dict[int, Stream] = {}
        for msgid in DEFAULT_RATES:
            hz = default_rate(msgid, kind, sitl_gcs)
            if hz > 0:
                self.streams[msgid] = Stream(msgid, 1.0 / hz, now)
        self._active: list[Stream] = list(self.streams.values())
        self.late = 0  # messages not sent because a tick came late
        self.late_by: dict[int, int] = {}  # the same, per msgid

    def _refresh(self) -> None:
        self._active = [s for s in self.streams.values() if s.interval > 0]

    def interval_us(self, msgid: int) -> int:
        """For MESSAGE_INTERVAL: µs, -1 when off (MAVLink convention)."""
        s = self.streams.get(msgid)
        if s is None or s.interval <= 0:
            return -1
        return int(round((s.requested or s.interval) * 1e6))

    def set_interval(self, msgid: int, interval_us: float, now: float) -> None:
        """SET_MESSAGE_INTERVAL semantics: <0 stop, 0 default, >0 interval in µs."""
        if interval_us < 0:
            interval = 0.0
        elif interval_us == 0:
            hz = default_rate(msgid, self.kind, self.sitl_gcs)
            interval = 1.0 / hz if hz > 0 else 0.0
        else:
            interval = interval_us * 1e-6
        requested = interval if interval > 0 else None
        interval = max(interval, MIN_INTERVAL_S) if interval > 0 else 0.0
        s = self.streams.get(msgid)
        if s is None:
            s = Stream(msgid, interval, now, requested)
            self.streams[msgid] = s
        else:
            s.interval, s.requested = interval, requested
            s.next_due = now
        self._refresh()

    def due(self, now: float) -> list[tuple[int, int]]:
        """(msgid, count) for each stream due at ``now``; advances its schedule."""
        out: list[tuple[int, int]] = []
        for s in self._active:
            if now + 1e-9 < s.next_due:  # float round-off must not skip a slot
                continue
            interval = s.interval
            # the epsilon keeps float round-off (0.06 - 0.05 < 0.01) from losing a message
            n = int((now - s.next_due) / interval + 1e-6) + 1
            if n > max(1, math.ceil(self.physics_period / interval - 1e-6)):
                self.late += n - 1  # late tick: one fresh sample, the rest are counted lost
                self.late_by[s.msgid] = self.late_by.get(s.msgid, 0) + n - 1
                n = 1
                s.next_due = now + interval
            else:
                s.next_due += n * interval
            out.append((s.msgid, n))
        return out
