"""Vehicle control over MAVLink: typed async commands, telemetry, parameters, missions."""

from companion.core.mission_item import MissionItem
from companion.vehicle.arming import ArmRefused, arm_when_ready
from companion.vehicle.errors import (
    CommandDenied,
    CommandTimeout,
    ModeChangeFailed,
    NotConnected,
    ParamError,
    VehicleError,
)
from companion.vehicle.mission_transfer import MissionTransferError, MissionVerifyError
from companion.vehicle.modes import FlightMode, decode_custom_mode, encode_custom_mode, parse_mode
from companion.vehicle.telemetry import Health, Telemetry
from companion.vehicle.vehicle import Subscription, Vehicle

__all__ = [
    "ArmRefused",
    "CommandDenied",
    "CommandTimeout",
    "FlightMode",
    "Health",
    "MissionItem",
    "MissionTransferError",
    "MissionVerifyError",
    "ModeChangeFailed",
    "NotConnected",
    "ParamError",
    "Subscription",
    "Telemetry",
    "Vehicle",
    "VehicleError",
    "arm_when_ready",
    "decode_custom_mode",
    "encode_custom_mode",
    "parse_mode",
]
