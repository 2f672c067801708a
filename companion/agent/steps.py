"""The agent's vehicle steps before and after the formation: upload, take-off, the mode watch,
braking, the end action and the failsafe stop.

Plain coroutines over a ``Vehicle`` and a clock, composed by ``Agent`` (which decides when
each runs and what a stop request or an operator's takeover does to it).
"""

from __future__ import annotations

import contextlib
import logging
import math

from companion.clock import Clock
from companion.mission.schema import Mission
from companion.safety.failsafe import Action
from companion.vehicle import mission_transfer
from companion.vehicle.errors import VehicleError
from companion.vehicle.modes import FlightMode
from companion.vehicle.vehicle import Vehicle

log = logging.getLogger(__name__)
BRAKE_S, BRAKED_MPS = 4.0, 0.3  # at the end of the formation: brake to this, this long at most
# modes the agent itself puts the vehicle in before the formation (anything else: hands off)
OWN_MODES = frozenset(
    {FlightMode.TAKEOFF, FlightMode.HOLD, FlightMode.READY, FlightMode.OFFBOARD, FlightMode.UNKNOWN}
)


async def upload(vehicle: Vehicle, mission: Mission, vid: int) -> None:
    """The vehicle's mission items, geofence and rally points (PX4 then has a fallback plan
    and enforces the fence)."""
    from companion.mission.items import vehicle_items

    items = vehicle_items(mission, vid)
    # an empty list uploads a count of 0, which clears what an earlier mission left behind
    for mtype, lst in ((0, items.mission), (1, items.fence), (2, items.rally)):
        await mission_transfer.upload(vehicle, lst, mtype)


async def takeoff(vehicle: Vehicle, clock: Clock, alt: float, timeout_s: float, vid: int) -> None:
    """PX4's take-off to ``alt`` m (MIS_TAKEOFF_ALT was set before arming), until it is
    (nearly) there or PX4 holds in the air at most of it."""
    await vehicle.takeoff()
    deadline = clock.now() + timeout_s
    while True:
        t = vehicle.telemetry
        if t.relative_alt_m >= alt - 0.7 or (
            t.flight_mode is FlightMode.HOLD and t.in_air and t.relative_alt_m >= 0.6 * alt
        ):
            return
        if clock.now() > deadline:
            raise TimeoutError(f"vehicle {vid}: takeoff to {alt} m not reached")
        if not t.armed and clock.now() > deadline - timeout_s + 3.0:
            raise VehicleError(f"vehicle {vid}: disarmed during takeoff")
        await clock.sleep(0.1)


async def watch_mode(vehicle: Vehicle, clock: Clock) -> str:
    """Returns (why) once the flight mode is one the agent did not command."""
    while True:
        mode = vehicle.telemetry.flight_mode
        if mode not in OWN_MODES:
            return f"mode changed to {mode.value} by operator/PX4 before the formation"
        await clock.sleep(0.05)


async def brake(vehicle: Vehicle, clock: Clock, period: float) -> None:
    """Stop under offboard before handing over: the setpoint stream would otherwise keep
    flying the last (filtered) velocity until PX4 takes the end mode, and PX4's own
    braking is outside the separation filter (campaign finding: a vehicle still closing
    at 2.5 m/s when the route ended stopped 2.9 m from its neighbour, inside keep-out).
    The zero setpoint is streamed every tick: a gap longer than COM_OF_LOSS_T is PX4's
    offboard loss, whose failsafe (then PX4's default RTL: a climb to the return altitude;
    now the mission's offboard_loss_action) is outside the filter too (campaign finding:
    two vehicles stacked 3 m apart climbed into each other)."""
    deadline = clock.now() + BRAKE_S
    while True:
        vehicle.set_velocity_ned(0.0, 0.0, 0.0)
        if clock.now() >= deadline:
            return
        vel = vehicle.telemetry.velocity_ned
        if math.isfinite(vel[0]) and math.hypot(vel[0], vel[1]) < BRAKED_MPS:
            return
        await clock.sleep(period)


async def end_action(vehicle: Vehicle, end: str, land_timeout_s: float) -> None:
    """The mission's end action (hold, rtl or land); waits for the disarm after landing."""
    if end == "hold":
        await vehicle.hold()
        return
    if end == "rtl":
        await vehicle.return_to_launch()
    else:
        await vehicle.land()
    with contextlib.suppress(TimeoutError):
        await vehicle.wait_until(lambda t: not t.armed, land_timeout_s, "disarmed after landing")


async def safe_stop(vehicle: Vehicle, action: Action, vid: int) -> None:
    """Streaming has already stopped (the loop ended); command hold/land, best effort."""
    if not vehicle.telemetry.armed:
        return
    try:
        if action is Action.LAND:
            await vehicle.land()
        elif action is Action.RTL:
            await vehicle.return_to_launch()
        else:
            await vehicle.hold()
    except (VehicleError, TimeoutError) as exc:
        log.error("vehicle %d: failsafe %s command failed: %s", vid, action.value, exc)
