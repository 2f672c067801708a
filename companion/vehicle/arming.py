"""Arming from whatever state a real vehicle was left in, with PX4's reasons when it refuses.

PX4 keeps a "mode after disarming" (reference 10): after the agent's LAND from OFFBOARD and
the auto-disarm, the vehicle sits in OFFBOARD again, and arming there without a setpoint
stream is refused (TEMPORARILY_REJECTED). An operator may also have left it in Mission, RTL
or Land. Section 10.1 measured two ways out; we take **Hold first, then arm**:

- one rule for every bad mode (OFFBOARD, MISSION, RTL, LAND), not a special case for OFFBOARD;
- the vehicle stays on the ground in Hold after arming, and the agent's takeoff is PX4's own
  AUTO.TAKEOFF; arming in OFFBOARD behind a stream instead lifts off in OFFBOARD 1.8 s later
  ("Takeoff detected"), driven by a stream that must not stop until the formation starts;
- no setpoint stream runs while the vehicle is disarmed on the ground, so a companion that
  dies there leaves no armed vehicle waiting for a stream (no offboard-loss failsafe).

``arm_when_ready`` retries a TEMPORARILY_REJECTED arm with backoff until its deadline (the
``--ready-timeout``); each refusal carries PX4's words and a pilot's sentence
(``errors.CommandDenied``), and the final error says how long it tried.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from companion.dialect import mavlink
from companion.vehicle.errors import CommandDenied, ParamError, VehicleError

if TYPE_CHECKING:
    from companion.vehicle.vehicle import Vehicle

log = logging.getLogger(__name__)


class ArmRefused(VehicleError):
    """PX4 kept refusing to arm until the deadline; ``last`` is the final refusal."""

    def __init__(self, last: CommandDenied, attempts: int, elapsed_s: float) -> None:
        self.last, self.attempts, self.elapsed_s = last, attempts, elapsed_s
        self.said, self.hints = last.said, last.hints
        tries = f"{attempts} tries" if attempts > 1 else "1 try"
        super().__init__(f"{last} [gave up after {tries} over {elapsed_s:.1f} s]")


async def reworded(v: Vehicle, exc: CommandDenied) -> CommandDenied:
    """The refusal with the facts a pilot needs looked up (NAV_DLL_ACT for a lost GCS)."""
    if "gcs_lost" not in exc.hints:
        return exc
    try:
        act = await v.get_param("NAV_DLL_ACT", timeout_s=0.3, retries=2)
    except ParamError:
        return exc
    return exc.with_context({"NAV_DLL_ACT": act})


async def arm_when_ready(
    v: Vehicle,
    timeout_s: float,
    *,
    first_delay_s: float = 0.5,
    max_delay_s: float = 4.0,
) -> int:
    """Arm (leaving a mode that cannot arm first); retry TEMPORARILY_REJECTED with doubling
    delays until ``timeout_s`` has passed. Returns the number of tries; raises ArmRefused
    (or the CommandDenied of a final DENIED/FAILED) with PX4's reason in pilot words."""
    t0 = v.clock.now()
    delay = first_delay_s
    attempt = 0
    while True:
        attempt += 1
        try:
            await v.arm()
            if attempt > 1:
                log.warning("sysid %d: armed on try %d", v.sysid, attempt)
            return attempt
        except CommandDenied as exc:
            if exc.command != mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
                raise  # the mode change before arming was refused: its own words say why
            exc = await reworded(v, exc)
            elapsed = v.clock.now() - t0
            if exc.result != mavlink.MAV_RESULT_TEMPORARILY_REJECTED:
                raise exc from None
            if elapsed + delay > timeout_s:
                raise ArmRefused(exc, attempt, elapsed) from None
            log.warning(
                "sysid %d: arm try %d refused, again in %.1f s: %s", v.sysid, attempt, delay, exc
            )
        await v.clock.sleep(delay)
        delay = min(2.0 * delay, max_delay_s)
