"""What the firmware reads each autopilot tick: the contract between a simulated (or real) vehicle's sensors
and the autopilot."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

# The autopilot board's own barometer inside the dry enclosure, read when the firmware needs it (its driver): the
# pressure (Pa) and temperature (degC) at a simulated time (s)
BoardBarometer = Callable[[float], tuple[float, float]]


class SensorReading(NamedTuple):
    """What the firmware sees each autopilot tick (a NamedTuple: immutable, and built 400 times a simulated
    second, where a frozen dataclass costs four times as much).

    time_s: simulated time since boot (s); pressure_pa: absolute pressure of the external depth sensor's
    latest sample; temperature_c: water temperature; velocity_mps: a perfect vertical velocity (m/s, down) from
    the ideal sensor, None to make the firmware estimate it; depth_healthy: False when the sensor dropped out;
    leak: the leak detector reports water (ArduSub's AP_LeakDetector); accel_mps2: the accelerometer's vertical
    reading (m/s^2, + down), None without one; pressure_time_s: when the pressure sample was taken (s; None:
    at time_s), so the firmware fuses a sample once, when it is new; range_m: the downward rangefinder's
    distance to the seafloor (m; math.inf: no echo within its reach), None: no reading this tick.
    """

    time_s: float
    pressure_pa: float
    temperature_c: float
    velocity_mps: float | None
    depth_healthy: bool = True
    leak: bool = False
    accel_mps2: float | None = None
    pressure_time_s: float | None = None
    range_m: float | None = None
