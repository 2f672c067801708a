"""The telemetry an agent reads, and asking PX4 to send just that.

PX4's onboard MAVLink instance streams about 395 messages/s per vehicle by default
(px4-mavlink-behaviour.md; sitl_mock/streams.py has the table): ATTITUDE at 100 Hz,
HIGHRES_IMU, ATTITUDE_QUATERNION, ODOMETRY and more that no part of the agent reads. pymavlink
decodes every one in Python before it can be dropped, which made an agent cost more CPU than a
bare MAVSDK offboard loop (bench/bench_vs_mavsdk.py). The ``lean`` profile stops the streams
the agent never reads and keeps the ones it does at PX4's rates; ``px4`` leaves PX4's defaults
(another program shares the onboard link and needs them).
"""

from __future__ import annotations

import logging
import math
from typing import Protocol

from companion.dialect import mavlink
from companion.vehicle.errors import CommandTimeout, VehicleError

log = logging.getLogger(__name__)

M = mavlink
PROFILES = ("lean", "px4")

# message id -> Hz the agent asks for (0 stops the stream). ATTITUDE is only logged;
# ESTIMATOR_STATUS (its position accuracy sizes the separation filter's margin) stays at 1 Hz.
# The position streams (POSITION_RATES) follow the control loop instead.
LEAN_RATES: dict[int, float] = {  # asked in this order: the heaviest streams stop first
    M.MAVLINK_MSG_ID_ATTITUDE: 5.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 0.0,
    M.MAVLINK_MSG_ID_HIGHRES_IMU: 0.0,
    M.MAVLINK_MSG_ID_ODOMETRY: 0.0,
    M.MAVLINK_MSG_ID_ALTITUDE: 0.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 0.0,
    M.MAVLINK_MSG_ID_TIMESYNC: 0.0,
    M.MAVLINK_MSG_ID_ATTITUDE_TARGET: 0.0,
    M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 0.0,
    M.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT: 0.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 0.0,
    M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 1.0,
}

# The agent's position comes from GLOBAL_POSITION_INT and its velocity from LOCAL_POSITION_NED,
# each read once per control tick: PX4's onboard rates (50 / 30 Hz) are asked down to the
# control rate (never up). Above it, two of every three samples were decoded and overwritten
# unread: about 40 % of the messages an agent decoded at 20 Hz (the agent campaign's profile).
POSITION_RATES: dict[int, float] = {
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 50.0,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0,
}


def lean_rates(control_hz: float | None = None) -> dict[int, float]:
    """The lean profile's requests; ``control_hz`` (the agent's loop) caps the position
    streams, None leaves them at PX4's rates (not asked)."""
    rates = dict(LEAN_RATES)
    if control_hz is not None:
        if not (math.isfinite(control_hz) and control_hz > 0):
            raise ValueError(f"telemetry streams: control rate must be > 0 Hz, got {control_hz}")
        for msg_id, px4_hz in POSITION_RATES.items():
            if control_hz < px4_hz:
                rates[msg_id] = float(control_hz)
    return rates


class RateSetter(Protocol):
    async def set_message_rate(self, msg_id: int | str, rate_hz: float) -> None: ...


async def request_streams(
    vehicle: RateSetter, profile: str, sysid: int, control_hz: float | None = None
) -> list[str]:
    """Apply ``profile`` (``control_hz``: see ``lean_rates``); returns the streams PX4 refused (the flight goes on with its
    defaults for those: more CPU, nothing unsafe). Unknown profiles are a ValueError.

    One request at a time (a COMMAND_ACK names only the command, so two in flight could not
    be told apart), each with the vehicle's ACK timeout and retries. A request that no ACK
    answers ends the set-up: a vehicle (or a router) that does not answer
    SET_MESSAGE_INTERVAL would otherwise hold the agent for timeout x retries per stream."""
    if profile not in PROFILES:
        raise ValueError(f"telemetry streams: unknown profile {profile!r}; known: {PROFILES}")
    if profile == "px4":
        return []
    refused: list[str] = []
    todo = list(lean_rates(control_hz).items())
    for k, (msg_id, hz) in enumerate(todo):
        name = M.mavlink_map[msg_id].msgname
        try:
            await vehicle.set_message_rate(msg_id, hz)
        except CommandTimeout as exc:  # unanswered: the rest would be too
            refused.append(f"{name}: {exc}")
            refused += [f"{M.mavlink_map[m].msgname}: not asked" for m, _ in todo[k + 1 :]]
            break
        except VehicleError as exc:  # denied: named and logged, the next is asked
            refused.append(f"{name}: {exc}")
    if refused:
        log.warning(
            "vehicle %d: PX4 kept its default rate for %d stream(s): %s",
            sysid,
            len(refused),
            "; ".join(refused),
        )
    return refused
