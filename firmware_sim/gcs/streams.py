"""Telemetry stream scheduling in simulated time: ArduPilot's stream groups, SRn_ rates, per-message intervals.

Groups and their default rates follow ArduSub (GCS_MAVLink_Sub / GCS_Common stream tables; docs/sitl.md,
Looking like ArduSub). MAV_CMD_SET_MESSAGE_INTERVAL overrides one message; REQUEST_DATA_STREAM sets a whole group.
Deadlines are absolute (next += interval), so a stream keeps its rate at any autopilot tick rate.
One schedule serves every link (ArduPilot keeps one per channel): a rate one ground station sets,
all of them get.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2


@dataclass(frozen=True)
class StreamGroup:
    """One ArduPilot stream group: SR0_<param> rate, its MAV_DATA_STREAM id (None: only via ALL) and message ids."""

    param: str
    stream_id: int | None
    messages: tuple[int, ...]


GROUPS: tuple[StreamGroup, ...] = (
    StreamGroup("RAW_SENS", mavlink2.MAV_DATA_STREAM_RAW_SENSORS, (mavlink2.MAVLINK_MSG_ID_SCALED_PRESSURE2,)),
    StreamGroup("EXT_STAT", mavlink2.MAV_DATA_STREAM_EXTENDED_STATUS,
                (mavlink2.MAVLINK_MSG_ID_SYS_STATUS, mavlink2.MAVLINK_MSG_ID_MISSION_CURRENT,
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
                 mavlink2.MAVLINK_MSG_ID_SYSTEM_TIME, mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS)),
    StreamGroup("PARAMS", None, ()),
    StreamGroup("ADSB", None, ()),
)
GROUP_BY_STREAM_ID: dict[int, StreamGroup] = {g.stream_id: g for g in GROUPS if g.stream_id is not None}
# In no group, so off until MAV_CMD_SET_MESSAGE_INTERVAL asks for them, as ArduPilot streams any message it
# can send (MAVSDK asks EXTENDED_SYS_STATE at connect; HOME_POSITION by Telemetry.set_rate_home).
ON_REQUEST: tuple[int, ...] = (mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, mavlink2.MAVLINK_MSG_ID_HOME_POSITION,
                               mavlink2.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
_NO_GROUP = "-"
HEARTBEAT_INTERVAL_S = 1.0


@dataclass(frozen=True)
class StreamRates:
    """Default SR0_* rates in Hz (ArduSub's defaults); 0 switches a group off."""

    RAW_SENS: float = 2.0
    EXT_STAT: float = 2.0
    RC_CHAN: float = 2.0
    RAW_CTRL: float = 0.0
    POSITION: float = 3.0
    EXTRA1: float = 10.0
    EXTRA2: float = 10.0
    EXTRA3: float = 3.0
    PARAMS: float = 0.0
    ADSB: float = 0.0


class StreamScheduler:
    """Which telemetry messages are due at a simulated time, per group rate or per-message interval."""

    def __init__(self, group_rates_hz: dict[str, float], now_s: float = 0.0) -> None:
        self._group_of: dict[int, str] = {m: g.param for g in GROUPS for m in g.messages}
        self._group_of[mavlink2.MAVLINK_MSG_ID_HEARTBEAT] = ""
        self._group_of.update(dict.fromkeys(ON_REQUEST, _NO_GROUP))
        self._group_hz = {g.param: 0.0 for g in GROUPS}
        self._group_hz[""] = 1.0 / HEARTBEAT_INTERVAL_S
        self._group_hz[_NO_GROUP] = 0.0
        self._override_s: dict[int, float] = {}
        self._interval: dict[int, float] = {}
        self._next: dict[int, float] = {}
        self._next_any = math.inf
        for group, hz in group_rates_hz.items():
            self._group_hz[group] = hz
        for msg_id in self._group_of:
            self._reschedule(msg_id, now_s)

    def streamable(self, msg_id: int) -> bool:
        """True if the scheduler can send msg_id periodically."""
        return msg_id in self._group_of

    def interval_s(self, msg_id: int) -> float:
        """Current interval of msg_id (s); math.inf when off."""
        return self._interval.get(msg_id, math.inf)

    def set_group_rate(self, group: str, hz: float, now_s: float) -> None:
        """Set a group's rate (Hz, 0 off); messages with their own interval keep it."""
        self._group_hz[group] = hz
        for msg_id, g in self._group_of.items():
            if g == group:
                self._reschedule(msg_id, now_s)

    def set_message_interval(self, msg_id: int, interval_us: float, now_s: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL: interval in us, -1 off, 0 back to the group's default."""
        if interval_us == 0:
            self._override_s.pop(msg_id, None)
        else:
            self._override_s[msg_id] = math.inf if interval_us < 0 else interval_us * 1e-6
        self._reschedule(msg_id, now_s)

    def _reschedule(self, msg_id: int, now_s: float) -> None:
        override = self._override_s.get(msg_id)
        if override is not None:
            interval = override
        else:
            hz = self._group_hz[self._group_of[msg_id]]
            interval = 1.0 / hz if hz > 0.0 else math.inf
        self._interval[msg_id] = interval
        if math.isinf(interval):
            self._next.pop(msg_id, None)
        else:
            self._next[msg_id] = now_s
        self._next_any = min(self._next.values(), default=math.inf)

    @property
    def next_due_s(self) -> float:
        """The simulated time (s) at which the next message falls due (math.inf: none streamed)."""
        return self._next_any

    def due(self, now_s: float) -> list[int]:
        """Message ids due at now_s, advancing their deadlines (an empty list costs one comparison)."""
        if now_s < self._next_any:
            return []
        out = []
        nxt = self._next
        for msg_id, t in nxt.items():
            if now_s >= t:
                out.append(msg_id)
                step = self._interval[msg_id]
                t += step
                nxt[msg_id] = t if t > now_s else now_s + step
        self._next_any = min(nxt.values())
        return out
