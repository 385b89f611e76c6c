"""The dry enclosure's air, as the autopilot board's own barometer reads it (ArduSub's barometer 0, SCALED_PRESSURE:
what FS_PRESS_* and FS_TEMP_* watch on a BlueROV2, the Bar30 outside being barometer 1).

The enclosure is sealed at the surface with the water's temperature and the atmosphere's pressure; the electronics
then warm its air first-order towards sensors.enclosure_warming_c above the water, with time constant
sensors.enclosure_warming_s, and the sealed air's pressure follows its temperature (the ideal gas at a constant
volume: p = p0 T / T0). A closed form in time, which the firmware reads when it needs it (firmware_sim.vehicle.
readings.BoardBarometer): the same whichever of a run's ticks ran compiled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

KELVIN = 273.15


@dataclass(frozen=True)
class EnclosureModel:
    """sealed_pa, water_c: the atmosphere's pressure (Pa) and the water's temperature (degC) it was sealed at;
    warming_c: how far above the water the electronics bring it (degC); warming_s: how fast (s, time constant)."""

    sealed_pa: float = 101325.0
    water_c: float = 15.0
    warming_c: float = 8.0
    warming_s: float = 600.0

    @classmethod
    def from_section(cls, section: dict) -> EnclosureModel:
        """The model from the `sensors:` configuration section."""
        return cls(section["atmosphere_pa"], section["temperature_c"], section["enclosure_warming_c"],
                   section["enclosure_warming_s"])

    def temperature_c(self, time_s: float) -> float:
        """The air's temperature (degC) at time_s (s) since boot."""
        return self.water_c + self.warming_c * (1.0 - math.exp(-max(time_s, 0.0) / self.warming_s))

    def reading(self, time_s: float) -> tuple[float, float]:
        """The board barometer's reading at time_s (s) (the firmware's BoardBarometer): the air's pressure (Pa), the
        sealed pressure times the temperature's ratio (K), and its temperature (degC)."""
        temperature_c = self.temperature_c(time_s)
        return self.sealed_pa * (temperature_c + KELVIN) / (self.water_c + KELVIN), temperature_c
