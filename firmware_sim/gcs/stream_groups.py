"""ArduPilot's telemetry stream groups as ArduSub fills them: which messages each SRn_ rate drives, and ArduSub's
default rates (GCS_MAVLink_Sub / GCS_Common stream tables; docs/sitl.md, Looking like ArduSub)."""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2


@dataclass(frozen=True)
class StreamGroup:
    """One ArduPilot stream group: SR0_<param> rate, its MAV_DATA_STREAM id (None: only via ALL) and message ids."""

    param: str
    stream_id: int | None
    messages: tuple[int, ...]


GROUPS: tuple[StreamGroup, ...] = (
    StreamGroup("RAW_SENS", mavlink2.MAV_DATA_STREAM_RAW_SENSORS,
                (mavlink2.MAVLINK_MSG_ID_RAW_IMU, mavlink2.MAVLINK_MSG_ID_SCALED_IMU2,
                 mavlink2.MAVLINK_MSG_ID_SCALED_PRESSURE, mavlink2.MAVLINK_MSG_ID_SCALED_PRESSURE2)),
    StreamGroup("EXT_STAT", mavlink2.MAV_DATA_STREAM_EXTENDED_STATUS,
                (mavlink2.MAVLINK_MSG_ID_SYS_STATUS, mavlink2.MAVLINK_MSG_ID_MISSION_CURRENT,
                 mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT,
                 mavlink2.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT, mavlink2.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT,
                 mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT)),
    StreamGroup("RC_CHAN", mavlink2.MAV_DATA_STREAM_RC_CHANNELS,
                (mavlink2.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, mavlink2.MAVLINK_MSG_ID_RC_CHANNELS)),
    StreamGroup("RAW_CTRL", mavlink2.MAV_DATA_STREAM_RAW_CONTROLLER, ()),
    StreamGroup("POSITION", mavlink2.MAV_DATA_STREAM_POSITION,
                (mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                 mavlink2.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED)),
    StreamGroup("EXTRA1", mavlink2.MAV_DATA_STREAM_EXTRA1,
                (mavlink2.MAVLINK_MSG_ID_ATTITUDE, mavlink2.MAVLINK_MSG_ID_AHRS2)),
    StreamGroup("EXTRA2", mavlink2.MAV_DATA_STREAM_EXTRA2, (mavlink2.MAVLINK_MSG_ID_VFR_HUD,)),
    StreamGroup("EXTRA3", mavlink2.MAV_DATA_STREAM_EXTRA3,
                (mavlink2.MAVLINK_MSG_ID_RANGEFINDER, mavlink2.MAVLINK_MSG_ID_DISTANCE_SENSOR,
                 mavlink2.MAVLINK_MSG_ID_SYSTEM_TIME, mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS,
                 mavlink2.MAVLINK_MSG_ID_EKF_STATUS_REPORT)),
    StreamGroup("PARAMS", None, ()),
    StreamGroup("ADSB", None, ()),
)
GROUP_BY_STREAM_ID: dict[int, StreamGroup] = {g.stream_id: g for g in GROUPS if g.stream_id is not None}
# In no group, so off until MAV_CMD_SET_MESSAGE_INTERVAL asks for them, as ArduPilot streams any message it
# can send (MAVSDK asks EXTENDED_SYS_STATE at connect; HOME_POSITION by Telemetry.set_rate_home).
ON_REQUEST: tuple[int, ...] = (mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, mavlink2.MAVLINK_MSG_ID_HOME_POSITION,
                               mavlink2.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, mavlink2.MAVLINK_MSG_ID_FLIGHT_INFORMATION)
