"""What PX4 accepts in a mission list: MAV_MISSION_RESULT codes, frames and commands, and
the per-item verdicts of PX4's parse_mavlink_mission_item (missions and rally points; fence
items are geofence.py's). Pure: the server (mission_server.py) and the executor use them.
"""

from __future__ import annotations

import math

from companion.core.mission_item import MissionItem
from companion.dialect import mavlink as mavlink2

from . import geofence

# MAV_MISSION_RESULT
ACCEPTED = mavlink2.MAV_MISSION_ACCEPTED
ERROR = mavlink2.MAV_MISSION_ERROR
UNSUPPORTED_FRAME = mavlink2.MAV_MISSION_UNSUPPORTED_FRAME
UNSUPPORTED = mavlink2.MAV_MISSION_UNSUPPORTED
NO_SPACE = mavlink2.MAV_MISSION_NO_SPACE
INVALID = mavlink2.MAV_MISSION_INVALID
INVALID_PARAM1 = mavlink2.MAV_MISSION_INVALID_PARAM1
INVALID_SEQUENCE = mavlink2.MAV_MISSION_INVALID_SEQUENCE
OPERATION_CANCELLED = mavlink2.MAV_MISSION_OPERATION_CANCELLED

FRAME_GLOBAL = 0
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
FLOAT_GLOBAL_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT})
INT_GLOBAL_FRAMES = frozenset({FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT_INT})

# Position commands PX4 takes in a global frame (mission type 0).
CMD_WAYPOINT = 16
CMD_LOITER_UNLIM = 17
CMD_LOITER_TIME = 19
CMD_RETURN_TO_LAUNCH = 20
CMD_LAND = 21
CMD_TAKEOFF = 22
CMD_DELAY = 93
CMD_DO_JUMP = 177
CMD_DO_CHANGE_SPEED = 178
CMD_DO_SET_HOME = 179
CMD_DO_SET_ROI = 201
CMD_RALLY_POINT = 5100
GLOBAL_MISSION_COMMANDS = frozenset(
    {CMD_WAYPOINT, CMD_LOITER_UNLIM, CMD_LOITER_TIME, CMD_LAND, CMD_TAKEOFF}
)
# Frame-2 (no position) commands: the five the executor acts on, plus the camera/gimbal/marker
# items PX4 also accepts, which the executor passes over as no-ops.
MISSION_FRAME_COMMANDS = frozenset(
    {
        CMD_DO_JUMP,
        CMD_DO_CHANGE_SPEED,
        CMD_RETURN_TO_LAUNCH,
        CMD_DO_SET_HOME,
        CMD_DELAY,
        112,  # CONDITION_DELAY
        114,  # CONDITION_DISTANCE
        189,  # DO_LAND_START
        203,  # DO_DIGICAM_CONTROL
        204,  # DO_MOUNT_CONFIGURE
        205,  # DO_MOUNT_CONTROL
        206,  # DO_SET_CAM_TRIGG_DIST
        214,  # DO_SET_CAM_TRIGG_INTERVAL
        530,  # SET_CAMERA_MODE
        1000,  # DO_GIMBAL_MANAGER_PITCHYAW
        1001,  # DO_GIMBAL_MANAGER_CONFIGURE
        2000,  # IMAGE_START_CAPTURE
        2001,  # IMAGE_STOP_CAPTURE
        2003,  # DO_TRIGGER_CONTROL
        2500,  # VIDEO_START_CAPTURE
        2501,  # VIDEO_STOP_CAPTURE
        3000,  # DO_VTOL_TRANSITION
    }
)
# Commands that belong to another mission type (PX4 rejects them in a mission with ERROR).
FOREIGN_IN_MISSION = frozenset(geofence.FENCE_COMMANDS | {CMD_RALLY_POINT})


def item_error(item: MissionItem, int_mode: bool) -> tuple[int, str] | None:
    """PX4's parse_mavlink_mission_item verdict for a mission-type-0 item, or None if OK."""
    frame, cmd = item.frame, item.command
    global_frame = frame in FLOAT_GLOBAL_FRAMES or (int_mode and frame in INT_GLOBAL_FRAMES)
    if global_frame:
        if cmd in GLOBAL_MISSION_COMMANDS:
            return None
        if cmd == CMD_DO_SET_ROI:
            if math.isfinite(item.param1) and int(item.param1) in (0, 3):
                return None
            return INVALID_PARAM1, f"DO_SET_ROI mode param1={item.param1} not NONE/LOCATION"
        if cmd in FOREIGN_IN_MISSION:
            return ERROR, f"command {cmd} belongs to a fence/rally list, not a mission"
        return UNSUPPORTED, f"command {cmd} is not supported in global frame {frame}"
    if frame == FRAME_MISSION:
        if cmd in MISSION_FRAME_COMMANDS:
            return None
        if cmd == CMD_DO_SET_ROI:
            if math.isfinite(item.param1) and int(item.param1) in (0, 1, 2):
                return None
            return INVALID_PARAM1, f"DO_SET_ROI mode param1={item.param1} not NONE/WPNEXT/WPINDEX"
        return UNSUPPORTED, f"command {cmd} is not supported in MAV_FRAME_MISSION"
    return UNSUPPORTED_FRAME, f"frame {frame} is not supported"


def rally_error(item: MissionItem, int_mode: bool) -> tuple[int, str] | None:
    global_frame = item.frame in FLOAT_GLOBAL_FRAMES or (
        int_mode and item.frame in INT_GLOBAL_FRAMES
    )
    if not global_frame:
        return UNSUPPORTED_FRAME, f"frame {item.frame} is not supported for a rally point"
    if item.command != CMD_RALLY_POINT:
        return UNSUPPORTED, f"command {item.command} is not a rally point (5100)"
    return None
