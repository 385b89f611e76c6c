"""The downward rangefinder the firmware sees: the distance from the vehicle's true depth to the seafloor.

A sonar (a Blue Robotics Ping) hears the seafloor at environment.bottom_depth when it is within its maximum
range; farther away, or with no bottom (.inf), there is no echo (math.inf). Closer than its minimum it still
reads the distance (the firmware flags it out of range). Noise is white Gaussian, proportional to the distance,
drawn from the seed and the reading's time, so a run reads the same ranges whether its quiet ticks ran compiled
or one by one (the sonar is read only at the ticks Python runs, which include every stream tick).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from firmware_sim.vehicle.readings import SensorReading


@dataclass(frozen=True)
class RangefinderModel:
    """bottom_depth_m: the seafloor (m, math.inf: none); max_range_m: farthest echo (m); noise: standard deviation
    of each reading as a fraction of the distance; seed: noise generator seed."""

    bottom_depth_m: float = math.inf
    max_range_m: float = 30.0
    noise: float = 0.0
    seed: int = 0

    @classmethod
    def from_config(cls, environment: dict, section: dict) -> RangefinderModel:
        """The model from the `environment:` and `rangefinder:` configuration sections."""
        return cls(environment["bottom_depth"], section["max_range"], section["noise"], section["seed"])


class Rangefinder:
    """Samples the model from the true depth, with noise reproducible from the model's seed and the time."""

    def __init__(self, model: RangefinderModel) -> None:
        self.model = model

    def range_m(self, time_s: float, depth_m: float) -> float:
        """The distance (m) the sonar reads at time_s (s) at the true depth_m (m, positive down); math.inf: no
        echo."""
        m = self.model
        distance = max(m.bottom_depth_m - max(depth_m, 0.0), 0.0)
        if distance > m.max_range_m:
            return math.inf
        if m.noise > 0.0:
            draw = random.Random(f"{m.seed}:{round(time_s * 1e6)}").gauss(0.0, m.noise * distance)
            distance = max(distance + draw, 0.0)
        return distance

    def with_range(self, reading: SensorReading, depth_m: float) -> SensorReading:
        """The depth sensor's reading with this sonar's, at its time and the true depth_m (m), added."""
        return reading._replace(range_m=self.range_m(reading.time_s, depth_m))
