"""Safety between the guidance law and the link: setpoint limits and failsafe decisions."""

from companion.safety.failsafe import Action, FailsafeConfig, Verdict
from companion.safety.limits import ClipReport, SetpointLimits

__all__ = ["Action", "ClipReport", "FailsafeConfig", "SetpointLimits", "Verdict"]
