"""What the mock vehicle's messages are made of: encoded message specs, PX4's capability and
version words, sensor bits and the PARAM_VALUE packer (shared by telemetry, commands and the
parameter protocol, so none of them imports another for a constant).
"""

from __future__ import annotations

import struct

from companion.dialect import mavlink as mavlink2
from companion.dialect.framing import spec_for

from .params import MAV_PARAM_TYPE_UINT32

M = mavlink2

SYS_SENSORS = (
    M.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | M.MAV_SYS_STATUS_SENSOR_3D_MAG
    | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | M.MAV_SYS_STATUS_SENSOR_GPS
    | M.MAV_SYS_STATUS_AHRS
)
SYS_CONTROL = (
    M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | M.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
)
SYS_RC = M.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
SYS_BATTERY = M.MAV_SYS_STATUS_SENSOR_BATTERY
SYS_PREARM = M.MAV_SYS_STATUS_PREARM_CHECK
SYS_LOGGING = M.MAV_SYS_STATUS_LOGGING

CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | M.MAV_PROTOCOL_CAPABILITY_FTP
    | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)
PX4_VERSION = (1 << 24) | (15 << 16) | (4 << 8) | 255  # v1.15.4 official

S_HEARTBEAT = spec_for(M.MAVLink_heartbeat_message)
S_ATTITUDE = spec_for(M.MAVLink_attitude_message)
S_ATTITUDE_Q = spec_for(M.MAVLink_attitude_quaternion_message)
S_LOCAL_POS = spec_for(M.MAVLink_local_position_ned_message)
S_GLOBAL_POS = spec_for(M.MAVLink_global_position_int_message)
S_ODOMETRY = spec_for(M.MAVLink_odometry_message)
S_HIGHRES = spec_for(M.MAVLink_highres_imu_message)
S_ALTITUDE = spec_for(M.MAVLink_altitude_message)
S_VFR = spec_for(M.MAVLink_vfr_hud_message)
S_SYS_STATUS = spec_for(M.MAVLink_sys_status_message)
S_EXT_STATE = spec_for(M.MAVLink_extended_sys_state_message)
S_GPS_RAW = spec_for(M.MAVLink_gps_raw_int_message)
S_ORIGIN = spec_for(M.MAVLink_gps_global_origin_message)
S_HOME = spec_for(M.MAVLink_home_position_message)
S_BATTERY = spec_for(M.MAVLink_battery_status_message)
S_ESTIMATOR = spec_for(M.MAVLink_estimator_status_message)
S_TIMESYNC = spec_for(M.MAVLink_timesync_message)
S_PING = spec_for(M.MAVLink_ping_message)
S_SYSTEM_TIME = spec_for(M.MAVLink_system_time_message)
S_POS_TARGET_LOCAL = spec_for(M.MAVLink_position_target_local_ned_message)
S_ATT_TARGET = spec_for(M.MAVLink_attitude_target_message)
S_POS_TARGET_GLOBAL = spec_for(M.MAVLink_position_target_global_int_message)
S_MISSION_CURRENT = spec_for(M.MAVLink_mission_current_message)
S_EVENT_SEQUENCE = spec_for(M.MAVLink_current_event_sequence_message)
S_STATUSTEXT = spec_for(M.MAVLink_statustext_message)
S_COMMAND_ACK = spec_for(M.MAVLink_command_ack_message)
S_PARAM_VALUE = spec_for(M.MAVLink_param_value_message)

_PV_FLOAT = struct.Struct("<fHH16sB")
_PV_INT = struct.Struct("<iHH16sB")
_PV_UINT = struct.Struct("<IHH16sB")


def param_value_payload(name: str, value: float | int, ptype: int, count: int, index: int) -> bytes:
    """PARAM_VALUE payload packed from the value itself (byte-wise ints stay bit-exact)."""
    if ptype == 9:
        raw = _PV_FLOAT.pack(float(value), count, index, name.encode(), ptype)
    elif ptype == MAV_PARAM_TYPE_UINT32:
        raw = _PV_UINT.pack(int(value) & 0xFFFFFFFF, count, index, name.encode(), ptype)
    else:
        raw = _PV_INT.pack(int(value), count, index, name.encode(), ptype)
    trimmed = raw.rstrip(b"\x00")
    return trimmed if trimmed else raw[:1]
