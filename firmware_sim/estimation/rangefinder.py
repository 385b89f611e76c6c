"""The downward rangefinder as the firmware configures and reports it (ArduPilot's RNGFND1_* and AP_RangeFinder).

The reading itself comes with every SensorReading (range_m) from the process that runs the firmware; here is
what the firmware makes of it: whether one is fitted (RNGFND1_TYPE, RNGFND1_ORIENT) and whether a reading is
within RNGFND1_MIN_CM..RNGFND1_MAX_CM (AP_RangeFinder_Backend's status: a reading outside is still data, out of
range). None is fitted by default, as in ArduSub; one fitted is a Blue Robotics Ping sonar on BlueOS, which
forwards its distance over MAVLink (type 10). SURFTRAK follows the good readings low-passed, as ArduSub's
read_rangefinder filters them for its terrain offset (sensors.cpp, rangefinder_state.alt_filt).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

RNGFND_TYPE_NONE = 0
RNGFND_TYPE_MAVLINK = 10          # AP_RangeFinder type 10: DISTANCE_SENSOR from a companion (BlueOS's Ping driver)
ROTATION_PITCH_270 = 25           # facing down (MAV_SENSOR_ROTATION_PITCH_270)


@dataclass(frozen=True)
class RangefinderConfig:
    """The RNGFND1_* defaults: fitted (type MAVLink) or not (type 0), and the valid range (m), a Ping sonar's
    0.5..30 m (Blue Robotics, Ping Echosounder technical guide: 30 m range)."""

    fitted: bool = False
    min_m: float = 0.5
    max_m: float = 30.0

    @property
    def type(self) -> int:
        """RNGFND1_TYPE's default."""
        return RNGFND_TYPE_MAVLINK if self.fitted else RNGFND_TYPE_NONE


def in_range(range_m: float, min_m: float, max_m: float) -> bool:
    """A reading (m; inf: no echo) inside the valid range, what AP_RangeFinder calls Good."""
    return min_m <= range_m <= max_m


FILTER_CUTOFF_HZ = 0.25   # ArduSub config.h RANGEFINDER_WPNAV_FILT_HZ: the cutoff of the range SURFTRAK follows
FILTER_TIMEOUT_S = 1.0    # RANGEFINDER_TIMEOUT_MS: a filter without a good reading this long restarts at the next


@dataclass(frozen=True)
class RangeFilter:
    """The low-passed range (m) and the time (s) of the good reading it last took."""

    range_m: float
    time_s: float


def filter_range(previous: RangeFilter | None, time_s: float, range_m: float) -> RangeFilter:
    """previous updated with a good reading range_m (m) at time_s (s): a first-order low pass at
    FILTER_CUTOFF_HZ (ArduPilot's LowPassFilter, alpha = dt / (dt + 1 / (2 pi fc)), at the readings' own
    interval), restarted at the reading when none came for FILTER_TIMEOUT_S (sensors.cpp's reset). A sonar's
    noise of sigma at 400 Hz leaves sqrt(alpha / (2 - alpha)) sigma, 4.4 %: 3.5 mm of 1 % at 8 m."""
    if previous is None or time_s - previous.time_s > FILTER_TIMEOUT_S:
        return RangeFilter(range_m, time_s)
    dt = time_s - previous.time_s
    alpha = dt / (dt + 1.0 / (2.0 * math.pi * FILTER_CUTOFF_HZ))
    return RangeFilter(previous.range_m + alpha * (range_m - previous.range_m), time_s)


def filter_fresh(f: RangeFilter | None, time_s: float) -> bool:
    """The filter took a good reading within FILTER_TIMEOUT_S of time_s (Sub::rangefinder_alt_ok's timeout)."""
    return f is not None and time_s - f.time_s < FILTER_TIMEOUT_S
